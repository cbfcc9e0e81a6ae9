//! The ReLU MLP op ([`nsr_autodiff::relu_mlp`]) against the op-by-op tape network: first order
//! on every SIMD kernel this CPU can run (each selected explicitly) over 1, 2 and the default
//! number of threads (`relu_mlp_portable.rs` runs the portable kernel); second order through
//! the recorded backward; `f64` taking the op-by-op path; and the image-training chain (an
//! encoding, a trunk, a colour head, a sigmoid and an MSE on one tape).

#[path = "relu_mlp_support/mod.rs"]
mod support;

#[test]
fn op_matches_tape() {
    for kernel in support::kernels_like_tape() {
        support::run_all(kernel);
    }
}

#[test]
fn op_matches_tape_on_one_and_two_workers() {
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for kernel in support::kernels_like_tape() {
            pool.install(|| support::run_all(kernel));
        }
    }
}

use ndarray::Array2;
use nsr_autodiff::ops::relu_mlp_ops;
use nsr_autodiff::{Real, Tape, Var, concat, grad, relu_mlp};
use support::{Net, Rng};

/// An op that builds a ReLU MLP on the tape (the op or the op-by-op network).
type MlpFn<T> = fn(&Var<T>, &[Var<T>], &[usize]) -> Var<T>;

/// First-order gradients with `create_graph`, then the gradients of a function of them
/// (`sum(C dx) + sum(dx^2) + sum(D dW_0)`), with respect to `x` and every parameter: all as
/// plain arrays.
fn second_order<T: Real>(
    mlp: MlpFn<T>,
    net: &[Array2<T>],
    skips: &[usize],
    x: &Array2<T>,
    a: &Array2<T>,
) -> Vec<Array2<T>> {
    let tape = Tape::new();
    let xv = tape.var(x.clone());
    let p: Vec<Var<T>> = net.iter().map(|w| tape.var(w.clone())).collect();
    let wrt: Vec<&Var<T>> = std::iter::once(&xv).chain(&p).collect();
    let y = mlp(&xv, &p, skips);
    let l1 = y.mul(&tape.constant(a.clone())).sum();
    let first = grad(&[&l1], &wrt, true).unwrap();
    let (dx, dw0) = (&first[0], &first[1]);
    let c = tape.constant(dx.value().mapv(|v| v.sin()));
    let d = tape.constant(dw0.value().mapv(|v| v.cos()));
    let l2 = dx.mul(&c).sum().add(&dx.square().sum()).add(&dw0.mul(&d).sum());
    let second = grad(&[&l2], &wrt, false).unwrap();
    first.iter().chain(&second).map(|v| v.value().clone()).collect()
}

#[test]
fn second_order_through_the_op_is_the_tape_networks() {
    // With the tape recording, the op's backward rule is the op-by-op network's backward,
    // created in the same order: the first-order gradients and the gradients of a function of
    // them must come out bit for bit as the op-by-op network's.
    let mut rng = Rng::new(11);
    let cases: [(&[usize], usize, &[usize]); 3] = [(&[37, 45], 3, &[1]), (&[33, 29, 31], 129, &[2, 3]), (&[], 1, &[])];
    for (hidden, outputs, skips) in cases {
        let net = Net::new(&mut rng, 9, hidden, outputs, skips);
        let x = rng.array((300, 9), -1.0, 1.0);
        let a = rng.array((300, outputs), -1.0, 1.0);
        let fused: MlpFn<f32> = relu_mlp;
        let ops: MlpFn<f32> = relu_mlp_ops;
        let got = second_order(fused, &net.params, skips, &x, &a);
        let want = second_order(ops, &net.params, skips, &x, &a);
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert_eq!(g, w, "hidden {hidden:?} -> {outputs}: result {i} differs from the op-by-op network's");
        }
        assert!(
            want[net.params.len() + 2..].iter().any(|w| w.iter().any(|&v| v != 0.0)),
            "vacuous: no second-order term"
        );
    }
}

