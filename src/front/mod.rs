//! `nsr front`: run time against error, the Pareto fronts the toolkit is tuned on. Each front sweeps the settings
//! of one stage over a grid, times every setting and measures its error against a stated reference, then writes
//! `DIR/front.json`, `DIR/front.svg` and `DIR/report.md` ([`report`]) with the front ([`pareto::pareto_front`])
//! and the shipped default marked:
//! - `trace`: sphere tracing (`max_iters` x `eps` x BVH on/off) against the closed-form hits ([`trace`]);
//! - `mesh`: marching-cubes resolution against the analytic surface ([`mesh`]);
//! - `render`: volume rendering of a trained model against a many-sample render of it ([`volume`]);
//! - `training`: the timelines of finished training runs, quality against training seconds ([`training`]).

mod mesh;
mod pareto;
mod record;
mod report;
mod trace;
mod training;
mod volume;

use crate::config;
use anyhow::{Result, bail};
use record::FrontRecord;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Instant;

/// `nsr front` arguments (each flag names the fronts that read it).
#[derive(clap::Args, Debug)]
pub struct FrontArgs {
    /// Which front: `trace`, `mesh`, `render` or `training`.
    front: String,
    /// The analytic `type: render` config (trace, mesh): `configs/NAME.yaml`, or the built-in config of that name.
    #[arg(long)]
    config_name: Option<String>,
    /// Folder holding the configs.
    #[arg(long, default_value_os_t = config::default_dir())]
    config_dir: PathBuf,
    /// The image-training checkpoint (render): its directory or its checkpoint.json.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Image size `W H` (trace: default the config's data.image_size; render: default 64 64).
    #[arg(long, num_args = 2, value_names = ["W", "H"])]
    size: Option<Vec<usize>>,
    /// trace: the `max_iters` values, comma-separated.
    #[arg(long, default_value = "16,32,64,128")]
    iters: String,
    /// trace: the `eps` values, comma-separated.
    #[arg(long, default_value = "1e-3,1e-4,1e-5,1e-6")]
    eps: String,
    /// trace: the error the front is drawn on: `depth` (mean |depth error| where either hits, a miss at far),
    /// `hit_max` or `hit_mean` (|t - t_ref| where both hit), `wrong` (share of pixels whose hit or miss is wrong).
    #[arg(long, default_value = "depth")]
    error: String,
    /// mesh: the marching-cubes resolutions (samples per axis), comma-separated.
    #[arg(long, default_value = "32,48,64,96,128,192,256")]
    resolutions: String,
    /// mesh: the resolution of the mesh the reference surface's samples are drawn from (then projected onto the
    /// surface, so this sets only their spread by area).
    #[arg(long, default_value_t = 256)]
    reference_resolution: usize,
    /// render: stratified samples per ray, comma-separated.
    #[arg(long, default_value = "16,32,64,128")]
    samples: String,
    /// render: importance samples per ray, comma-separated (0: stratified only).
    #[arg(long, default_value = "0,32,64")]
    importance: String,
    /// render: early-termination thresholds, comma-separated (0: never).
    #[arg(long, default_value = "0,1e-4,1e-2")]
    termination: String,
    /// render: stratified samples per ray of the reference render (no importance, skipping or termination).
    #[arg(long, default_value_t = 1024)]
    reference_samples: usize,
    /// training: a finished run's summary (`part_2_summary.json` or `part_3_summary.json`), one flag a run; the
    /// run is named after its folder.
    #[arg(long = "summary", value_name = "FILE")]
    summaries: Vec<PathBuf>,
    /// Timed runs of each setting; the median is kept.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// The folder front.json, front.svg and report.md go to.
    #[arg(long)]
    out: PathBuf,
    /// Hydra-style overrides of the config (trace, mesh).
    overrides: Vec<String>,
}

/// Runs the front `args` names and writes its report.
pub fn run(args: &FrontArgs) -> Result<()> {
    if args.repeats == 0 {
        bail!("--repeats: expected an integer > 0, got 0");
    }
    let mut front = match args.front.as_str() {
        "trace" => trace::run(args)?,
        "mesh" => mesh::run(args)?,
        "render" => volume::run(args)?,
        "training" => training::run(args)?,
        other => bail!("unknown front `{}`: expected trace, mesh, render or training", other.escape_debug()),
    };
    front.mark_front();
    // A zero error (a setting that is exact) has no place on a log axis.
    front.log_error &= front.settings.iter().all(|s| s.error > 0.0);
    report::write(&args.out, &front)?;
    println!(
        "front `{}`: {} settings, {} on the front; {} -> {}",
        front.front,
        front.settings.len(),
        front.settings.iter().filter(|s| s.on_front).count(),
        report::verdict(&front),
        args.out.join("report.md").display()
    );
    Ok(())
}

impl FrontArgs {
    /// The `--config-name` a front of analytic scenes needs.
    fn config_name(&self) -> Result<&str> {
        match (&self.config_name, &self.checkpoint) {
            (_, Some(_)) => bail!("nsr front {}: --checkpoint is for the render front", self.front),
            (Some(name), None) => Ok(name),
            (None, None) => bail!("nsr front {}: expected --config-name NAME (a type: render config)", self.front),
        }
    }
}

/// A comma-separated list of `flag`, each value parsed and checked by `ok`.
fn list<T: FromStr + Copy>(flag: &str, text: &str, ok: impl Fn(T) -> bool, expected: &str) -> Result<Vec<T>> {
    text.split(',')
        .map(|v| match v.trim().parse::<T>() {
            Ok(x) if ok(x) => Ok(x),
            _ => bail!("{flag} `{}`: expected a comma-separated list of {expected}", text.escape_debug()),
        })
        .collect()
}

/// `x` for a table: `0`, else in exponent form (`1e-5`).
fn short(x: f32) -> String {
    if x == 0.0 { "0".into() } else { format!("{x:e}") }
}

/// For each of `n` settings, the median over `repeats` rounds of the seconds one call of `run(k)` takes. Each
/// round times every setting once in turn, so a change in the machine's load reaches all of them alike; a timing
/// repeats `run(k)` until it has taken at least 20 ms (so sub-millisecond work is timed above the clock's noise)
/// and divides by the calls.
fn median_seconds(repeats: usize, n: usize, mut run: impl FnMut(usize)) -> Vec<f64> {
    let mut runs = vec![Vec::with_capacity(repeats); n];
    for _ in 0..repeats {
        for (k, times) in runs.iter_mut().enumerate() {
            let (start, mut calls) = (Instant::now(), 0u32);
            while calls == 0 || start.elapsed().as_secs_f64() < 0.02 {
                run(k);
                calls += 1;
            }
            times.push(start.elapsed().as_secs_f64() / calls as f64);
        }
    }
    runs.into_iter()
        .map(|mut t| {
            t.sort_by(f64::total_cmp);
            t[t.len() / 2]
        })
        .collect()
}

/// The front record of `front` with no settings yet.
fn record(front: &str, subject: String, reference: &str, time: String, error: &str, log_error: bool) -> FrontRecord {
    FrontRecord {
        front: front.into(),
        subject,
        reference: reference.into(),
        time,
        error: error.into(),
        log_error,
        cpu: crate::study::record::cpu_name(),
        series: None,
        settings: Vec::new(),
    }
}
