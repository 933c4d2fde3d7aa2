// Tests of this crate embed Python through `scenes`: bake the libpython rpath into them too.
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
