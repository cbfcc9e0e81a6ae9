use crate::error::positive;
use crate::kernel::combine_batch;
use crate::{Aabb, Points, Result, Sdf, Vec3};

/// Smooth union with the polynomial smooth minimum of width `k`:
///
/// `h = clamp(1/2 + (b - a) / (2k), 0, 1)`, `d = b + h (a - b) - k h (1 - h)`.
///
/// - Deviation: `min(a, b) - d = k/4 (1 - |a - b| / k)^2` where `|a - b| < k`, else 0; so
///   `min - k/4 <= d <= min`, and the blend reaches at most `k/4` beyond the union.
/// - Gradient: `dd/da = h`, `dd/db = 1 - h` (the `h'` terms cancel), so
///   `grad d = h grad a + (1 - h) grad b` and the Lipschitz bound is `max(L_a, L_b)`.
///   Not an exact distance, but 1-Lipschitz for exact operands, hence a safe sphere-tracing bound.
/// - Bounds: `d <= 0` needs `min(a, b) <= k/4`, so the operands' sublevel boxes at `k/4`.
#[derive(Clone, Copy, Debug)]
pub struct SmoothUnion<A, B> {
    /// First operand.
    pub a: A,
    /// Second operand.
    pub b: B,
    /// Blend width (> 0): how far apart the operands' values may be and still blend.
    pub k: f32,
}

impl<A: Sdf, B: Sdf> SmoothUnion<A, B> {
    /// A smooth union; panics on `k` not > 0 (see [`SmoothUnion::try_new`]).
    pub fn new(a: A, b: B, k: f32) -> Self {
        Self::try_new(a, b, k).unwrap_or_else(|e| panic!("SmoothUnion::new: {e}"))
    }

    /// A smooth union, or an error for a blend width that is not > 0.
    pub fn try_new(a: A, b: B, k: f32) -> Result<Self> {
        Ok(Self { a, b, k: positive("k", k)? })
    }

    #[inline(always)]
    fn weight(k: f32, a: f32, b: f32) -> f32 {
        (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0)
    }

    #[inline(always)]
    fn blend(k: f32, a: f32, b: f32) -> f32 {
        let h = Self::weight(k, a, b);
        let d = b + h * (a - b) - k * h * (1.0 - h);
        // Equal infinities (points overflowing f32 far away) make `b - a` NaN: their minimum is
        // the answer. A NaN operand stays NaN (NaN != NaN).
        if h.is_nan() && a == b { a } else { d }
    }
}

impl<A: Sdf, B: Sdf> Sdf for SmoothUnion<A, B> {
    fn distance(&self, p: Vec3) -> f32 {
        Self::blend(self.k, self.a.distance(p), self.b.distance(p))
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        let h = Self::weight(self.k, self.a.distance(p), self.b.distance(p));
        // Equal infinite operands (overflow far away): any convex weight is a valid gradient.
        let h = if h.is_nan() { 0.5 } else { h };
        self.a.gradient(p) * h + self.b.gradient(p) * (1.0 - h)
    }

    fn bounds(&self) -> Aabb {
        self.sublevel_bounds(0.0)
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        let l = level.max(0.0) + 0.25 * self.k;
        self.a.sublevel_bounds(l).union(&self.b.sublevel_bounds(l))
    }

    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        let k = self.k;
        self.a.distance_batch(p, out);
        combine_batch(&self.b, p, out, |a, b| Self::blend(k, a, b));
    }
}
