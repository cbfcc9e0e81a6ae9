//! A batch of rays rendered on the tape: the training step's forward pass.
//!
//! Points `o + t d` at the given samples go to the field in one call (`R S x 3`), its geometry becomes optical
//! depth through the density, and the compositor makes pixels, all recorded on `tape` so a loss on the colours
//! differentiates to the field's parameters (and to a learnable `beta` or `s` inside the density). Hierarchical
//! sampling is two calls: a coarse one inside [`Tape::no_grad`](nsr_autodiff::Tape::no_grad), whose weights go
//! to [`importance`](super::importance), then this one on the merged samples.

use super::composite::{Composited, composite};
use super::density::Density;
use super::field::{FieldOutput, RadianceField};
use super::sampler::RaySamples;
use crate::Ray;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{Real, Tape, Var};

/// Everything a training loss may need from rendering a batch.
pub struct BatchRender<T: Real> {
    /// `R S x 3` sample points, a leaf on the tape (take gradients of the geometry with respect to it for normals).
    pub points: Var<T>,
    /// The field's output at `points`.
    pub field: FieldOutput<T>,
    /// `R x S` optical depths.
    pub tau: Var<T>,
    /// The composited rays.
    pub composited: Composited<T>,
}

/// Renders `rays` at `samples` (one row of samples per ray) through `field` and `density` on `tape`.
pub fn render_batch<T: Real, F: RadianceField<T> + ?Sized, D: Density<T> + ?Sized>(
    tape: &Tape<T>,
    field: &F,
    density: &D,
    rays: &[Ray],
    samples: &RaySamples,
    background: [T; 3],
) -> BatchRender<T> {
    let (r, s) = samples.t.dim();
    assert_eq!(rays.len(), r, "render_batch: one row of samples per ray");
    // In f64 and rounded once, so an f64 tape sees the points of the f32 rays and depths exactly.
    let points = tape.var(Array2::from_shape_fn((r * s, 3), |(k, c)| {
        let ray = &rays[k / s];
        T::from_f64(ray.origin[c] as f64 + samples.t[[k / s, k % s]] as f64 * ray.dir[c] as f64)
    }));
    let dirs = tape.constant(Array2::from_shape_fn((r * s, 3), |(k, c)| T::from_f64(rays[k / s].dir[c] as f64)));
    let out = field.eval(&points, &dirs);
    assert_eq!(out.geometry.shape(), (r * s, 1), "a field returns one geometry value per point");
    let to_t = |a: &Array2<f32>| tape.constant(a.mapv(|v| T::from_f64(v as f64)));
    let tau = density.optical_depth(&out.geometry.reshape((r, s)), &to_t(&samples.delta));
    let composited = composite(&tau, &out.colour, &to_t(&samples.t), background, None);
    BatchRender { points, field: out, tau, composited }
}
