//! Provisioning of the Python side: the pinned `mujoco` package and its few dependencies, installed on first
//! use into a cache directory with the very interpreter pyo3 linked against, then put on `sys.path`.
//!
//! Why `pip install --target` rather than a venv: the interpreter is embedded, so there is no `python`
//! process whose prefix a venv could redirect; a target directory on `sys.path` is all that is needed, and
//! it cannot be broken by PYTHONHOME. The install goes into a temporary sibling directory and is renamed
//! into place, so a killed install never leaves a half-provisioned environment behind.

use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The exact Python packages the harness runs on. Changing a pin changes the cache directory name, so old
/// and new environments never mix.
pub const MUJOCO_VERSION: &str = "4.0.1";
pub const PINNED_PACKAGES: &[&str] = &[
    "mujoco==4.0.1",
    "mujoco-core==4.0.1",
    "numpy==2.4.6",
    // `import mujoco` imports glfw; EGL rendering goes through PyOpenGL.
    "glfw==2.11.1",
    "pyopengl==3.1.10",
];

/// The dataset writers and readers (`harness collect`, `offline-eval`): zarr-python 2 (3DFA's loader uses its
/// `DirectoryStore` and `LRUStoreCache`, which zarr 3 removed) with numcodecs' Blosc, and pyarrow for
/// LeRobot's
/// parquet, with their pure-Python dependencies (installed without dependency resolution, so every one is
/// listed). numpy is the pinned one above. Installed on first use only, into a directory of their own.
pub const DATASET_PACKAGES: &[&str] = &[
    "zarr==2.18.7",
    "numcodecs==0.15.2",
    "asciitree==1.0.0",
    "fasteners==0.20",
    "deprecated==1.3.1",
    "wrapt==2.5.2",
    "pyarrow==22.0.0",
];

/// Environment variable naming an existing directory (site-packages or a `--target` dir) that already holds
/// the packages; provisioning is then skipped.
pub const PYTHONPATH_ENV: &str = "HARNESS_PYTHON_PACKAGES";
/// Environment variable overriding the cache root (default: `$XDG_CACHE_HOME` or `~/.cache`).
pub const CACHE_ENV: &str = "HARNESS_CACHE_DIR";

/// The interpreter pyo3 linked against, recorded by build.rs.
pub fn linked_python() -> &'static str {
    option_env!("HARNESS_LINKED_PYTHON").unwrap_or("python3")
}

pub fn linked_python_version() -> &'static str {
    env!("HARNESS_LINKED_PYTHON_VERSION")
}

fn cache_root() -> PathBuf {
    if let Some(dir) = std::env::var_os(CACHE_ENV) {
        return PathBuf::from(dir);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("bimanual-harness")
}

/// Directory name that changes whenever the interpreter version or a pin changes.
fn env_dir_name() -> String {
    format!(
        "py{}-mujoco{}-{:08x}",
        linked_python_version(),
        MUJOCO_VERSION,
        pins_hash(PINNED_PACKAGES)
    )
}

fn pins_hash(pins: &[&str]) -> u32 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in pins.join(" ").bytes() {
        h = (h ^ b as u64).wrapping_mul(0x100000001b3);
    }
    h as u32
}

/// A directory holding `pins` (installed on first use, like the pinned packages) for an optional feature
/// named `label`, e.g. the dataset writers; the caller puts it on `sys.path`.
pub fn feature_packages_dir(label: &str, pins: &[&str]) -> Result<PathBuf> {
    let root = cache_root();
    let name = format!("py{}-{label}-{:08x}", linked_python_version(), pins_hash(pins));
    let dir = root.join(&name);
    if !dir.join(".complete").is_file() {
        install_into(&root, &dir, &name, pins)?;
    }
    Ok(dir)
}

/// Returns the directory to put on `sys.path`, provisioning it if needed.
pub fn packages_dir() -> Result<PathBuf> {
    static DIR: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    DIR.get_or_init(|| resolve().map_err(|e| format!("{e:#}")))
        .clone()
        .map_err(|e| anyhow!(e))
}

fn resolve() -> Result<PathBuf> {
    if let Some(dir) = std::env::var_os(PYTHONPATH_ENV) {
        let dir = PathBuf::from(dir);
        if !dir.join("mujoco").is_dir() {
            bail!(
                "{PYTHONPATH_ENV}={} holds no `mujoco` package; unset it to let the harness provision \
                 mujoco=={MUJOCO_VERSION} itself, or install it there with \
                 `{} -m pip install --target {} {}`",
                dir.display(),
                linked_python(),
                dir.display(),
                PINNED_PACKAGES.join(" ")
            );
        }
        return Ok(dir);
    }
    let root = cache_root();
    let dir = root.join(env_dir_name());
    if dir.join(".complete").is_file() {
        return Ok(dir);
    }
    install(&root, &dir)?;
    Ok(dir)
}

fn install(root: &Path, dir: &Path) -> Result<()> {
    install_into(root, dir, &env_dir_name(), PINNED_PACKAGES)
}

fn install_into(root: &Path, dir: &Path, name: &str, pins: &[&str]) -> Result<()> {
    std::fs::create_dir_all(root).with_context(|| {
        format!(
            "cannot create the cache directory {} (set {CACHE_ENV} to a writable one)",
            root.display()
        )
    })?;
    let tmp = root.join(format!("{name}.partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    eprintln!(
        "harness: first use: installing {} for Python {} into {} (one time, about a minute)…",
        pins.join(" "),
        linked_python_version(),
        dir.display()
    );
    let python = linked_python();
    let out = Command::new(python)
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-deps", "--target"])
        .arg(&tmp)
        .args(pins)
        .output()
        .with_context(|| format!("cannot run `{python} -m pip`: install pip for that interpreter (Debian: apt-get install python3-pip)"))?;
    if !out.status.success() {
        let _ = std::fs::remove_dir_all(&tmp);
        let stderr = String::from_utf8_lossy(&out.stderr);
        if stderr.contains("No module named pip") {
            bail!("`{python}` has no pip: install it (Debian: apt-get install python3-pip), or point {PYTHONPATH_ENV} at a directory holding mujoco=={MUJOCO_VERSION}");
        }
        bail!("installing the pinned Python packages failed (is PyPI reachable?):\n{stderr}");
    }
    std::fs::write(tmp.join(".complete"), pins.join("\n"))?;
    match std::fs::rename(&tmp, dir) {
        Ok(()) => {}
        // Another process finished the same install first: theirs is as good as ours.
        Err(_) if dir.join(".complete").is_file() => {
            let _ = std::fs::remove_dir_all(&tmp);
        }
        Err(e) => {
            return Err(e).with_context(|| format!("cannot move {} to {}", tmp.display(), dir.display()))
        }
    }
    Ok(())
}
