//! What a study keeps of each variant (`variants/NAME/variant.json`, written when it finishes) and of the whole
//! (`study.json`): the variant's config, time, steps and metrics, read from its training summary and its
//! evaluation, so the report can be rebuilt from the files alone.

use super::grid::{Assignment, GridPoint};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;

/// Where a variant stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Not run yet, or killed part way (it resumes from its checkpoint).
    Pending,
    /// Trained and measured.
    Finished,
    /// Stopped by an error (e.g. diverged); kept as a result, not re-run.
    Failed,
}

/// One variant of the study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct VariantRecord {
    /// Its folder under `variants/`.
    pub name: String,
    /// The swept values.
    pub assignments: Vec<Assignment>,
    /// Where it stands.
    pub status: Status,
    /// The full config it trained with (after every override).
    pub config: Value,
    /// The error that stopped it (failed variants).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The measurements (finished variants).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub result: Option<VariantResult>,
}

/// A finished variant's numbers and pictures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct VariantResult {
    /// `images` or `points`.
    pub task: String,
    /// Optimisation steps (pretraining excluded).
    pub steps: u64,
    /// Epochs completed.
    pub epochs: u64,
    /// Training seconds of its last process (evaluations and outputs excluded).
    pub training_seconds: f64,
    /// Wall seconds of its last process: training, outputs and the study's evaluation.
    pub wall_seconds: f64,
    /// The last step's total loss.
    pub loss: Option<f64>,
    /// Mean PSNR on the held-out views, dB.
    pub psnr: Option<f64>,
    /// Mean SSIM on the held-out views.
    pub ssim: Option<f64>,
    /// Mean surface thickness on the held-out views: the spread of the weights along rays that hit, scene units.
    pub thickness: Option<f64>,
    /// Chamfer distance: to the held-out points (points), to the analytic scene (images with `--scene`).
    pub chamfer: Option<f64>,
    /// VolSDF's beta at the end.
    pub beta: Option<f64>,
    /// The measurements during training, the end of training last.
    pub timeline: Vec<Moment>,
    /// The colour (or, for points, the surface) turntable GIF, relative to the study folder.
    pub colour: Option<String>,
    /// The geometry turntable GIF, relative to the study folder.
    pub geometry: Option<String>,
}

/// One measurement during training.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Moment {
    /// Training seconds so far.
    pub seconds: f64,
    /// Steps so far.
    pub steps: u64,
    /// Mean total loss since the previous moment.
    pub loss: Option<f64>,
    /// PSNR on the held-out views (images).
    pub psnr: Option<f64>,
    /// Chamfer distance to the held-out points (points).
    pub chamfer: Option<f64>,
}

impl VariantRecord {
    /// A variant not run yet.
    pub fn pending(point: &GridPoint, config: Value) -> Self {
        VariantRecord {
            name: point.name.clone(),
            assignments: point.assignments.clone(),
            status: Status::Pending,
            config,
            error: None,
            result: None,
        }
    }
}

/// The whole study as `study.json` holds it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyRecord {
    /// The config every variant starts from.
    pub config_name: String,
    /// The swept keys, in order.
    pub sweeps: Vec<String>,
    /// The budget each variant trained for, as given (`20s`, `400steps`), if any.
    pub budget: Option<String>,
    /// The overrides applied to every variant.
    pub overrides: Vec<String>,
    /// The processor the study ran on.
    pub cpu: Option<String>,
    /// Every variant, in grid order.
    pub variants: Vec<VariantRecord>,
}

impl StudyRecord {
    /// Reads `path`.
    pub fn read(path: &Path) -> Result<Self> {
        read_json(path)
    }
}

/// `path` parsed as JSON of `T`.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a study record", path.display()))
}

/// Writes `value` as pretty JSON to `path` atomically (a temporary beside it, then a rename), so a kill leaves
/// the old file or the new one, never half of one.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(value)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// The numbers of a training summary (`part_2_summary.json` or `part_3_summary.json`) as a study keeps them;
/// the evaluation's PSNR, SSIM and Chamfer are filled in by the caller.
pub fn from_summary(task: &str, summary: &Value, wall_seconds: f64) -> VariantResult {
    let number = |v: &Value| v.as_f64();
    let timeline = summary["timeline"]
        .as_array()
        .map(|moments| {
            moments
                .iter()
                .map(|m| Moment {
                    seconds: m["seconds"].as_f64().unwrap_or(0.0),
                    steps: m["steps"].as_u64().unwrap_or(0),
                    loss: number(&m["loss"]),
                    psnr: number(&m["psnr"]),
                    chamfer: number(&m["chamfer"]["chamfer"]),
                })
                .collect()
        })
        .unwrap_or_default();
    let mut result = VariantResult {
        task: task.to_string(),
        steps: summary["steps"].as_u64().unwrap_or(0),
        epochs: summary["epochs"].as_u64().unwrap_or(0),
        training_seconds: summary["seconds"].as_f64().unwrap_or(0.0),
        wall_seconds,
        loss: number(&summary["losses"]["total"]),
        psnr: number(&summary["held_out"]["psnr"]),
        ssim: None,
        thickness: None,
        chamfer: number(&summary["chamfer"]["chamfer"]),
        beta: number(&summary["beta"]),
        timeline,
        colour: None,
        geometry: None,
    };
    // The end of training is a moment of the timeline too (the summary measures it as the timeline does).
    if result.timeline.last().is_none_or(|m| m.steps < result.steps) {
        let end = Moment {
            seconds: result.training_seconds,
            steps: result.steps,
            loss: None,
            psnr: result.psnr,
            chamfer: result.chamfer,
        };
        result.timeline.push(end);
    }
    result
}

/// The model name of this machine's processor (Linux's /proc/cpuinfo), for labelling timings.
pub fn cpu_name() -> Option<String> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("model name"))?;
    Some(line.split_once(':')?.1.trim().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_end_of_training_closes_the_timeline_once() {
        let summary = serde_json::json!({
            "steps": 5, "epochs": 0, "seconds": 2.5, "losses": {"total": 0.1}, "chamfer": {"chamfer": 0.01},
            "timeline": [{"seconds": 1.0, "steps": 3, "loss": 0.2, "chamfer": {"chamfer": 0.02}}],
        });
        let r = from_summary("points", &summary, 4.0);
        let t: Vec<_> = r.timeline.iter().map(|m| (m.steps, m.seconds, m.chamfer)).collect();
        assert_eq!(t, [(3, 1.0, Some(0.02)), (5, 2.5, Some(0.01))]);
        let mut ended = summary.clone();
        ended["timeline"][0]["steps"] = 5.into();
        assert_eq!(from_summary("points", &ended, 4.0).timeline.len(), 1);
    }
}
