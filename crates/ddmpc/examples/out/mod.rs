//! The examples' output: `out::say!` is `println!` for a closed stdout (`example | head`), which
//! ends the program quietly with status 141, a shell's status for a closed pipe, where
//! `println!` would panic.

use std::io::Write;

/// Writes `args` and a newline to stdout: exits 141 once the reader has gone, 1 on any other
/// write error.
pub fn write_line(args: std::fmt::Arguments) {
    if let Err(e) = writeln!(std::io::stdout().lock(), "{args}") {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("error: writing to stdout: {e}");
        std::process::exit(1);
    }
}

/// `println!`, quiet on a closed stdout (see [`write_line`]).
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::out::write_line(format_args!($($arg)*))
    };
}
pub(crate) use say;
