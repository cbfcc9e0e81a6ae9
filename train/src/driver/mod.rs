//! The training driver every task runs under: a task supplies its batches, its loss and gradients, its
//! evaluation and its pictures ([`Task`]); the driver owns everything else, the same for all of them.
//!
//! The flow, top to bottom in [`train`]: resume from the checkpoint folder (when `training.resume` and one is there),
//! pretraining (`training.pretrain_iters` steps of the task's own, once per run), then epochs of steps with the
//! learning-rate schedule, the evaluation timeline (`training.eval_at_seconds` and `training.eval_every_steps`, the
//! clock paused while it measures), `training.max_seconds` and `training.max_steps`, checkpoints every
//! `training.checkpoint_interval` epochs and every `training.checkpoint_every_steps` steps (part way through an epoch
//! too, recording its rest as a time limit's stop does), renders every `training.render_interval`, the progress bar; at
//! the end a checkpoint, the task's final outputs and the summary JSON. After every step the loss terms, the gradients
//! and (after the optimiser's update) the parameters are checked: anything NaN or infinite stops the run with
//! [`Error::Diverged`], naming the step and what broke, before any checkpoint could be written from it, so the last
//! good checkpoint stays in place; a checkpoint that cannot be written ([`Error::Save`]) leaves it in place too. A
//! finite spike of the eikonal term or the gradient norm only warns ([`Health`]). The summary's `curve` (each epoch's
//! mean loss), `warnings` and `timeline` cover the whole run: they are checkpointed with the generator and the training
//! clock, so a resumed run reports what an uninterrupted one would, and its `training.max_seconds` and
//! `training.eval_at_seconds` count the training seconds of the run it resumed too.

mod clock;
mod health;

use crate::checkpoint::{
    Checkpoint, CheckpointError, ClockState, PartialEpoch, TrainingState, adam_state, has_checkpoint, load_checkpoint,
    load_params, param_tensors, restore_adam, save_checkpoint,
};
use crate::config::TrainingConfig;
use crate::progress::Progress;
use crate::{Error, Result, RunRng};
use clock::TrainingClock;
pub use health::{Health, Warning, Watch};
use nsr_autodiff::ParamSet;
use nsr_autodiff::optim::Adam;
use serde::Serialize;
use std::fmt::Display;
use std::path::{Path, PathBuf};

/// A training task as the driver runs it.
pub trait Task {
    /// One step's loss terms.
    type Losses: LossTerms;
    /// A measurement of the model at one moment (an entry of the summary's timeline).
    type Evaluation: Serialize + Display;
    /// What the finished run produced (meshes, metrics), flattened into the summary.
    type Outcome: Serialize;