#[test]
fn f64_takes_the_op_by_op_network() {
    // The hook's default: an f64 caller (a gradient check) runs the network's definition.
    let mut rng = Rng::new(5);
    let net = Net::new(&mut rng, 6, &[8, 7], 3, &[1]);
    let params: Vec<Array2<f64>> = net.params.iter().map(|w| w.mapv(f64::from)).collect();
    let x = rng.array((20, 6), -1.0, 1.0).mapv(f64::from);
    let count = |mlp: MlpFn<f64>| {
        let tape = Tape::new();
        let p: Vec<Var<f64>> = params.iter().map(|w| tape.var(w.clone())).collect();
        let y = mlp(&tape.var(x.clone()), &p, &[1]);
        (tape.len(), y.value().clone())
    };
    assert_eq!(count(relu_mlp), count(relu_mlp_ops));
    let a = rng.array((20, 3), -1.0, 1.0).mapv(f64::from);
    assert_eq!(second_order(relu_mlp, &params, &[1], &x, &a), second_order(relu_mlp_ops, &params, &[1], &x, &a));
}

/// A stand-in for image training on one tape: points encoded (sin, cos), a trunk to a
/// geometry value and a feature, a colour head on the feature, a sigmoid, an MSE against target
/// colours plus a geometry term; gradients of every parameter and the points, first order.
fn image_loss(
    mlp: MlpFn<f32>,
    trunk: &Net,
    colour: &Net,
    points: &Array2<f32>,
    target: &Array2<f32>,
) -> Vec<Array2<f32>> {
    let tape = Tape::new();
    let pts = tape.var(points.clone());
    let pt: Vec<Var<f32>> = trunk.params.iter().map(|w| tape.var(w.clone())).collect();
    let pc: Vec<Var<f32>> = colour.params.iter().map(|w| tape.var(w.clone())).collect();
    let s = pts.scale(3.0);
    let encoded = concat(&[&pts, &s.sin(), &s.cos()], 1);
    let out = mlp(&encoded, &pt, &trunk.skips);
    let (geometry, feature) = (out.slice(1, 0, 1), out.slice(1, 1, out.shape().1));
    let rgb = mlp(&feature, &pc, &colour.skips).sigmoid();
    let mse = rgb.sub(&tape.constant(target.clone())).square().mean();
    let loss = mse.add(&geometry.abs().mean().scale(0.1));
    let wrt: Vec<&Var<f32>> = std::iter::once(&pts).chain(&pt).chain(&pc).collect();
    let mut all = vec![loss.value().clone()];
    all.extend(grad(&[&loss], &wrt, false).unwrap().iter().map(|v| v.value().clone()));
    all
}

#[test]
fn image_training_chain_matches_tape() {
    // Trunk 9 -> 2 x 40 -> 1 + 16 with a skip, colour head 16 -> 2 x 24 -> 3: the colour head's
    // input cotangent flows back into the trunk through the feature, the geometry's through the
    // same output. Each op was held entry by entry to the support module's bound; through the
    // chain its magnitudes are not at hand, so this compares norm-wise: a gradient entry is a
    // sum m = N + sum k ~ 2130 terms deep, within 2 lambda sqrt(m) u of its magnitude (lambda =
    // 8), which exceeds the largest entry by at most ~sqrt(N) (terms of random sign): max |a - b|
    // <= 16 sqrt(m N) u max |b| = 2e-3 max |b| (measured: 3e-6), against a cotangent dropped or
    // misrouted between the heads, which moves the trunk's gradients by O(1).
    let mut rng = Rng::new(13);
    let trunk = Net::new(&mut rng, 9, &[40, 40], 17, &[1]);
    let colour = Net::new(&mut rng, 16, &[24, 24], 3, &[]);
    let points = rng.array((2000, 3), -1.0, 1.0);
    let target = rng.array((2000, 3), 0.0, 1.0);
    let got = image_loss(relu_mlp, &trunk, &colour, &points, &target);
    let want = image_loss(relu_mlp_ops, &trunk, &colour, &points, &target);
    let tol = 16.0 * (2130.0f32 * 2000.0).sqrt() * f32::EPSILON / 2.0;
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        let scale = w.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let err = g.iter().zip(w).fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        eprintln!("result {i}: err {:.2e} of {scale:.2e}", err);
        assert!(scale > 0.0, "result {i}: vacuous (all zeros)");
        assert!(err <= tol * scale, "result {i}: {err:e} > {tol:e} x {scale:e}");
    }
}
