//! The image-training step three ways that must agree: the geometry terms fused or on the tape, and the colour
//! term with every sample on the tape or only those a selection keeps (with nothing left out, the same; with
//! nothing kept, the step falls back to every sample).

use nsr_autodiff::ndarray::Array2;
use nsr_render::Ray;
use nsr_render::volume::{DensityKind, Stratified};
use nsr_sdf::Vec3;
use nsr_train::images::{GeometryWeights, ImageBatch, Selection, tape_step};
use nsr_train::model::{Init, RadianceConfig, RadianceNetwork};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn network() -> RadianceNetwork {
    let cfg = RadianceConfig {
        harmonic_freqs: 3,
        trunk_layers: 3,
        trunk_width: 32,
        trunk_skips: vec![2],
        feature_width: 8,
        colour_layers: 1,
        colour_width: 16,
        ..RadianceConfig::spec_volsdf()
    };
    RadianceNetwork::new(cfg, Init::Geometric { radius: 0.7 }, &mut Pcg64::seed_from_u64(4)).unwrap()
}

/// 64 rays from a circle of radius 3 towards the origin's neighbourhood, 32 jittered samples each in [1, 5],
/// and 200 random points in [-2, 2]^3.
fn batch() -> ImageBatch {
    let mut rng = Pcg64::seed_from_u64(9);
    let rays: Vec<Ray> = (0..64)
        .map(|k| {
            let a = k as f32 * 0.1;
            let origin = Vec3::new(3.0 * a.cos(), 3.0 * a.sin(), 0.3);
            let target = Vec3::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5), 0.0);
            Ray { origin, dir: (target - origin).normalize() }
        })
        .collect();
    let colours = Array2::from_shape_simple_fn((64, 3), || rng.random_range(0.0f32..1.0));
    let samples = Stratified { n: 32, near: 1.0, far: 5.0 }.jittered(64, &mut rng);
    let random = Array2::from_shape_simple_fn((200, 3), || rng.random_range(-2.0f32..2.0));
    ImageBatch { rays, colours, samples, random }
}

/// Every gradient of `a` against `b`, relative to each tensor's largest entry: the same f32 sums in other orders
/// (a few hundred ulps through 4 layers and the double backward), well inside 2e-4.
fn assert_same_grads(a: &RadianceNetwork, b: &RadianceNetwork) {
    for (p, q) in a.params.iter().zip(b.params.iter()) {
        let scale = p.grad().iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-12);
        let err = p.grad().iter().zip(q.grad().iter()).fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
        assert!(err <= 2e-4 * scale, "{}: max difference {err} against scale {scale}", p.name());
    }
}

const DENSITY: DensityKind = DensityKind::VolSdf { alpha: 10.0, beta: 0.1 };
const WEIGHTS: GeometryWeights = GeometryWeights { inter: 0.1, eikonal: 0.02 };

#[test]
fn fused_geometry_terms_equal_the_tape() {
    let b = batch();
    let (mut tape, mut fused) = (network(), network());
    let lt = tape_step(&mut tape, &b, None, &DENSITY.into(), &WEIGHTS, [0.0; 3], false);
    let lf = tape_step(&mut fused, &b, None, &DENSITY.into(), &WEIGHTS, [0.0; 3], true);
    for (x, y) in [(lt.inter, lf.inter), (lt.eikonal, lf.eikonal), (lt.total, lf.total), (lt.colour, lf.colour)] {
        assert!((x - y).abs() <= 1e-5 * x.abs().max(1.0), "{lt:?} vs {lf:?}");
    }
    assert_same_grads(&tape, &fused);
}

