//! Which samples of a training batch get gradients: a coarse pass without a tape finds, per ray, the samples whose
//! optical depth is not negligible before the ray is opaque; only those are evaluated on the tape.
//!
//! The coarse pass asks the trunk's distance network (fused inference path) for the geometry at every sample that
//! the occupancy grid does not prove far outside the surface (those get the grid's bound), and turns it into
//! optical depth with the run's density. A sample is **kept** when its optical depth is at least
//! `sampler.skip_below` and the transmittance in front of it at least `sampler.skip_behind`. The others are
//! **passed**: their optical depth still attenuates the light behind them ([`nsr_render::volume::Passed`]), so
//! the forward pass is the full composite up to the colour of passed samples, whose weights are at most
//! `skip_below` each, or all together at most `skip_behind` behind the cut. What the gradient loses is
//! `d tau / d geometry` at passed samples, which for VolSDF and NeuS is at most `tau / beta` (`s tau`), so small
//! where `tau` is. With VolSDF's course values (alpha 10, beta 0.05, 128 samples in [2, 6]) the defaults (1e-3
//! both) leave out about 0.1% of a ray's colour in front of its surface and 0.1% behind, and keep about 8
//! samples in front of a surface and 22 behind it.

use super::field::EmptySpace;
use nsr_autodiff::Tape;
use nsr_autodiff::ndarray::Array2;
use nsr_render::Ray;
use nsr_render::volume::{Density, DensityKind, RaySamples};
use nsr_sdf::{Points, Sdf, Vec3};

/// Samples per ray the coarse pass evaluates at a time (rays that became opaque stop between groups).
pub const COARSE_GROUP: usize = 16;

/// The samples of a batch to evaluate on the tape, laid out `R x K` (`K` the most any ray keeps).
pub struct Selection {
    /// Index of each kept sample in the batch's `R x S` samples (`r S + i`), ray after ray.
    pub kept: Vec<usize>,
    /// Kept samples per ray slot: `R K` entries, each an index into `kept` or `kept.len()` for an empty slot.
    pub slots: Vec<usize>,
    /// Slots per ray.
    pub per_ray: usize,
    /// `R x K`: the passed optical depth before each slot (0 for empty slots).
    pub before: Array2<f32>,
    /// `R x 1`: all passed optical depth of each ray.
    pub total: Array2<f32>,
}

impl Selection {
    /// Selects the samples of `rays` at `samples` whose optical depth ([`coarse_tau`]) is at least `min_tau`
    /// and which lie in front of transmittance `termination`.
    pub fn coarse<S: Sdf>(
        sdf: &S,
        empty: Option<&EmptySpace>,
        density: &DensityKind,
        rays: &[Ray],
        samples: &RaySamples,
        min_tau: f32,
        termination: f32,
    ) -> Self {
        Self::from_tau(&coarse_tau(sdf, empty, density, rays, samples, termination), min_tau, termination)
    }

    /// The selection of `tau` (`R x S`): see the module docs.
    pub fn from_tau(tau: &Array2<f32>, min_tau: f32, termination: f32) -> Self {
        let (r, s) = tau.dim();
        let mut per_ray: Vec<Vec<(usize, f32)>> = Vec::with_capacity(r);
        let mut total = Array2::zeros((r, 1));
        for ray in 0..r {
            let (mut passed, mut depth, mut keep) = (0.0f32, 0.0f32, Vec::new());
            for i in 0..s {
                let v = tau[[ray, i]];
                if v >= min_tau && (-depth).exp() >= termination {
                    keep.push((ray * s + i, passed));
                } else {
                    passed += v;
                }
                depth += v;
            }
            total[[ray, 0]] = passed;
            per_ray.push(keep);
        }
        let k = per_ray.iter().map(Vec::len).max().unwrap_or(0);
        let mut kept = Vec::new();
        let mut before = Array2::zeros((r, k));
        let mut slots = Vec::with_capacity(r * k);
        for (ray, keep) in per_ray.iter().enumerate() {
            for (j, &(index, b)) in keep.iter().enumerate() {
                slots.push(kept.len());
                kept.push(index);
                before[[ray, j]] = b;
            }
            slots.extend(std::iter::repeat_n(usize::MAX, k - keep.len()));
        }
        let empty = kept.len();
        slots.iter_mut().filter(|v| **v == usize::MAX).for_each(|v| *v = empty);
        Self { kept, slots, per_ray: k, before, total }
    }
}

