//! Behaviour of the tape itself: recording, no-grad mode, errors, parameters, Adam.

use ndarray::{Array2, array};
use nsr_autodiff::optim::Adam;
use nsr_autodiff::{Error, ParamSet, Tape, grad, grad_with_seeds};

#[test]
fn no_grad_records_nothing_and_matches_values() {
    let tape = Tape::<f32>::new();
    let x = tape.var(array![[1.0, -2.0], [0.5, 3.0]]);
    let before = tape.len();
    let y = tape.no_grad(|| x.matmul(&x).relu().exp().sum());
    assert_eq!(tape.len(), before, "no-grad mode must not add nodes");
    assert!(!y.is_tracked());
    assert!(tape.is_recording(), "recording restored after no_grad");
    let z = x.matmul(&x).relu().exp().sum();
    assert_eq!(y.item(), z.item());
    assert!(tape.len() > before);
}

#[test]
fn constants_record_nothing() {
    let tape = Tape::<f64>::new();
    let c = tape.constant(array![[1.0, 2.0]]);
    let _ = c.exp().mul(&c).sum();
    assert!(tape.is_empty());
}

#[test]
fn unreachable_input_gets_zeros_and_shared_inputs_accumulate() {
    let tape = Tape::<f64>::new();
    let x = tape.var(array![[2.0, 3.0]]);
    let u = tape.var(Array2::ones((2, 2)));
    // y = sum(x * x + x): dy/dx = 2x + 1.
    let y = x.mul(&x).add(&x).sum();
    let g = grad(&[&y], &[&x, &u], false).unwrap();
    assert_eq!(g[0].value(), &array![[5.0, 7.0]]);
    assert_eq!(g[1].value(), &Array2::<f64>::zeros((2, 2)));
}

#[test]
fn grad_without_create_graph_leaves_untracked_results() {
    let tape = Tape::<f64>::new();
    let x = tape.var(array![[2.0]]);
    let y = x.square().sum();
    let n = tape.len();
    let [g] = grad(&[&y], &[&x], false).unwrap().try_into().unwrap();
    assert!(!g.is_tracked());
    assert_eq!(tape.len(), n, "a plain backward pass records nothing");
    let [g2] = grad(&[&y], &[&x], true).unwrap().try_into().unwrap();
    assert!(g2.is_tracked());
}

#[test]
fn errors_are_reported() {
    let tape = Tape::<f64>::new();
    let x = tape.var(array![[1.0, 2.0]]);
    assert!(matches!(grad(&[&x], &[&x], false), Err(Error::NonScalarOutput { index: 0, .. })));
    assert!(matches!(grad_with_seeds(&[&x], vec![Array2::ones((2, 1))], &[&x], false), Err(Error::SeedShape { .. })));
    let other = Tape::<f64>::new().var(array![[1.0]]);
    assert!(matches!(grad(&[&x.sum()], &[&other], false), Err(Error::ForeignTape)));
    // A seed turns a vector output into a vector-Jacobian product.
    let y = x.square();
    let g = grad_with_seeds(&[&y], vec![array![[1.0, 10.0]]], &[&x], false).unwrap();
    assert_eq!(g[0].value(), &array![[2.0, 40.0]]);
}

#[test]
fn params_accumulate_and_zero() {
    let mut ps = ParamSet::<f64>::new();
    ps.add("w", array![[1.0, 2.0]]).unwrap();
    ps.add("b", array![[0.5]]).unwrap();
    assert!(matches!(ps.add("w", array![[0.0]]), Err(Error::DuplicateParam(_))));
    assert!(matches!(ps.set("w", array![[0.0]]), Err(Error::ParamShape { .. })));
    assert!(matches!(ps.get("nope"), Err(Error::UnknownParam(_))));
    for _ in 0..2 {
        let tape = Tape::new();
        let v = ps.leaves(&tape);
        let y = v[0].mul(&v[1]).sum();
        let g = grad(&[&y], &v.iter().collect::<Vec<_>>(), false).unwrap();
        ps.accumulate(&g);
    }
    assert_eq!(ps.get("w").unwrap().grad(), &array![[1.0, 1.0]]);
    assert_eq!(ps.get("b").unwrap().grad(), &array![[6.0]]);
    ps.zero_grad();
    assert_eq!(ps.get("b").unwrap().grad(), &array![[0.0]]);
    assert_eq!(ps.numel(), 3);
}

