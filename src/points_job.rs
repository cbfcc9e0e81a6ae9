//! The `train_points` job and the `mesh` and `eval` commands on its checkpoints: thin wrappers over
//! `nsr_train::points`, which holds the flow.

use anyhow::{Context, Result, bail};
use nsr_render::mesh::{MarchingCubes, Mesh, PlyFormat, save_ply};
use nsr_sdf::{Aabb, Vec3};
use nsr_train::data::{LoadOptions, load_point_cloud};
use nsr_train::eval::{ChamferOptions, chamfer_mesh};
use nsr_train::points::{PointsConfig, extract_mesh, load_field, train_points};
use std::path::Path;

/// Trains the config and prints where everything went.
pub fn run(cfg: PointsConfig, out: &Path) -> Result<()> {
    let s = train_points(&cfg, out)?;
    let chamfer = match &s.outcome.chamfer {
        Some(c) => format!("Chamfer {:.5}", c.chamfer),
        None if s.outcome.mesh_triangles == 0 => "no surface inside the box yet (empty mesh)".to_string(),
        None => "no held-out points".to_string(),
    };
    println!(
        "trained {} epochs ({} {} steps) in {:.1} s{}: loss {}, {chamfer} -> {}",
        s.epochs,
        s.steps,
        s.outcome.step,
        s.seconds,
        if s.stopped_by_time { " (stopped by training.max_seconds or max_steps)" } else { "" },
        s.losses.map_or("n/a (no step taken)".to_string(), |l| format!("{:.5}", l.total)),
        out.display()
    );
    Ok(())
}

/// `nsr mesh`: marching cubes of a checkpoint's network over its surface box, written as PLY with normals, in
/// the cloud file's coordinates.
pub fn mesh(checkpoint: &Path, resolution: usize, bounds: Option<&[f32]>, out: &Path, ascii: bool) -> Result<()> {
    let mesh = checkpoint_mesh(checkpoint, resolution, bounds)?;
    let format = if ascii { PlyFormat::Ascii } else { PlyFormat::BinaryLittleEndian };
    save_ply(&mesh, out, format)?;
    let topo = mesh.topology();
    println!(
        "{} vertices, {} triangles, {} -> {}",
        mesh.vertices.len(),
        mesh.triangles.len(),
        if topo.is_watertight() { "watertight" } else { "open (the surface leaves the box)" },
        out.display()
    );
    Ok(())
}

/// Marching cubes of a checkpoint's network in the cloud file's coordinates, over `bounds` (`x0 y0 z0 x1 y1 z1`,
/// file coordinates) or the checkpoint's surface box.
fn checkpoint_mesh(checkpoint: &Path, resolution: usize, bounds: Option<&[f32]>) -> Result<Mesh> {
    let (field, run) = load_field(checkpoint)?;
    let centre = Vec3::from(run.centre);
    let mut mesh = match bounds {
        None => extract_mesh(&field, resolution)?,
        Some(b) => {
            let (lo, hi) = (Vec3::new(b[0], b[1], b[2]) - centre, Vec3::new(b[3], b[4], b[5]) - centre);
            if !(0..3).all(|j| lo[j].is_finite() && hi[j].is_finite() && lo[j] < hi[j]) {
                bail!("--bounds: expected x0 y0 z0 x1 y1 z1 with each min < max, got {b:?}");
            }
            MarchingCubes::new(resolution, Aabb::new(lo, hi)).extract(&field)?
        }
    };
    mesh.vertices.iter_mut().for_each(|v| *v += centre);
    Ok(mesh)
}

/// `nsr eval`: the Chamfer distance (SPEC section 4) between a checkpoint's mesh and a point file, printed and
/// written as JSON.
pub fn eval(checkpoint: &Path, points: &Path, options: &EvalOptions) -> Result<()> {
    let mesh = checkpoint_mesh(checkpoint, options.resolution, None)?;
    let cloud = load_point_cloud(points, &LoadOptions { npz_key: options.key.clone(), npz_normals_key: None })?;
    let cloud = cloud.strided(options.start, options.every.max(1));
    let c = chamfer_mesh(&mesh, &cloud.points, &ChamferOptions::default())
        .with_context(|| format!("{}: mesh and points", checkpoint.display()))?;
    let json = serde_json::json!({
        "checkpoint": checkpoint, "points": points, "key": options.key, "start": options.start, "every": options.every,
        "resolution": options.resolution, "reference_points": cloud.len(), "chamfer": c,
    });
    std::fs::write(&options.json, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("cannot write {}", options.json.display()))?;
    println!(
        "Chamfer {:.6} (mesh->points {:.6}, points->mesh {:.6}) -> {}",
        c.chamfer,
        c.forward,
        c.backward,
        options.json.display()
    );
    Ok(())
}

/// What `nsr eval` compares against.
pub struct EvalOptions {
    /// Array name in an `.npz`.
    pub key: String,
    /// First point used.
    pub start: usize,
    /// Use every this many points.
    pub every: usize,
    /// Marching-cubes resolution.
    pub resolution: usize,
    /// Where the JSON goes.
    pub json: std::path::PathBuf,
}
