use crate::fused::{self, ReluMlp};
use crate::gemm::Kernel;
use crate::tape::Ctx;
use crate::{Real, Var, concat};
use ndarray::{Array2, CowArray, Ix2};

/// A ReLU MLP, `y = MLP(x)`: layers `l = 0..n` with `params = [W_0, b_0, W_1, b_1, ...]`
/// (`W_l` `in x out`, `b_l` `1 x out`), `z_l = x_l W_l + b_l`, ReLU on every hidden layer, the
/// last linear with any output width; a layer `l` in `skips` (`1 <= l < n`) takes `x_l =
/// [h_{l-1}, x]` (hidden first), as [`fused::ReluMlp`] and the toolkit's `Mlp` do. The network
/// is defined once, by [`relu_mlp_ops`]; this is a way of evaluating it:
/// - `f32` ([`Real::relu_mlp`]) records **one** node whose inputs are `x` and every weight and
///   bias ([`relu_mlp_fused`]): its forward and its first-order backward run on the packed GEMM
///   kernels, chunked so activations stay in cache ([`fused::values`], [`fused::vjp`]);
/// - `f64` (gradient checks) records the op-by-op network itself.
///
/// Derivative, with `delta_n = g`, masks `m_l = [h_l > 0]`: `dW_l = x_l^T delta_l`, `db_l =
/// colsum(delta_l)`, `delta_{l-1} = (delta_l W_l^T)[.., hidden] m_{l-1}`, and `dx` sums
/// `(delta_l W_l^T)[.., features]` over layer 0 and the skip layers. When the backward pass is
/// recorded (`grad(.., create_graph = true)`: the gradient will be differentiated again) the
/// node's rule is the op-by-op network's backward instead, built from `linear`, `concat` and
/// their derivatives on the node's inputs, so every higher derivative is the generic path's.
///
/// # Panics
/// If the shapes do not chain, a bias is not `1 x out`, or a skip index is outside `1..n`.
pub fn relu_mlp<T: Real>(x: &Var<T>, params: &[Var<T>], skips: &[usize]) -> Var<T> {
    T::relu_mlp(x, params, skips)
}

/// [`relu_mlp`] op by op on the tape (`linear` with ReLU per layer, `concat` at skip layers):
/// the network's definition, which every type takes for higher derivatives and `f64` for all.
///
/// # Panics
/// As [`relu_mlp`].
pub fn relu_mlp_ops<T: Real>(x: &Var<T>, params: &[Var<T>], skips: &[usize]) -> Var<T> {
    check(x, params, skips);
    layers_ops(x, params, skips).pop().expect("at least one layer").1
}

/// [`relu_mlp`] as one node on `kernel` (the process's, [`crate::gemm::kernel`], is what
/// `f32` takes; this picks one to compare kernels in one process).
///
/// # Panics
/// As [`relu_mlp`], and if the CPU cannot run `kernel`.
pub fn relu_mlp_fused(kernel: Kernel, x: &Var<f32>, params: &[Var<f32>], skips: &[usize]) -> Var<f32> {
    check(x, params, skips);
    let weights: Vec<&Array2<f32>> = params.iter().map(Var::value).collect();
    let value = with_mlp(&weights, skips, |mlp| fused::values(kernel, mlp, x.value().view()));
    let inputs: Vec<&Var<f32>> = std::iter::once(x).chain(params).collect();
    let skips = skips.to_vec();
    Var::from_op(&inputs, value, move |ctx| {
        if ctx.tape.is_recording() {
            return backward_ops(ctx, &skips);
        }
        let weights: Vec<&Array2<f32>> = ctx.inputs[1..].iter().map(|(_, v)| &**v).collect();
        let want_x = ctx.needs(0);
        let want_params = (1..ctx.inputs.len()).any(|i| ctx.needs(i));
        let (x, g) = (ctx.inputs[0].1.view(), ctx.grad.value().view());
        let out = with_mlp(&weights, &skips, |mlp| fused::vjp(kernel, mlp, x, g, want_x, want_params));
        let mut params = out.params.into_iter();
        std::iter::once(out.x.map(|dx| ctx.tape.constant(dx)))
            .chain((1..ctx.inputs.len()).map(|i| params.next().filter(|_| ctx.needs(i)).map(|p| ctx.tape.constant(p))))
            .collect()
    })
}

