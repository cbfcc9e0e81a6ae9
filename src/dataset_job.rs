//! `nsr dataset`: a NeRF-synthetic dataset of an analytic render config, so image training can be measured
//! against a scene whose true surface is known.
//!
//! Cameras look at the origin from a sphere of radius `--radius` (z up): the training views from a Fibonacci
//! spiral of `--views` directions, uniform by area over the band `z >= --lowest-z` of the unit sphere (by default
//! the upper hemisphere and a little below the equator; -1 for the whole sphere), the test views from the same spiral of `--test-views` directions
//! turned by half the golden angle, so no test view repeats a training view. The focal length is the config's
//! `cameras.focal` (default 2, the SPEC VolSDF cameras). Each view is sphere-traced with the config's tracer
//! (`renderer.far` raised where needed to reach past the scene from the cameras) and lit by a fixed key light
//! ([`Shading::default_lambert`]: from `(-0.4, 0.5, 0.77)`, ambient 0.15) on the config's albedo (rainbow,
//! per-shape or constant colour), so views differ in shading; alpha is 1 where the ray hits, 0 elsewhere.

use crate::render_job::RenderConfig;
use crate::scene::AnalyticScene;
use anyhow::{Context, Result, bail};
use nsr_render::config::Turntable;
use nsr_render::output::to_rgb8;
use nsr_render::{Camera, Shading, shade, trace};
use nsr_sdf::Vec3;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The default lowest `z` of a camera direction: about 11.5 degrees below the equator, so the training views
/// also see a little of the underside (as the lego's views, which are all above it, do not).
pub const LOWEST_Z: f64 = -0.2;

/// What `nsr dataset` writes.
pub struct DatasetOptions {
    /// The dataset folder.
    pub out: PathBuf,
    /// Training views.
    pub views: usize,
    /// Test views.
    pub test_views: usize,
    /// Image size (default: the config's `data.image_size`).
    pub size: Option<[usize; 2]>,
    /// Distance of the cameras from the origin.
    pub radius: f32,
    /// The lowest `z` of a camera's direction, in [-1, 1).
    pub lowest_z: f64,
}

/// `n` unit directions of a Fibonacci spiral over `z in [lowest_z, 1]`: `z` stepped evenly (even steps in `z` are
/// even steps in area on a sphere; none at the poles, where a camera with z up has no sideways), the azimuth
/// advanced by the golden angle from `phase`.
pub fn spiral(n: usize, phase: f64, lowest_z: f64) -> Vec<Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - (1.0 - lowest_z) * (k as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = phase + golden * k as f64;
            Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32)
        })
        .collect()
}

/// The cameras of one split: at `radius` along each direction, looking at the origin with z up.
pub fn cameras(directions: &[Vec3], radius: f32, focal: f32, [w, h]: [usize; 2]) -> Result<Vec<Camera>> {
    directions.iter().map(|d| Ok(Camera::look_at(d * radius, Vec3::zeros(), Vec3::z(), focal, w, h)?)).collect()
}

/// The NeRF-synthetic `transforms_<split>.json` text of `cameras`, whose images are `./<split>/r_<k>.png`, one
/// matrix row per line. Values are written as the f64 of each f32, so they read back exactly.
pub fn transforms_json(split: &str, cameras: &[Camera]) -> String {
    let angle = cameras.first().map_or(0.0, |c| c.nerf_pose().1);
    let frames: Vec<String> = cameras
        .iter()
        .enumerate()
        .map(|(k, cam)| {
            let (c2w, _) = cam.nerf_pose();
            let rows: Vec<String> = (0..4)
                .map(|r| {
                    let row: Vec<f64> = (0..4).map(|c| c2w[(r, c)] as f64).collect();
                    format!("        {}", serde_json::to_string(&row).expect("numbers serialise"))
                })
                .collect();
            format!(
                "    {{\n      \"file_path\": \"./{split}/r_{k}\",\n      \"transform_matrix\": [\n{}\n      ]\n    }}",
                rows.join(",\n")
            )
        })
        .collect();
    format!("{{\n  \"camera_angle_x\": {},\n  \"frames\": [\n{}\n  ]\n}}\n", angle as f64, frames.join(",\n"))
}

