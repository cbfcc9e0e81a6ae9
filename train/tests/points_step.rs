//! The fused training step against the generic tape on the same batch: same losses, same gradients.

use nsr_autodiff::ndarray::Array2;
use nsr_train::model::{Init, NetworkConfig, SdfNetwork};
use nsr_train::points::{Batch, LossWeights, fused_step, pretrain_step, tape_step};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn network(skips: Vec<usize>, seed: u64) -> SdfNetwork {
    let cfg =
        NetworkConfig { harmonic_freqs: 3, hidden_layers: 3, hidden_width: 24, skips, ..NetworkConfig::spec_points() };
    SdfNetwork::new(cfg, Init::Geometric { radius: 0.8 }, &mut Pcg64::seed_from_u64(seed)).unwrap()
}

fn points(rng: &mut Pcg64, n: usize, half: f32) -> Array2<f32> {
    Array2::from_shape_simple_fn((n, 3), || rng.random_range(-half..half))
}

fn unit_rows(a: &Array2<f32>) -> Array2<f32> {
    let mut out = a.clone();
    for mut r in out.outer_iter_mut() {
        let n = r.dot(&r).sqrt();
        r.mapv_inplace(|v| v / n);
    }
    out
}

/// Both paths sum the same f32 products in different orders over <= 128-term dot products and batch means;
/// relative to the largest gradient entry of a tensor that is a few hundred ulps at most.
const REL_TOL: f32 = 2e-4;

fn assert_same_grads(a: &SdfNetwork, b: &SdfNetwork) {
    for (p, q) in a.params.iter().zip(b.params.iter()) {
        let scale = p.grad().iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-12);
        let err = p.grad().iter().zip(q.grad().iter()).fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
        assert!(err <= REL_TOL * scale, "{}: max difference {err} against scale {scale}", p.name());
    }
}

#[test]
fn fused_step_equals_tape_step() {
    // The last case spans several of the fused step's parts (row blocks that ask for their cotangents separately),
    // with the cloud's rows (normal term) and the random rows meeting inside one.
    for (skips, with_normals, n_s, n_r) in
        [(vec![], false, 37, 53), (vec![2], false, 37, 53), (vec![], true, 37, 53), (vec![], true, 300, 530)]
    {
        let mut rng = Pcg64::seed_from_u64(7);
        let surface = points(&mut rng, n_s, 1.0);
        let normals = unit_rows(&surface);
        let random = points(&mut rng, n_r, 2.0);
        let weights = LossWeights { inter: 0.1, eikonal: 0.02, normal: if with_normals { 0.5 } else { 0.0 } };
        let batch =
            Batch { surface: surface.view(), normals: with_normals.then(|| normals.view()), random: random.view() };
        let (mut a, mut b) = (network(skips.clone(), 3), network(skips.clone(), 3));
        let la = tape_step(&mut a, &batch, &weights);
        let lb = fused_step(&mut b, &batch, &weights);
        for (x, y, name) in
            [(la.total, lb.total, "total"), (la.eikonal, lb.eikonal, "eikonal"), (la.normal, lb.normal, "normal")]
        {
            assert!((x - y).abs() <= 1e-5 * x.abs().max(1.0), "{name} loss: tape {x}, fused {y} (skips {skips:?})");
        }
        assert!(la.surface > 0.0 && la.inter > 0.0 && la.eikonal > 0.0);
        assert_eq!(with_normals, la.normal > 0.0);
        assert_same_grads(&a, &b);
    }
}

#[test]
fn fused_pretraining_equals_tape_pretraining() {
    let mut rng = Pcg64::seed_from_u64(9);
    let x = points(&mut rng, 41, 3.0);
    let mut a = network(vec![], 5);
    let mut b = network(vec![], 5);
    b.config.activation = nsr_train::model::Activation::Softplus { beta: 1e6 };
    // Softplus with a huge beta is ReLU to f32 precision away from 0, but takes the tape path.
    let la = pretrain_step(&mut a, x.view());
    let lb = pretrain_step(&mut b, x.view());
    assert!((la - lb).abs() <= 1e-4 * la.max(1.0), "fused {la} vs tape {lb}");
    assert_same_grads(&a, &b);
}
