//! Hierarchical importance sampling: more samples where a coarse pass found the ray's weight.
//!
//! The coarse pass's weights `w_i` (no gradient) define a piecewise-constant density along each ray. Sample `i`'s
//! density was measured at `t_i`, and a surface that made it large lies on either side of `t_i` (for a sharp
//! VolSDF surface, between the last sample outside and the first inside, i.e. *before* the sample that holds the
//! weight), so each `w_i` is spread evenly over the two stretches next to it: the stretch `[t_{i-1}, t_i]`
//! between consecutive samples (with `t_{-1} = near`, `t_S = far`) gets mass `(w_{i-1} + w_i) / 2`, uniform over
//! it. A padding of a 1e-5 share of the ray, spread by length over `[near, far]`, keeps the inverse CDF defined
//! on rays with no weight (there the fine samples are uniform in depth) and is small enough to leave the fine
//! samples where the weight is.
//!
//! `n_fine` depths are drawn by inverse-CDF sampling at stratified quantiles `u_k = (k + v_k) / n_fine`, `v_k` the
//! stratum centre 1/2 (evaluation) or uniform in `[0, 1)` (training): stratifying the quantiles, as in the coarse
//! pass, spreads the samples over the whole weight instead of letting them clump as independent draws do. The
//! fine depths are merged with the coarse ones, sorted, and get fresh deltas ([`RaySamples::from_depths`]).

use super::sampler::RaySamples;
use nsr_autodiff::ndarray::{Array2, ArrayViewMut1};
use rand::{Rng, RngCore};

/// Weight added to each ray's coarse weights, spread over `[near, far]` by length.
const PAD: f32 = 1e-5;

/// `n_fine` more depths per ray drawn from the coarse `weights` (`R x S`, as `coarse`) over `[near, far]`, merged
/// with the coarse depths and sorted. Quantiles are jittered from `rng` when it is given, else at the centres of
/// their strata.
pub fn importance(
    coarse: &RaySamples,
    weights: &Array2<f32>,
    n_fine: usize,
    near: f32,
    far: f32,
    mut rng: Option<&mut dyn RngCore>,
) -> RaySamples {
    assert_eq!(coarse.t.dim(), weights.dim(), "importance: weights must match the coarse samples");
    let (rays, s) = coarse.t.dim();
    let mut merged = Array2::<f32>::zeros((rays, s + n_fine));
    let mut fine = vec![0.0f32; n_fine];
    // Stretch k is [edge[k], edge[k + 1]]: near, the coarse depths, far.
    let mut edge = vec![0.0f32; s + 2];
    let mut mass = vec![0.0f32; s + 1];
    let pad = if far > near { PAD / (far - near) } else { 0.0 };
    for r in 0..rays {
        let (t, w) = (coarse.t.row(r), weights.row(r));
        edge[0] = near;
        edge[1..=s].iter_mut().zip(t).for_each(|(e, &v)| *e = v);
        edge[s + 1] = far;
        let w_at = |i: usize| if (1..=s).contains(&i) { w[i - 1].max(0.0) } else { 0.0 };
        for (k, m) in mass.iter_mut().enumerate() {
            *m = 0.5 * (w_at(k) + w_at(k + 1)) + pad * (edge[k + 1] - edge[k]).max(0.0);
        }
        let total: f32 = mass.iter().sum();
        // Walk the strata and the stretches together: the quantiles increase, so each is found after the last.
        let (mut k, mut below) = (0usize, 0.0f32);
        for (j, out) in fine.iter_mut().enumerate() {
            let v = match rng.as_deref_mut() {
                Some(rng) => rng.random::<f32>(),
                None => 0.5,
            };
            let u = total * (j as f32 + v) / n_fine as f32;
            while k < s && below + mass[k] <= u {
                below += mass[k];
                k += 1;
            }
            let frac = if mass[k] > 0.0 { ((u - below) / mass[k]).clamp(0.0, 1.0) } else { 0.5 };
            *out = (edge[k] + frac * (edge[k + 1] - edge[k])).clamp(near, far);
        }
        merge(&edge[1..=s], &fine, merged.row_mut(r));
    }
    RaySamples::from_depths(merged, far)
}

/// Merges two increasing sequences into `out`.
fn merge(a: &[f32], b: &[f32], mut out: ArrayViewMut1<'_, f32>) {
    let (mut i, mut j) = (0, 0);
    for o in out.iter_mut() {
        let take_a = j >= b.len() || (i < a.len() && a[i] <= b[j]);
        *o = if take_a { a[i] } else { b[j] };
        if take_a {
            i += 1;
        } else {
            j += 1;
        }
    }
}
