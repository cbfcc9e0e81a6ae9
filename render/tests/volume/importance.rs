//! Hierarchical importance sampling.

use crate::common::*;
use nsr_autodiff::Tape;
use nsr_autodiff::ndarray::Array2;
use nsr_render::Ray;
use nsr_render::volume::{
    DensityKind, RaySamples, SdfField, Stratified, VolumeSettings, importance, render_batch, render_rays,
};
use nsr_sdf::Vec3;
use nsr_sdf::primitives::Sphere;
use rand::SeedableRng;
use rand::rngs::StdRng;

/// The fine depths of each ray: `merged` minus `coarse` (both sorted; the merge puts a coarse depth first on ties).
fn fine_of(merged: &RaySamples, coarse: &RaySamples) -> Vec<Vec<f32>> {
    (0..merged.rays())
        .map(|r| {
            let mut c = coarse.t.row(r).to_vec().into_iter().peekable();
            let mut fine = Vec::new();
            for &t in merged.t.row(r) {
                if c.peek() == Some(&t) {
                    c.next();
                } else {
                    fine.push(t);
                }
            }
            fine
        })
        .collect()
}

/// The weights of the unit sphere along `rays` at the `coarse` samples (the training path, recording nothing).
fn coarse_weights(kind: DensityKind, rays: &[Ray], coarse: &RaySamples) -> Array2<f32> {
    let field = SdfField::new(Sphere::new(Vec3::zeros(), 1.0), [1.0; 3], f32::INFINITY);
    let tape = Tape::<f32>::new();
    tape.no_grad(|| render_batch(&tape, &field, &kind, rays, coarse, [0.0; 3]).composited.weights.value().clone())
}

#[test]
fn fine_samples_fall_where_the_coarse_weight_is() {
    let rays = parallel_rays(&[0.0, 0.4, 0.8, 0.95]);
    let kind = DensityKind::VolSdf { alpha: 50.0, beta: 0.02 };
    let coarse = Stratified { n: 64, near: NEAR, far: FAR }.centres(rays.len());
    let w = coarse_weights(kind, &rays, &coarse);
    let n_fine = 64;
    let det = fine_of(&importance(&coarse, &w, n_fine, NEAR, FAR, None), &coarse);
    let mut rng = StdRng::seed_from_u64(3);
    let jit = fine_of(&importance(&coarse, &w, n_fine, NEAR, FAR, Some(&mut rng)), &coarse);
    for r in 0..rays.len() {
        assert_eq!((det[r].len(), jit[r].len()), (n_fine, n_fine));
        // The bins holding the central 99% of the weight: from the one where the cumulative weight passes 0.5%
        // of the total to the one where it passes 99.5%. Sample i's weight is spread over the stretches on either
        // side of t_i, so the padded mass below t_{first-1} is at most the weight of samples before `first`
        // (<= 0.5%) plus the 1e-5 padding, and likewise above t_{last+1}.
        let cum: Vec<f32> = w
            .row(r)
            .iter()
            .scan(0.0, |a, &x| {
                *a += x;
                Some(*a)
            })
            .collect();
        let total = *cum.last().unwrap();
        let first = cum.iter().position(|&c| c > 0.005 * total).unwrap();
        let last = cum.iter().position(|&c| c >= 0.995 * total).unwrap();
        let lo = if first > 0 { coarse.t[[r, first - 1]] } else { NEAR };
        let hi = if last + 1 < 64 { coarse.t[[r, last + 1]] } else { FAR };
        // Deterministic quantiles are (k + 1/2) / 64 of the padded mass, from 0.0078 to 0.9922: inside
        // [0.005, 0.995] with room for the padding's 1e-5 / total share and f32 rounding of the cumulative sums.
        assert!(det[r].iter().all(|&t| t >= lo && t <= hi), "ray {r}: fine {:?} outside [{lo}, {hi}]", det[r]);
        // Jittered quantiles (k + v) / 64 lie in [1/64, 63/64] except for the first and last stratum.
        let inner = &jit[r][1..n_fine - 1];
        assert!(inner.iter().all(|&t| t >= lo && t <= hi), "ray {r}: jittered fine samples outside [{lo}, {hi}]");
        let bins = last - first + 1;
        eprintln!(
            "ray {r}: 99% of the weight in {bins} coarse bins; all fine samples in them and their neighbours, [{lo:.3}, {hi:.3}]"
        );
    }
    // A ray with no weight at all: the padding alone places the fine samples uniformly in depth.
    let empty = importance(&coarse.select_rays(&[0]), &Array2::zeros((1, 64)), 8, NEAR, FAR, None);
    let fine = &fine_of(&empty, &coarse.select_rays(&[0]))[0];
    let expect: Vec<f32> = (0..8).map(|k| NEAR + (FAR - NEAR) * (k as f32 + 0.5) / 8.0).collect();
    // Uniform over [near, far] (the padding is spread by length); f32 rounding of the cumulative masses.
    assert!(fine.iter().zip(&expect).all(|(a, b)| (a - b).abs() < 1e-4), "{fine:?} vs {expect:?}");
}

#[test]
fn coarse_plus_fine_renders_closer_to_the_reference_than_coarse_alone() {
    let rays = camera_rays(1.5);
    let kind = DensityKind::VolSdf { alpha: 50.0, beta: 0.01 };
    let field = SdfField::new(Sphere::new(Vec3::zeros(), 1.0), [1.0; 3], kind.margin(1e-7, FAR - NEAR).unwrap());
    let render = |n, n_importance| {
        let set = VolumeSettings { n_importance, background: [0.0, 0.0, 1.0], ..settings(kind, n) };
        render_rays(&field, &rays, &set)
    };
    let reference = render(2048, 0);
    let mean_err = |out: &nsr_render::volume::VolumeRays| {
        let e: f64 = (0..rays.len())
            .map(|k| {
                (out.colour[k] - reference.colour[k]).amax() as f64 + (out.depth[k] - reference.depth[k]).abs() as f64
            })
            .sum();
        e / rays.len() as f64
    };
    let coarse = mean_err(&render(32, 0));
    let same_count = mean_err(&render(64, 0));
    let hierarchical = mean_err(&render(32, 32));
    eprintln!(
        "mean |colour| + |depth| error against 2048 stratified samples: coarse 32 {coarse:.2e}, stratified 64 \
         {same_count:.2e}, 32 + 32 importance {hierarchical:.2e}"
    );
    assert!(hierarchical < coarse, "importance sampling did not help: {hierarchical} vs {coarse}");
    assert!(hierarchical < same_count, "importance sampling no better than as many stratified samples");
}
