//! Where along each ray the field is sampled: stratified depths in `[near, far]` and the interval each stands for.
//!
//! Stratified sampling splits `[near, far]` into `n` equal bins of width `h = (far - near) / n` and puts one sample
//! in each: uniformly at random in training (so over many steps the whole ray is seen and the quadrature is
//! unbiased in expectation), at the bin centre in evaluation (deterministic images). Sample `i` stands for the
//! interval `[t_i, t_{i+1}]`: `delta_i = t_{i+1} - t_i`, and the last stands for `[t_last, far]`, so the deltas of
//! a ray sum to `far - t_0` and nothing past `far` is rendered (NeRF instead gives the last sample a delta of
//! 1e10, which makes any density at the far end opaque; here the background shows through it as it should). This
//! is also the convention of [`NeusUnbiased`](super::NeusUnbiased), whose interval `i` runs from sample `i` to
//! `i + 1`. Sampling is not differentiated: depths are plain `f32` arrays.

use nsr_autodiff::ndarray::{Array2, Axis};
use rand::{Rng, RngCore};

/// Sample depths along a batch of rays (`R x S`, each row increasing) and the interval length of each sample.
#[derive(Clone, Debug, PartialEq)]
pub struct RaySamples {
    /// Depth `t` of each sample along its (unit-direction) ray.
    pub t: Array2<f32>,
    /// `delta_i = t_{i+1} - t_i`, and `far - t_last` for the last sample of a ray.
    pub delta: Array2<f32>,
}

impl RaySamples {
    /// Samples at depths `t` (rows increasing, all `<= far`), with the deltas of the module's convention.
    pub fn from_depths(t: Array2<f32>, far: f32) -> Self {
        let mut delta = Array2::zeros(t.dim());
        for (row, mut d) in t.axis_iter(Axis(0)).zip(delta.axis_iter_mut(Axis(0))) {
            let n = row.len();
            for i in 0..n {
                let next = if i + 1 < n { row[i + 1] } else { far };
                d[i] = (next - row[i]).max(0.0);
            }
        }
        Self { t, delta }
    }

    /// Number of rays.
    pub fn rays(&self) -> usize {
        self.t.nrows()
    }

    /// Samples per ray.
    pub fn per_ray(&self) -> usize {
        self.t.ncols()
    }

    /// The samples of the rays `rows` (in that order).
    pub fn select_rays(&self, rows: &[usize]) -> Self {
        Self { t: self.t.select(Axis(0), rows), delta: self.delta.select(Axis(0), rows) }
    }
}

/// One sample in each of `n` equal bins of `[near, far]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stratified {
    /// Samples per ray (`sampler.n_pts_per_ray`).
    pub n: usize,
    /// Start of the sampled range (`sampler.min_depth`).
    pub near: f32,
    /// End of the sampled range (`sampler.max_depth`).
    pub far: f32,
}

impl Stratified {
    /// Bin width `h = (far - near) / n`.
    pub fn bin_width(&self) -> f32 {
        (self.far - self.near) / self.n as f32
    }

    /// Evaluation samples: every ray at the bin centres `near + (i + 1/2) h`.
    pub fn centres(&self, rays: usize) -> RaySamples {
        let h = self.bin_width();
        let t = Array2::from_shape_fn((rays, self.n), |(_, i)| self.near + (i as f32 + 0.5) * h);
        RaySamples::from_depths(t, self.far)
    }

    /// Training samples: `near + (i + u) h` with `u` uniform in `[0, 1)`, drawn per ray and bin from `rng`.
    pub fn jittered(&self, rays: usize, rng: &mut dyn RngCore) -> RaySamples {
        let h = self.bin_width();
        let t = Array2::from_shape_fn((rays, self.n), |(_, i)| {
            // Clamped so rounding of `near + (i + u) h` never leaves the bin's right end past `far`.
            (self.near + (i as f32 + rng.random::<f32>()) * h).min(self.far)
        });
        RaySamples::from_depths(t, self.far)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn centres_and_deltas_follow_the_convention() {
        let s = Stratified { n: 4, near: 2.0, far: 6.0 }.centres(2);
        assert_eq!(s.t.row(1).to_vec(), vec![2.5, 3.5, 4.5, 5.5]);
        assert_eq!(s.delta.row(0).to_vec(), vec![1.0, 1.0, 1.0, 0.5]);
    }

    #[test]
    fn jittered_samples_stay_in_their_bins() {
        let strat = Stratified { n: 128, near: 2.0, far: 6.0 };
        let s = strat.jittered(64, &mut StdRng::seed_from_u64(7));
        let h = strat.bin_width();
        for row in s.t.rows() {
            for (i, &t) in row.iter().enumerate() {
                // The bin edges are computed in f32 like the samples: one rounding of a value <= 6 each.
                let (lo, hi) = (2.0 + i as f32 * h, 2.0 + (i + 1) as f32 * h);
                assert!(t >= lo - 1e-6 && t <= hi + 1e-6, "bin {i}: {t} outside [{lo}, {hi}]");
            }
        }
        for (t, d) in s.t.rows().into_iter().zip(s.delta.rows()) {
            // The deltas telescope to far - t_0 (f32 sums of 128 values <= 0.07: < 1e-5).
            assert!((d.sum() - (6.0 - t[0])).abs() < 1e-5);
        }
        let again = strat.jittered(64, &mut StdRng::seed_from_u64(7));
        assert_eq!(s, again, "same seed, same samples");
    }
}
