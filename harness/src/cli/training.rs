//! What the training commands (`train-repair`, `train-policy`) share: the progress bar with the running
//! loss and a line per epoch (with the process's CPU time per step: the steps' own, the validation's left
//! out), a stop on SIGINT or SIGTERM after the step in flight (`harness::stop`), and the report of a
//! stopped training.

use indicatif::{ProgressBar, ProgressStyle};

/// The bar, and the line an epoch's record makes (`epoch_line`).
pub struct Bar<F> {
    bar: ProgressBar,
    running: f64,
    epoch_line: F,
    /// The process's CPU clock at the last step, and the CPU time summed over the epoch's steps timed.
    last_cpu: Option<f64>,
    cpu: (f64, usize),
}

impl<F> Bar<F> {
    /// A bar of `total` steps named `command` (hidden: lines go to stderr).
    pub fn new(command: &str, total: usize, hidden: bool, epoch_line: F) -> Bar<F> {
        let bar = if hidden {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(total as u64)
        };
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{command} [{{bar:30}}] {{pos}}/{{len}} steps · {{msg}} · {{elapsed_precise}} (ETA {{eta}})"
            ))
            .unwrap()
            .progress_chars("=> "),
        );
        Bar {
            bar,
            running: 0.0,
            epoch_line,
            last_cpu: None,
            cpu: (0.0, 0),
        }
    }

    /// A line above the bar, or on stderr without one (--no-progress, a log file).
    pub fn say(&self, line: String) {
        if self.bar.is_hidden() {
            eprintln!("{line}");
        } else {
            self.bar.println(line);
        }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl<L, F: Fn(&L) -> String> nn::Progress<L> for Bar<F> {
    fn step(&mut self, step: usize, _total: usize, loss: f64, lr: f64) {
        let now = depth::bench::process_cpu_s();
        if let Some(last) = self.last_cpu {
            self.cpu = (self.cpu.0 + now - last, self.cpu.1 + 1);
        }
        self.last_cpu = Some(now);
        self.running = if self.running == 0.0 {
            loss
        } else {
            0.98 * self.running + 0.02 * loss
        };
        self.bar.set_position(step as u64);
        self.bar.set_message(format!(
            "loss {:.4} (running {:.4}) · lr {lr:.1e}",
            loss, self.running
        ));
    }
    fn epoch(&mut self, l: &L) {
        let (cpu, n) = std::mem::take(&mut self.cpu);
        self.say(format!(
            "{} · {:.0} ms CPU per step",
            (self.epoch_line)(l),
            1e3 * cpu / n.max(1) as f64
        ));
        // The validation that follows is not a step's.
        self.last_cpu = None;
    }
    fn stop(&mut self) -> bool {
        harness::stop::requested().is_some()
    }
    fn resumed(&mut self, step: usize) {
        self.last_cpu = None;
        self.say(format!("resumed from the checkpoint at step {step}"));
        self.bar.set_position(step as u64);
    }
}

/// The end of a finished training: its log `doc` to `<out>.json`, the working directory `<out>.train/` (its
/// lock aside, which the caller still holds) removed, and a line saying what was written.
pub fn finish(
    command: &str,
    out: &std::path::Path,
    n_params: usize,
    doc: serde_json::Value,
    t0: std::time::Instant,
) -> anyhow::Result<()> {
    use anyhow::Context;
    let log_path = out.with_extension("json");
    std::fs::write(&log_path, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("cannot write {}", log_path.display()))?;
    let _ = std::fs::remove_dir_all(nn::work_dir(out));
    println!(
        "{command}: wrote {} ({n_params} parameters) and {} in {:.0} s",
        out.display(),
        log_path.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// A training's error, or, when a stop signal ended it after a checkpoint (`nn::Stopped`), its one-line
/// report and the signal's exit status.
pub fn stopped(e: anyhow::Error) -> anyhow::Error {
    match (e.downcast_ref::<nn::Stopped>(), harness::stop::requested()) {
        (Some(s), Some(sig)) => super::StoppedReport {
            line: format!(
                "harness: {s} (stopped by {}): {}",
                sig.name(),
                harness::stop::command_line()
            ),
            status: sig.exit_status(),
        }
        .into(),
        _ => e,
    }
}
