//! The `train_images` flow top to bottom: posed images -> networks -> the driver's loop over this task's steps
//! (a batch of rays from the training views, rendered on the tape, the colour and geometry losses) -> PSNR on the
//! held-out views, the colour and geometry turntables and the mesh.

use super::config::ImagesConfig;
use super::density::TrainedDensity;
use super::field::{EmptySpace, FrozenField, empty_margin};
use super::previews::{render_colour, render_geometry};
use super::saved::SavedImages;
use super::selection::{Selection, coarse_tau, weights};
use super::step::{GeometryWeights, ImageBatch, ImageLosses, fused_geometry_applies, pretrain_step, tape_step};
use crate::data::posed::{PosedDataset, ViewSelection};
use crate::driver::{LossTerms, RunFiles, Task, TaskSummary, train};
use crate::eval::{mean_psnr, psnr};
use crate::model::{NeuralSdf, RadianceNetwork};
use crate::points::uniform_points;
use crate::{Error, Result, RunRng};
use nsr_autodiff::ParamSet;
use nsr_render::Camera;
use nsr_render::accel::GridSettings;
use nsr_render::config::Turntable;
use nsr_render::mesh::{MarchingCubes, PlyFormat, save_ply};
use nsr_render::volume::Density;
use nsr_render::volume::{VolumeSettings, importance, render_image};
use nsr_sdf::{Aabb, Vec3};
use rand::SeedableRng;
use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// A finished `train_images` run (also written as `<out>/part_3_summary.json`).
pub type Summary = TaskSummary<ImagesTask>;

/// Trains the config, writing the turntables, the mesh, checkpoints and the summary under `out`.
pub fn train_images(cfg: &ImagesConfig, out: &Path) -> Result<Summary> {
    let mut rng = RunRng::seed_from_u64(cfg.seed);
    let mut task = ImagesTask::new(cfg, out, &mut rng)?;
    let t = &cfg.training;
    let files = RunFiles { checkpoints: t.checkpoint_dir(out, "images"), summary: out.join("part_3_summary.json") };
    train(&mut task, rng, t, &files)
}

/// Training networks on posed images by volume rendering, as the driver runs it.
pub struct ImagesTask {
    cfg: ImagesConfig,
    out: PathBuf,
    data: PosedDataset,
    net: RadianceNetwork,
    /// The renderer's settings (their density with the config's numbers; see `density`).
    settings: VolumeSettings,
    /// The density trained with (a learned beta lives among the parameters).
    density: TrainedDensity,
    cameras: Vec<Camera>,
    /// Where random points for the geometry terms are drawn (`training.bounds`).
    bounds: Aabb,
    /// Where the scene lies (`data.bounds`).
    scene: Aabb,
    weights: GeometryWeights,
    /// The occupancy grid of the current SDF that training skips empty space with, and the steps since it was
    /// built.
    empty: Option<EmptySpace>,
    empty_age: usize,
    /// Rays the next step draws: `training.batch_size`, or with `sampler.samples_per_step` as many as kept that
    /// many samples the step before (reset at every checkpoint, as a run resumed from it starts).
    rays: usize,
}

/// The occupancy grid training skips samples with: coarser than the tracer's (it is rebuilt every
/// `sampler.occupancy_interval` steps), 32 cells along the scene box split 2 ways where the surface may be.
fn training_grid() -> GridSettings {
    GridSettings { resolution: 32, subdivision: 2, ..GridSettings::default() }
}

/// Rays for the next step to keep about `target` samples, when `rays` kept `kept`: in proportion, at most doubling or
/// halving a step (the kept count follows the geometry, which changes slowly) and within 64 to 2^20 rays.
fn rays_for(target: usize, rays: usize, kept: usize) -> usize {
    let want = (rays as f64 * target as f64 / kept.max(1) as f64).round() as usize;
    want.clamp(rays / 2, rays * 2).clamp(64, 1 << 20)
}

