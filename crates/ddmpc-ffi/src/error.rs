//! Error codes and the last error's message, in a fixed buffer (no heap, no std).

use core::ffi::c_char;
use core::fmt::{self, Write};
use core::sync::atomic::{AtomicU8, AtomicUsize, Ordering};

/// What a call returns: `DDMPC_OK` or why it failed ([`ddmpc_last_error_message`] says more).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DdmpcError {
    /// Success.
    DdmpcOk = 0,
    /// A pointer argument was NULL.
    DdmpcNullPointer = 1,
    /// A buffer was shorter than the call needs (for example `y_len` below the measurement's
    /// length).
    DdmpcShortBuffer = 2,
    /// A value is outside its domain (a setting, a parameter, a step index, an enum value).
    DdmpcInvalidValue = 3,
    /// The reference cannot be followed (it stops, turns too fast, or is not finite).
    DdmpcReference = 4,
    /// The solver could not be set up or refused the data.
    DdmpcSolver = 5,
    /// Memory could not be reserved.
    DdmpcOutOfMemory = 6,
    /// A panic inside the library was caught at the boundary (host builds; on bare metal a
    /// panic aborts).
    DdmpcPanic = 7,
    /// Any other error of the core.
    DdmpcOther = 8,
}

/// Capacity of the message buffer in bytes; longer messages are cut at a character boundary.
pub const DDMPC_MESSAGE_CAPACITY: usize = 256;

static MESSAGE: [AtomicU8; DDMPC_MESSAGE_CAPACITY] =
    [const { AtomicU8::new(0) }; DDMPC_MESSAGE_CAPACITY];
static MESSAGE_LEN: AtomicUsize = AtomicUsize::new(0);

/// Writes into [`MESSAGE`] from the start, dropping what does not fit.
struct Sink(usize);

impl Write for Sink {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for ch in s.chars() {
            let mut b = [0u8; 4];
            let bytes = ch.encode_utf8(&mut b).as_bytes();
            if self.0 + bytes.len() > DDMPC_MESSAGE_CAPACITY {
                return Ok(());
            }
            for &x in bytes {
                MESSAGE[self.0].store(x, Ordering::Relaxed);
                self.0 += 1;
            }
        }
        Ok(())
    }
}

/// Records `message` as the last error and returns `code`.
pub(crate) fn fail(code: DdmpcError, message: fmt::Arguments<'_>) -> DdmpcError {
    let mut sink = Sink(0);
    let _ = sink.write_fmt(message);
    MESSAGE_LEN.store(sink.0, Ordering::Release);
    code
}

/// The code and message of a core error.
pub(crate) fn from_core(e: &ddmpc::Error) -> DdmpcError {
    use ddmpc::Error as E;
    let code = match e {
        E::InvalidValue { .. } => DdmpcError::DdmpcInvalidValue,
        E::Shape { .. } => DdmpcError::DdmpcShortBuffer,
        E::Reference { .. } => DdmpcError::DdmpcReference,
        E::SolverSetup { .. } | E::DataUpdate { .. } => DdmpcError::DdmpcSolver,
        E::OutOfMemory { .. } => DdmpcError::DdmpcOutOfMemory,
        _ => DdmpcError::DdmpcOther,
    };
    fail(code, format_args!("{e}"))
}

/// Copies the last error's message into `buf` (at most `len − 1` bytes, then a NUL) and returns
/// the message's full length in bytes, as `snprintf` does: a return `>= len` means it was cut.
/// With `buf` NULL or `len` 0 it only returns the length. The message is the last failed call's
/// in the whole program (one buffer, not per thread: with several threads, read it on the
/// thread that failed before another call fails). UTF-8, at most
/// [`DDMPC_MESSAGE_CAPACITY`] bytes.
///
/// # Safety
/// `buf`, when not NULL, points to `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn ddmpc_last_error_message(buf: *mut c_char, len: usize) -> usize {
    let n = MESSAGE_LEN.load(Ordering::Acquire);
    if buf.is_null() || len == 0 {
        return n;
    }
    let m = n.min(len - 1);
    for i in 0..m {
        // SAFETY: i < len − 1 and the caller gives `len` writable bytes at `buf`
        unsafe { *buf.add(i) = MESSAGE[i].load(Ordering::Relaxed) as c_char };
    }
    // SAFETY: m < len
    unsafe { *buf.add(m) = 0 };
    n
}
