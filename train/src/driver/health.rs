//! Long-run health: a warning when a watched series (the eikonal term, the gradient norm) jumps far above its
//! recent level.
//!
//! Divergence (NaN or infinity) stops a run; a spike need not: a loss that jumps 100x and settles again deserves a
//! line on stderr and an entry in the summary, not the end of a long run. The level is the median of the series'
//! last `window` values (a median, so one spike does not raise the bar for the next), and nothing is judged until
//! the window is full, so the steep start of training does not warn. A median below the smallest normal `f32`
//! (zeros, a denormal storm) judges nothing: any ratio over it is noise. After a warning the series stays quiet for
//! a window's worth of steps, so one event is one line. The state is checkpointed, so a resumed run warns where an
//! uninterrupted one would.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};

/// When a value counts as a spike.
#[derive(Clone, Copy, Debug)]
pub struct Watch {
    /// Values in the median's window (also the warm-up).
    pub window: usize,
    /// A value this many times the median is a spike.
    pub factor: f32,
}

/// A spike, as the summary records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Warning {
    /// The step (counted as the summary counts them) whose value spiked.
    pub step: u64,
    /// The series: a loss term's name, or `gradient_norm`.
    pub term: String,
    /// Its value.
    pub value: f32,
    /// The median of the window before it.
    pub median: f32,
    /// `value / median`.
    pub ratio: f32,
}

/// One series' recent values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Series {
    /// The last values, oldest first.
    recent: VecDeque<f32>,
    /// No warning before this step (the quiet after one).
    quiet_until: u64,
}

/// The watched series of a run and the warnings so far.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Health {
    series: BTreeMap<String, Series>,
    /// Every warning of the run (those before a resume included).
    pub warnings: Vec<Warning>,
}

impl Health {
    /// Records `value` of series `term` at `step`; returns the warning when it is a spike under `watch` against
    /// the window before it.
    pub fn observe(&mut self, watch: Watch, step: u64, term: &str, value: f32) -> Option<&Warning> {
        let s = self.series.entry(term.to_string()).or_default();
        let median = (s.recent.len() >= watch.window && step >= s.quiet_until).then(|| median(&s.recent));
        s.recent.push_back(value);
        while s.recent.len() > watch.window {
            s.recent.pop_front();
        }
        let median = median.filter(|m| *m >= f32::MIN_POSITIVE)?;
        let ratio = value / median;
        if ratio.is_nan() || ratio < watch.factor {
            return None;
        }
        s.quiet_until = step + watch.window as u64;
        self.warnings.push(Warning { step, term: term.to_string(), value, median, ratio });
        self.warnings.last()
    }
}

/// The median of `values` (the mean of the middle two for an even count).
fn median(values: &VecDeque<f32>) -> f32 {
    let mut v: Vec<f32> = values.iter().copied().collect();
    v.sort_by(f32::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { ((v[n / 2 - 1] as f64 + v[n / 2] as f64) / 2.0) as f32 }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "warning: step {}: {} {:.3e} is {:.0}x its recent median {:.3e} (training goes on)",
            self.step, self.term, self.value, self.ratio, self.median
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WATCH: Watch = Watch { window: 50, factor: 100.0 };

    /// Feeds `values` from step 1; returns the steps that warned.
    fn warned(values: impl IntoIterator<Item = f32>) -> Vec<u64> {
        let mut h = Health::default();
        for (k, v) in values.into_iter().enumerate() {
            h.observe(WATCH, k as u64 + 1, "eikonal", v);
        }
        h.warnings.iter().map(|w| w.step).collect()
    }

    /// A noisy level around `level` (a deterministic wobble of +-50%).
    fn noisy(level: f32, n: usize) -> impl Iterator<Item = f32> {
        (0..n).map(move |k| level * (1.0 + 0.5 * ((k * 7919) % 13) as f32 / 13.0 - 0.25))
    }

    #[test]
    fn a_spike_warns_once_with_its_ratio() {
        let mut h = Health::default();
        for (k, v) in noisy(0.02, 60).enumerate() {
            assert!(h.observe(WATCH, k as u64 + 1, "eikonal", v).is_none(), "no spike at step {}", k + 1);
        }
        let w = h.observe(WATCH, 61, "eikonal", 50.0).expect("2500x the level").clone();
        assert_eq!((w.step, w.term.as_str(), w.value), (61, "eikonal", 50.0));
        assert!((w.ratio - 50.0 / w.median).abs() <= 1e-6 * w.ratio && w.median > 0.01 && w.median < 0.03, "{w:?}");
        // One event, one line: the spike's neighbours stay quiet for a window, then a new spike warns again.
        let after: Vec<f32> = [40.0, 60.0].into_iter().chain(noisy(0.02, 60)).chain([30.0]).collect();
        for (k, v) in after.into_iter().enumerate() {
            h.observe(WATCH, 62 + k as u64, "eikonal", v);
        }
        assert_eq!(h.warnings.iter().map(|w| w.step).collect::<Vec<_>>(), [61, 62 + 62]);
    }

    #[test]
    fn the_warm_up_and_slow_change_do_not_warn() {
        // Training's start: the first value 1e4 times the later level, within the first window.
        assert!(warned([200.0].into_iter().chain(noisy(0.02, 300))).is_empty());
        // A steady fall by 1e6 and a steady rise by 1e3 over 300 steps: never 100x the last 50 steps' median.
        assert!(warned((0..300).map(|k| 10f32.powf(-(k as f32) / 50.0))).is_empty());
        assert!(warned((0..300).map(|k| 10f32.powf(k as f32 / 100.0))).is_empty());
        // Just under the factor is not a spike; at it is.
        let level = || std::iter::repeat_n(1.0f32, 50);
        assert!(warned(level().chain([99.9])).is_empty());
        assert_eq!(warned(level().chain([100.0])), [51]);
    }

    #[test]
    fn a_denormal_storm_judges_nothing() {
        // Values sinking into denormals and zeros, then back: no ratio against a median below f32::MIN_POSITIVE, so
        // no flood of infinite ratios, and the first normal window after it judges again.
        let storm = (0..100).map(|k| f32::MIN_POSITIVE / 2f32.powi(k % 24)).chain(std::iter::repeat_n(0.0, 100));
        let back: Vec<f32> = storm.chain(noisy(1.0, 50)).chain([1e3]).collect();
        assert_eq!(warned(back), [251]);
        let subnormal = f32::MIN_POSITIVE / 4.0;
        assert!(subnormal > 0.0 && !subnormal.is_normal());
        assert!(warned(std::iter::repeat_n(subnormal, 50).chain([1.0])).is_empty());
    }

    #[test]
    fn the_state_round_trips_so_a_resume_warns_as_the_run_would() {
        let series: Vec<f32> = noisy(0.5, 80).chain([500.0]).collect();
        let mut whole = Health::default();
        let mut split = Health::default();
        for (k, &v) in series.iter().enumerate() {
            whole.observe(WATCH, k as u64 + 1, "gradient_norm", v);
            if k == 40 {
                split = serde_json::from_str(&serde_json::to_string(&split).unwrap()).unwrap();
            }
            split.observe(WATCH, k as u64 + 1, "gradient_norm", v);
        }
        assert_eq!(whole.warnings.len(), 1);
        assert_eq!(split, whole);
    }
}
