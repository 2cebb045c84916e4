//! The C API of `crates/ddmpc-ffi` as one static library for the chip. A crate of the
//! firmware's workspace, so `core`, `alloc`, nalgebra and the core are built once for both.
#![no_std]

pub use ddmpc_ffi::*;
