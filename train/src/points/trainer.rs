//! The `points` flow top to bottom: cloud -> network and optimiser (or resume) -> pretraining -> epochs of steps
//! with periodic renders and checkpoints -> final checkpoint, mesh, Chamfer distance and turntable.

use super::config::PointsConfig;
use super::losses::{LossWeights, Losses};
use super::sampler::{epoch_batches, gather, uniform_points};
use super::saved::{SavedRun, load_tensors, saved_run, to_tensors};
use super::step::{Batch, fused_applies, fused_step, pretrain_step, tape_step};
use super::turntable::{render_cloud, render_surface};
use crate::checkpoint::{Checkpoint, TensorMap, has_checkpoint, load_checkpoint, save_checkpoint};
use crate::data::{LoadOptions, PointCloud, load_point_cloud};
use crate::eval::{Chamfer, ChamferOptions, chamfer_mesh};
use crate::model::{NeuralSdf, SdfNetwork};
use crate::progress::Progress;
use crate::{Error, Result};
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::optim::Adam;
use nsr_render::TraceSettings;
use nsr_render::mesh::{MarchingCubes, Mesh, PlyFormat, save_ply};
use nsr_sdf::{Aabb, Vec3};
use rand::SeedableRng;
/// The run's generator: PCG-32, whose 64-bit state and stream serialise to JSON exactly (Pcg64's u128 do not).
type RunRng = rand_pcg::Pcg32;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The padding of the cloud's bounding box that makes the surface box (10% of its longest side on every face):
/// room for a surface that bulges past the samples, without reaching into the empty bounds.
pub const SURFACE_PAD: f32 = 0.1;

/// What a finished run reports (also written as `<out>/part_2_summary.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Epochs completed (including those of an earlier run that this one resumed).
    pub epochs: u64,
    /// Optimisation steps taken, pretraining excluded.
    pub steps: u64,
    /// Wall time of this process's training, seconds.
    pub seconds: f64,
    /// Whether `training.max_seconds` ended the run.
    pub stopped_by_time: bool,
    /// The last step's losses (none when this process took no step, e.g. a resumed run already at its end).
    pub losses: Option<Losses>,
    /// Which step implementation ran (`fused` or `tape`).
    pub step: &'static str,
    /// Chamfer distance of the final mesh against the held-out points (when there are any).
    pub chamfer: Option<Chamfer>,
    /// The final mesh file.
    pub mesh: PathBuf,
    /// Its triangle count (0 when the zero set does not cross the surface box).
    pub mesh_triangles: usize,
    /// The Chamfer distances measured at `training.eval_at_seconds`.
    pub timeline: Vec<TimelinePoint>,
}

/// Quality at one moment of training (SPEC W3).
#[derive(Clone, Debug, Serialize)]
pub struct TimelinePoint {
    /// Training seconds so far (evaluations excluded).
    pub seconds: f64,
    /// Steps so far.
    pub steps: u64,
    /// Chamfer distance of the mesh at that moment (none while the surface is outside the box).
    pub chamfer: Option<Chamfer>,
}

/// Wall time spent training, with pauses for evaluations taken out.
struct TrainingClock {
    started: Instant,
    paused_at: Option<Instant>,
    paused: std::time::Duration,
}

impl TrainingClock {
    fn new() -> Self {
        Self { started: Instant::now(), paused_at: None, paused: std::time::Duration::ZERO }
    }
    fn seconds(&self) -> f64 {
        let now = self.paused_at.unwrap_or_else(Instant::now);
        (now - self.started - self.paused).as_secs_f64()
    }
    fn pause(&mut self) {
        self.paused_at = Some(Instant::now());
    }
    fn resume(&mut self) {
        if let Some(at) = self.paused_at.take() {
            self.paused += at.elapsed();
        }
    }
}

