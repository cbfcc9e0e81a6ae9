use crate::kernel::combine_batch;
use crate::{Aabb, Points, Sdf, Vec3};

/// Union `min(a, b)`: exact outside when both operands are exact (inside it is a bound, still
/// 1-Lipschitz). Lipschitz bound `max(L_a, L_b)`; bounds the union of the operands' bounds.
#[derive(Clone, Copy, Debug)]
pub struct Union<A, B> {
    /// First operand.
    pub a: A,
    /// Second operand.
    pub b: B,
}

impl<A: Sdf, B: Sdf> Union<A, B> {
    /// The union of two fields.
    pub fn new(a: A, b: B) -> Self {
        Self { a, b }
    }
}

impl<A: Sdf, B: Sdf> Sdf for Union<A, B> {
    fn distance(&self, p: Vec3) -> f32 {
        self.a.distance(p).min(self.b.distance(p))
    }

    /// The gradient of whichever operand is nearer (the first on a tie).
    fn gradient(&self, p: Vec3) -> Vec3 {
        if self.a.distance(p) <= self.b.distance(p) { self.a.gradient(p) } else { self.b.gradient(p) }
    }

    fn bounds(&self) -> Aabb {
        self.a.bounds().union(&self.b.bounds())
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.a.sublevel_bounds(level).union(&self.b.sublevel_bounds(level))
    }

    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        self.a.distance_batch(p, out);
        combine_batch(&self.b, p, out, f32::min);
    }
}
