//! The git commit a checkout is at, for the provenance of a run (`Provenance::git_commit`). Shared with the
//! records crate's build script (`build.rs` includes this file), which asks it about the checkout the harness
//! is built from; the library exposes it so the answer outside a checkout can be tested.

use std::path::{Path, PathBuf};
use std::process::Command;

/// What git says about a directory's checkout.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GitState {
    /// `git rev-parse HEAD` (40 hex digits), or "unknown" outside a git checkout or without git.
    pub commit: String,
    /// Whether tracked files differ from that commit (`git status --porcelain --untracked-files=no` prints
    /// anything); None when the commit is unknown.
    pub dirty: Option<bool>,
    /// Files whose change moves HEAD or the branch it names (HEAD, the branch's ref, packed-refs, the index):
    /// the build script reruns when one of them changes. Only files that exist.
    pub watch: Vec<PathBuf>,
}

/// The state of the checkout holding `dir`. Never fails: anything git cannot answer is "unknown".
pub fn git_state(dir: &Path) -> GitState {
    let git = |args: &[&str]| -> Option<String> {
        let o = Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(args)
            .env_remove("GIT_DIR")
            .env_remove("GIT_WORK_TREE")
            .output()
            .ok()?;
        o.status
            .success()
            .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = git(&["rev-parse", "--verify", "-q", "HEAD"]).filter(|c| is_commit_hash(c));
    let Some(commit) = commit else {
        return GitState {
            commit: "unknown".into(),
            dirty: None,
            watch: Vec::new(),
        };
    };
    // --no-optional-locks: status must not refresh the index, which would rerun this script on every build.
    let dirty = git(&[
        "--no-optional-locks",
        "status",
        "--porcelain",
        "--untracked-files=no",
    ])
    .map(|s| !s.is_empty());
    let mut names = vec!["HEAD".to_string(), "packed-refs".into(), "index".into()];
    names.extend(git(&["symbolic-ref", "-q", "HEAD"]));
    // `--git-path` resolves each name where git keeps it (a worktree's HEAD and index in its own git
    // directory, the branches in the common one); a relative answer is relative to `dir`.
    let watch = names
        .iter()
        .filter_map(|n| git(&["rev-parse", "--git-path", n]))
        .map(|p| dir.join(p))
        .filter(|p| p.exists())
        .collect();
    GitState { commit, dirty, watch }
}

/// 40 lowercase or uppercase hex digits (a SHA-1 commit name).
pub fn is_commit_hash(s: &str) -> bool {
    s.len() == 40 && s.chars().all(|c| c.is_ascii_hexdigit())
}