/// Panics unless `params` are weights and `1 x out` biases that chain from `x`'s width, and
/// the skips lie in `1..n`.
fn check<T: Real>(x: &Var<T>, params: &[Var<T>], skips: &[usize]) {
    assert!(!params.is_empty() && params.len().is_multiple_of(2), "relu_mlp: one weight and one bias per layer");
    let n = params.len() / 2;
    for &s in skips {
        assert!(s >= 1 && s < n, "relu_mlp: skip layer {s} outside 1..{n}");
    }
    let features = x.shape().1;
    let mut width = features;
    for l in 0..n {
        let (w, b) = (params[2 * l].shape(), params[2 * l + 1].shape());
        let want = width + if skips.contains(&l) { features } else { 0 };
        assert_eq!(w.0, want, "relu_mlp: layer {l}'s weight is {w:?}, its input {want} wide");
        assert_eq!(b, (1, w.1), "relu_mlp: layer {l}'s bias must be 1 x {}", w.1);
        width = w.1;
    }
}

/// Every layer's input and output, op by op.
fn layers_ops<T: Real>(x: &Var<T>, params: &[Var<T>], skips: &[usize]) -> Vec<(Var<T>, Var<T>)> {
    let n = params.len() / 2;
    let mut layers: Vec<(Var<T>, Var<T>)> = Vec::with_capacity(n);
    for l in 0..n {
        let h = layers.last().map_or_else(|| x.clone(), |(_, y)| y.clone());
        let input = if skips.contains(&l) { concat(&[&h, x], 1) } else { h };
        let y = input.linear(&params[2 * l], &params[2 * l + 1], l + 1 < n);
        layers.push((input, y));
    }
    layers
}

/// The backward rule while the tape records: the op-by-op network rebuilt on the node's inputs
/// and its backward written out as `linear`'s and `concat`'s rules write it (so it is
/// differentiable to any order and equals the generic path's).
fn backward_ops<T: Real>(ctx: &Ctx<'_, T>, skips: &[usize]) -> Vec<Option<Var<T>>> {
    let x = ctx.input(0);
    let params: Vec<Var<T>> = (1..ctx.inputs.len()).map(|i| ctx.input(i)).collect();
    let n = params.len() / 2;
    let layers = layers_ops(&x, &params, skips);
    let mut grads = vec![None; 2 * n];
    let mut dx: Option<Var<T>> = None;
    let mut g = ctx.grad();
    // In the order the tape's walk over the op-by-op network creates these nodes (linear's
    // rule: its input's cotangent, then the weight's and the bias's; concat's: the hidden part,
    // then the features' added to theirs), so that differentiating them again sums in its order.
    for (l, (input, y)) in layers.iter().enumerate().rev() {
        let gz = if l + 1 < n { g.relu_grad(y) } else { g.clone() };
        let gin = (l > 0 || ctx.needs(0)).then(|| gz.matmul_t(&params[2 * l], false, true));
        grads[2 * l] = ctx.needs(1 + 2 * l).then(|| input.matmul_t(&gz, true, false));
        grads[2 * l + 1] = ctx.needs(2 + 2 * l).then(|| gz.sum_to((1, y.shape().1)));
        let Some(gin) = gin else { break };
        let hidden = if l == 0 { 0 } else { layers[l - 1].1.shape().1 };
        if l > 0 {
            g = gin.slice(1, 0, hidden);
        }
        if l == 0 || skips.contains(&l) {
            let part = gin.slice(1, hidden, gin.shape().1);
            dx = Some(match dx {
                Some(old) => old.add(&part),
                None => part,
            });
        }
    }
    std::iter::once(dx.filter(|_| ctx.needs(0))).chain(grads).collect()
}

/// `f` on the network `weights` (`w0, b0, ...`) and `skips` describe, biases made contiguous
/// where they are not.
fn with_mlp<R>(weights: &[&Array2<f32>], skips: &[usize], f: impl FnOnce(&ReluMlp<'_>) -> R) -> R {
    let biases: Vec<CowArray<'_, f32, Ix2>> =
        weights.iter().skip(1).step_by(2).map(|b| b.as_standard_layout()).collect();
    let layers = weights
        .iter()
        .step_by(2)
        .zip(&biases)
        .map(|(w, b)| (w.view(), b.as_slice().expect("standard layout")))
        .collect();
    f(&ReluMlp { layers, skips })
}
