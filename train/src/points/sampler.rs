//! Seeded batches: random subsets of the cloud, an epoch's worth at a time, and uniform random points in the bounds.

use nsr_autodiff::ndarray::Array2;
use nsr_sdf::{Aabb, Vec3};
use rand::Rng;
use rand::seq::SliceRandom;

/// Uniform points in `bounds` as an `n x 3` array.
pub fn uniform_points<R: Rng + ?Sized>(rng: &mut R, bounds: &Aabb, n: usize) -> Array2<f32> {
    let (lo, hi) = (bounds.min, bounds.max);
    Array2::from_shape_fn((n, 3), |(_, j)| rng.random_range(lo[j]..=hi[j]))
}

/// The cloud points of each step of an epoch, as the course's `train_points` draws them: `ceil(n / batch)` steps,
/// each `min(batch, n)` distinct points picked at random afresh (`select_random_points`), so every step sees a full
/// batch and an epoch need not visit every point.
pub fn epoch_batches<R: Rng + ?Sized>(rng: &mut R, n: usize, batch: usize) -> Vec<Vec<u32>> {
    let batch = batch.max(1);
    let mut order: Vec<u32> = (0..n as u32).collect();
    (0..n.div_ceil(batch))
        .map(|_| {
            let (picked, _) = order.partial_shuffle(rng, batch.min(n));
            picked.to_vec()
        })
        .collect()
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
    fn full_batches_of_distinct_points_and_in_bounds() {
        let mut rng = Pcg64::seed_from_u64(4);
        let b = epoch_batches(&mut rng, 10, 4);
        assert_eq!(b.iter().map(Vec::len).collect::<Vec<_>>(), [4, 4, 4]);
        for batch in &b {
            let mut s = batch.clone();
            s.sort();
            s.dedup();
            assert_eq!(s.len(), 4, "distinct points: {batch:?}");
            assert!(s.iter().all(|&i| i < 10));
        }
        assert_ne!(b[0], b[1], "each step draws afresh");
        // A batch larger than the cloud takes all of it, once per step.
        let all = epoch_batches(&mut rng, 3, 4096);
        assert_eq!(all.len(), 1);
        let mut s = all[0].clone();
        s.sort();
        assert_eq!(s, [0, 1, 2]);
        let bounds = Aabb::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(1.0, 0.5, 3.0));
        let p = uniform_points(&mut rng, &bounds, 1000);
        assert!(p.outer_iter().all(|r| (0..3).all(|j| r[j] >= bounds.min[j] && r[j] <= bounds.max[j])));
    }
}
