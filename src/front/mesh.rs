//! The marching-cubes front: an analytic scene meshed at each resolution over its padded bounds, each timed
//! (the median extraction) and measured against the analytic surface without a sampling floor
//! ([`ReferenceSurface::mesh_error`]: |field| at samples of the mesh, and the distance from samples of the
//! surface to the mesh's triangles).

use super::record::{FrontRecord, Setting};
use super::{FrontArgs, list, median_seconds, record};
use crate::config;
use crate::render_job::RenderConfig;
use crate::scene::AnalyticScene;
use anyhow::{Context, Result, anyhow};
use nsr_render::mesh::MarchingCubes;
use nsr_train::eval::ReferenceSurface;

/// The shipped marching-cubes resolution (`training.mesh_resolution` of every training config).
pub const SHIPPED_RESOLUTION: usize = 128;
/// Samples on each side of the two-sided distance (SPEC section 4's count).
const SAMPLES: usize = 10_000;

/// Runs the marching-cubes front of `args`.
pub fn run(args: &FrontArgs) -> Result<FrontRecord> {
    let name = args.config_name()?;
    let (tree, source) = config::load_render(&args.config_dir, name, &args.overrides, "nsr front mesh")?;
    let cfg: RenderConfig = config::parse(tree, &source)?;
    let scene = AnalyticScene::new(&cfg.implicit_function).with_context(|| source.clone())?;
    let bounds = scene.padded_bounds().ok_or_else(|| anyhow!("{source}: an unbounded surface has no mesh"))?;
    let sdf = scene.sdf();
    let reference = ReferenceSurface::new(sdf, bounds, args.reference_resolution)
        .with_context(|| format!("{source}: --reference-resolution {}", args.reference_resolution))?;
    let mut resolutions =
        list("--resolutions", &args.resolutions, |n: usize| (2..=1024).contains(&n), "integers in 2..=1024")?;
    if !resolutions.contains(&SHIPPED_RESOLUTION) {
        resolutions.push(SHIPPED_RESOLUTION);
    }
    let mut front = record(
        "mesh",
        format!("config `{name}` in its bounds padded by 5% of their diagonal"),
        "the analytic surface: |field| at 10000 samples of the mesh, and the distance from 10000 points of the \
         surface to the mesh's triangles",
        format!("the median over {} rounds of the seconds marching cubes takes (every core)", args.repeats),
        "two-sided mean distance to the analytic surface",
        true,
    );
    let cubes: Vec<MarchingCubes> = resolutions.iter().map(|&res| MarchingCubes::new(res, bounds)).collect();
    let seconds = median_seconds(args.repeats, cubes.len(), |k| {
        std::hint::black_box(cubes[k].extract(sdf).ok());
    });
    for ((&res, cubes), seconds) in resolutions.iter().zip(&cubes).zip(seconds) {
        let at = || format!("{source}: --resolutions {res}");
        let mesh = cubes.extract(sdf).with_context(at)?;
        let e = reference.mesh_error(&mesh, SAMPLES, 0).with_context(at)?;
        let metrics =
            [("mesh_to_surface", e.forward), ("surface_to_mesh", e.backward), ("triangles", mesh.len() as f64)];
        let params = [("resolution", res.to_string())];
        front.settings.push(Setting::new(&params, seconds, e.chamfer, &metrics, res == SHIPPED_RESOLUTION));
    }
    Ok(front)
}
