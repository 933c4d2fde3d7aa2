//! Compiles the committed model in when `weights/default.safetensors` exists (cfg `committed_model`).
fn main() {
    println!("cargo::rustc-check-cfg=cfg(committed_model)");
    // The directory: a file added to it or removed from it reruns this script.
    println!("cargo::rerun-if-changed=weights");
    if std::path::Path::new("weights/default.safetensors").exists() {
        println!("cargo::rustc-cfg=committed_model");
    }
}
