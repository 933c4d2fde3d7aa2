//! Stopping a run or sweep by signal: SIGINT (Ctrl-C, `timeout -s INT`, a job manager) or SIGTERM (SLURM's
//! scancel and time limits, `kill`) to the harness stops it after the episodes in flight finish. No new
//! episode starts, the records written are kept, and the command prints one line naming how many episodes
//! are kept and the command that resumes, then exits 130 (SIGINT) or 143 (SIGTERM). A second signal ends
//! the process at once (the signal's default action); a resume still finds every record written.
//!
//! The handlers are Rust's, installed before the embedded interpreter starts: CPython's `signal` module
//! installs its KeyboardInterrupt handler only over a default SIGINT disposition, so with ours in place
//! Python never handles the signal (and never raises KeyboardInterrupt inside a policy or the bridge).
//! Worker processes ignore SIGINT (a Ctrl-C reaches the whole process group; the parent tells its children
//! to stop by closing their stdin), and on SIGTERM finish the episode in flight, answer it, and exit with
//! status 143, which the parent takes as a stop of the run (scancel signals every process of a job).

use std::sync::atomic::{AtomicI32, Ordering};

/// The first stop signal received, 0 while none.
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// The exit status of a worker process that stopped on SIGTERM after answering its episode in flight.
pub const CHILD_STOPPED_STATUS: i32 = 143;

extern "C" fn on_signal(sig: libc::c_int) {
    if SIGNAL
        .compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst)
        .is_err()
    {
        // A second signal: its default action, now (signal and raise are async-signal-safe).
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
        }
    }
}

fn set(sig: libc::c_int, handler: libc::sighandler_t) {
    // SA_RESTART: a blocking read or wait interrupted by the signal goes on; the flag is polled.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = handler;
        sa.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(sig, &sa, std::ptr::null_mut());
    }
}

fn handler() -> libc::sighandler_t {
    on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t
}

/// The harness process (anything but a worker process): SIGINT and SIGTERM request a stop. Called first in
/// `main`, before Python is initialised.
pub fn install() {
    set(libc::SIGINT, handler());
    set(libc::SIGTERM, handler());
}

/// A worker process: SIGINT ignored (its parent stops it), SIGTERM requests a stop after the episode in
/// flight.
pub fn install_worker_process() {
    set(libc::SIGINT, libc::SIG_IGN);
    set(libc::SIGTERM, handler());
}

/// The signal that requested a stop, if any.
pub fn requested() -> Option<Signal> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(Signal(s)),
    }
}

/// Requests a stop as if `sig` had been received (a worker process stopped on SIGTERM: its parent stops too).
pub fn request(sig: Signal) {
    let _ = SIGNAL.compare_exchange(0, sig.0, Ordering::SeqCst, Ordering::SeqCst);
}

/// A stop signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Signal(pub i32);

impl Signal {
    pub const INT: Signal = Signal(libc::SIGINT);
    pub const TERM: Signal = Signal(libc::SIGTERM);

    pub fn name(self) -> String {
        match self.0 {
            libc::SIGINT => "SIGINT".into(),
            libc::SIGTERM => "SIGTERM".into(),
            n => format!("signal {n}"),
        }
    }

    /// The conventional exit status of a process that stopped on this signal: 128 + its number (130 for
    /// SIGINT, 143 for SIGTERM).
    pub fn exit_status(self) -> i32 {
        128 + self.0
    }
}

/// The error a run or sweep returns when a signal stopped it (after its episodes in flight).
#[derive(Debug)]
pub struct Stopped(pub Signal);

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "stopped by {} after the episodes in flight finished",
            self.0.name()
        )
    }
}

impl std::error::Error for Stopped {}

/// The error to return when a stop was requested.
pub fn check() -> anyhow::Result<()> {
    match requested() {
        Some(s) => Err(Stopped(s).into()),
        None => Ok(()),
    }
}

/// The records kept under `dir`: the lines of every episodes.jsonl in it or below it (a run directory, the
/// directory of `run --task all`, a sweep's directory).
pub fn records_under(dir: &std::path::Path) -> u64 {
    let mut n = 0;
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            n += records_under(&p);
        } else if p.file_name().is_some_and(|f| f == "episodes.jsonl") {
            n += std::fs::read_to_string(&p)
                .map(|t| t.lines().filter(|l| !l.trim().is_empty()).count() as u64)
                .unwrap_or(0);
        }
    }
    n
}

/// This process's command line as a shell would take it back: what resumes a stopped run.
pub fn command_line() -> String {
    std::env::args()
        .map(|a| shell_quote(&a))
        .collect::<Vec<_>>()
        .join(" ")
}

fn shell_quote(a: &str) -> String {
    if !a.is_empty()
        && a.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_-./:=,@%+".contains(&b))
    {
        a.to_string()
    } else {
        format!("'{}'", a.replace('\'', r"'\''"))
    }
}

/// The one line a stopped run or sweep prints.
pub fn report(stopped: &Stopped, what: &str, dir: &std::path::Path) -> String {
    format!(
        "harness: {what} {stopped}; {} episodes are kept in {}; resume with the same command: {}",
        records_under(dir),
        dir.display(),
        command_line()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_are_quoted_only_when_a_shell_would_split_or_expand_them() {
        assert_eq!(shell_quote("--task"), "--task");
        assert_eq!(shell_quote("python:pol/a.py:P"), "python:pol/a.py:P");
        assert_eq!(shell_quote("holes:0.1,blocks:4"), "holes:0.1,blocks:4");
        assert_eq!(shell_quote("{holes:0.1}"), "'{holes:0.1}'");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote(""), "''");
    }
}
