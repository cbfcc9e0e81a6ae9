use super::Primitive;
use crate::error::{finite, positive};
use crate::kernel::{Kernel, Rows, eval_batch};
use crate::{Aabb, Mat3, Points, Result, Sdf, Vec3};
use nalgebra::UnitQuaternion;

/// A primitive placed by a similarity transform, `world = scale * R * local + translation`, with
/// `d(p) = scale * primitive(R^T (p - translation) / scale)`. Rigid motions and uniform scaling
/// keep exact fields exact, so a scene of shapes stays exact where its primitives are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    primitive: Primitive,
    rotation: UnitQuaternion<f32>,
    translation: Vec3,
    scale: f32,
    /// `R^T / scale` as rows: world offset to local point in one product.
    to_local: Rows,
}

impl Shape {
    /// The primitive where it is defined (identity transform).
    pub fn new(primitive: impl Into<Primitive>) -> Self {
        Self::from_parts(primitive.into(), UnitQuaternion::identity(), Vec3::zeros(), 1.0)
    }

    fn from_parts(primitive: Primitive, rotation: UnitQuaternion<f32>, translation: Vec3, scale: f32) -> Self {
        let m = rotation.inverse().to_rotation_matrix().into_inner() / scale;
        Self { primitive, rotation, translation, scale, to_local: Rows::from_matrix(&m) }
    }

    /// This shape turned by `rotation` about the world origin (applied after the current transform).
    pub fn rotated(self, rotation: UnitQuaternion<f32>) -> Self {
        Self::from_parts(self.primitive, rotation * self.rotation, rotation * self.translation, self.scale)
    }

    /// This shape moved by `offset`; panics on a non-finite offset.
    pub fn translated(self, offset: Vec3) -> Self {
        let offset = finite("offset", offset).unwrap_or_else(|e| panic!("Shape::translated: {e}"));
        Self::from_parts(self.primitive, self.rotation, self.translation + offset, self.scale)
    }

    /// This shape scaled by `factor` about the world origin; panics on a factor not > 0.
    pub fn scaled(self, factor: f32) -> Self {
        self.try_scaled(factor).unwrap_or_else(|e| panic!("Shape::scaled: {e}"))
    }

    /// This shape scaled by `factor`, or an error for a factor that is not > 0.
    pub fn try_scaled(self, factor: f32) -> Result<Self> {
        let f = positive("scale", factor)?;
        Ok(Self::from_parts(self.primitive, self.rotation, self.translation * f, self.scale * f))
    }

    /// The primitive in its own frame.
    pub fn primitive(&self) -> &Primitive {
        &self.primitive
    }

    /// Rotation part of the transform.
    pub fn rotation(&self) -> UnitQuaternion<f32> {
        self.rotation
    }

    /// Translation part of the transform.
    pub fn translation(&self) -> Vec3 {
        self.translation
    }

    /// Uniform scale part of the transform.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    fn matrix(&self) -> Mat3 {
        self.rotation.to_rotation_matrix().into_inner()
    }

    /// World box from a box in the rotated frame: scale, then move.
    fn place(&self, b: Aabb) -> Aabb {
        Aabb::new(b.min * self.scale + self.translation, b.max * self.scale + self.translation)
    }

    /// Box `B` with `distance >= B.signed_distance` everywhere, for BVH pruning.
    pub(crate) fn prune_bounds(&self) -> Aabb {
        self.place(self.primitive.rotated_prune_bounds(&self.matrix()))
    }

    /// Magnitude of the coordinates and sizes this shape computes with, which scales its rounding error.
    pub(crate) fn magnitude(&self) -> f32 {
        let b = self.bounds();
        if b.is_finite() {
            b.min.abs().sup(&b.max.abs()).sum()
        } else {
            let off = if let Primitive::Plane(p) = self.primitive { p.offset.abs() } else { 0.0 };
            self.translation.abs().sum() + self.scale * off
        }
    }
}

/// A shape with its variant resolved, so a batch loop holds no `match` and vectorises.
/// Same arithmetic, in the same order, as [`Shape`]'s own kernel.
struct Placed<'a, P> {
    translation: Vec3,
    to_local: Rows,
    scale: f32,
    primitive: &'a P,
}

impl<P: Kernel> Kernel for Placed<'_, P> {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let t = self.translation;
        let (lx, ly, lz) = self.to_local.apply(x - t.x, y - t.y, z - t.z);
        self.scale * self.primitive.eval(lx, ly, lz)
    }
}

impl Shape {
    /// Distances at the points `(x, y, z)` into `out`, through the vectorised kernel of this
    /// shape's primitive kind.
    pub(crate) fn eval_slices(&self, x: &[f32], y: &[f32], z: &[f32], out: &mut [f32]) {
        macro_rules! run {
            ($($v:ident),*) => {
                match &self.primitive {
                    $(Primitive::$v(p) => {
                        let k = Placed { translation: self.translation, to_local: self.to_local, scale: self.scale, primitive: p };
                        eval_batch(&k, x, y, z, out)
                    })*
                }
            };
        }
        run!(Sphere, Cuboid, RoundedBox, Torus, CappedCylinder, Capsule, CappedCone, Octahedron, Ellipsoid, Plane)
    }
}

/// Points per packet in the scene's batch traversal.
pub(crate) const LANES: usize = 8;

impl Shape {
    /// Distances at a packet of points, the primitive kind resolved once outside the lane loop
    /// so the loop vectorises where this is inlined into a SIMD clone.
    #[inline(always)]
    pub(crate) fn eval_lanes(&self, x: &[f32; LANES], y: &[f32; LANES], z: &[f32; LANES], out: &mut [f32; LANES]) {
        macro_rules! run {
            ($($v:ident),*) => {
                match &self.primitive {
                    $(Primitive::$v(p) => {
                        let k = Placed { translation: self.translation, to_local: self.to_local, scale: self.scale, primitive: p };
                        for l in 0..LANES {
                            out[l] = k.eval(x[l], y[l], z[l]);
                        }
                    })*
                }
            };
        }
        run!(Sphere, Cuboid, RoundedBox, Torus, CappedCylinder, Capsule, CappedCone, Octahedron, Ellipsoid, Plane)
    }
}

impl Kernel for Shape {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let t = self.translation;
        let (lx, ly, lz) = self.to_local.apply(x - t.x, y - t.y, z - t.z);
        self.scale * self.primitive.eval(lx, ly, lz)
    }
}

impl Sdf for Shape {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    /// `R grad primitive(local)`: the scale cancels (distance and argument both scale).
    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.translation;
        let (lx, ly, lz) = self.to_local.apply(d.x, d.y, d.z);
        self.rotation * self.primitive.gradient(Vec3::new(lx, ly, lz))
    }

    fn bounds(&self) -> Aabb {
        self.place(self.primitive.rotated_bounds(&self.matrix()))
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.place(self.primitive.rotated_sublevel_bounds(&self.matrix(), level / self.scale))
    }

    fn lipschitz(&self) -> f32 {
        self.primitive.lipschitz()
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        assert_eq!(p.len(), out.len(), "distance_batch: output length differs from the batch");
        self.eval_slices(p.x, p.y, p.z, out);
    }
}
