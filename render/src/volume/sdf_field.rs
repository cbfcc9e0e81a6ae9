//! Any analytic [`Sdf`] with a constant colour as a radiance field: the compositor's closed-form checks and
//! `verify` render through it.
//!
//! Distances are computed by the `Sdf` in `f32` batches and enter the tape as constants (an analytic scene has no
//! parameters to train), converted to the tape's type; view directions are ignored.

use super::field::{FieldOutput, FieldValues, RadianceField};
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{Real, Var};
use nsr_sdf::{Aabb, Points, Sdf, Vec3};

/// An [`Sdf`] seen as a radiance field of one colour.
#[derive(Clone, Debug)]
pub struct SdfField<S> {
    /// The distance field.
    pub sdf: S,
    /// The colour everywhere (linear RGB).
    pub colour: [f32; 3],
    /// [`RadianceField::bounds`] is the region where the distance is at most this: the renderer skips rays that
    /// stay farther from the surface, and the samples of other rays that lie farther (its
    /// [`RadianceField::clearance`]). Choose it so the density left out is negligible, e.g. with
    /// [`DensityKind::margin`](super::DensityKind::margin); `f32::INFINITY` skips nothing.
    pub margin: f32,
}

impl<S: Sdf> SdfField<S> {
    /// The field of `sdf` in `colour`, bounded `margin` beyond its surface.
    pub fn new(sdf: S, colour: [f32; 3], margin: f32) -> Self {
        Self { sdf, colour, margin }
    }

    /// Where the distance is at most `margin` ([`RadianceField::bounds`], callable without naming the tape's type).
    pub fn bounds(&self) -> Aabb {
        if self.margin.is_finite() { self.sdf.sublevel_bounds(self.margin.max(0.0)) } else { Aabb::infinite() }
    }

    /// Distances at the rows of `points` (`N x 3`), in `f32` as the `Sdf` computes them.
    fn distances<T: Real>(&self, points: &Array2<T>) -> Array2<T> {
        let (x, y, z) = columns(points);
        let mut d = vec![0.0f32; x.len()];
        self.sdf.distance_batch(Points::new(&x, &y, &z), &mut d);
        Array2::from_shape_fn((d.len(), 1), |(i, _)| T::from_f64(d[i] as f64))
    }

    fn colours<T: Real>(&self, n: usize) -> Array2<T> {
        Array2::from_shape_fn((n, 3), |(_, c)| T::from_f64(self.colour[c] as f64))
    }
}

impl<T: Real, S: Sdf> RadianceField<T> for SdfField<S> {
    fn eval(&self, points: &Var<T>, _dirs: &Var<T>) -> FieldOutput<T> {
        let n = points.shape().0;
        FieldOutput {
            geometry: points.constant(self.distances(points.value())),
            colour: points.constant(self.colours(n)),
        }
    }

    fn eval_values(&self, points: Array2<T>, _dirs: Array2<T>) -> FieldValues<T> {
        FieldValues { geometry: self.distances(&points), colour: self.colours(points.nrows()) }
    }

    fn bounds(&self) -> Aabb {
        SdfField::bounds(self)
    }

    /// Beyond the margin the density is negligible by the margin's choice; a step of `(d - margin) / L` keeps a
    /// point there (`L` the SDF's Lipschitz constant).
    fn clearance(&self, p: Vec3) -> f32 {
        let d = self.sdf.distance(p);
        if d > self.margin { (d - self.margin) / self.sdf.lipschitz() } else { 0.0 }
    }

    fn normals(&self, points: &Array2<T>) -> Option<Array2<T>> {
        let (x, y, z) = columns(points);
        let mut n = vec![Vec3::zeros(); x.len()];
        self.sdf.normal_batch(Points::new(&x, &y, &z), &mut n);
        Some(Array2::from_shape_fn((n.len(), 3), |(i, c)| T::from_f64(n[i][c] as f64)))
    }
}

/// The three coordinate columns of `N x 3` points in `f32` (the `Sdf`'s structure of arrays).
fn columns<T: Real>(points: &Array2<T>) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    assert_eq!(points.ncols(), 3, "points must be N x 3");
    let col = |c: usize| points.column(c).iter().map(|v| v.to_f64() as f32).collect::<Vec<f32>>();
    (col(0), col(1), col(2))
}
