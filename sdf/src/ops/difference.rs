use crate::kernel::combine_batch;
use crate::{Aabb, Points, Sdf, Vec3};

/// Difference `a` minus `b`, `max(a, -b)`: a 1-Lipschitz bound like [`super::Intersection`].
/// Lipschitz bound `max(L_a, L_b)`; bounds those of `a` (removing material cannot grow it).
#[derive(Clone, Copy, Debug)]
pub struct Difference<A, B> {
    /// The field material is taken from.
    pub a: A,
    /// The field whose inside is removed.
    pub b: B,
}

impl<A: Sdf, B: Sdf> Difference<A, B> {
    /// `a` with the inside of `b` removed.
    pub fn new(a: A, b: B) -> Self {
        Self { a, b }
    }
}

impl<A: Sdf, B: Sdf> Sdf for Difference<A, B> {
    fn distance(&self, p: Vec3) -> f32 {
        self.a.distance(p).max(-self.b.distance(p))
    }

    /// `grad a` where `a` is the larger term, else `-grad b`.
    fn gradient(&self, p: Vec3) -> Vec3 {
        if self.a.distance(p) >= -self.b.distance(p) { self.a.gradient(p) } else { -self.b.gradient(p) }
    }

    fn bounds(&self) -> Aabb {
        self.a.bounds()
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.a.sublevel_bounds(level)
    }

    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        self.a.distance_batch(p, out);
        combine_batch(&self.b, p, out, |a, b| a.max(-b));
    }
}