/// The timeline's measurement: PSNR on the held-out views.
#[derive(Clone, Debug, Serialize)]
pub struct ImagesEvaluation {
    /// Mean over the held-out views, dB.
    pub psnr: f64,
    /// Per view, in the order of the held-out file indices.
    pub views: Vec<f64>,
}

impl fmt::Display for ImagesEvaluation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PSNR {:.2} dB on {} held-out views", self.psnr, self.views.len())
    }
}

/// What a finished run produced.
#[derive(Clone, Debug, Serialize)]
pub struct ImagesOutcome {
    /// Which views trained and which were held out (file indices).
    pub selection: ViewSelection,
    /// PSNR on the held-out views at the end (none without held-out views).
    pub held_out: Option<ImagesEvaluation>,
    /// The mesh of the zero level set (none for a raw density).
    pub mesh: Option<PathBuf>,
    /// Its triangle count.
    pub mesh_triangles: usize,
    /// VolSDF's beta at the end (learned, or the config's).
    pub beta: Option<f32>,
}

impl LossTerms for ImageLosses {
    fn total(&self) -> f32 {
        self.total
    }

    fn terms(&self) -> Vec<(&'static str, f32)> {
        vec![("colour", self.colour), ("inter", self.inter), ("eikonal", self.eikonal), ("total", self.total)]
    }

    fn message(&self) -> String {
        format!("loss {:.5} psnr {:.2}", self.total, self.psnr)
    }
}

impl ImagesTask {
    /// The task of `cfg` writing to `out`: the config checked, the dataset loaded, the networks initialised from
    /// `rng`.
    pub fn new(cfg: &ImagesConfig, out: &Path, rng: &mut RunRng) -> Result<Self> {
        cfg.validate()?;
        let settings = cfg.renderer.settings(&cfg.sampler)?;
        let data = PosedDataset::load(&cfg.dataset_dir(), &cfg.posed_options())?;
        let [w, h] = cfg.data.image_size;
        let cameras = cfg.cameras.turntable(Turntable::VOLUME).cameras(w, h)?;
        let t = &cfg.training;
        let mut net = RadianceNetwork::new(cfg.network(), t.init, rng)?;
        let density = TrainedDensity::new(&cfg.renderer, settings.density, &mut net.params)?;
        Ok(ImagesTask {
            bounds: Aabb::new(Vec3::from(t.bounds[0]), Vec3::from(t.bounds[1])),
            scene: cfg.scene_bounds(),
            weights: if cfg.has_surface() {
                GeometryWeights { inter: t.inter_weight, eikonal: t.eikonal_weight }
            } else {
                GeometryWeights { inter: 0.0, eikonal: 0.0 }
            },
            cfg: cfg.clone(),
            out: out.to_path_buf(),
            data,
            net,
            settings,
            density,
            cameras,
            empty: None,
            empty_age: 0,
            rays: t.batch_size,
        })
    }

    /// The networks being trained.
    pub fn network(&self) -> &RadianceNetwork {
        &self.net
    }

    /// The volume renderer's settings, with the density as it stands (a learned beta at its current value).
    pub fn settings(&self) -> VolumeSettings {
        VolumeSettings { density: self.density.current(&self.net.params), ..self.settings }
    }

    /// The dataset.
    pub fn data(&self) -> &PosedDataset {
        &self.data
    }

    /// Whether steps evaluate only the samples that matter (`sampler.skip_empty`): a surface, and a density
    /// that reads no neighbouring samples.
    fn skipping(&self) -> bool {
        self.cfg.sampler.skip_empty && self.cfg.has_surface() && Density::<f32>::lookahead(&self.density.kind) == 0
    }

    /// Whether the geometry terms take the fused pass (`training.force_tape` keeps them on the tape).
    fn fused(&self) -> bool {
        fused_geometry_applies(&self.net) && !self.cfg.training.force_tape
    }

    /// The networks frozen for rendering, skipping empty space where the density adds less than the renderer's
    /// termination threshold of optical depth per sample.
    pub fn frozen(&self) -> FrozenField {
        FrozenField::for_images(&self.net, self.scene, &self.settings(), self.cfg.has_surface())
    }

