//! Physics of the motor-drive FMU (safe Rust, no FFI).
