use crate::kernel::{Rows, mapped_batch};
use crate::{Aabb, Points, Sdf, Vec3};
use nalgebra::UnitQuaternion;

/// The field turned by `rotation` about the origin: `d(p) = inner(R^T p)`,
/// `grad d(p) = R grad inner(R^T p)`. Exactness and Lipschitz bound unchanged (R is an isometry).
/// Bounds: the box of the rotated corners of the inner box (infinite if that is not finite).
#[derive(Clone, Copy, Debug)]
pub struct Rotate<S> {
    /// The field being turned.
    pub inner: S,
    rotation: UnitQuaternion<f32>,
    inverse: Rows,
}

impl<S: Sdf> Rotate<S> {
    /// `inner` turned by `rotation` (a unit quaternion; build one from a `Rotation3` with
    /// `UnitQuaternion::from_rotation_matrix`).
    pub fn new(inner: S, rotation: UnitQuaternion<f32>) -> Self {
        let inverse = Rows::from_matrix(rotation.inverse().to_rotation_matrix().matrix());
        Self { inner, rotation, inverse }
    }

    /// The rotation.
    pub fn rotation(&self) -> UnitQuaternion<f32> {
        self.rotation
    }

    fn rotate_box(&self, b: Aabb) -> Aabb {
        if b.is_empty() {
            return b;
        }
        if !b.is_finite() {
            return Aabb::infinite();
        }
        Aabb::from_points(b.corners().iter().map(|c| self.rotation * c))
    }
}

impl<S: Sdf> Sdf for Rotate<S> {
    fn distance(&self, p: Vec3) -> f32 {
        let (x, y, z) = self.inverse.apply(p.x, p.y, p.z);
        self.inner.distance(Vec3::new(x, y, z))
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        let (x, y, z) = self.inverse.apply(p.x, p.y, p.z);
        self.rotation * self.inner.gradient(Vec3::new(x, y, z))
    }

    fn bounds(&self) -> Aabb {
        self.rotate_box(self.inner.bounds())
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.rotate_box(self.inner.sublevel_bounds(level))
    }

    fn lipschitz(&self) -> f32 {
        self.inner.lipschitz()
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        let r = self.inverse;
        mapped_batch(&self.inner, p, out, |x, y, z| r.apply(x, y, z));
    }
}
