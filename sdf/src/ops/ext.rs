use super::{Difference, Intersection, Rotate, Scale, SmoothUnion, Translate, Union};
use crate::{Sdf, Vec3};
use nalgebra::UnitQuaternion;

/// Builder-style combinators on every field, so a composition reads left to right:
/// `Sphere::new(..).union(Torus::new(..)).translate(v)`. Each returns the matching operation.
pub trait SdfExt: Sdf + Sized {
    /// [`Union`] with `other`.
    fn union<B: Sdf>(self, other: B) -> Union<Self, B> {
        Union::new(self, other)
    }
    /// [`Intersection`] with `other`.
    fn intersect<B: Sdf>(self, other: B) -> Intersection<Self, B> {
        Intersection::new(self, other)
    }
    /// [`Difference`]: `self` minus `other`.
    fn subtract<B: Sdf>(self, other: B) -> Difference<Self, B> {
        Difference::new(self, other)
    }
    /// [`SmoothUnion`] with `other`, blend width `k` (> 0; panics otherwise).
    fn smooth_union<B: Sdf>(self, other: B, k: f32) -> SmoothUnion<Self, B> {
        SmoothUnion::new(self, other, k)
    }
    /// [`Translate`] by `offset`.
    fn translate(self, offset: Vec3) -> Translate<Self> {
        Translate::new(self, offset)
    }
    /// [`Rotate`] by `rotation`.
    fn rotate(self, rotation: UnitQuaternion<f32>) -> Rotate<Self> {
        Rotate::new(self, rotation)
    }
    /// [`Scale`] by `factor` (> 0; panics otherwise).
    fn scale(self, factor: f32) -> Scale<Self> {
        Scale::new(self, factor)
    }
}

impl<S: Sdf + Sized> SdfExt for S {}
