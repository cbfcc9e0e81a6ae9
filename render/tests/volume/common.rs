//! Helpers shared by the volume tests: constants, reference functions, settings, a counting field, rays.

use nsr_autodiff::Var;
use nsr_autodiff::ndarray::Array2;
use nsr_render::Ray;
use nsr_render::volume::{DensityKind, FieldOutput, FieldValues, RadianceField, SdfField, VolumeSettings, render_rays};
use nsr_sdf::primitives::Sphere;
use nsr_sdf::{Aabb, Vec3};
use std::sync::atomic::{AtomicUsize, Ordering};

pub const EPS32: f64 = f32::EPSILON as f64;
/// Half an ulp of f32 numbers below 8.
pub const U: f64 = 2.4e-7;
pub const NEAR: f32 = 2.0;
pub const FAR: f32 = 6.0;

pub fn logistic(u: f64) -> f64 {
    if u >= 0.0 { 1.0 / (1.0 + (-u).exp()) } else { u.exp() / (1.0 + u.exp()) }
}

pub fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// Settings for exact comparisons: no early termination, the given density and sample count.
pub fn settings(density: DensityKind, n: usize) -> VolumeSettings {
    VolumeSettings { n_pts_per_ray: n, termination: 0.0, density, ..VolumeSettings::default() }
}

/// Counts the points it is evaluated at.
pub struct Counting<F> {
    pub inner: F,
    points: AtomicUsize,
}

impl<F> Counting<F> {
    pub fn new(inner: F) -> Self {
        Self { inner, points: AtomicUsize::new(0) }
    }
    pub fn take(&self) -> usize {
        self.points.swap(0, Ordering::Relaxed)
    }
}

impl<F: RadianceField<f32>> RadianceField<f32> for Counting<F> {
    fn eval(&self, points: &Var<f32>, dirs: &Var<f32>) -> FieldOutput<f32> {
        self.points.fetch_add(points.shape().0, Ordering::Relaxed);
        self.inner.eval(points, dirs)
    }
    fn eval_values(&self, points: Array2<f32>, dirs: Array2<f32>) -> FieldValues<f32> {
        self.points.fetch_add(points.nrows(), Ordering::Relaxed);
        self.inner.eval_values(points, dirs)
    }
    fn bounds(&self) -> Aabb {
        self.inner.bounds()
    }
    fn clearance(&self, p: Vec3) -> f32 {
        self.inner.clearance(p)
    }
    fn normals(&self, points: &Array2<f32>) -> Option<Array2<f32>> {
        self.inner.normals(points)
    }
}

/// `inner` without its [`RadianceField::clearance`]: every sample of a ray is evaluated.
pub struct Unskipped<F>(pub F);

impl<F: RadianceField<f32>> RadianceField<f32> for Unskipped<F> {
    fn eval(&self, points: &Var<f32>, dirs: &Var<f32>) -> FieldOutput<f32> {
        self.0.eval(points, dirs)
    }
    fn bounds(&self) -> Aabb {
        self.0.bounds()
    }
}

pub fn parallel_rays(bs: &[f32]) -> Vec<Ray> {
    bs.iter().map(|&b| Ray { origin: Vec3::new(b, -4.0, 0.0), dir: Vec3::y() }).collect()
}

/// Renders the unit sphere along `parallel_rays(bs)` with `kind`, 128 centred samples, bounds from `kind.margin`.
pub fn sphere_rays(kind: DensityKind, bs: &[f32]) -> nsr_render::volume::VolumeRays {
    let margin = kind.margin(1e-9, FAR - NEAR).unwrap();
    let field = SdfField::new(Sphere::new(Vec3::zeros(), 1.0), [1.0; 3], margin);
    render_rays(&field, &parallel_rays(bs), &settings(kind, 128))
}

/// Rays of a 16x16 camera at (0, -4, 0.5) looking at the unit sphere: with focal length 3 the sphere fills most
/// of the image, with 1 it fills a small disc.
pub fn camera_rays(focal: f32) -> Vec<Ray> {
    let cam = nsr_render::Camera::look_at(Vec3::new(0.0, -4.0, 0.5), Vec3::zeros(), Vec3::z(), focal, 16, 16).unwrap();
    (0..16).flat_map(|j| (0..16).map(move |i| cam.ray(i, j))).collect()
}

/// `inner` with colours only where the renderer asks for them ([`RadianceField::eval_values_where`]): the others
/// are NaN, so a render that read one would show it. Counts the points evaluated and the colours asked for.
pub struct ColourOnDemand<F> {
    pub inner: F,
    points: AtomicUsize,
    colours: AtomicUsize,
}

impl<F> ColourOnDemand<F> {
    pub fn new(inner: F) -> Self {
        Self { inner, points: AtomicUsize::new(0), colours: AtomicUsize::new(0) }
    }
    /// Points evaluated and colours asked for since the last call.
    pub fn take(&self) -> (usize, usize) {
        (self.points.swap(0, Ordering::Relaxed), self.colours.swap(0, Ordering::Relaxed))
    }
}

impl<F: RadianceField<f32>> RadianceField<f32> for ColourOnDemand<F> {
    fn eval(&self, points: &Var<f32>, dirs: &Var<f32>) -> FieldOutput<f32> {
        self.inner.eval(points, dirs)
    }
    fn eval_values_where(
        &self,
        points: Array2<f32>,
        dirs: Array2<f32>,
        needs_colour: &mut dyn FnMut(&Array2<f32>) -> Vec<bool>,
    ) -> FieldValues<f32> {
        let mut values = self.inner.eval_values(points, dirs);
        let needed = needs_colour(&values.geometry);
        assert_eq!(needed.len(), values.geometry.nrows(), "one answer a point");
        self.points.fetch_add(needed.len(), Ordering::Relaxed);
        self.colours.fetch_add(needed.iter().filter(|&&c| c).count(), Ordering::Relaxed);
        for (mut row, _) in values.colour.outer_iter_mut().zip(&needed).filter(|(_, c)| !**c) {
            row.fill(f32::NAN);
        }
        values
    }
    fn bounds(&self) -> Aabb {
        self.inner.bounds()
    }
    fn clearance(&self, p: Vec3) -> f32 {
        self.inner.clearance(p)
    }
    fn normals(&self, points: &Array2<f32>) -> Option<Array2<f32>> {
        self.inner.normals(points)
    }
}