    fn held_out_psnr(&self, field: &FrozenField) -> Result<Option<ImagesEvaluation>> {
        let held = self.data.held_out_views();
        if held.is_empty() {
            return Ok(None);
        }
        let settings = self.settings();
        let renders: Vec<Vec<f32>> =
            held.iter().map(|v| render_image(field, v.camera(), &settings).pixels.rgb()).collect();
        let views =
            renders.iter().zip(held).map(|(r, v)| psnr(r, v.image())).collect::<std::result::Result<Vec<_>, _>>()?;
        let mean = mean_psnr(renders.iter().zip(held).map(|(r, v)| (&r[..], v.image())))?;
        Ok(Some(ImagesEvaluation { psnr: mean, views }))
    }

    /// Coarse to fine: the table rows of levels `active..` get no gradient, so (the table being a sparse
    /// parameter) Adam leaves them at their initial values, within 1e-4 of zero, until their level starts.
    fn freeze_levels_from(&mut self, active: usize) {
        let Some(grid) = &self.net.config().hash_grid else { return };
        let start = active * grid.table_rows();
        let table = self.net.params.iter_mut().next().expect("the table is the first parameter");
        table.grad_mut().slice_mut(nsr_autodiff::ndarray::s![start.., ..]).fill(0.0);
    }

    /// A step with every level's gradient.
    fn step_all_levels(&mut self, rng: &mut RunRng) -> ImageLosses {
        let n = self.cfg.training.batch_size;
        let random = if self.cfg.has_surface() { n } else { 0 };
        let (rays, stratified) = (self.rays, self.settings.stratified());
        let mut batch = ImageBatch::draw(&self.data, &stratified, &self.bounds, rays, random, rng);
        let (bg, fused) = (self.settings.background, self.fused());
        // Passes without a tape see beta as it stands.
        let density = self.density.current(&self.net.params);
        let (skipping, fine) = (self.skipping(), self.settings.n_importance);
        if !skipping && fine == 0 {
            return tape_step(&mut self.net, &batch, None, &self.density, &self.weights, bg, fused);
        }
        let sampler = &self.cfg.sampler;
        if skipping && (self.empty.is_none() || self.empty_age >= sampler.occupancy_interval) {
            let settings = VolumeSettings { density, ..self.settings };
            let margin = empty_margin(&settings, sampler.skip_below, 2.0);
            self.empty = Some(EmptySpace::build(&self.net, self.scene, training_grid(), margin));
            self.empty_age = 0;
        }
        self.empty_age += 1;
        // The trunk's geometry output without a tape: the coarse passes of importance sampling and selection.
        let coarse = NeuralSdf::new(&self.net.distance_network(), self.scene);
        let empty = self.empty.as_ref().filter(|_| skipping);
        if fine > 0 {
            let tau = coarse_tau(&coarse, empty, &density, &batch.rays, &batch.samples, self.settings.termination);
            let (near, far) = (self.settings.min_depth, self.settings.max_depth);
            batch.samples = importance(&batch.samples, &weights(&tau), fine, near, far, Some(rng));
        }
        let selection = skipping.then(|| {
            let (rays, samples) = (&batch.rays, &batch.samples);
            Selection::coarse(&coarse, empty, &density, rays, samples, sampler.skip_below, sampler.skip_behind)
        });
        if let (Some(target), Some(sel)) = (sampler.samples_per_step, &selection) {
            self.rays = rays_for(target, rays, sel.kept.len());
        }
        tape_step(&mut self.net, &batch, selection.as_ref(), &self.density, &self.weights, bg, fused)
    }