/// Writes the dataset of `cfg` (see the module docs) and prints what went where.
pub fn run(cfg: RenderConfig, options: &DatasetOptions) -> Result<()> {
    if options.views == 0 {
        bail!("--views: expected at least 1 training view, got 0");
    }
    if options.test_views == 0 {
        bail!("--test-views: expected at least 1 test view, got 0");
    }
    if !(options.radius.is_finite() && options.radius > 0.0) {
        bail!("--radius: expected a finite distance > 0, got {}", options.radius);
    }
    if !(-1.0..1.0).contains(&options.lowest_z) {
        bail!("--lowest-z: expected a z in [-1, 1) (-1: the whole sphere), got {}", options.lowest_z);
    }
    let [w, h] = options.size.unwrap_or(cfg.data.image_size);
    if w == 0 || h == 0 {
        let from = if options.size.is_some() { "--size" } else { "key `data.image_size`" };
        bail!("{from}: expected two integers > 0, got {w} {h}");
    }
    let scene = AnalyticScene::new(&cfg.implicit_function)?;
    let mut settings = cfg.renderer.settings()?;
    settings.far = reach(scene.sdf().bounds(), options.radius, settings.far);
    let focal = cfg.cameras.turntable(Turntable::VOLUME).focal;
    let albedo = scene.albedo();
    let light = Shading::default_lambert();

    let start = Instant::now();
    let mut hits = 0usize;
    let mut total = 0usize;
    for (split, n, phase) in [("train", options.views, 0.0), ("test", options.test_views, 0.5)] {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let cams = cameras(&spiral(n, phase * golden, options.lowest_z), options.radius, focal, [w, h])
            .context("--radius/--size: the cameras")?;
        for (k, cam) in cams.iter().enumerate() {
            let frame = trace(scene.sdf(), cam, &settings);
            let colours = shade(&frame, &light, &albedo, Vec3::zeros());
            let rgb = to_rgb8(&colours, w, h);
            let mask = frame.mask();
            hits += mask.iter().filter(|&&m| m).count();
            let rgba = image::RgbaImage::from_fn(w as u32, h as u32, |i, j| {
                let [r, g, b] = rgb.get_pixel(i, j).0;
                image::Rgba([r, g, b, if mask[j as usize * w + i as usize] { 255 } else { 0 }])
            });
            let path = options.out.join(split).join(format!("r_{k}.png"));
            write(&path, |p| rgba.save(p).map_err(anyhow::Error::from))?;
        }
        let json = options.out.join(format!("transforms_{split}.json"));
        write(&json, |p| Ok(std::fs::write(p, transforms_json(split, &cams))?))?;
        total += n;
    }
    println!(
        "wrote {} training and {} test views of {w}x{h} (cameras at radius {}, focal {focal}) in {:.1} s ({:.1}% of \
         pixels hit) -> {}",
        options.views,
        options.test_views,
        options.radius,
        start.elapsed().as_secs_f64(),
        100.0 * hits as f64 / (total * w * h) as f64,
        options.out.display()
    );
    Ok(())
}

/// `far`, raised to reach the far side of `bounds` from any camera at `radius` (unchanged for unbounded scenes).
fn reach(bounds: nsr_sdf::Aabb, radius: f32, far: f32) -> f32 {
    if !bounds.is_finite() {
        return far;
    }
    let extent = bounds.corners().iter().map(|c| c.norm()).fold(0.0, f32::max);
    far.max(radius + extent)
}

/// Runs `write` on `path` after creating its folder, naming the file in any error.
fn write(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    write(path).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_train::data::posed::{PosedDataset, PosedOptions};

    #[test]
    fn spiral_covers_the_band_evenly() {
        for (lowest, middle) in [(LOWEST_Z, 0.4), (-1.0, 0.0)] {
            let d = spiral(100, 0.0, lowest);
            assert!(d.iter().all(|v| (v.norm() - 1.0).abs() < 1e-6 && v.z >= lowest as f32 && v.z < 1.0));
            // Even in z: the mean z is the band's middle; the azimuths spread (the mean direction is near the axis).
            let mean = d.iter().sum::<Vec3>() / 100.0;
            assert!((mean.z - middle).abs() < 1e-3 && mean.xy().norm() < 0.05, "{mean:?}");
            // Down to the lowest z, by half a step.
            let low = d.iter().map(|v| v.z).fold(f32::INFINITY, f32::min) as f64;
            assert!((low - (lowest + (1.0 - lowest) / 200.0)).abs() < 1e-6, "{low}");
            let test = spiral(20, 0.5 * std::f64::consts::PI * (3.0 - 5f64.sqrt()), lowest);
            let nearest = test.iter().map(|t| d.iter().map(|v| (t - v).norm()).fold(f32::INFINITY, f32::min));
            assert!(nearest.fold(f32::INFINITY, f32::min) > 1e-3, "a test view repeats a training view");
        }
    }

    #[test]
    fn written_poses_load_as_the_tracer_cameras() {
        let dir = std::env::temp_dir().join(format!("nsr-dataset-poses-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("train")).unwrap();
        let (w, h) = (9, 7);
        let cams = cameras(&spiral(12, 0.0, LOWEST_Z), 4.0, 2.0, [w, h]).unwrap();
        std::fs::write(dir.join("transforms_train.json"), transforms_json("train", &cams)).unwrap();
        for k in 0..cams.len() {
            image::RgbaImage::new(w as u32, h as u32).save(dir.join(format!("train/r_{k}.png"))).unwrap();
        }
        let data = PosedDataset::load(&dir, &PosedOptions { image_size: [w, h], ..Default::default() }).unwrap();
        assert_eq!(data.train_views().len(), cams.len());
        let mut worst = 0.0f32;
        for (view, cam) in data.train_views().iter().zip(&cams) {
            assert_eq!(view.camera().eye, cam.eye);
            for j in 0..h {
                for i in 0..w {
                    worst = worst.max((view.camera().ray(i, j).dir - cam.ray(i, j).dir).amax());
                }
            }
        }
        // The pose is the camera's own axes written exactly (f32 as f64); from_nerf recomputes the focal through
        // tan(atan(.)) and the corner by its own sums: a few f32 ulps of unit vectors.
        assert!(worst < 1e-6, "rays differ by {worst}");
        std::fs::remove_dir_all(dir).ok();
    }
}
