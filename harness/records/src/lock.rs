//! One owner per run directory. A run holds an exclusive OS lock on `DIR/lock` (std's `File::try_lock`,
//! `flock(2)` on Linux) for as long as it writes there; the kernel releases it when the process ends however
//! it ends, so a killed run never leaves a stale lock and its directory can be resumed at once. A second
//! process into the same directory is refused, with the holder's pid and host (written into the lock file
//! once it is locked), before it changes anything there. The `lock` file stays behind after the run; it
//! means nothing unless a process holds it. Readers (`harness table`, `harness merge`'s inputs) take no lock.
//!
//! On NFS, Linux implements `flock` with the server's byte-range locks (NFSv4, or NFSv3 with lockd), so the
//! lock holds across the nodes of a cluster that share the filesystem.

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

pub const LOCK_FILE: &str = "lock";

/// Who holds a lock, as its holder wrote it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Holder {
    pub pid: u32,
    pub host: String,
    /// Seconds since the Unix epoch when the lock was taken.
    pub since_unix_s: u64,
}

impl Holder {
    fn me() -> Holder {
        Holder {
            pid: std::process::id(),
            host: hostname(),
            since_unix_s: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
        }
    }
    fn describe(&self) -> String {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        format!(
            "pid {} on host {}, for {} s",
            self.pid,
            self.host,
            now.saturating_sub(self.since_unix_s)
        )
    }
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// An exclusive lock on a directory, held until dropped (or the process ends).
#[derive(Debug)]
pub struct DirLock {
    dir: PathBuf,
    _file: File,
}

impl DirLock {
    /// Locks `dir` (created if missing). Refuses a directory another process holds, naming that process;
    /// a refused call leaves every file in `dir` as it was.
    pub fn acquire(dir: &Path) -> Result<DirLock> {
        std::fs::create_dir_all(dir).with_context(|| {
            format!(
                "cannot create the output directory {} (choose a writable --out)",
                dir.display()
            )
        })?;
        let path = dir.join(LOCK_FILE);
        // No truncation on open: the holder's pid and host must survive a refused open.
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .with_context(|| {
                format!(
                    "cannot create the lock file {} (choose a writable --out)",
                    path.display()
                )
            })?;
        // A few tries over 0.1 s: `check_free` elsewhere holds a shared lock for an instant.
        for attempt in 0.. {
            match file.try_lock() {
                Ok(()) => break,
                Err(TryLockError::WouldBlock) if attempt < 5 => std::thread::sleep(Duration::from_millis(20)),
                Err(TryLockError::WouldBlock) => bail!("{}", busy_message(dir)),
                Err(TryLockError::Error(e)) => {
                    return Err(e).with_context(|| {
                        format!(
                            "cannot lock {} (does this filesystem support file locks?)",
                            path.display()
                        )
                    })
                }
            }
        }
        file.set_len(0)?;
        (&file).write_all(format!("{}\n", serde_json::to_string(&Holder::me())?).as_bytes())?;
        (&file).flush()?;
        Ok(DirLock {
            dir: dir.to_path_buf(),
            _file: file,
        })
    }

    /// Fails if another process holds `dir`'s lock, without creating or changing anything (for checking
    /// before
    /// slow start-up work; `acquire` is the real claim).
    pub fn check_free(dir: &Path) -> Result<()> {
        let Ok(file) = File::open(dir.join(LOCK_FILE)) else {
            return Ok(());
        };
        match file.try_lock_shared() {
            Err(TryLockError::WouldBlock) => bail!("{}", busy_message(dir)),
            // Released when `file` closes.
            _ => Ok(()),
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The process holding `dir`'s lock as it recorded itself (None when unreadable); says nothing about
    /// whether the lock is still held.
    pub fn recorded_holder(dir: &Path) -> Option<Holder> {
        let text = std::fs::read_to_string(dir.join(LOCK_FILE)).ok()?;
        serde_json::from_str(text.trim()).ok()
    }
}

fn busy_message(dir: &Path) -> String {
    // The holder writes its name just after locking: give it a moment (bounded) if it has not yet.
    let mut holder = DirLock::recorded_holder(dir);
    for _ in 0..10 {
        if holder.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
        holder = DirLock::recorded_holder(dir);
    }
    let who = holder
        .map(|h| h.describe())
        .unwrap_or_else(|| "a process that has not recorded its pid".into());
    format!(
        "{} is in use by another harness process ({who}); one run directory has one owner at a time: wait for that run to end, or choose another --out (for parallel runs, --shard K/N with a directory per shard)",
        dir.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_with_the_holder_and_freed_on_drop() {
        let tmp = std::env::temp_dir().join(format!("records-lock-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let a = DirLock::acquire(&tmp).unwrap();
        let holder = DirLock::recorded_holder(&tmp).unwrap();
        assert_eq!(holder.pid, std::process::id());
        // flock locks belong to the open file, so a second open in the same process conflicts too.
        let before = std::fs::read(tmp.join(LOCK_FILE)).unwrap();
        let e = DirLock::acquire(&tmp).unwrap_err().to_string();
        assert!(
            e.contains(&format!("pid {}", std::process::id())) && e.contains("in use"),
            "{e}"
        );
        assert!(DirLock::check_free(&tmp).is_err());
        assert_eq!(
            std::fs::read(tmp.join(LOCK_FILE)).unwrap(),
            before,
            "a refused lock changed the lock file"
        );
        drop(a);
        DirLock::check_free(&tmp).unwrap();
        let b = DirLock::acquire(&tmp).unwrap();
        assert_eq!(b.dir(), tmp.as_path());
        drop(b);
        std::fs::remove_dir_all(&tmp).unwrap();
    }
}
