//! What the CLI tests share: the harness binary run from the repository's root (so paths such as
//! `policy/examples/...` resolve), and the check that a run succeeded.
#![allow(dead_code)] // each test file uses its own part

use std::path::PathBuf;
use std::process::{Command, Output};

/// The repository's root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Runs the harness binary with `args` from the repository's root.
pub fn harness(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap()
}

/// Runs the harness and fails the test, with its stderr, unless it succeeded.
pub fn run_ok(args: &[&str]) -> Output {
    let o = harness(args);
    assert!(
        o.status.success(),
        "{args:?}:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}
