// The binary and tests embed Python through `scenes`: bake the libpython rpath into them so the loader finds
// the very libpython pyo3 linked against (the system one may live outside the loader path).
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
