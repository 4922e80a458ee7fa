// The importer's logger callback is variadic; stable Rust cannot define one, so a few lines
// of C format the message and hand the text to Rust (src/ffi.rs).
fn main() {
    println!("cargo:rerun-if-changed=csrc/logger.c");
    cc::Build::new()
        .file("csrc/logger.c")
        .compile("fmi_import_logger");
}
