//! Bakes the libpython rpath into every binary of this crate (tests included) and records which interpreter
//! pyo3 linked against, so that the runtime provisions packages for exactly that interpreter.
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
    let cfg = pyo3_build_config::get();
    if let Some(exe) = cfg.executable() {
        println!("cargo:rustc-env=HARNESS_LINKED_PYTHON={exe}");
    }
    println!(
        "cargo:rustc-env=HARNESS_LINKED_PYTHON_VERSION={}.{}",
        cfg.version().major,
        cfg.version().minor
    );
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
}
