use crate::kernel::Kernel;
use crate::primitives::{
    CappedCone, CappedCylinder, Capsule, Cuboid, Ellipsoid, Octahedron, Plane, RoundedBox, Sphere, Torus,
};
use crate::{Aabb, Mat3, Sdf, Vec3};

/// Any one primitive, as a closed enum so scene queries dispatch with a `match` (no virtual
/// call, and the kernels inline into the BVH loop).
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(missing_docs)] // each variant is its primitive type
pub enum Primitive {
    Sphere(Sphere),
    Cuboid(Cuboid),
    RoundedBox(RoundedBox),
    Torus(Torus),
    CappedCylinder(CappedCylinder),
    Capsule(Capsule),
    CappedCone(CappedCone),
    Octahedron(Octahedron),
    Ellipsoid(Ellipsoid),
    Plane(Plane),
}

/// Calls `$body` with `$p` bound to the primitive inside any variant.
macro_rules! each {
    ($self:expr, $p:ident => $body:expr) => {
        match $self {
            Primitive::Sphere($p) => $body,
            Primitive::Cuboid($p) => $body,
            Primitive::RoundedBox($p) => $body,
            Primitive::Torus($p) => $body,
            Primitive::CappedCylinder($p) => $body,
            Primitive::Capsule($p) => $body,
            Primitive::CappedCone($p) => $body,
            Primitive::Octahedron($p) => $body,
            Primitive::Ellipsoid($p) => $body,
            Primitive::Plane($p) => $body,
        }
    };
}

impl Primitive {
    /// Short lower-case name of the kind (`"sphere"`, `"capped_cone"`), for reports and configs.
    pub fn kind(&self) -> &'static str {
        match self {
            Primitive::Sphere(_) => "sphere",
            Primitive::Cuboid(_) => "box",
            Primitive::RoundedBox(_) => "rounded_box",
            Primitive::Torus(_) => "torus",
            Primitive::CappedCylinder(_) => "capped_cylinder",
            Primitive::Capsule(_) => "capsule",
            Primitive::CappedCone(_) => "capped_cone",
            Primitive::Octahedron(_) => "octahedron",
            Primitive::Ellipsoid(_) => "ellipsoid",
            Primitive::Plane(_) => "plane",
        }
    }

    /// True for the exact distances (all but the ellipsoid bound).
    pub fn is_exact(&self) -> bool {
        !matches!(self, Primitive::Ellipsoid(_))
    }

    /// Tight box of the primitive after the rotation `m` about the origin.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        each!(self, p => p.rotated_bounds(m))
    }

    /// Box holding `distance <= level` after the rotation `m`.
    pub(crate) fn rotated_sublevel_bounds(&self, m: &Mat3, level: f32) -> Aabb {
        match self {
            Primitive::Ellipsoid(e) => e.rotated_sublevel_bounds(m, level),
            _ => self.rotated_bounds(m).padded(level.max(0.0)),
        }
    }

    /// Box `B` after the rotation `m` with `distance >= B.signed_distance` everywhere (the
    /// tight box for exact fields), the lower bound BVH pruning relies on.
    pub(crate) fn rotated_prune_bounds(&self, m: &Mat3) -> Aabb {
        match self {
            Primitive::Ellipsoid(e) => e.rotated_prune_bounds(m),
            _ => self.rotated_bounds(m),
        }
    }
}

impl Kernel for Primitive {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        each!(self, p => p.eval(x, y, z))
    }
}

impl Sdf for Primitive {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }
    fn gradient(&self, p: Vec3) -> Vec3 {
        each!(self, s => s.gradient(p))
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        each!(self, s => s.normal(p))
    }
    fn bounds(&self) -> Aabb {
        each!(self, s => s.bounds())
    }
    fn sublevel_bounds(&self, level: f32) -> Aabb {
        each!(self, s => s.sublevel_bounds(level))
    }
    fn lipschitz(&self) -> f32 {
        each!(self, s => s.lipschitz())
    }
    fn distance_batch(&self, p: crate::Points<'_>, out: &mut [f32]) {
        each!(self, s => s.distance_batch(p, out))
    }
    fn normal_batch(&self, p: crate::Points<'_>, out: &mut [Vec3]) {
        each!(self, s => s.normal_batch(p, out))
    }
}

macro_rules! from_variant {
    ($($t:ident),*) => {$(
        impl From<$t> for Primitive {
            fn from(p: $t) -> Self {
                Primitive::$t(p)
            }
        }
    )*};
}
from_variant!(Sphere, Cuboid, RoundedBox, Torus, CappedCylinder, Capsule, CappedCone, Octahedron, Ellipsoid, Plane);
