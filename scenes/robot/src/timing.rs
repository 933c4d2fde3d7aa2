//! Wall-clock accounting per stage of an episode, for the per-episode record and the benchmark.

// The per-stage totals are data of the episode records: `types` holds them (and the stages they count).
use std::time::Instant;
pub use types::{Stage, Timings};

#[derive(Default)]
pub struct Timer {
    pub totals: Timings,
}

/// Adds the time from its creation to its drop to one stage.
pub struct Guard<'a> {
    timer: &'a mut Timer,
    stage: Stage,
    t0: Instant,
}

impl Timer {
    pub fn start(&mut self, stage: Stage) -> Guard<'_> {
        Guard {
            timer: self,
            stage,
            t0: Instant::now(),
        }
    }
}

impl Drop for Guard<'_> {
    fn drop(&mut self) {
        *self.timer.totals.slot(self.stage) += self.t0.elapsed().as_secs_f64();
    }
}