/// The optical depth (`R x S`) of `rays` at `samples` under `density`, without a tape: the geometry from `sdf`, or
/// the grid's bound in the empty space `empty`. The rays are marched in groups of [`COARSE_GROUP`] samples and a
/// ray whose transmittance has fallen below `termination` is not evaluated further: the samples behind get no
/// optical depth (they would add at most `termination` of weight and change the background's by as little).
pub fn coarse_tau<S: Sdf>(
    sdf: &S,
    empty: Option<&EmptySpace>,
    density: &DensityKind,
    rays: &[Ray],
    samples: &RaySamples,
    termination: f32,
) -> Array2<f32> {
    let (r, s) = samples.t.dim();
    let mut tau = Array2::zeros((r, s));
    let mut depth = vec![0.0f32; r];
    let mut alive: Vec<usize> = (0..r).collect();
    let tape = Tape::<f32>::new();
    for g0 in (0..s).step_by(COARSE_GROUP) {
        if alive.is_empty() {
            break;
        }
        let k = COARSE_GROUP.min(s - g0);
        let mut geometry = vec![0.0f32; alive.len() * k];
        let (mut x, mut y, mut z, mut live) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (a, &ray) in alive.iter().enumerate() {
            let (o, d) = (rays[ray].origin, rays[ray].dir);
            for i in 0..k {
                let p: Vec3 = o + d * samples.t[[ray, g0 + i]];
                match empty.and_then(|e| e.bound(p)) {
                    Some(b) => geometry[a * k + i] = b,
                    None => {
                        live.push(a * k + i);
                        x.push(p.x);
                        y.push(p.y);
                        z.push(p.z);
                    }
                }
            }
        }
        let mut d = vec![0.0; live.len()];
        if !live.is_empty() {
            sdf.distance_batch(Points::new(&x, &y, &z), &mut d);
        }
        for (&j, &v) in live.iter().zip(&d) {
            geometry[j] = v;
        }
        let delta = Array2::from_shape_fn((alive.len(), k), |(a, i)| samples.delta[[alive[a], g0 + i]]);
        let group = tape.no_grad(|| {
            let g = tape.constant(Array2::from_shape_vec((alive.len(), k), geometry).expect("n x k"));
            density.optical_depth(&g, &tape.constant(delta)).value().clone()
        });
        for (a, &ray) in alive.iter().enumerate() {
            for i in 0..k {
                tau[[ray, g0 + i]] = group[[a, i]];
                depth[ray] += group[[a, i]];
            }
        }
        alive.retain(|&ray| (-depth[ray]).exp() >= termination);
    }
    tau
}

/// The compositing weights `T_i (1 - e^{-tau_i})` of optical depths `tau` (`R x S`), without a tape: what
/// hierarchical sampling places its fine samples by.
pub fn weights(tau: &Array2<f32>) -> Array2<f32> {
    let mut w = Array2::zeros(tau.dim());
    for (row, mut out) in tau.rows().into_iter().zip(w.rows_mut()) {
        let mut depth = 0.0f32;
        for (o, &v) in out.iter_mut().zip(row) {
            *o = (-depth).exp() * -(-v).exp_m1();
            depth += v;
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::ndarray::array;
    use nsr_render::volume::Stratified;
    use nsr_sdf::primitives::Sphere;

    #[test]
    fn the_coarse_pass_keeps_the_band_and_stops_behind_opacity() {
        // Rays from x = -4 along +x through the unit sphere (and one that misses it), VolSDF at the course's values.
        let density = DensityKind::VolSdf { alpha: 10.0, beta: 0.05 };
        let rays: Vec<Ray> =
            [0.0f32, 0.5, 1.5].iter().map(|&y| Ray { origin: Vec3::new(-4.0, y, 0.0), dir: Vec3::x() }).collect();
        let samples = Stratified { n: 128, near: 2.0, far: 6.0 }.centres(3);
        let sel = Selection::coarse(&Sphere::new(Vec3::zeros(), 1.0), None, &density, &rays, &samples, 1e-3, 1e-3);
        let count = |ray: usize| sel.kept.iter().filter(|&&k| k / 128 == ray).count();
        // Kept: VolSDF's tau >= 1e-3 outside the surface, i.e. d <= beta ln(alpha delta / (2 1e-3)) = 0.25 (8 bins
        // of 1/32), then inside until exp(-10 t) < 1e-3, t = 0.69 (22 bins): about 30; none for the miss.
        assert!((26..=34).contains(&count(0)), "{} kept on the central ray", count(0));
        assert!(count(1) > 0 && count(2) == 0, "{} / {}", count(1), count(2));
        // Nothing is kept from the far side of the sphere (t > 4 + 0.7).
        assert!(sel.kept.iter().all(|&k| k / 128 != 0 || samples.t[[0, k % 128]] < 4.8));
    }

    #[test]
    fn keeps_what_matters_and_passes_the_rest() {
        // Ray 0: a faint sample, two dense ones, then samples behind an opaque wall. Ray 1: nothing dense.
        let tau = array![[1e-6, 0.5, 20.0, 0.7, 1e-7], [1e-6, 2e-6, 0.0, 1e-6, 3e-6]];
        let sel = Selection::from_tau(&tau, 1e-4, 1e-3);
        assert_eq!(sel.kept, [1, 2]);
        assert_eq!(sel.per_ray, 2);
        // Ray 0 keeps both slots; ray 1 has two empty ones.
        assert_eq!(sel.slots, [0, 1, 2, 2]);
        assert_eq!(sel.before.row(0).to_vec(), [1e-6, 1e-6]);
        // Passed: everything not kept, the samples behind the wall included.
        assert!((sel.total[[0, 0]] - (1e-6 + 0.7 + 1e-7)).abs() < 1e-7);
        assert!((sel.total[[1, 0]] - 7e-6).abs() < 1e-9);
    }
}