    /// The task's name: the progress bar's label and the default checkpoint folder's (`<out>/checkpoints/<name>`).
    fn name(&self) -> &'static str;
    /// The parameters the optimiser updates.
    fn params(&self) -> &ParamSet<f32>;
    /// The same, for the update.
    fn params_mut(&mut self) -> &mut ParamSet<f32>;
    /// The task's part of a checkpoint: its config and what a reader needs to use the weights.
    fn describe(&self) -> serde_json::Value;
    /// Whether a checkpoint written with `saved` (its [`Task::describe`]) can continue as this run.
    fn check_resume(&self, saved: &serde_json::Value, path: &Path) -> Result<()>;
    /// Starts an epoch: draws what the epoch needs from `rng` and returns its number of steps.
    fn begin_epoch(&mut self, rng: &mut RunRng) -> usize;
    /// What the task holds of the rest of the current epoch (its remaining batches), for a checkpoint written part
    /// way through one; null (the default) for a task whose epoch is only a count of steps.
    fn epoch_rest(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// Continues an epoch from `rest` (what [`Task::epoch_rest`] returned, in the checkpoint at `path`) with
    /// `steps_left` steps to go, instead of [`Task::begin_epoch`].
    fn resume_epoch(&mut self, rest: &serde_json::Value, steps_left: usize, path: &Path) -> Result<()> {
        let _ = (rest, steps_left, path);
        Ok(())
    }
    /// Called after every checkpoint is written. A resumed run starts from the checkpoint with nothing but what it
    /// holds, so what a task derives from its parameters and keeps between steps (the images task's occupancy
    /// grid) is dropped here too and rebuilt on the next step: the run that goes on and the one resumed from this
    /// checkpoint then continue alike.
    fn checkpointed(&mut self) {}
    /// One optimisation step after `steps` steps (schedules read it): a batch, the loss, and its gradients left in
    /// the parameters.
    fn step(&mut self, steps: u64, rng: &mut RunRng) -> Self::Losses;
    /// One step of pretraining (gradients in the parameters); returns its loss.
    fn pretrain_step(&mut self, rng: &mut RunRng) -> f32;
    /// Measures the model now (none when the task has nothing to measure against).
    fn evaluate(&mut self) -> Result<Option<Self::Evaluation>>;
    /// Writes the previews of the model now; returns the file to name in the log.
    fn render(&mut self) -> Result<PathBuf>;
    /// Writes the final outputs of the finished run.
    fn finish(&mut self) -> Result<Self::Outcome>;
}

/// A step's loss terms, as the summary stores them and the divergence check reads them.
pub trait LossTerms: Serialize + Copy {
    /// The minimised total.
    fn total(&self) -> f32;
    /// Every term by name (the total included), in the order to check them.
    fn terms(&self) -> Vec<(&'static str, f32)>;
    /// What the progress bar shows.
    fn message(&self) -> String {
        format!("loss {:.5}", self.total())
    }
}

/// What a finished run reports (written as the summary JSON).
#[derive(Clone, Debug, Serialize)]
pub struct Summary<L, O> {
    /// Epochs completed (including those of an earlier run that this one resumed; one `training.max_seconds`
    /// stopped part way is not, and a resumed run finishes it).
    pub epochs: u64,
    /// Optimisation steps taken, pretraining excluded.
    pub steps: u64,
    /// Training seconds up to the last step, evaluations excluded (those of a run this one resumed included).
    pub seconds: f64,
    /// Whether `training.max_seconds` or `training.max_steps` ended the run.
    pub stopped_by_time: bool,
    /// The last step's losses (none when this process took no step, e.g. a resumed run already at its end).
    pub losses: Option<L>,
    /// The mean total loss of each epoch, from the first (those of a run this one resumed included).
    pub curve: Vec<f32>,
    /// The spikes of the eikonal term and the gradient norm (see [`Health`]), from the first step.
    pub warnings: Vec<Warning>,
    /// The measurements at `training.eval_at_seconds` and every `training.eval_every_steps`, each a
    /// [`TimelinePoint`] as JSON (a resumed run's earlier ones are read back from its checkpoint as they were
    /// written).
    pub timeline: Vec<serde_json::Value>,
    /// The task's final outputs.
    #[serde(flatten)]
    pub outcome: O,
}

/// The summary of a run of task `T`.
pub type TaskSummary<T> = Summary<<T as Task>::Losses, <T as Task>::Outcome>;

/// One measurement of the timeline.
#[derive(Clone, Debug, Serialize)]
pub struct TimelinePoint<E> {
    /// Training seconds so far (evaluations excluded).
    pub seconds: f64,
    /// Steps so far.
    pub steps: u64,
    /// The mean total loss of the steps since the previous measurement (a loss curve at the timeline's moments,
    /// for runs too short to complete an epoch).
    pub loss: f64,
    /// What was measured.
    #[serde(flatten)]
    pub evaluation: E,
}

/// Where a run keeps its checkpoints and writes its summary.
pub struct RunFiles {
    /// The checkpoint folder.
    pub checkpoints: PathBuf,
    /// The summary JSON.
    pub summary: PathBuf,
}

/// Trains `task` under `cfg` with the generator `rng` (already used for the task's initialisation), resuming
/// from `files.checkpoints` when `cfg.resume` says so.
pub fn train<T: Task>(task: &mut T, mut rng: RunRng, cfg: &TrainingConfig, files: &RunFiles) -> Result<TaskSummary<T>> {
    let dir = &files.checkpoints;
    let mut adam = Adam::new(cfg.lr);
    let (mut epoch, mut steps, mut pretrained) = (0u64, 0u64, cfg.pretrain_iters == 0);
    let mut saved_any = false;
    let (mut curve, mut health, mut partial) = (Vec::new(), Health::default(), None);
    let mut resumed = ClockState::default();
    if cfg.resume && has_checkpoint(dir) {
        let ckpt = load_checkpoint(dir)?;
        task.check_resume(&ckpt.task, dir)?;
        let state = ckpt.training.ok_or_else(|| Error::Incompatible {
            path: dir.clone(),
            problem: "a weights-only checkpoint (no optimiser or generator state) cannot be resumed".into(),
        })?;
        load_params(task.params_mut(), &ckpt.weights, dir)?;
        adam = restore_adam(&state.adam, &state.moments, task.params(), dir)?;
        (epoch, steps, pretrained, rng) = (state.epoch, state.steps, state.pretrained, state.rng);
        (curve, health, partial, resumed) = (state.curve, state.health, state.in_epoch, state.clock);
        if let Some(p) = &partial {
            task.resume_epoch(&p.task, p.steps_left, dir)?;
        }
        saved_any = true;
        eprintln!("resuming from {} at epoch {epoch}", dir.display());
    }
    let diverged = |step: String, problem: String, saved_any: bool| Error::Diverged {
        step,
        problem,
        kept: kept(dir, saved_any, "lower training.lr"),
    };
    let unsaved =
        |source, saved_any| Error::Save { source, kept: kept(dir, saved_any, "free space or fix the folder") };

    if !pretrained {
        let mut pre = Adam::new(cfg.lr);
        for k in 0..cfg.pretrain_iters {
            let loss = task.pretrain_step(&mut rng);
            let at = || format!("pretraining step {}", k + 1);
            if let Some(problem) = non_finite(&[("pretraining", loss)], task.params(), Check::Gradients) {
                return Err(diverged(at(), problem, saved_any));
            }
            pre.step(task.params_mut());
            if let Some(problem) = non_finite(&[], task.params(), Check::Values) {
                return Err(diverged(at(), problem, saved_any));
            }
        }
        pretrained = true;
        let (in_epoch, clock) = (None, resumed.clone());
        let at = Position { epoch, steps, pretrained, curve: &curve, health: &health, in_epoch, clock };
        save(dir, task, &adam, &rng, &at).map_err(|e| unsaved(e, saved_any))?;
        task.checkpointed();
        saved_any = true;
    }

    // The clock goes on from the resumed run's last step, whose reading consumed every mark it had passed (one
    // measurement stands for all the marks a step passes).
    let mut seconds = resumed.seconds;
    let mut clock = TrainingClock::starting_at(seconds);
    let mut marks = cfg.eval_at_seconds.clone();
    if steps > 0 {
        marks.retain(|&mark| mark > seconds);
    }
    marks.sort_by(f64::total_cmp);
    let mut marks = marks.into_iter().peekable();
    let mut timeline = resumed.timeline;
    let mut progress = Progress::new(task.name(), epoch, cfg.num_epochs, steps);
    let mut losses: Option<T::Losses> = None;
    let mut stopped_by_time = false;
    let mut since_eval = (resumed.loss_sum, resumed.loss_steps);
    let watch = Watch { window: cfg.health_window as usize, factor: cfg.health_factor };
    let budget_spent = |steps: u64, seconds: f64| {
        cfg.max_seconds.is_some_and(|s| seconds >= s) || cfg.max_steps.is_some_and(|m| steps >= m)
    };
    while epoch < cfg.num_epochs {
        // A run resumed with its budget already spent goes straight to its outputs (any partial epoch kept).
        if budget_spent(steps, seconds) {
            stopped_by_time = true;
            break;
        }
        // A resumed epoch that a time limit stopped goes on where it stopped, with its batches and its loss so far.
        let (todo, mut epoch_loss) = match partial.take() {
            Some(p) => (p.steps_left, (p.loss_sum, p.loss_steps)),
            None => (task.begin_epoch(&mut rng), (0.0f64, 0u32)),
        };
        for done in 1..=todo {
            adam.lr = cfg.lr_at_step(epoch, steps);
            let l = task.step(steps, &mut rng);
            let at = || format!("step {}", steps + 1);
            let terms = l.terms();
            if let Some(problem) = non_finite(&terms, task.params(), Check::Gradients) {
                return Err(diverged(at(), problem, saved_any));
            }
            // Spikes warn and training goes on (finite values only: the check above stops the rest).
            let watched = terms.iter().filter(|(name, _)| *name == "eikonal").copied();
            for (term, value) in watched.chain([("gradient_norm", grad_norm(task.params()))]) {
                if let Some(w) = health.observe(watch, steps + 1, term, value) {
                    progress.println(&w.to_string());
                }
            }
            epoch_loss = (epoch_loss.0 + l.total() as f64, epoch_loss.1 + 1);
            since_eval = (since_eval.0 + l.total() as f64, since_eval.1 + 1);
            adam.step(task.params_mut());
            if let Some(problem) = non_finite(&[], task.params(), Check::Values) {
                return Err(diverged(at(), problem, saved_any));
            }
            steps += 1;
            progress.update(epoch, steps, &l.message());
            losses = Some(l);
            // One reading a step decides the marks and the budget, and is what a checkpoint records.
            seconds = clock.seconds();
            let due = marks.peek().is_some_and(|&mark| seconds >= mark);
            while marks.next_if(|&mark| seconds >= mark).is_some() {}
            let every = cfg.eval_every_steps.is_some_and(|n| steps.is_multiple_of(n));
            if due || every {
                // The evaluation is not training: the clock stops while it runs.
                clock.pause();
                if let Some(evaluation) = task.evaluate()? {
                    progress.println(&format!("{seconds:.0} s, step {steps}: {evaluation}"));
                    let loss = since_eval.0 / since_eval.1 as f64;
                    let point = TimelinePoint { seconds, steps, loss, evaluation };
                    timeline.push(serde_json::to_value(&point).expect("timeline points serialise"));
                    since_eval = (0.0, 0);
                }
                clock.resume();
            }
            let rest_of_epoch = |task: &T| {
                let (loss_sum, loss_steps) = epoch_loss;
                PartialEpoch { steps_left: todo - done, task: task.epoch_rest(), loss_sum, loss_steps }
            };
            if budget_spent(steps, seconds) {
                stopped_by_time = true;
                if done < todo {
                    partial = Some(rest_of_epoch(task));
                }
                break;
            }
            // A step checkpoint part way through an epoch records its rest, as a stop there does; one at the
            // epoch's end waits for the epoch to be counted (below).
            if done < todo && cfg.checkpoint_every_steps.is_some_and(|n| steps.is_multiple_of(n)) {
                let clock = clock_state(seconds, &timeline, since_eval);
                let in_epoch = Some(rest_of_epoch(task));
                let at = Position { epoch, steps, pretrained, curve: &curve, health: &health, in_epoch, clock };
                save(dir, task, &adam, &rng, &at).map_err(|e| unsaved(e, saved_any))?;
                task.checkpointed();
                saved_any = true;
            }
        }
        if partial.is_some() {
            // Stopped part way: not a completed epoch (the final checkpoint records the rest).
            break;
        }
        epoch += 1;
        if epoch_loss.1 > 0 {
            curve.push((epoch_loss.0 / epoch_loss.1 as f64) as f32);
        }
        if stopped_by_time {
            break;
        }
        let every_epochs = cfg.checkpoint_interval > 0 && epoch.is_multiple_of(cfg.checkpoint_interval);
        if every_epochs || cfg.checkpoint_every_steps.is_some_and(|n| steps.is_multiple_of(n)) {
            let clock = clock_state(seconds, &timeline, since_eval);
            let at = Position { epoch, steps, pretrained, curve: &curve, health: &health, in_epoch: None, clock };
            save(dir, task, &adam, &rng, &at).map_err(|e| unsaved(e, saved_any))?;
            task.checkpointed();
            saved_any = true;
        }
        if cfg.render_interval > 0 && epoch.is_multiple_of(cfg.render_interval) && epoch < cfg.num_epochs {
            let file = task.render()?;
            let loss = losses.map_or("no step yet".into(), |l| l.message());
            progress.println(&format!("epoch {epoch}: {loss}, rendered {}", file.display()));
        }
    }
    progress.finish();
    let clock = clock_state(seconds, &timeline, since_eval);
    let at = Position { epoch, steps, pretrained, curve: &curve, health: &health, in_epoch: partial, clock };
    save(dir, task, &adam, &rng, &at).map_err(|e| unsaved(e, saved_any))?;
    task.checkpointed();
    let warnings = health.warnings.clone();
    let outcome = task.finish()?;
    let summary =
        Summary { epochs: epoch, steps, seconds, stopped_by_time, losses, curve, warnings, timeline, outcome };
    let json = serde_json::to_string_pretty(&summary).expect("summaries serialise");
    std::fs::write(&files.summary, json).map_err(|source| Error::Io { path: files.summary.clone(), source })?;
    Ok(summary)
}

/// What [`non_finite`] checks of the parameters.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Check {
    /// Their accumulated gradients (after a step computed them).
    Gradients,
    /// Their values (after the optimiser moved them).
    Values,
}

/// The first non-finite loss term, gradient or parameter, described in words.
fn non_finite(terms: &[(&str, f32)], params: &ParamSet<f32>, check: Check) -> Option<String> {
    if let Some((name, v)) = terms.iter().find(|(_, v)| !v.is_finite()) {
        return Some(format!("loss term `{name}` is {v}"));
    }
    params.iter().find_map(|p| {
        let (what, values) = match check {
            Check::Gradients => ("the gradient of", p.grad()),
            Check::Values => ("parameter", p.value()),
        };
        let bad = values.iter().find(|v| !v.is_finite())?;
        Some(format!("{what} `{}` holds {bad}", p.name()))
    })
}

/// What a run that stops now leaves in `dir` (`saved_any`: whether it wrote a checkpoint there, or resumed from
/// one), and what to do (`fix`) before going on.
fn kept(dir: &Path, saved_any: bool, fix: &str) -> String {
    if saved_any {
        format!("the last checkpoint in {} is kept ({fix}, then resume with training.resume=true)", dir.display())
    } else {
        format!("no checkpoint was written before it ({fix} and run again)")
    }
}

/// Where training stands, as a checkpoint records it besides the parameters, the optimiser and the generator.
struct Position<'a> {
    epoch: u64,
    steps: u64,
    pretrained: bool,
    curve: &'a [f32],
    health: &'a Health,
    in_epoch: Option<PartialEpoch>,
    clock: ClockState,
}

