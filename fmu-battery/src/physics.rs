//! Physics of the battery FMU (safe Rust, no FFI).
