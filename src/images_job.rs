//! The `train_images` job (VolSDF, NeuS, NeRF) and the `render` and `eval` commands on its checkpoints: thin
//! wrappers over `nsr_train::images`, which holds the flows.

use crate::render_job::RenderConfig;
use crate::scene::AnalyticScene;
use anyhow::{Context, Result, bail};
use nsr_render::mesh::MarchingCubes;
use nsr_train::data::posed::{PosedDataset, PosedOptions, PosedView, load_cameras};
use nsr_train::eval::{ChamferOptions, ReferenceSurface, SSIM_WINDOW, chamfer_mesh, chamfer_points};
use nsr_train::images::views::{ViewRenderer, ViewScore};
use nsr_train::images::{ImagesConfig, SavedImages, load_networks, train_images};
use nsr_train::model::NeuralSdf;
use std::path::Path;
use std::time::Instant;

/// Trains the config and prints where everything went.
pub fn run(cfg: ImagesConfig, out: &Path) -> Result<()> {
    let s = train_images(&cfg, out)?;
    let held = match &s.outcome.held_out {
        Some(e) => format!(", {e}"),
        None => String::new(),
    };
    println!(
        "trained {} epochs ({} steps) in {:.1} s{}: loss {}{held} -> {}",
        s.epochs,
        s.steps,
        s.seconds,
        if s.stopped_by_time { " (stopped by training.max_seconds or max_steps)" } else { "" },
        s.losses.map_or("n/a (no step taken)".to_string(), |l| format!("{:.5}", l.total)),
        out.display()
    );
    Ok(())
}

