//! Physics of the driver FMU (safe Rust, no FFI).