    fn finish_run(&mut self) -> Result<ImagesOutcome> {
        let field = self.frozen();
        let (mesh, mesh_triangles) = if self.cfg.has_surface() {
            let sdf = NeuralSdf::new(&self.net.distance_network(), self.scene);
            let mesh = MarchingCubes::new(self.cfg.training.mesh_resolution, self.scene).extract(&sdf)?;
            let path = self.out.join("part_3.ply");
            save_ply(&mesh, &path, PlyFormat::BinaryLittleEndian)?;
            (Some(path), mesh.triangles.len())
        } else {
            (None, 0)
        };
        let held_out = self.held_out_psnr(&field)?;
        self.render_to(&field)?;
        let beta = self.density.beta(&self.net.params);
        Ok(ImagesOutcome { selection: self.data.selection().clone(), held_out, mesh, mesh_triangles, beta })
    }

    fn render_to(&self, field: &FrozenField) -> Result<PathBuf> {
        let gif = self.out.join("part_3.gif");
        render_colour(field, &self.cameras, &self.settings(), &gif)?;
        if self.cfg.has_surface() {
            render_geometry(&self.net, self.scene, &self.cameras, &self.out.join("part_3_geometry.gif"))?;
        }
        Ok(gif)
    }
}

impl Task for ImagesTask {
    type Losses = ImageLosses;
    type Evaluation = ImagesEvaluation;
    type Outcome = ImagesOutcome;

    fn name(&self) -> &'static str {
        "images"
    }

    fn params(&self) -> &ParamSet<f32> {
        &self.net.params
    }

    fn params_mut(&mut self) -> &mut ParamSet<f32> {
        &mut self.net.params
    }

    fn describe(&self) -> serde_json::Value {
        let run = SavedImages {
            images: self.cfg.clone(),
            network: self.net.config().clone(),
            bounds: [self.scene.min.into(), self.scene.max.into()],
        };
        serde_json::to_value(run).expect("runs serialise")
    }

    fn check_resume(&self, saved: &serde_json::Value, path: &Path) -> Result<()> {
        let saved = SavedImages::from_json(saved, path)?;
        if saved.network != *self.net.config() {
            return Err(Error::Incompatible {
                path: path.into(),
                problem: format!(
                    "was trained with networks {:?}, the config asks for {:?}",
                    saved.network,
                    self.net.config()
                ),
            });
        }
        Ok(())
    }

    /// An epoch is one step per training view (each step draws its rays from all of them).
    fn begin_epoch(&mut self, _rng: &mut RunRng) -> usize {
        self.data.train_views().len()
    }

    fn checkpointed(&mut self) {
        // A run resumed from this checkpoint builds its grid from these parameters on its first step and draws
        // `batch_size` rays; so does this one.
        self.empty = None;
        self.rays = self.cfg.training.batch_size;
    }

    fn step(&mut self, steps: u64, rng: &mut RunRng) -> ImageLosses {
        let losses = self.step_all_levels(rng);
        if let Some(h) = &self.cfg.implicit_function.hash_grid {
            self.freeze_levels_from(h.active_levels(steps));
        }
        losses
    }

    fn pretrain_step(&mut self, rng: &mut RunRng) -> f32 {
        let x = uniform_points(rng, &self.bounds, self.cfg.training.batch_size);
        pretrain_step(&mut self.net, &x)
    }

    fn evaluate(&mut self) -> Result<Option<ImagesEvaluation>> {
        self.held_out_psnr(&self.frozen())
    }

    fn render(&mut self) -> Result<PathBuf> {
        self.render_to(&self.frozen())
    }

    fn finish(&mut self) -> Result<ImagesOutcome> {
        self.finish_run()
    }
}

#[cfg(test)]
mod tests {
    use super::rays_for;

    #[test]
    fn batches_follow_their_samples_within_a_factor_of_two_a_step() {
        assert_eq!(rays_for(65536, 2048, 32768), 4096);
        assert_eq!(rays_for(65536, 2048, 16384), 4096, "at most doubling");
        assert_eq!(rays_for(65536, 2048, 200_000), 1024, "at most halving");
        assert_eq!(rays_for(65536, 2048, 0), 4096, "a step that kept nothing doubles");
        assert_eq!(rays_for(100, 100, 1000), 64, "never below 64 rays");
    }
}
