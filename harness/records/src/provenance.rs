//! Where and with what a run's summary was made (`Summary::provenance`): the harness's commit, the MuJoCo
//! and Python versions, the CPU, and when the run started and its summary was written. For readers of
//! published numbers: what to rebuild and rerun to get them again.

use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

pub use crate::git::{git_state, is_commit_hash, GitState};

/// The commit the harness was built from (40 hex digits), or "unknown" when built outside a git checkout or
/// without git (see the records crate's build.rs).
pub const BUILD_COMMIT: &str = env!("HARNESS_GIT_COMMIT");

/// Whether tracked files differed from [`BUILD_COMMIT`] when the harness was built: None when unknown.
pub fn build_dirty() -> Option<bool> {
    match env!("HARNESS_GIT_DIRTY") {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    }
}

/// The provenance of a summary. Every field is defaulted, so summaries written before it load.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct Provenance {
    /// [`BUILD_COMMIT`]: the harness's git commit, or "unknown".
    pub git_commit: String,
    /// Tracked files of the checkout differed from `git_commit` at build time (None: unknown).
    pub git_dirty: Option<bool>,
    /// The version of the `mujoco` Python package the run loaded.
    pub mujoco_version: String,
    /// The embedded Python interpreter's version.
    pub python_version: String,
    /// `model name` of /proc/cpuinfo, or "unknown".
    pub cpu_model: String,
    /// `std::thread::available_parallelism` (cores this process may use).
    pub cpu_cores: usize,
    /// When the invocation that wrote the summary started its run (a resumed run: when the resume started; a
    /// rerun that had nothing left to run keeps the provenance of the one before),
    /// UTC, RFC 3339.
    pub started_at: String,
    /// When the summary was written, UTC, RFC 3339.
    pub finished_at: String,
    /// A merged summary's (`harness merge`): the provenance of each input summary that records one, in input
    /// order, while the fields above are the merge's own (its start and write time). Empty, and absent from
    /// the JSON, for a run's summary.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub parts: Vec<Provenance>,
}

/// The versions of the simulator's software a process loaded: the caller asks the simulator (`scenes`), which
/// this crate does not link.
#[derive(Clone, Debug, PartialEq)]
pub struct Versions {
    /// The `mujoco` Python package's.
    pub mujoco: String,
    /// The embedded Python interpreter's.
    pub python: String,
}

impl Provenance {
    /// This process's provenance for a run that started at `started`, finishing now, with the `versions` it
    /// loaded.
    pub fn collect(started: SystemTime, versions: Versions) -> Provenance {
        Provenance {
            git_commit: BUILD_COMMIT.to_string(),
            git_dirty: build_dirty(),
            mujoco_version: versions.mujoco,
            python_version: versions.python,
            cpu_model: cpu_model(Path::new("/proc/cpuinfo")),
            cpu_cores: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            started_at: rfc3339_utc(started),
            finished_at: rfc3339_utc(SystemTime::now()),
            parts: Vec::new(),
        }
    }
}

/// The first `model name` of a /proc/cpuinfo-style file, "unknown" when the file or the line is missing
/// (e.g. on some ARM kernels, which name no model).
pub fn cpu_model(cpuinfo: &Path) -> String {
    let text = std::fs::read_to_string(cpuinfo).unwrap_or_default();
    text.lines()
        .filter_map(|l| l.split_once(':'))
        .find(|(k, _)| k.trim() == "model name")
        .map(|(_, v)| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// `t` as UTC in RFC 3339 to the second, e.g. `2026-12-24T00:25:02Z` (a time before 1970 prints as 1970).
pub fn rfc3339_utc(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn outside_a_checkout_the_commit_is_unknown() {
        let dir = std::env::temp_dir().join(format!("records-not-a-checkout-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // The temporary directory must not itself sit in a checkout, or the test would not test anything.
        let inside = std::process::Command::new("git")
            .arg("-C")
            .arg(&dir)
            .args(["rev-parse", "--git-dir"])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        assert!(!inside, "{} is inside a git checkout", dir.display());
        assert_eq!(
            git_state(&dir),
            GitState {
                commit: "unknown".into(),
                dirty: None,
                watch: Vec::new()
            }
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn inside_this_checkout_the_commit_is_its_head() {
        let here = Path::new(env!("CARGO_MANIFEST_DIR"));
        let head = std::process::Command::new("git")
            .arg("-C")
            .arg(here)
            .args(["rev-parse", "HEAD"])
            .output()
            .unwrap();
        let s = git_state(here);
        assert_eq!(s.commit, String::from_utf8_lossy(&head.stdout).trim());
        assert!(is_commit_hash(&s.commit), "{}", s.commit);
        assert!(s.dirty.is_some());
        assert!(s.watch.iter().any(|p| p.ends_with("HEAD")), "{:?}", s.watch);
    }

    #[test]
    fn cpu_model_reads_the_first_model_name_or_says_unknown() {
        let dir = std::env::temp_dir().join(format!("records-cpuinfo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("cpuinfo");
        std::fs::write(
            &f,
            "processor\t: 0\nmodel name\t: Example CPU @ 2.00GHz\n\nprocessor\t: 1\nmodel name\t: Other\n",
        )
        .unwrap();
        assert_eq!(cpu_model(&f), "Example CPU @ 2.00GHz");
        std::fs::write(&f, "processor\t: 0\nCPU implementer\t: 0x41\n").unwrap();
        assert_eq!(cpu_model(&f), "unknown");
        assert_eq!(cpu_model(&dir.join("absent")), "unknown");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rfc3339_of_known_instants() {
        assert_eq!(rfc3339_utc(UNIX_EPOCH), "1970-01-01T00:00:00Z");
        // 2000-02-29 (a leap day of a century leap year) 12:34:56 UTC.
        assert_eq!(
            rfc3339_utc(UNIX_EPOCH + Duration::from_secs(951_827_696)),
            "2000-02-29T12:34:56Z"
        );
        // 2026-12-24 00:25:02 UTC.
        assert_eq!(
            rfc3339_utc(UNIX_EPOCH + Duration::from_secs(1_798_071_902)),
            "2026-12-24T00:25:02Z"
        );
    }
}
