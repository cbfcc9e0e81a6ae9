//! The `points` flow top to bottom: cloud -> network -> the driver's loop over this task's steps (batches of
//! cloud points and random points, the SPEC losses, fused or on the tape) -> final mesh, Chamfer distance and
//! turntable.

use super::config::PointsConfig;
use super::losses::{LossWeights, Losses};
use super::previews::{render_cloud, render_surface};
use super::sampler::{epoch_batches, gather, uniform_points};
use super::saved::SavedRun;
use super::step::{Batch, fused_applies, fused_step, pretrain_step, tape_step};
use crate::data::{LoadOptions, PointCloud, load_point_cloud};
use crate::driver::{LossTerms, RunFiles, Task, TaskSummary, train};
use crate::eval::{Chamfer, ChamferOptions, chamfer_mesh};
use crate::model::{NeuralSdf, SdfNetwork};
use crate::{Error, Result, RunRng};
use nsr_autodiff::ParamSet;
use nsr_autodiff::ndarray::Array2;
use nsr_render::config::{ShadingName, Turntable};
use nsr_render::mesh::{MarchingCubes, Mesh, PlyFormat, save_ply};
use nsr_render::{Camera, TraceSettings};
use nsr_sdf::{Aabb, Vec3};
use rand::SeedableRng;
use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// The padding of the cloud's bounding box that makes the surface box (10% of its longest side on every face):
/// room for a surface that bulges past the samples, without reaching into the empty bounds.
pub const SURFACE_PAD: f32 = 0.1;

/// A finished `points` run (also written as `<out>/part_2_summary.json`).
pub type Summary = TaskSummary<PointsTask>;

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

/// Marching cubes of `field` over its surface box at `resolution` samples per axis.
pub fn extract_mesh(field: &NeuralSdf, resolution: usize) -> Result<Mesh> {
    use nsr_sdf::Sdf;
    Ok(MarchingCubes::new(resolution, field.bounds()).extract(field)?)
}

/// Trains the config, writing GIFs, the mesh, checkpoints and the summary under `out`.
pub fn train_points(cfg: &PointsConfig, out: &Path) -> Result<Summary> {
    cfg.validate()?;
    let t = &cfg.training;
    let clouds = load_clouds(cfg)?;
    let surface_box = surface_bounds(&clouds.train);
    let settings = cfg.renderer.settings()?;
    let [w, h] = cfg.data.image_size;
    let cameras = cfg.cameras.turntable(Turntable::POINT_CLOUD).cameras(w, h)?;
    render_cloud(&clouds.train.points, &cameras, &out.join("part_2_input.gif"))?;

    let mut rng = RunRng::seed_from_u64(cfg.seed);
    let net = SdfNetwork::new(cfg.implicit_function.network(), t.init, &mut rng)?;
    let mut task = PointsTask {
        cfg: cfg.clone(),
        out: out.to_path_buf(),
        bounds: Aabb::new(Vec3::from(t.bounds[0]), Vec3::from(t.bounds[1])),
        surface_box,
        fused: fused_applies(&net) && !t.force_tape,
        net,
        clouds,
        weights: LossWeights { inter: t.inter_weight, eikonal: t.eikonal_weight, normal: t.normal_weight },
        settings,
        cameras,
        batches: Vec::new(),
    };
    let files = RunFiles { checkpoints: t.checkpoint_dir(out, "points"), summary: out.join("part_2_summary.json") };
    train(&mut task, rng, t, &files)
}

/// Fitting a distance network to a point cloud, as the driver runs it.
pub struct PointsTask {
    cfg: PointsConfig,
    out: PathBuf,
    clouds: Clouds,
    /// Where random points are drawn (`training.bounds`).
    bounds: Aabb,
    /// Where the surface of interest lies (meshes, renders).
    surface_box: Aabb,
    net: SdfNetwork,
    /// Whether steps take the fused path (else the generic tape).
    fused: bool,
    weights: LossWeights,
    settings: TraceSettings,
    cameras: Vec<Camera>,
    /// The epoch's remaining batches of cloud indices, last first.
    batches: Vec<Vec<u32>>,
}

/// The timeline's measurement: the Chamfer distance of the mesh against the held-out points.
#[derive(Clone, Debug, Serialize)]
pub struct PointsEvaluation {
    /// None while the surface is outside the box (an empty mesh).
    pub chamfer: Option<Chamfer>,
}

impl fmt::Display for PointsEvaluation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Chamfer {:.5}", self.chamfer.as_ref().map_or(f64::NAN, |c| c.chamfer))
    }
}

/// What a finished run produced.
#[derive(Clone, Debug, Serialize)]
pub struct PointsOutcome {
    /// Which step implementation ran (`fused` or `tape`).
    pub step: &'static str,
    /// Chamfer distance of the final mesh against the held-out points (when there are any).
    pub chamfer: Option<Chamfer>,
    /// The final mesh file.
    pub mesh: PathBuf,
    /// Its triangle count (0 when the zero set does not cross the surface box).
    pub mesh_triangles: usize,
}

impl LossTerms for Losses {
    fn total(&self) -> f32 {
        self.total
    }

    fn terms(&self) -> Vec<(&'static str, f32)> {
        vec![
            ("surface", self.surface),
            ("inter", self.inter),
            ("eikonal", self.eikonal),
            ("normal", self.normal),
            ("total", self.total),
        ]
    }
}

