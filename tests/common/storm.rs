//! A kill storm: a `points` run SIGKILLed at seeded random moments (while it starts, pretrains, steps or writes
//! a checkpoint) and resumed each time. After every kill the checkpoint on disk must load as a field and must not
//! stand before the one the killed run resumed from; at the end the run is finished and compared bit for bit with
//! an uninterrupted run of the same seed and epochs. Shared by `tests/points_crash.rs` (50 kills, test profile)
//! and `examples/kill_storm.rs` (as many as asked, release).
#![allow(dead_code)]

use super::points::{SMALL_STEPS_PER_EPOCH, checkpoints, command, run_files, small_args, sphere_cloud};
use super::runs::differences;
use nsr_train::checkpoint::{SIDECAR, has_checkpoint, load_checkpoint};
use nsr_train::points::load_field;
use rand::{Rng, SeedableRng};
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

/// How hard to storm.
pub struct Storm {
    /// Kills to deliver (runs that finish before their kill do not count).
    pub kills: usize,
    /// Seed of the kill moments.
    pub seed: u64,
    /// Kill moments are uniform in `0..=max_delay` after the start (doubled, up to 16 times, while five kills in a
    /// row see no new checkpoint, so a slow or busy machine still makes progress).
    pub max_delay: Duration,
}

/// What a storm found.
#[derive(Debug, Default)]
pub struct Report {
    /// SIGKILLs delivered to a running `nsr`.
    pub kills: usize,
    /// Runs that said they resumed (from the right epoch, or they are mismatches).
    pub resumes: usize,
    /// Checkpoints loaded and checked after a kill.
    pub checked: usize,
    /// Kills that landed inside a checkpoint write (they left a file the sidecar does not name).
    pub mid_write: usize,
    /// The epoch the storm had reached when it stopped (the final run and the reference train that far + 2).
    pub epoch: u64,
    /// Everything that went wrong, one line each; empty for a pass.
    pub mismatches: Vec<String>,
}

impl Report {
    /// The short table the example prints.
    pub fn table(&self) -> String {
        format!(
            "kills  resumes  checkpoints checked  kills mid-write  epochs reached  mismatches\n\
             {:>5}  {:>7}  {:>19}  {:>15}  {:>14}  {:>10}",
            self.kills,
            self.resumes,
            self.checked,
            self.mid_write,
            self.epoch,
            self.mismatches.len()
        )
    }
}

/// Storms a run in `dir/storm` with the `nsr` binary `bin`, then finishes it and an uninterrupted reference in
/// `dir/reference`; `extra` overrides go to every run.
pub fn storm(bin: &Path, dir: &Path, storm: &Storm, extra: &[&str]) -> Report {
    let (run, reference) = (dir.join("storm"), dir.join("reference"));
    for d in [&run, &reference] {
        std::fs::create_dir_all(d).unwrap();
        sphere_cloud(d);
    }
    let ckpt = checkpoints(&run);
    let mut rng = nsr_train::RunRng::seed_from_u64(storm.seed);
    let mut report = Report::default();
    // Where the checkpoint on disk stood before each run: (epoch, steps).
    let mut last: Option<(u64, u64)> = None;
    // A huge epoch count: the storm never reaches the end (the count does not enter the training itself).
    let args = [small_args(&run, &["training.num_epochs=1000000", "training.render_interval=0"]), own(extra)].concat();
    let (mut max_ms, mut stalled) = (storm.max_delay.as_millis() as u64, 0);
    let mut attempts = 0;
    while report.kills < storm.kills {
        attempts += 1;
        assert!(attempts <= 2 * storm.kills + 10, "runs keep ending before their kill: {report:?}");
        let mut child = command(bin)
            .args(&args)
            .arg("training.resume=true")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(rng.random_range(0..=max_ms)));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL on Unix
            report.kills += 1;
        }
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let k = report.kills;
        if out.status.code().is_some() {
            report.mismatches.push(format!("run {attempts} exited by itself ({}): {err}", out.status));
        }
        if err.contains("resuming from") {
            report.resumes += 1;
            match last {
                Some((epoch, _)) if err.contains(&format!("at epoch {epoch}\n")) => {}
                _ => report.mismatches.push(format!("kill {k}: resumed from the wrong place ({last:?}): {err}")),
            }
        }
        if !has_checkpoint(&ckpt) {
            back_off(&mut max_ms, &mut stalled, false, storm);
            if last.is_some() {
                report.mismatches.push(format!("kill {k}: the checkpoint vanished"));
            }
            continue;
        }
        report.checked += 1;
        report.mid_write += usize::from(has_debris(&ckpt));
        let now = match (load_checkpoint(&ckpt), load_field(&ckpt)) {
            (Ok(c), Ok(_)) => c.training.map(|t| (t.epoch, t.steps)),
            (Err(e), _) => {
                report.mismatches.push(format!("kill {k}: the checkpoint does not load: {e}"));
                continue;
            }
            (_, Err(e)) => {
                report.mismatches.push(format!("kill {k}: the checkpoint is no field: {e}"));
                continue;
            }
        };
        let Some((epoch, steps)) = now else {
            report.mismatches.push(format!("kill {k}: the checkpoint has no training state"));
            continue;
        };
        if steps != epoch * SMALL_STEPS_PER_EPOCH {
            report.mismatches.push(format!("kill {k}: epoch {epoch} with {steps} steps is not an epoch's end"));
        }
        if last.is_some_and(|(e, s)| epoch < e || steps < s) {
            report.mismatches.push(format!("kill {k}: the checkpoint went back from {last:?} to {:?}", (epoch, steps)));
        }
        back_off(&mut max_ms, &mut stalled, last != Some((epoch, steps)), storm);
        last = Some((epoch, steps));
    }
    report.epoch = last.map_or(0, |(e, _)| e);

    // Finish both: the stormed run resumed once more, the reference from scratch in one go.
    let epochs = format!("training.num_epochs={}", report.epoch + 2);
    for (d, resume) in [(&run, "training.resume=true"), (&reference, "training.resume=false")] {
        let args = [small_args(d, &[&epochs, "training.render_interval=0"]), own(extra), own(&[resume])].concat();
        let out = command(bin).args(&args).output().unwrap();
        if !out.status.success() {
            report.mismatches.push(format!("{}: {}", d.display(), String::from_utf8_lossy(&out.stderr)));
            return report;
        }
    }
    report
        .mismatches
        .extend(differences(&run_files(&run), &run_files(&reference)).into_iter().map(|d| format!("at the end: {d}")));
    report
}

/// Doubles the kill moments' range `max_ms` (up to 16 times the storm's) after five kills in a row without a new
/// checkpoint (`progressed` says whether this one saw one; `stalled` counts them).
fn back_off(max_ms: &mut u64, stalled: &mut usize, progressed: bool, storm: &Storm) {
    *stalled = if progressed { 0 } else { *stalled + 1 };
    if *stalled >= 5 && *max_ms < 16 * storm.max_delay.as_millis() as u64 {
        (*max_ms, *stalled) = (2 * *max_ms, 0);
    }
}

/// Whether checkpoint folder `dir` holds a file its sidecar does not name (a temporary or a tensor file of a write
/// that never committed).
fn has_debris(dir: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join(SIDECAR)) else { return false };
    let sidecar: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    let named = [&sidecar["weights"]["file"], &sidecar["training"]["moments"]["file"]];
    std::fs::read_dir(dir).unwrap().any(|e| {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        name != SIDECAR && !named.iter().any(|n| n.as_str() == Some(name.as_str()))
    })
}

fn own(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}
