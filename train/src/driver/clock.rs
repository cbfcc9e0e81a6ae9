//! Wall time spent training, with the pauses for evaluations taken out.

use std::time::{Duration, Instant};

/// A stopwatch that can be paused: `training.max_seconds` and `training.eval_at_seconds` count training only.
pub(super) struct TrainingClock {
    /// Seconds counted before it started (by the run a resumed one continues).
    before: f64,
    started: Instant,
    paused_at: Option<Instant>,
    paused: Duration,
}

impl TrainingClock {
    /// Starts now, at `seconds`.
    pub fn starting_at(seconds: f64) -> Self {
        Self { before: seconds, started: Instant::now(), paused_at: None, paused: Duration::ZERO }
    }

    /// Training seconds so far.
    pub fn seconds(&self) -> f64 {
        let now = self.paused_at.unwrap_or_else(Instant::now);
        self.before + (now - self.started - self.paused).as_secs_f64()
    }

    /// Stops counting (an evaluation starts).
    pub fn pause(&mut self) {
        self.paused_at = Some(Instant::now());
    }

    /// Counts again.
    pub fn resume(&mut self) {
        if let Some(at) = self.paused_at.take() {
            self.paused += at.elapsed();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pauses_do_not_count() {
        let mut c = TrainingClock::starting_at(2.5);
        assert!(c.seconds() >= 2.5, "it goes on from where it started");
        c.pause();
        let at = c.seconds();
        std::thread::sleep(Duration::from_millis(30));
        assert_eq!(c.seconds(), at, "a paused clock stands still");
        c.resume();
        assert!(c.seconds() < at + 0.025, "the pause was taken out: {} after {at}", c.seconds());
    }
}
