// The commit the harness is built from, for the provenance every run's summary.json records
// (`records::Provenance`): `HARNESS_GIT_COMMIT` (40 hex digits, or "unknown" outside a git checkout or
// without git) and `HARNESS_GIT_DIRTY` ("true", "false" or "unknown"). Never fails the build. Reruns when
// HEAD, the branch it names, packed-refs or the index change, so a commit or checkout updates it; an edit
// of a tracked file that touches none of them leaves the dirty flag as of the last build.
#[path = "src/git.rs"]
mod git;

fn main() {
    let dir = std::path::PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let state = git::git_state(&dir);
    println!("cargo:rustc-env=HARNESS_GIT_COMMIT={}", state.commit);
    let dirty = state
        .dirty
        .map(|d| d.to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=HARNESS_GIT_DIRTY={dirty}");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/git.rs");
    for p in &state.watch {
        println!("cargo:rerun-if-changed={}", p.display());
    }
}