/// The cloud split and centred as the course does: training points, held-out points, the centre.
pub struct Clouds {
    /// Points trained on (centred).
    pub train: PointCloud,
    /// Points held out for evaluation (centred the same way), if the stride leaves any.
    pub held_out: Option<PointCloud>,
    /// The mean of the training points, subtracted from both.
    pub centre: Vec3,
}

/// Loads and splits the cloud of `cfg`.
pub fn load_clouds(cfg: &PointsConfig) -> Result<Clouds> {
    let opts = LoadOptions { npz_key: cfg.data.npz_key.clone(), npz_normals_key: cfg.data.npz_normals_key.clone() };
    let all = load_point_cloud(&cfg.cloud_path(), &opts)?;
    let (stride, offset) = (cfg.data.train_stride, cfg.data.train_offset);
    if offset >= all.len() {
        return Err(Error::Config {
            key: "data.train_offset".into(),
            expected: format!("an index below the cloud's {} points, got {offset}", all.len()),
        });
    }
    let mut train = all.strided(offset, stride);
    let mut held_out = (stride > 1).then(|| all.strided((offset + 1) % stride, stride));
    let centre = train.centre();
    if let Some(h) = &mut held_out {
        h.translate(-centre);
    }
    Ok(Clouds { train, held_out, centre })
}

/// The box around `cloud` padded by [`SURFACE_PAD`].
pub fn surface_bounds(cloud: &PointCloud) -> Aabb {
    let b = cloud.bounds();
    b.padded(SURFACE_PAD * (b.max - b.min).max())
}

