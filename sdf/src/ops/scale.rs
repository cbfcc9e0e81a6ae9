use crate::error::positive;
use crate::kernel::mapped_batch;
use crate::{Aabb, Points, Result, Sdf, Vec3};

/// The field scaled uniformly by `s` about the origin: `d(p) = s * inner(p / s)`. Multiplying by
/// `s` keeps distances in world units, so exactness and the Lipschitz bound are unchanged.
#[derive(Clone, Copy, Debug)]
pub struct Scale<S> {
    /// The field being scaled.
    pub inner: S,
    /// Scale factor (> 0).
    pub factor: f32,
}

impl<S: Sdf> Scale<S> {
    /// `inner` scaled by `factor`; panics on a factor not > 0 (see [`Scale::try_new`]).
    pub fn new(inner: S, factor: f32) -> Self {
        Self::try_new(inner, factor).unwrap_or_else(|e| panic!("Scale::new: {e}"))
    }

    /// `inner` scaled by `factor`, or an error for a factor that is not > 0.
    pub fn try_new(inner: S, factor: f32) -> Result<Self> {
        Ok(Self { inner, factor: positive("scale", factor)? })
    }

    fn scale_box(&self, b: Aabb) -> Aabb {
        Aabb::new(b.min * self.factor, b.max * self.factor)
    }
}

impl<S: Sdf> Sdf for Scale<S> {
    fn distance(&self, p: Vec3) -> f32 {
        let s = self.factor;
        s * self.inner.distance(Vec3::new(p.x / s, p.y / s, p.z / s))
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        self.inner.gradient(p / self.factor)
    }

    fn bounds(&self) -> Aabb {
        self.scale_box(self.inner.bounds())
    }

    /// `s * inner(p / s) <= level` where `inner(p / s) <= level / s`.
    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.scale_box(self.inner.sublevel_bounds(level / self.factor))
    }

    fn lipschitz(&self) -> f32 {
        self.inner.lipschitz()
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        let s = self.factor;
        mapped_batch(&self.inner, p, out, |x, y, z| (x / s, y / s, z / s));
        for o in out.iter_mut() {
            *o *= s;
        }
    }
}