impl PointsTask {
    fn field(&self) -> NeuralSdf {
        NeuralSdf::new(&self.net, self.surface_box)
    }

    fn chamfer(&self, mesh: &Mesh) -> Result<Option<Chamfer>> {
        match &self.clouds.held_out {
            Some(h) if !mesh.is_empty() => Ok(Some(chamfer_mesh(mesh, &h.points, &ChamferOptions::default())?)),
            _ => Ok(None),
        }
    }

    fn render_to(&self, field: &NeuralSdf) -> Result<PathBuf> {
        let gif = self.out.join("part_2.gif");
        let shading = self.cfg.renderer.shading.unwrap_or(ShadingName::Headlight);
        render_surface(field, &self.cameras, &self.settings, shading, &gif)?;
        Ok(gif)
    }
}

impl Task for PointsTask {
    type Losses = Losses;
    type Evaluation = PointsEvaluation;
    type Outcome = PointsOutcome;

    fn name(&self) -> &'static str {
        "points"
    }

    fn params(&self) -> &ParamSet<f32> {
        &self.net.params
    }

    fn params_mut(&mut self) -> &mut ParamSet<f32> {
        &mut self.net.params
    }

    fn describe(&self) -> serde_json::Value {
        let run = SavedRun {
            points: serde_json::to_value(&self.cfg).expect("configs serialise"),
            network: self.net.config.clone(),
            centre: self.clouds.centre.into(),
            surface_bounds: [self.surface_box.min.into(), self.surface_box.max.into()],
        };
        serde_json::to_value(run).expect("runs serialise")
    }

    fn check_resume(&self, saved: &serde_json::Value, path: &Path) -> Result<()> {
        let saved = SavedRun::from_json(saved, path)?;
        if saved.network != self.net.config {
            return Err(Error::Incompatible {
                path: path.into(),
                problem: format!(
                    "was trained with network {:?}, the config asks for {:?}",
                    saved.network, self.net.config
                ),
            });
        }
        Ok(())
    }

    fn begin_epoch(&mut self, rng: &mut RunRng) -> usize {
        self.batches = epoch_batches(rng, self.clouds.train.len(), self.cfg.training.batch_size);
        self.batches.reverse();
        self.batches.len()
    }

    fn epoch_rest(&self) -> serde_json::Value {
        serde_json::to_value(&self.batches).expect("index lists serialise")
    }

    fn resume_epoch(&mut self, rest: &serde_json::Value, steps_left: usize, path: &Path) -> Result<()> {
        let n = self.clouds.train.len();
        let bad = |problem: String| Error::Incompatible { path: path.into(), problem };
        let batches: Vec<Vec<u32>> =
            serde_json::from_value(rest.clone()).map_err(|e| bad(format!("the interrupted epoch's batches: {e}")))?;
        if batches.len() != steps_left || batches.iter().flatten().any(|&i| i as usize >= n) {
            return Err(bad(format!(
                "the interrupted epoch's {} batches do not fit its {steps_left} steps left over {n} training points",
                batches.len()
            )));
        }
        self.batches = batches;
        Ok(())
    }

    fn step(&mut self, _steps: u64, rng: &mut RunRng) -> Losses {
        let idx = self.batches.pop().expect("begin_epoch drew this epoch's batches");
        let surface = gather(&self.clouds.train.points, &idx);
        let normals = self.clouds.train.normals.as_ref().filter(|_| self.weights.normal > 0.0);
        let nrm: Option<Array2<f32>> = normals.map(|n| gather(n, &idx));
        let random = uniform_points(rng, &self.bounds, self.cfg.training.batch_size);
        let batch = Batch { surface: surface.view(), normals: nrm.as_ref().map(|n| n.view()), random: random.view() };
        if self.fused {
            fused_step(&mut self.net, &batch, &self.weights)
        } else {
            tape_step(&mut self.net, &batch, &self.weights)
        }
    }

    fn pretrain_step(&mut self, rng: &mut RunRng) -> f32 {
        let x = uniform_points(rng, &self.bounds, self.cfg.training.batch_size);
        pretrain_step(&mut self.net, x.view())
    }

    fn evaluate(&mut self) -> Result<Option<PointsEvaluation>> {
        if self.clouds.held_out.is_none() {
            return Ok(None);
        }
        let mesh = extract_mesh(&self.field(), self.cfg.training.mesh_resolution)?;
        Ok(Some(PointsEvaluation { chamfer: self.chamfer(&mesh)? }))
    }

    fn render(&mut self) -> Result<PathBuf> {
        self.render_to(&self.field())
    }

    fn finish(&mut self) -> Result<PointsOutcome> {
        let field = self.field();
        let mesh = extract_mesh(&field, self.cfg.training.mesh_resolution)?;
        let mesh_path = self.out.join("part_2.ply");
        save_ply(&mesh, &mesh_path, PlyFormat::BinaryLittleEndian)?;
        let chamfer = self.chamfer(&mesh)?;
        self.render_to(&field)?;
        let step = if self.fused { "fused" } else { "tape" };
        Ok(PointsOutcome { step, chamfer, mesh: mesh_path, mesh_triangles: mesh.triangles.len() })
    }
}