/// Trains the config, writing GIFs, the mesh, checkpoints and the summary under `out`.
pub fn train_points(cfg: &PointsConfig, out: &Path) -> Result<Summary> {
    cfg.validate()?;
    let t = &cfg.training;
    let clouds = load_clouds(cfg)?;
    let bounds = Aabb::new(Vec3::from(t.bounds[0]), Vec3::from(t.bounds[1]));
    let surface_box = surface_bounds(&clouds.train);
    let ckpt_dir =
        if t.checkpoint_dir.as_os_str().is_empty() { out.join("checkpoints/points") } else { t.checkpoint_dir.clone() };
    let [w, h] = cfg.data.image_size;
    let settings = TraceSettings {
        near: cfg.renderer.near,
        far: cfg.renderer.far,
        max_iters: cfg.renderer.max_iters,
        eps: cfg.renderer.eps,
        batch_rays: cfg.renderer.chunk_size,
    };
    settings.validate()?;

    render_cloud(&clouds.train.points, w, h, &out.join("part_2_input.gif"))?;

    let mut rng = RunRng::seed_from_u64(cfg.seed);
    let mut net = SdfNetwork::new(cfg.implicit_function.network(), t.init, &mut rng)?;
    let mut adam = Adam::new(t.lr);
    let mut run = SavedRun {
        points: serde_json::to_value(cfg).expect("configs serialise"),
        network: net.config.clone(),
        centre: clouds.centre.into(),
        surface_bounds: [surface_box.min.into(), surface_box.max.into()],
        pretrained: t.pretrain_iters == 0,
    };
    let mut epoch = 0u64;
    let mut steps = 0u64;
    if t.resume && has_checkpoint(&ckpt_dir) {
        let ckpt = load_checkpoint(&ckpt_dir)?;
        let saved = saved_run(&ckpt, &ckpt_dir)?;
        if saved.network != net.config {
            return Err(Error::Incompatible {
                path: ckpt_dir,
                problem: format!("was trained with network {:?}, the config asks for {:?}", saved.network, net.config),
            });
        }
        load_tensors(&mut net.params, &ckpt.weights, &ckpt_dir)?;
        restore_adam(&mut adam, &net, &ckpt, &ckpt_dir)?;
        rng = serde_json::from_value(ckpt.rng.clone())
            .map_err(|e| Error::Incompatible { path: ckpt_dir.clone(), problem: format!("bad RNG state: {e}") })?;
        steps = ckpt.optimizer_state["steps_total"].as_u64().unwrap_or(0);
        epoch = ckpt.epoch;
        run.pretrained = saved.pretrained;
        eprintln!("resuming from {} at epoch {epoch}", ckpt_dir.display());
    }

    let use_fused = fused_applies(&net) && !t.force_tape;
    let weights = LossWeights { inter: t.inter_weight, eikonal: t.eikonal_weight, normal: t.normal_weight };
    let mut clock = TrainingClock::new();
    let mut marks = t.eval_at_seconds.clone();
    marks.sort_by(f64::total_cmp);
    let mut marks = marks.into_iter().peekable();
    let mut timeline = Vec::new();

    if !run.pretrained {
        let mut pre = Adam::new(t.lr);
        for _ in 0..t.pretrain_iters {
            let x = uniform_points(&mut rng, &bounds, t.batch_size);
            let loss = pretrain_step(&mut net, x.view());
            check_finite(0, loss)?;
            pre.step(&mut net.params);
        }
        run.pretrained = true;
        save(&ckpt_dir, &run, &net, &adam, &rng, epoch, steps)?;
    }

    let train_points = &clouds.train.points;
    let normals = clouds.train.normals.as_ref().filter(|_| t.normal_weight > 0.0);
    let mut progress = Progress::new("points", epoch, t.num_epochs, steps);
    let mut losses: Option<Losses> = None;
    let mut stopped_by_time = false;
    while epoch < t.num_epochs {
        adam.lr = t.lr * t.lr_scheduler_gamma.powf(epoch as f32 / t.lr_scheduler_step_size as f32);
        for idx in epoch_batches(&mut rng, train_points.len(), t.batch_size) {
            let surface = gather(train_points, &idx);
            let nrm: Option<Array2<f32>> = normals.map(|n| gather(n, &idx));
            let random = uniform_points(&mut rng, &bounds, t.batch_size);
            let batch =
                Batch { surface: surface.view(), normals: nrm.as_ref().map(|n| n.view()), random: random.view() };
            let l =
                if use_fused { fused_step(&mut net, &batch, &weights) } else { tape_step(&mut net, &batch, &weights) };
            check_finite(steps, l.total)?;
            adam.step(&mut net.params);
            steps += 1;
            progress.update(epoch, steps, l.total);
            losses = Some(l);
            if let (Some(&mark), Some(held_out)) = (marks.peek(), &clouds.held_out)
                && clock.seconds() >= mark
            {
                marks.next();
                // The evaluation is not training: the clock stops while it runs.
                clock.pause();
                let mesh = extract_mesh(&NeuralSdf::new(&net, surface_box), t.mesh_resolution)?;
                let chamfer = if mesh.is_empty() {
                    None
                } else {
                    Some(chamfer_mesh(&mesh, &held_out.points, &ChamferOptions::default())?)
                };
                let c = chamfer.as_ref().map_or(f64::NAN, |c| c.chamfer);
                progress.println(&format!("{:.0} s, step {steps}: Chamfer {c:.5}", clock.seconds()));
                timeline.push(TimelinePoint { seconds: clock.seconds(), steps, chamfer });
                clock.resume();
            }
            if t.max_seconds.is_some_and(|s| clock.seconds() >= s) {
                stopped_by_time = true;
                break;
            }
        }
        epoch += 1;
        if stopped_by_time {
            break;
        }
        if t.checkpoint_interval > 0 && epoch.is_multiple_of(t.checkpoint_interval) {
            save(&ckpt_dir, &run, &net, &adam, &rng, epoch, steps)?;
        }
        if t.render_interval > 0 && epoch.is_multiple_of(t.render_interval) && epoch < t.num_epochs {
            let field = NeuralSdf::new(&net, surface_box);
            render_surface(&field, &settings, w, h, &out.join("part_2.gif"))?;
            let loss = losses.map_or(f32::NAN, |l| l.total);
            progress.println(&format!("epoch {epoch}: loss {loss:.5}, rendered {}", out.join("part_2.gif").display()));
        }
    }
    progress.finish();
    let seconds = clock.seconds();
    save(&ckpt_dir, &run, &net, &adam, &rng, epoch, steps)?;

    let field = NeuralSdf::new(&net, surface_box);
    let mesh = extract_mesh(&field, t.mesh_resolution)?;
    let mesh_path = out.join("part_2.ply");
    save_ply(&mesh, &mesh_path, PlyFormat::BinaryLittleEndian)?;
    let chamfer = match &clouds.held_out {
        Some(h) if !mesh.is_empty() => Some(chamfer_mesh(&mesh, &h.points, &ChamferOptions::default())?),
        _ => None,
    };
    render_surface(&field, &settings, w, h, &out.join("part_2.gif"))?;
    let summary = Summary {
        epochs: epoch,
        steps,
        seconds,
        stopped_by_time,
        losses,
        step: if use_fused { "fused" } else { "tape" },
        chamfer,
        mesh: mesh_path,
        mesh_triangles: mesh.triangles.len(),
        timeline,
    };
    let json = serde_json::to_string_pretty(&summary).expect("summaries serialise");
    let path = out.join("part_2_summary.json");
    std::fs::write(&path, json).map_err(|source| Error::Io { path, source })?;
    Ok(summary)
}

