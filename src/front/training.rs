//! The training front: the timelines of finished runs (their `part_2_summary.json` or `part_3_summary.json`, as
//! a study reads them), every measurement a point of quality against training seconds: Chamfer distance to the
//! held-out points for `points` runs, PSNR on the held-out views for image runs (as its mean squared error, so
//! lower is better on both).

use super::record::{FrontRecord, Setting};
use super::{FrontArgs, record};
use crate::study::record::{from_summary, read_json};
use anyhow::{Result, bail};

/// Runs the training front of the summaries `args` names.
pub fn run(args: &FrontArgs) -> Result<FrontRecord> {
    if args.summaries.is_empty() {
        bail!("nsr front training: expected --summary FILE (a run's part_2_summary.json or part_3_summary.json)");
    }
    let mut task = None;
    let mut front = record(
        "training",
        format!("{} training runs", args.summaries.len()),
        "each run's own evaluation: Chamfer distance to the held-out points (points), PSNR on the held-out views \
         (images)",
        "training seconds at the measurement (evaluations excluded)".into(),
        "",
        true,
    );
    front.series = Some("run".into());
    for path in &args.summaries {
        let summary: serde_json::Value = read_json(path)?;
        let images = summary.get("held_out").is_some();
        if *task.get_or_insert(images) != images {
            bail!("--summary {}: points and image runs have different errors; give one kind", path.display());
        }
        let name = path.parent().and_then(|p| p.file_name()).map_or("run".into(), |n| n.to_string_lossy().into_owned());
        let result = from_summary(if images { "images" } else { "points" }, &summary, 0.0);
        for m in &result.timeline {
            let params = [("run", name.clone()), ("steps", m.steps.to_string())];
            let setting = match (images, m.psnr, m.chamfer) {
                (true, Some(db), _) => {
                    Setting::new(&params, m.seconds, 10f64.powf(-db / 10.0), &[("psnr_db", db)], false)
                }
                (false, _, Some(c)) => Setting::new(&params, m.seconds, c, &[], false),
                _ => continue,
            };
            front.settings.push(setting);
        }
    }
    if front.settings.is_empty() {
        bail!("--summary: no measurement in the timelines (train with training.eval_at_seconds or eval_every_steps)");
    }
    front.error = if task == Some(true) {
        "mean squared error on the held-out views (PSNR in the table)".into()
    } else {
        "Chamfer distance to the held-out points".into()
    };
    Ok(front)
}