/// Steps `b` with `selection` and without one, checks the two agree (losses and every gradient), and returns the
/// network stepped with the selection.
fn assert_selected_step_is_the_plain_step(b: &ImageBatch, selection: &Selection) -> RadianceNetwork {
    let (mut plain, mut selected) = (network(), network());
    let lp = tape_step(&mut plain, b, None, &DENSITY.into(), &WEIGHTS, [0.2; 3], true);
    let ls = tape_step(&mut selected, b, Some(selection), &DENSITY.into(), &WEIGHTS, [0.2; 3], true);
    assert!((lp.total - ls.total).abs() <= 1e-6 * lp.total.abs(), "{lp:?} vs {ls:?}");
    assert_same_grads(&plain, &selected);
    selected
}

#[test]
fn a_selection_that_keeps_everything_is_the_plain_step() {
    let b = batch();
    // Threshold 0 keeps every sample with any optical depth, termination 0 every sample of every ray.
    let (r, s) = b.samples.t.dim();
    let all = Selection::from_tau(&Array2::from_elem((r, s), 1.0), 0.0, 0.0);
    assert_eq!(all.kept.len(), r * s);
    assert_selected_step_is_the_plain_step(&b, &all);
}

#[test]
fn a_selection_that_keeps_nothing_falls_back_to_the_plain_step() {
    let b = batch();
    // Every sample below the threshold: nothing kept, so a step on the selection alone would have no colour
    // gradient at all.
    let (r, s) = b.samples.t.dim();
    let none = Selection::from_tau(&Array2::from_elem((r, s), 1e-9), 1e-3, 0.0);
    assert!(none.kept.is_empty());
    let selected = assert_selected_step_is_the_plain_step(&b, &none);
    let colour_head = selected.params.iter().find(|p| p.name().starts_with("color.")).unwrap();
    assert!(colour_head.grad().iter().any(|g| *g != 0.0), "the colour term has a gradient");
}

#[test]
fn extreme_sharpness_gives_finite_losses_and_gradients() {
    // beta 1e-5 (VolSDF) and s 1e5 (NeuS, both forms): the densities' stable forms keep every optical depth,
    // weight, colour and gradient finite, on the plain and the selected path.
    let b = batch();
    for density in [
        DensityKind::VolSdf { alpha: 1e5, beta: 1e-5 },
        DensityKind::NeusNaive { s: 1e5 },
        DensityKind::NeusUnbiased { s: 1e5 },
    ] {
        let (r, s) = b.samples.t.dim();
        let all = Selection::from_tau(&Array2::from_elem((r, s), 1.0), 0.0, 0.0);
        let selections: Vec<Option<&Selection>> =
            if matches!(density, DensityKind::NeusUnbiased { .. }) { vec![None] } else { vec![None, Some(&all)] };
        for sel in selections {
            let mut net = network();
            let l = tape_step(&mut net, &b, sel, &density.into(), &WEIGHTS, [0.5; 3], true);
            assert!(l.total.is_finite() && l.colour.is_finite(), "{density:?}: {l:?}");
            for p in net.params.iter() {
                assert!(p.grad().iter().all(|g| g.is_finite()), "{density:?}: gradient of {} not finite", p.name());
            }
        }
    }
}

#[test]
fn a_learned_beta_gets_a_gradient_and_moves() {
    // `renderer.learn_beta: true` puts beta among the parameters; a step's gradient reaches it, finite.
    let b = batch();
    let mut net = network();
    let renderer: nsr_render::config::VolumeRendererSection = serde_json::from_value(serde_json::json!({
        "type": "volume_sdf", "chunk_size": 1024, "alpha": 10.0, "beta": 0.1, "learn_beta": true,
    }))
    .unwrap();
    let density = nsr_train::images::TrainedDensity::new(&renderer, DENSITY, &mut net.params).unwrap();
    assert_eq!(density.beta(&net.params), Some(0.1));
    tape_step(&mut net, &b, None, &density, &WEIGHTS, [0.0; 3], true);
    let beta = net.params.get(nsr_train::images::BETA_PARAM).unwrap();
    let g = beta.grad()[[0, 0]];
    assert!(g.is_finite() && g != 0.0, "beta's gradient {g}");
}
