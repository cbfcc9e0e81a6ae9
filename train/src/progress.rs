//! Training progress: an `indicatif` bar with epoch, loss and steps per second on a terminal, plain log lines
//! (one every few seconds) when the output is a file or a pipe. The training driver's, so every task's.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Seconds between log lines when not on a terminal.
const LOG_EVERY: Duration = Duration::from_secs(10);

/// Reports a run's progress.
pub struct Progress {
    bar: Option<ProgressBar>,
    total_epochs: u64,
    started: Instant,
    last_line: Instant,
    steps_at_start: u64,
}

impl Progress {
    /// A reporter for `total_epochs`, starting at `epoch` with `steps` already taken (a resumed run).
    pub fn new(label: &str, epoch: u64, total_epochs: u64, steps: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total_epochs).with_position(epoch).with_prefix(label.to_string());
            bar.set_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] epoch {pos}/{len} {msg} [{elapsed_precise}<{eta}]")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            bar
        });
        let now = Instant::now();
        Self { bar, total_epochs, started: now, last_line: now, steps_at_start: steps }
    }

    /// Steps per second since this reporter started.
    pub fn rate(&self, steps: u64) -> f64 {
        (steps - self.steps_at_start) as f64 / self.started.elapsed().as_secs_f64().max(1e-9)
    }

    /// After a step: updates the bar with `message` (the loss), or prints a line when one is due.
    pub fn update(&mut self, epoch: u64, steps: u64, message: &str) {
        let rate = self.rate(steps);
        match &self.bar {
            Some(bar) => {
                bar.set_position(epoch);
                bar.set_message(format!("{message} {rate:.1} it/s"));
            }
            None if self.last_line.elapsed() >= LOG_EVERY => {
                self.last_line = Instant::now();
                eprintln!("epoch {epoch}/{} step {steps} {message} {rate:.1} it/s", self.total_epochs);
            }
            None => {}
        }
    }

    /// Prints a message without breaking the bar.
    pub fn println(&self, text: &str) {
        match &self.bar {
            Some(bar) => bar.println(text),
            None => eprintln!("{text}"),
        }
    }

    /// Ends the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish();
        }
    }
}
