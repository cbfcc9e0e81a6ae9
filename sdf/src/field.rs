use crate::{Aabb, Points, Vec3};

/// A signed distance field: negative inside, positive outside, zero on the surface.
///
/// Exact fields return the Euclidean distance to the surface. Fields that are only bounds
/// (an ellipsoid, a smooth union, a trained network) return a value whose magnitude is at most
/// `lipschitz()` times the true distance's rate of change, so a sphere tracer that divides by
/// [`Sdf::lipschitz`] never steps through the surface.
pub trait Sdf: Send + Sync {
    /// Signed distance at `p`.
    fn distance(&self, p: Vec3) -> f32;

    /// Gradient of the distance at `p` (unit length for exact fields away from the medial axis).
    /// The default is a central difference; primitives override it with the analytic form.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let h = 1e-3_f32;
        let dx = Vec3::new(h, 0.0, 0.0);
        let dy = Vec3::new(0.0, h, 0.0);
        let dz = Vec3::new(0.0, 0.0, h);
        Vec3::new(
            self.distance(p + dx) - self.distance(p - dx),
            self.distance(p + dy) - self.distance(p - dy),
            self.distance(p + dz) - self.distance(p - dz),
        ) / (2.0 * h)
    }

    /// Unit surface normal at `p`: the normalised gradient (zero where the gradient vanishes).
    fn normal(&self, p: Vec3) -> Vec3 {
        let g = self.gradient(p);
        let n = g.norm();
        if n > 0.0 && n.is_finite() { g / n } else { Vec3::zeros() }
    }

    /// A box that holds every point where the distance is <= 0 (the surface and the inside).
    /// Rays that miss it cannot hit; [`Aabb::infinite`] when there is no finite bound.
    fn bounds(&self) -> Aabb;

    /// A box that holds every point where the distance is <= `level` (>= 0): what an operation
    /// that lowers its operands' values (smooth union) needs in order to bound its own surface.
    /// The default pads [`Sdf::bounds`] by `level`, which is right for exact distances and for
    /// any field that is at least the Euclidean distance to its bounds box outside it; fields that
    /// underestimate more (the ellipsoid bound) override it.
    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.bounds().padded(level.max(0.0))
    }

    /// An upper bound on |grad distance|: 1 for exact distances, larger for fields that only
    /// bound the distance. Sphere tracers step by `distance / lipschitz`.
    fn lipschitz(&self) -> f32 {
        1.0
    }

    /// Distances at many points at once into `out` (same length as `points`). Implementations
    /// vectorise across points; the default calls [`Sdf::distance`] per point.
    fn distance_batch(&self, points: Points<'_>, out: &mut [f32]) {
        assert_eq!(points.len(), out.len(), "distance_batch: output length differs from the batch");
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.distance(points.get(i));
        }
    }

    /// Unit normals at many points at once into `out` (same length as `points`).
    fn normal_batch(&self, points: Points<'_>, out: &mut [Vec3]) {
        assert_eq!(points.len(), out.len(), "normal_batch: output length differs from the batch");
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.normal(points.get(i));
        }
    }
}

/// A reference or a box to a field is that field: every method forwards, so overrides (batches, bounds) are kept.
macro_rules! forward_sdf {
    ($($wrapper:ty),*) => {$(
        impl<S: Sdf + ?Sized> Sdf for $wrapper {
            fn distance(&self, p: Vec3) -> f32 {
                (**self).distance(p)
            }
            fn gradient(&self, p: Vec3) -> Vec3 {
                (**self).gradient(p)
            }
            fn normal(&self, p: Vec3) -> Vec3 {
                (**self).normal(p)
            }
            fn bounds(&self) -> Aabb {
                (**self).bounds()
            }
            fn sublevel_bounds(&self, level: f32) -> Aabb {
                (**self).sublevel_bounds(level)
            }
            fn lipschitz(&self) -> f32 {
                (**self).lipschitz()
            }
            fn distance_batch(&self, points: Points<'_>, out: &mut [f32]) {
                (**self).distance_batch(points, out)
            }
            fn normal_batch(&self, points: Points<'_>, out: &mut [Vec3]) {
                (**self).normal_batch(points, out)
            }
        }
    )*};
}

forward_sdf!(&S, Box<S>);
