//! The paper scenario's closed loop on a Cortex-M7, plant simulated on the chip. Prints each
//! step's input (to compare with the host) and each run's costs over semihosting: the
//! instructions per step (QEMU's `-icount shift=0` ties SysTick to the instruction count),
//! the heap's and the stack's high-water marks and the allocations made inside steps.
#![no_std]
#![no_main]

extern crate alloc;

mod scenario;

use core::alloc::{GlobalAlloc, Layout};
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicUsize, Ordering};

use alloc::vec::Vec;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use embedded_alloc::LlffHeap;

/// The heap the controllers are built in.
const HEAP_BYTES: usize = 3 * 1024 * 1024;
static mut HEAP_MEM: [MaybeUninit<u8>; HEAP_BYTES] = [MaybeUninit::uninit(); HEAP_BYTES];

/// The heap, counting what it hands out.
struct Counting {
    heap: LlffHeap,
    allocations: AtomicUsize,
    live: AtomicUsize,
    peak: AtomicUsize,
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = self.heap.alloc(layout);
        if !p.is_null() {
            self.allocations.fetch_add(1, Ordering::Relaxed);
            let live = self.live.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            self.peak.fetch_max(live, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        self.live.fetch_sub(layout.size(), Ordering::Relaxed);
        self.heap.dealloc(ptr, layout);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting {
    heap: LlffHeap::empty(),
    allocations: AtomicUsize::new(0),
    live: AtomicUsize::new(0),
    peak: AtomicUsize::new(0),
};

/// Written over the free stack at start; the deepest word no longer holding it is the stack's
/// high-water mark.
const PAINT: u32 = 0xA5A5_5A5A;

extern "C" {
    static mut __ebss: u32;
    static _stack_start: u32;
}

/// Paints from the end of the statics up to a little below the current stack pointer.
fn paint_stack() {
    let sp = cortex_m::register::msp::read() as usize - 256;
    let mut p = core::ptr::addr_of_mut!(__ebss) as usize;
    while p < sp {
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// Bytes of stack used since [`paint_stack`].
fn stack_used() -> usize {
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = core::ptr::addr_of_mut!(__ebss) as usize;
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    top - p
}

/// SysTick ticks between two readings (it counts down, 24 bits).
fn ticks(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & 0x00FF_FFFF
}

fn median(v: &mut [u32]) -> u32 {
    v.sort_unstable();
    v[v.len() / 2]
}

#[entry]
fn main() -> ! {
    unsafe {
        ALLOCATOR
            .heap
            .init(core::ptr::addr_of_mut!(HEAP_MEM) as usize, HEAP_BYTES)
    };
    paint_stack();
    let mut cp = cortex_m::Peripherals::take().unwrap_or_else(|| fail("no peripherals"));
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00FF_FFFF);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();
    // instructions per tick: a loop of a known instruction count (`delay` runs two
    // instructions per iteration of half the count)
    let t0 = SYST::get_current();
    cortex_m::asm::delay(1_000_000);
    let calibration = ticks(t0, SYST::get_current());
    hprintln!("calibration 1000000 {}", calibration);
    hprintln!("heap_bytes {}", HEAP_BYTES);
    let mut status = 0;
    for run in &scenario::RUNS {
        ALLOCATOR
            .peak
            .store(ALLOCATOR.live.load(Ordering::Relaxed), Ordering::Relaxed);
        let live_before = ALLOCATOR.live.load(Ordering::Relaxed);
        let (mut ctrl, plant, mut x) =
            scenario::build(run).unwrap_or_else(|e| fail_with(run.name, &e));
        let built = ALLOCATOR.live.load(Ordering::Relaxed) - live_before;
        let allocs_before = ALLOCATOR.allocations.load(Ordering::Relaxed);
        let mut per_step: Vec<u32> = Vec::with_capacity(ctrl.n_steps());
        let mut fallbacks = 0;
        let allocs_per_step_buffer = ALLOCATOR.allocations.load(Ordering::Relaxed);
        for k in 0..ctrl.n_steps() {
            let t0 = SYST::get_current();
            let out = ctrl.step(k, &x);
            let t1 = SYST::get_current();
            let out = out.unwrap_or_else(|e| fail_with(run.name, &e));
            per_step.push(ticks(t0, t1));
            if !out.status.is_solved() {
                fallbacks += 1;
            }
            hprintln!("u {} {} {:e} {:e}", run.name, k, out.u[0], out.u[1]);
            plant.advance(&mut x, out.u);
        }
        // the one allocation of `per_step` happened before the steps
        let step_allocs = ALLOCATOR.allocations.load(Ordering::Relaxed) - allocs_per_step_buffer;
        let worst = per_step.iter().copied().max().unwrap_or(0);
        let med = median(&mut per_step);
        hprintln!(
            "run {} steps {} fallbacks {} ticks_median {} ticks_worst {} step_allocations {} construction_allocations {} heap_live {} heap_peak {}",
            run.name,
            ctrl.n_steps(),
            fallbacks,
            med,
            worst,
            step_allocs,
            allocs_before,
            built,
            ALLOCATOR.peak.load(Ordering::Relaxed) - live_before
        );
        if step_allocs != 0 || fallbacks != 0 {
            status = 1;
        }
        drop(ctrl);
        ALLOCATOR.allocations.store(0, Ordering::Relaxed);
    }
    hprintln!("heap_peak {}", ALLOCATOR.peak.load(Ordering::Relaxed));
    hprintln!("stack_peak {}", stack_used());
    debug::exit(if status == 0 {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::nop();
    }
}

fn fail(what: &str) -> ! {
    hprintln!("error {}", what);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::nop();
    }
}

fn fail_with(run: &str, e: &ddmpc::Error) -> ! {
    hprintln!("error {} {}", run, e);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::nop();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("panic {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::nop();
    }
}
