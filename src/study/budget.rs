//! A study's training budget per variant: wall time (`20s`, `5m`, `1h`) or a step count (`400steps`), the latter
//! reproducible on a busy machine where a time budget is not.

use anyhow::{Result, bail};
use std::fmt;

/// How long each variant trains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// Training seconds (`training.max_seconds`).
    Seconds(f64),
    /// Optimisation steps (`training.max_steps`).
    Steps(u64),
}

impl Budget {
    /// Parses `20s`, `1.5m`, `1h`, `400steps` (also `400 steps`).
    pub fn parse(text: &str) -> Result<Self> {
        let t = text.trim();
        let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
        let (number, unit) = (&t[..split], t[split..].trim());
        let expected = || {
            format!(
                "--budget `{}`: expected a time like 20s, 5m or 1h, or a step count like 400steps",
                text.escape_debug()
            )
        };
        let Ok(n) = number.parse::<f64>() else { bail!(expected()) };
        let seconds = match unit {
            "s" => n,
            "m" => n * 60.0,
            "h" => n * 3600.0,
            "steps" | "step" => {
                let Ok(steps) = number.parse::<u64>() else { bail!(expected()) };
                if steps == 0 {
                    bail!("{}: at least 1 step", expected());
                }
                return Ok(Budget::Steps(steps));
            }
            _ => bail!(expected()),
        };
        if !(seconds.is_finite() && seconds > 0.0) {
            bail!("{}: more than 0 seconds", expected());
        }
        Ok(Budget::Seconds(seconds))
    }

    /// The overrides that impose it on a training config, with the timeline's moments (`points` of them, evenly
    /// spread, the last at the end of the budget) for the PSNR or Chamfer against time plots.
    pub fn overrides(&self, points: usize) -> Vec<String> {
        let n = points.max(1);
        match *self {
            Budget::Seconds(s) => {
                let marks: Vec<String> = (1..=n).map(|k| format!("{}", s * k as f64 / n as f64)).collect();
                vec![format!("+training.max_seconds={s}"), format!("+training.eval_at_seconds=[{}]", marks.join(","))]
            }
            Budget::Steps(steps) => vec![
                format!("+training.max_steps={steps}"),
                format!("+training.eval_every_steps={}", steps.div_ceil(n as u64)),
            ],
        }
    }
}

impl fmt::Display for Budget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Budget::Seconds(s) => write!(f, "{s} s"),
            Budget::Steps(n) => write!(f, "{n} steps"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_and_step_counts_parse_and_the_rest_is_refused() {
        assert_eq!(Budget::parse("20s").unwrap(), Budget::Seconds(20.0));
        assert_eq!(Budget::parse("1.5m").unwrap(), Budget::Seconds(90.0));
        assert_eq!(Budget::parse("1h").unwrap(), Budget::Seconds(3600.0));
        assert_eq!(Budget::parse("400steps").unwrap(), Budget::Steps(400));
        assert_eq!(Budget::parse("400 steps").unwrap(), Budget::Steps(400));
        for bad in ["", "20", "5x", "m", "0s", "0steps", "1.5steps", "-3s", "1e400s"] {
            let e = Budget::parse(bad).unwrap_err().to_string();
            assert!(e.starts_with("--budget") && !e.contains('\n'), "{bad}: {e}");
        }
    }

    #[test]
    fn the_timeline_spreads_over_the_budget() {
        let o = Budget::Seconds(20.0).overrides(4);
        assert_eq!(o, ["+training.max_seconds=20", "+training.eval_at_seconds=[5,10,15,20]"]);
        assert_eq!(Budget::Steps(400).overrides(4), ["+training.max_steps=400", "+training.eval_every_steps=100"]);
        assert_eq!(Budget::Steps(10).overrides(4), ["+training.max_steps=10", "+training.eval_every_steps=3"]);
    }
}
