//! Seeded random points for the scene tests (the conformance suite over every field is `nsr-verify`'s).

use nsr_sdf::{Aabb, Vec3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

pub fn rng(seed: u64) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(seed)
}

/// A uniform point in the box.
pub fn point_in(rng: &mut Pcg64Mcg, b: &Aabb) -> Vec3 {
    Vec3::from_fn(|i, _| b.min[i] + (b.max[i] - b.min[i]) * rng.random::<f32>())
}

/// A rotation with no symmetry.
pub fn rot() -> nalgebra::UnitQuaternion<f32> {
    nalgebra::UnitQuaternion::from_euler_angles(0.4, -0.7, 1.1)
}