/// Marching cubes of `field` over its surface box at `resolution` samples per axis.
pub fn extract_mesh(field: &NeuralSdf, resolution: usize) -> Result<Mesh> {
    use nsr_sdf::Sdf;
    Ok(MarchingCubes::new(resolution, field.bounds()).extract(field)?)
}

fn check_finite(step: u64, loss: f32) -> Result<()> {
    if loss.is_finite() { Ok(()) } else { Err(Error::Diverged { step, loss }) }
}

fn save(
    dir: &Path,
    run: &SavedRun,
    net: &SdfNetwork,
    adam: &Adam<f32>,
    rng: &RunRng,
    epoch: u64,
    steps: u64,
) -> Result<()> {
    let (m, v) = adam.moments();
    let mut optimizer = TensorMap::new();
    for (k, p) in net.params.iter().enumerate() {
        for (prefix, moments) in [("m", m), ("v", v)] {
            if let Some(a) = moments.get(k) {
                optimizer.insert(
                    format!("{prefix}.{}", p.name()),
                    (vec![a.nrows(), a.ncols()], a.iter().copied().collect()),
                );
            }
        }
    }
    let ckpt = Checkpoint {
        epoch,
        config: serde_json::to_value(run).expect("runs serialise"),
        weights: to_tensors(&net.params),
        optimizer,
        optimizer_state: serde_json::json!({ "adam_steps": adam.steps(), "lr": adam.lr, "steps_total": steps }),
        rng: serde_json::to_value(rng).expect("the generator serialises"),
    };
    save_checkpoint(dir, &ckpt)?;
    Ok(())
}

fn restore_adam(adam: &mut Adam<f32>, net: &SdfNetwork, ckpt: &Checkpoint, path: &Path) -> Result<()> {
    let steps = ckpt.optimizer_state["adam_steps"].as_i64().unwrap_or(0) as i32;
    if steps == 0 {
        return Ok(());
    }
    let take = |prefix: &str| -> Result<Vec<Array2<f32>>> {
        net.params
            .iter()
            .map(|p| {
                let name = format!("{prefix}.{}", p.name());
                let (shape, data) = ckpt.optimizer.get(&name).ok_or_else(|| Error::Incompatible {
                    path: path.into(),
                    problem: format!("no optimiser tensor `{name}`"),
                })?;
                Array2::from_shape_vec((shape[0], shape[1]), data.clone())
                    .ok()
                    .filter(|a| a.dim() == p.value().dim())
                    .ok_or_else(|| Error::Incompatible {
                        path: path.into(),
                        problem: format!("optimiser tensor `{name}` has the wrong shape"),
                    })
            })
            .collect()
    };
    adam.restore(steps, take("m")?, take("v")?);
    Ok(())
}
