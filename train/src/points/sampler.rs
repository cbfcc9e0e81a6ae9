//! Seeded batches: cloud points in shuffled order, an epoch at a time, and uniform random points in the bounds.

use nsr_autodiff::ndarray::Array2;
use nsr_sdf::{Aabb, Vec3};
use rand::Rng;
use rand::seq::SliceRandom;

/// Uniform points in `bounds` as an `n x 3` array.
pub fn uniform_points<R: Rng + ?Sized>(rng: &mut R, bounds: &Aabb, n: usize) -> Array2<f32> {
    let (lo, hi) = (bounds.min, bounds.max);
    Array2::from_shape_fn((n, 3), |(_, j)| rng.random_range(lo[j]..=hi[j]))
}

/// The cloud points of each batch of an epoch: a fresh permutation split into `batch`-sized pieces (the last may
/// be smaller), so every point is used once per epoch as the course's loader did.
pub fn epoch_batches<R: Rng + ?Sized>(rng: &mut R, n: usize, batch: usize) -> Vec<Vec<u32>> {
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.shuffle(rng);
    order.chunks(batch.max(1)).map(<[u32]>::to_vec).collect()
}

/// Rows `idx` of `points` as an `k x 3` array.
pub fn gather(points: &[Vec3], idx: &[u32]) -> Array2<f32> {
    Array2::from_shape_fn((idx.len(), 3), |(i, j)| points[idx[i] as usize][j])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    #[test]
    fn every_point_once_per_epoch_and_in_bounds() {
        let mut rng = Pcg64::seed_from_u64(4);
        let b = epoch_batches(&mut rng, 10, 4);
        assert_eq!(b.iter().map(Vec::len).collect::<Vec<_>>(), [4, 4, 2]);
        let mut all: Vec<u32> = b.concat();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        let bounds = Aabb::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(1.0, 0.5, 3.0));
        let p = uniform_points(&mut rng, &bounds, 1000);
        assert!(p.outer_iter().all(|r| (0..3).all(|j| r[j] >= bounds.min[j] && r[j] <= bounds.max[j])));
    }
}