/// The clock's record for a checkpoint: the last step's reading, the timeline, the losses since its last point.
fn clock_state(seconds: f64, timeline: &[serde_json::Value], since_eval: (f64, u32)) -> ClockState {
    ClockState { seconds, timeline: timeline.to_vec(), loss_sum: since_eval.0, loss_steps: since_eval.1 }
}

/// Writes the run's checkpoint.
fn save<T: Task>(dir: &Path, task: &T, adam: &Adam<f32>, rng: &RunRng, at: &Position) -> Result<(), CheckpointError> {
    let (adam, moments) = adam_state(adam, task.params());
    let training = TrainingState {
        epoch: at.epoch,
        steps: at.steps,
        pretrained: at.pretrained,
        adam,
        moments,
        rng: rng.clone(),
        curve: at.curve.to_vec(),
        health: at.health.clone(),
        in_epoch: at.in_epoch.clone(),
        clock: at.clock.clone(),
    };
    let ckpt = Checkpoint { task: task.describe(), weights: param_tensors(task.params()), training: Some(training) };
    save_checkpoint(dir, &ckpt)?;
    Ok(())
}

/// The Euclidean norm of all the parameters' gradients together (summed in f64: a norm, not a race with rounding).
fn grad_norm(params: &ParamSet<f32>) -> f32 {
    params.iter().flat_map(|p| p.grad().iter()).map(|&g| g as f64 * g as f64).sum::<f64>().sqrt() as f32
}
