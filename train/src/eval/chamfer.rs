use nsr_render::mesh::Mesh;
use nsr_sdf::Vec3;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{EvalError, KdTree, Result};

/// Chamfer distance between two point sets, with both directions kept for reporting.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chamfer {
    /// Mean distance from each point of the first set to its nearest in the second.
    pub forward: f64,
    /// Mean distance from each point of the second set to its nearest in the first.
    pub backward: f64,
    /// The average of the two: the figure SPEC section 4 reports.
    pub chamfer: f64,
}

/// How the mesh side of a Chamfer distance is sampled (SPEC section 4: 10,000 area-weighted points).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChamferOptions {
    /// Points drawn on the mesh surface.
    pub samples: usize,
    /// Seed of the sampling generator, so an evaluation can be repeated exactly.
    pub seed: u64,
}

impl Default for ChamferOptions {
    fn default() -> Self {
        Self { samples: 10_000, seed: 0 }
    }
}

/// Mean Euclidean distance from each of `from` to its nearest point in `to`. Distances are found
/// in parallel, collected in order and summed in f64, so the result does not depend on threads.
pub fn mean_nearest_distance(from: &[Vec3], to: &KdTree) -> f64 {
    assert!(!to.is_empty() && !from.is_empty(), "mean_nearest_distance: empty point set");
    let d: Vec<f32> = from.par_iter().map(|&q| to.nearest(q).expect("tree is nonempty").1).collect();
    d.iter().map(|&v| v as f64).sum::<f64>() / d.len() as f64
}

fn check(what: &'static str, p: &[Vec3]) -> Result<()> {
    if p.is_empty() {
        return Err(EvalError::Empty(what));
    }
    match p.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
        Some(index) => Err(EvalError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Chamfer distance between point sets `a` and `b`: the average of the mean nearest-neighbour
/// distances a->b and b->a (unsquared, as SPEC section 4).
pub fn chamfer_points(a: &[Vec3], b: &[Vec3]) -> Result<Chamfer> {
    check("first point set", a)?;
    check("second point set", b)?;
    let forward = mean_nearest_distance(a, &KdTree::new(b));
    let backward = mean_nearest_distance(b, &KdTree::new(a));
    Ok(Chamfer { forward, backward, chamfer: 0.5 * (forward + backward) })
}

/// SPEC section 4: `options.samples` area-weighted points on `mesh` against `reference`;
/// `forward` is mesh -> reference.
pub fn chamfer_mesh(mesh: &Mesh, reference: &[Vec3], options: &ChamferOptions) -> Result<Chamfer> {
    if options.samples == 0 {
        return Err(EvalError::Empty("mesh sample"));
    }
    let samples = mesh.sample_surface(options.samples, &mut Pcg64::seed_from_u64(options.seed))?;
    chamfer_points(&samples, reference)
}
