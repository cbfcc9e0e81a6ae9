//! The point-cloud losses of SPEC section 1, on a tape and as closed-form cotangents for the fused step.
//!
//! `surface = mean |d(p)|` over cloud points, `inter = mean exp(-100 |d(q)|)` over random points `q` in the
//! bounds (pushes the zero set away from empty space), `eikonal = mean | |grad d(q)| - 1 |`, and, when the cloud
//! has normals, `normal = mean |grad d(p) - n(p)|` (optional). Total: `surface + w_i inter + w_e eikonal + w_n normal`.

use nsr_autodiff::{Real, Var};
use serde::Serialize;

/// Sharpness of the inter term (the course's `exp(-1e2 |d|)`).
pub const INTER_SHARPNESS: f32 = 100.0;

/// Term weights (the surface term has weight 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossWeights {
    /// Weight of the inter term.
    pub inter: f32,
    /// Weight of the eikonal term.
    pub eikonal: f32,
    /// Weight of the normal term (0 = off).
    pub normal: f32,
}

/// One step's loss terms (unweighted) and the weighted total.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Losses {
    /// Mean |d| on the cloud.
    pub surface: f32,
    /// Mean exp(-100 |d|) on random points.
    pub inter: f32,
    /// Mean | |grad d| - 1 | on random points.
    pub eikonal: f32,
    /// Mean |grad d - n| on the cloud (0 when unused).
    pub normal: f32,
    /// The weighted sum that is minimised.
    pub total: f32,
}

/// The losses on a tape: `d_surface` (`N x 1`), `d_random` (`M x 1`), `grad_random` (`M x 3`), and the cloud
/// gradients against normals (`N x 3` each) when the normal term is on. Returns the total and the terms. Generic
/// over the float so the f64 gradient checks run this code.
pub fn losses_var<T: Real>(
    w: &LossWeights,
    d_surface: &Var<T>,
    d_random: &Var<T>,
    grad_random: &Var<T>,
    normal_fit: Option<(&Var<T>, &Var<T>)>,
) -> (Var<T>, Losses) {
    let c = |v: f32| T::from_f64(v as f64);
    let surface = d_surface.abs().mean();
    let inter = d_random.abs().scale(c(-INTER_SHARPNESS)).exp().mean();
    let eikonal = grad_random.norm(1).shift(-T::one()).abs().mean();
    let mut total = surface.add(&inter.scale(c(w.inter))).add(&eikonal.scale(c(w.eikonal)));
    let value = |v: &Var<T>| v.item().to_f64() as f32;
    let mut normal_value = 0.0;
    if let Some((g, n)) = normal_fit {
        let normal = g.sub(n).norm(1).mean();
        normal_value = value(&normal);
        total = total.add(&normal.scale(c(w.normal)));
    }
    let terms = Losses {
        surface: value(&surface),
        inter: value(&inter),
        eikonal: value(&eikonal),
        normal: normal_value,
        total: value(&total),
    };
    (total, terms)
}

/// One random point's inter term `exp(-100 |d|)` and its derivative in `d`.
pub fn inter_term(d: f32) -> (f32, f32) {
    let e = (-INTER_SHARPNESS * d.abs()).exp();
    (e, -INTER_SHARPNESS * sign(d) * e)
}

/// One random point's eikonal term `| |g| - 1 |` and its gradient in `g` (0 at `g = 0`, where the norm has none).
pub fn eikonal_term(g: [f32; 3]) -> (f32, [f32; 3]) {
    let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let k = if len > 0.0 { sign(len - 1.0) / len } else { 0.0 };
    ((len - 1.0).abs(), g.map(|v| k * v))
}

/// One cloud point's normal term `|g - n|` and its gradient in `g` (0 where `g = n`).
pub fn normal_term(g: [f32; 3], n: [f32; 3]) -> (f32, [f32; 3]) {
    let diff = [g[0] - n[0], g[1] - n[1], g[2] - n[2]];
    let len = (diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2]).sqrt();
    let k = if len > 0.0 { 1.0 / len } else { 0.0 };
    (len, diff.map(|v| k * v))
}

/// `d/dx |x|` with the subgradient 0 at 0 (what the tape's `abs` uses).
pub fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}