/// `nsr render`: every pose of `transforms` rendered with the image-training checkpoint at `checkpoint`, at `size`
/// (default: the run's `data.image_size`), as `<out>/<k>_colour.png`, `_depth.png`, `_opacity.png` and, for a
/// surface, `_normal.png` (see [`nsr_train::images::views`] for the mappings).
pub fn render(
    checkpoint: &Path,
    transforms: &Path,
    out: &Path,
    size: Option<[usize; 2]>,
    overrides: &[String],
) -> Result<()> {
    let (renderer, saved) = load_renderer(checkpoint, overrides)?;
    let [w, h] = size.unwrap_or(saved.images.data.image_size);
    let cameras = load_cameras(transforms, [w, h])?;
    let start = Instant::now();
    for (k, camera) in cameras.iter().enumerate() {
        let t = Instant::now();
        let view = renderer.render(camera);
        let written = view.save(out, k)?;
        let covered = view.depth.iter().filter(|d| d.is_some()).count();
        println!(
            "view {k}: {w}x{h} in {:.0} ms, {:.1}% of pixels on a surface -> {}",
            t.elapsed().as_secs_f64() * 1e3,
            100.0 * covered as f64 / (w * h) as f64,
            written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    println!(
        "rendered {} views of {w}x{h} in {:.2} s{} -> {}",
        cameras.len(),
        start.elapsed().as_secs_f64(),
        if renderer.has_surface() { "" } else { " (no normals: a NeRF density has no surface)" },
        out.display()
    );
    Ok(())
}

/// `nsr eval --transforms`: every view of `transforms` (a `transforms_<split>.json` in a NeRF-synthetic folder)
/// rendered with the checkpoint and compared with its image, loaded as training loads views (resampled to the
/// render size, composited onto the run's background): PSNR and SSIM per view and their means, printed and
/// written to `json`.
pub fn eval_views(
    checkpoint: &Path,
    transforms: &Path,
    size: Option<[usize; 2]>,
    overrides: &[String],
    json: &Path,
) -> Result<()> {
    let (renderer, saved) = load_renderer(checkpoint, overrides)?;
    let [w, h] = size.unwrap_or(saved.images.data.image_size);
    if w < SSIM_WINDOW || h < SSIM_WINDOW {
        let from = if size.is_some() { "" } else { " (the checkpoint's data.image_size)" };
        bail!("--size: SSIM needs views of at least {SSIM_WINDOW}x{SSIM_WINDOW} pixels, got {w}x{h}{from}");
    }
    let (dir, split) = split_of(transforms)?;
    let options = PosedOptions {
        split,
        image_size: [w, h],
        num_views: None,
        holdout_every: None,
        ..saved.images.posed_options()
    };
    let data = PosedDataset::load(dir, &options)?;
    let (scores, mean) = score_views(&renderer, data.train_views(), transforms)?;
    let report = serde_json::json!({
        "checkpoint": checkpoint, "transforms": transforms, "image_size": [w, h], "overrides": overrides, "views": scores,
        "psnr": mean.psnr, "ssim": mean.ssim, "thickness": mean.thickness,
    });
    write_json(json, &report)?;
    println!("mean over {} views: {mean} -> {}", scores.len(), json.display());
    Ok(())
}

/// The renderer of the checkpoint at `checkpoint`, with its run's `renderer` and `sampler` keys changed by
/// `overrides` (`renderer.group_size=16`, `renderer.termination_threshold=1e-3`), and the run's description as
/// rendered.
fn load_renderer(checkpoint: &Path, overrides: &[String]) -> Result<(ViewRenderer, SavedImages)> {
    let (net, mut saved) = load_networks(checkpoint)?;
    if !overrides.is_empty() {
        let source = format!("{} with overrides", checkpoint.display());
        saved.images = crate::config::override_rendering(&saved.images, overrides, &source)?;
    }
    Ok((ViewRenderer::new(&net, &saved)?, saved))
}

/// The means of views' scores.
pub struct MeanScores {
    /// Mean PSNR, dB.
    pub psnr: f64,
    /// Mean SSIM.
    pub ssim: f64,
    /// Mean surface thickness ([`ViewScore::thickness`]) over the views that show a surface.
    pub thickness: Option<f64>,
}

impl std::fmt::Display for MeanScores {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PSNR {:.2} dB, SSIM {:.4}", self.psnr, self.ssim)?;
        match self.thickness {
            Some(t) => write!(f, ", surface thickness {t:.4}"),
            None => Ok(()),
        }
    }
}

/// Every view of `views` (from `source`) rendered and scored, printed one a line: the scores and their means.
fn score_views(renderer: &ViewRenderer, views: &[PosedView], source: &Path) -> Result<(Vec<ViewScore>, MeanScores)> {
    let mut scores = Vec::new();
    for view in views {
        let s = renderer.score(view).with_context(|| format!("{}: view {}", source.display(), view.file_index()))?;
        let thickness = s.thickness.map_or(String::new(), |t| format!(", surface thickness {t:.4}"));
        println!("view {} ({}): PSNR {:.2} dB, SSIM {:.4}{thickness}", s.index, s.image.display(), s.psnr, s.ssim);
        scores.push(s);
    }
    let average = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let mean = MeanScores {
        psnr: average(scores.iter().map(|s| s.psnr).collect()).unwrap_or(f64::NAN),
        ssim: average(scores.iter().map(|s| s.ssim).collect()).unwrap_or(f64::NAN),
        thickness: average(scores.iter().filter_map(|s| s.thickness).collect()),
    };
    Ok((scores, mean))
}

/// The mean scores of the checkpoint's renders of its run's held-out views (`data.holdout_every`), as training
/// loaded them; none when the run held out no view or its views are smaller than the SSIM window.
pub fn held_out_scores(checkpoint: &Path) -> Result<Option<MeanScores>> {
    let (renderer, saved) = ViewRenderer::load(checkpoint)?;
    let [w, h] = saved.images.data.image_size;
    if w < SSIM_WINDOW || h < SSIM_WINDOW {
        return Ok(None);
    }
    let data = PosedDataset::load(&saved.images.dataset_dir(), &saved.images.posed_options())?;
    if data.held_out_views().is_empty() {
        return Ok(None);
    }
    let (_, mean) = score_views(&renderer, data.held_out_views(), data.json_path())?;
    Ok(Some(mean))
}

/// The folder and split of a `transforms_<split>.json`.
fn split_of(transforms: &Path) -> Result<(&Path, String)> {
    let name = transforms.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    let Some(split) = name.strip_prefix("transforms_").and_then(|s| s.strip_suffix(".json")) else {
        bail!(
            "--transforms {}: expected a NeRF-synthetic folder's transforms_<split>.json (split train, test or val)",
            transforms.display()
        );
    };
    let dir = transforms.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    Ok((dir, split.to_string()))
}

/// Samples on each surface for the Chamfer distance (SPEC section 4).
const CHAMFER_SAMPLES: usize = 10_000;

/// `nsr eval --scene`: the Chamfer distance (SPEC section 4) between the checkpoint's surface (marching cubes at
/// `resolution` over the run's scene box, 10,000 area-weighted samples) and the analytic surface of config `name`
/// (10,000 points on it, [`ReferenceSurface`] meshed at `scene_resolution`), beside the floor (the Chamfer distance
/// of two independent samplings of the analytic surface: what a perfect reconstruction scores) and the scene's
/// size (its bounding-box diagonal), printed and written to `json`.
pub fn eval_scene(
    checkpoint: &Path,
    name: &str,
    cfg: RenderConfig,
    resolution: usize,
    scene_resolution: usize,
    json: &Path,
) -> Result<()> {
    let (net, saved) = load_networks(checkpoint)?;
    if !saved.images.has_surface() {
        bail!("{}: a NeRF checkpoint (a raw density) has no surface to compare with --scene", checkpoint.display());
    }
    let box_ = saved.bounds();
    let mesh = MarchingCubes::new(resolution, box_)
        .extract(&NeuralSdf::new(&net.distance_network(), box_))
        .with_context(|| format!("{}: --resolution {resolution}", checkpoint.display()))?;
    let analytic = AnalyticScene::new(&cfg.implicit_function).with_context(|| format!("config `{name}`"))?;
    let sdf = analytic.sdf();
    // The scene's own bounds with a margin, or the run's box for an unbounded scene.
    let scene_box = analytic.padded_bounds().unwrap_or(box_);
    let reference = ReferenceSurface::new(sdf, scene_box, scene_resolution)
        .with_context(|| format!("config `{name}`: --scene-resolution {scene_resolution}"))?;
    let points = reference.sample(CHAMFER_SAMPLES, 1).with_context(|| format!("config `{name}`: its surface"))?;
    let options = ChamferOptions { samples: CHAMFER_SAMPLES, seed: 0 };
    let c = chamfer_mesh(&mesh, &points, &options).with_context(|| {
        format!("{}: no surface inside the scene box at --resolution {resolution}", checkpoint.display())
    })?;
    let floor = chamfer_points(&reference.sample(CHAMFER_SAMPLES, 2)?, &points)?.chamfer;
    let extent = reference.extent();
    let size = (extent.max - extent.min).norm() as f64;
    let report = serde_json::json!({
        "checkpoint": checkpoint, "scene": name, "resolution": resolution, "scene_resolution": scene_resolution,
        "samples": CHAMFER_SAMPLES, "chamfer": c, "floor": floor, "scene_size": size,
        "scene_extent": [<[f32; 3]>::from(extent.min), <[f32; 3]>::from(extent.max)], "relative": c.chamfer / size,
    });
    write_json(json, &report)?;
    println!(
        "Chamfer {:.6} (mesh->scene {:.6}, scene->mesh {:.6}; floor {floor:.6}) against `{name}` of size {size:.4} \
         (bounding-box diagonal): {:.3}% of it -> {}",
        c.chamfer,
        c.forward,
        c.backward,
        100.0 * c.chamfer / size,
        json.display()
    );
    Ok(())
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(value)?)
        .with_context(|| format!("cannot write {}", path.display()))
}
