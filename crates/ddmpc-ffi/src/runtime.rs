//! What a Rust static library without std needs from the C program it is linked into: a
//! global allocator (C's `malloc`, `memalign` and `free`; newlib has all three) and a panic
//! handler. Bare-metal targets build with `panic = "abort"`: a panic cannot unwind into C, so
//! the handler calls C's `abort()` (under semihosting, QEMU exits with a failure status).

use core::alloc::{GlobalAlloc, Layout};
use core::ffi::c_void;

extern "C" {
    fn malloc(size: usize) -> *mut c_void;
    fn memalign(align: usize, size: usize) -> *mut c_void;
    fn free(ptr: *mut c_void);
    fn abort() -> !;
}

/// `malloc` aligns to 8 bytes on the 32-bit ARM targets (newlib's `MALLOC_ALIGNMENT`).
const MALLOC_ALIGN: usize = 8;

struct CAllocator;

unsafe impl GlobalAlloc for CAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: C's allocator, any size; NULL on failure is what GlobalAlloc expects
        unsafe {
            if layout.align() <= MALLOC_ALIGN {
                malloc(layout.size()).cast()
            } else {
                memalign(layout.align(), layout.size()).cast()
            }
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, _layout: Layout) {
        // SAFETY: `ptr` came from malloc or memalign above
        unsafe { free(ptr.cast()) }
    }
}

#[global_allocator]
static ALLOCATOR: CAllocator = CAllocator;

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    // SAFETY: C's abort never returns
    unsafe { abort() }
}