#[test]
fn adam_first_step_moves_by_lr() {
    // With bias correction the first Adam step is lr * g / (|g| + eps) = lr * sign(g).
    let mut ps = ParamSet::<f64>::new();
    ps.add("p", array![[1.0, -1.0, 0.0]]).unwrap();
    let tape = Tape::new();
    let v = ps.leaves(&tape);
    let y = v[0].scale(3.0).sum().add(&v[0].square().sum());
    let g = grad(&[&y], &[&v[0]], false).unwrap();
    drop(v);
    ps.accumulate(&g);
    let mut adam = Adam::new(0.1);
    adam.step(&mut ps);
    let p = ps.get("p").unwrap().value();
    // Gradients 5, 1, 3 (all positive): every entry moves down by 0.1 (to within eps/|g|).
    for (a, b) in p.iter().zip([0.9, -1.1, -0.1]) {
        assert!((a - b).abs() < 1e-8, "{a} vs {b}");
    }
    assert_eq!(adam.steps(), 1);
}

#[test]
fn sparse_adam_leaves_untouched_rows_and_their_moments_alone() {
    // Two identical tables, one dense, one sparse; step 1 touches rows 0 and 2, step 2 only row 0. The sparse
    // table's row 2 keeps its step-1 value after step 2 (its moments were not decayed), the dense one's moves on
    // its momentum; the rows both touch move identically, and row 1 (never touched) never moves in the sparse one.
    let mut ps = ParamSet::<f64>::new();
    ps.add("dense", Array2::ones((3, 2))).unwrap();
    ps.add_sparse("sparse", Array2::ones((3, 2))).unwrap();
    assert!(!ps.at(0).is_sparse() && ps.at(1).is_sparse());
    let mut adam = Adam::new(0.1);
    let mut snapshots = Vec::new();
    for touched in [vec![0usize, 2], vec![0]] {
        ps.zero_grad();
        for p in ps.iter_mut() {
            for &r in &touched {
                p.grad_mut().row_mut(r).fill(0.5 + r as f64);
            }
        }
        adam.step(&mut ps);
        snapshots.push((ps.at(0).value().clone(), ps.at(1).value().clone()));
    }
    let (dense, sparse) = &snapshots[1];
    assert_eq!(dense.row(0), sparse.row(0));
    assert_eq!(sparse.row(2), snapshots[0].1.row(2), "an untouched row keeps its value");
    assert!(dense.row(2)[0] < snapshots[0].0.row(2)[0], "dense Adam moves it on momentum");
    assert_eq!(sparse.row(1), array![1.0, 1.0]);
}

#[test]
fn norm_at_origin_is_finite() {
    let tape = Tape::<f32>::new();
    let x = tape.var(array![[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]]);
    let n = x.norm(1);
    assert_eq!(n.value(), &array![[0.0], [5.0]]);
    let [g] = grad(&[&n.sum()], &[&x], true).unwrap().try_into().unwrap();
    assert_eq!(g.value(), &array![[0.0, 0.0, 0.0], [0.6, 0.8, 0.0]]);
    let [h] = grad(&[&g.sum()], &[&x], false).unwrap().try_into().unwrap();
    assert!(h.value().iter().all(|v| v.is_finite()));
}

#[test]
fn large_elementwise_ops_take_the_parallel_path() {
    // 2^16 elements is above the parallel threshold; results must equal the serial map.
    let tape = Tape::<f32>::new();
    let x = Array2::from_shape_fn((256, 256), |(i, j)| (i as f32 - j as f32) * 0.01);
    let v = tape.var(x.clone());
    let y = v.sigmoid().mul(&v);
    let expect = x.mapv(|a| a / (1.0 + (-a).exp()));
    let err = y.value().iter().zip(expect.iter()).fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
    assert!(err < 1e-6, "{err}");
}
