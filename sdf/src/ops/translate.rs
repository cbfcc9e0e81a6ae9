use crate::error::finite;
use crate::kernel::mapped_batch;
use crate::{Aabb, Points, Result, Sdf, Vec3};

/// The field moved by `offset`: `d(p) = inner(p - offset)`. Exactness and Lipschitz bound unchanged.
#[derive(Clone, Copy, Debug)]
pub struct Translate<S> {
    /// The field being moved.
    pub inner: S,
    /// Where the inner field's origin goes.
    pub offset: Vec3,
}

impl<S: Sdf> Translate<S> {
    /// `inner` moved by `offset`; panics on a non-finite offset (see [`Translate::try_new`]).
    pub fn new(inner: S, offset: Vec3) -> Self {
        Self::try_new(inner, offset).unwrap_or_else(|e| panic!("Translate::new: {e}"))
    }

    /// `inner` moved by `offset`, or an error for a non-finite offset.
    pub fn try_new(inner: S, offset: Vec3) -> Result<Self> {
        Ok(Self { inner, offset: finite("offset", offset)? })
    }
}

impl<S: Sdf> Sdf for Translate<S> {
    fn distance(&self, p: Vec3) -> f32 {
        let t = self.offset;
        self.inner.distance(Vec3::new(p.x - t.x, p.y - t.y, p.z - t.z))
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        self.inner.gradient(p - self.offset)
    }

    fn bounds(&self) -> Aabb {
        let b = self.inner.bounds();
        Aabb::new(b.min + self.offset, b.max + self.offset)
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        let b = self.inner.sublevel_bounds(level);
        Aabb::new(b.min + self.offset, b.max + self.offset)
    }

    fn lipschitz(&self) -> f32 {
        self.inner.lipschitz()
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        let t = self.offset;
        mapped_batch(&self.inner, p, out, |x, y, z| (x - t.x, y - t.y, z - t.z));
    }
}
