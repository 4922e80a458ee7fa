//! Physics of the vehicle FMU (safe Rust, no FFI).
