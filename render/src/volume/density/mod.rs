//! Densities: how a field's geometry output becomes the optical depth of each interval along a ray.
//!
//! The compositor needs, per ray and sample, the optical depth `tau_i = int_{t_i}^{t_i + delta_i} sigma dt` of the
//! interval the sample stands for. VolSDF, NeuS and NeRF differ only here, so each is a small strategy behind
//! [`Density`] and everything else (samplers, compositor, image renderer) is shared:
//!
//! | strategy | `tau_i` | file |
//! |---|---|---|
//! | [`VolSdf`] | `alpha Psi_beta(-f_i) delta_i`, Psi the Laplace CDF | `volsdf.rs` |
//! | [`NeusNaive`] | `s phi(s f_i) delta_i`, phi the logistic density | `neus_naive.rs` |
//! | [`NeusUnbiased`] | `max(0, softplus(-s f_{i+1}) - softplus(-s f_i))`, 0 at the last sample | `neus_unbiased.rs` |
//! | [`Nerf`] | `relu(raw_i) delta_i` | `nerf.rs` |
//!
//! All are written in tape ops, generic over [`Real`], so the `f64` finite-difference tests run the shipped code,
//! and with forms that neither overflow nor return NaN for extreme sharpness (beta down to 1e-6, s up to 1e6) and
//! geometry values (+-1e3, exactly 0): every `tau` is finite and >= 0. A sharpness (`beta`, `s`) is a
//! [`Positive`]: a fixed number, or a 1x1 tape variable the caller owns so its gradient flows.
//! [`DensityKind`] is the plain-number form the config gives (`renderer.alpha`, `renderer.beta`,
//! `renderer.s_value`), and is itself a [`Density`].

mod nerf;
mod neus_naive;
mod neus_unbiased;
mod volsdf;

pub use nerf::Nerf;
pub use neus_naive::NeusNaive;
pub use neus_unbiased::NeusUnbiased;
pub use volsdf::VolSdf;

use crate::{Error, Result};
use nsr_autodiff::{Real, Tape, Var};

/// SDF (or raw density) values to per-interval optical depth.
pub trait Density<T: Real> {
    /// Optical depth `tau` (`R x S`, finite, >= 0) of each sample's interval, from the field's `geometry` at the
    /// samples and the interval lengths `delta` (both `R x S`, rays by samples in depth order).
    fn optical_depth(&self, geometry: &Var<T>, delta: &Var<T>) -> Var<T>;

    /// How many samples past sample `i` its `tau` reads (1 for [`NeusUnbiased`], which differences consecutive
    /// samples). A renderer that evaluates a ray's samples in groups evaluates this many more at a group's end.
    fn lookahead(&self) -> usize {
        0
    }
}

/// A sharpness parameter (`beta`, `s`): a fixed number or a tracked 1x1 variable.
#[derive(Clone, Debug)]
pub enum Positive<T: Real> {
    /// A constant (> 0).
    Fixed(T),
    /// A 1x1 variable (> 0) computed on the tape from the caller's parameters; gradients flow through it.
    Tracked(Var<T>),
}

impl<T: Real> Positive<T> {
    /// `|raw| + min` from a 1x1 variable `raw` (a leaf the caller owns): VolSDF's learnable
    /// `beta = |b| + beta_min`, positive for any `raw` and differentiable in it (with `d|b|/db = 0` at `b = 0`).
    pub fn abs_plus(raw: &Var<T>, min: T) -> Self {
        assert_eq!(raw.shape(), (1, 1), "a learnable sharpness is a 1x1 variable");
        Positive::Tracked(raw.abs().shift(min))
    }

    /// The value as a 1x1 variable on `tape` (a constant when fixed).
    pub fn on(&self, tape: &Tape<T>) -> Var<T> {
        match self {
            Positive::Fixed(v) => tape.scalar(*v),
            Positive::Tracked(v) => v.clone(),
        }
    }

    /// The current value.
    pub fn value(&self) -> T {
        match self {
            Positive::Fixed(v) => *v,
            Positive::Tracked(v) => v.item(),
        }
    }
}

/// The density of a config, with fixed numbers (a learned sharpness enters as the value it reached).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DensityKind {
    /// VolSDF: `sigma = alpha Psi_beta(-f)` (`renderer.alpha`, `renderer.beta`).
    VolSdf {
        /// Density inside the surface (`renderer.alpha`).
        alpha: f32,
        /// Laplace scale: the width of the surface's fringe (`renderer.beta`).
        beta: f32,
    },
    /// NeuS's naive density `sigma = s phi(s f)` (`renderer.s_value`).
    NeusNaive {
        /// Logistic sharpness (`renderer.s_value`).
        s: f32,
    },
    /// NeuS's unbiased per-interval opacity from the logistic CDF (`renderer.s_value`).
    NeusUnbiased {
        /// Logistic sharpness (`renderer.s_value`).
        s: f32,
    },
    /// NeRF: the field's geometry output is a raw density, `sigma = relu(raw)`.
    Nerf,
}

impl DensityKind {
    /// Checks the parameters, naming the config key of the first bad one.
    pub fn validate(&self) -> Result<()> {
        let positive = |key: &'static str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::Setting { key, expected: format!("a finite number > 0, got {v}") })
            }
        };
        match *self {
            DensityKind::VolSdf { alpha, beta } => {
                positive("renderer.alpha", alpha).and(positive("renderer.beta", beta))
            }
            DensityKind::NeusNaive { s } | DensityKind::NeusUnbiased { s } => positive("renderer.s_value", s),
            DensityKind::Nerf => Ok(()),
        }
    }

    /// An SDF level beyond which this density adds at most `eps` optical depth to a ray of `length` (the margin
    /// for [`SdfField`](super::SdfField) bounds): VolSDF `sigma <= alpha/2 e^{-f/beta}` gives
    /// `beta ln(alpha length / (2 eps))`; naive NeuS `sigma <= s e^{-s f}` gives `ln(s length / eps) / s`; unbiased
    /// NeuS adds at most `softplus(-s m) <= e^{-s m}` per stretch where the SDF decreases towards its minimum `m`,
    /// giving `ln(1 / eps) / s`. `None` for NeRF, whose raw density has no SDF level.
    pub fn margin(&self, eps: f32, length: f32) -> Option<f32> {
        let level = match *self {
            DensityKind::VolSdf { alpha, beta } => beta * (alpha * length / (2.0 * eps)).ln(),
            DensityKind::NeusNaive { s } => (s * length / eps).ln() / s,
            DensityKind::NeusUnbiased { s } => (1.0 / eps).ln() / s,
            DensityKind::Nerf => return None,
        };
        Some(level.max(0.0))
    }
}

impl<T: Real> Density<T> for DensityKind {
    fn optical_depth(&self, geometry: &Var<T>, delta: &Var<T>) -> Var<T> {
        let fixed = |v: f32| Positive::Fixed(T::from_f64(v as f64));
        match *self {
            DensityKind::VolSdf { alpha, beta } => {
                VolSdf { alpha: T::from_f64(alpha as f64), beta: fixed(beta) }.optical_depth(geometry, delta)
            }
            DensityKind::NeusNaive { s } => NeusNaive { s: fixed(s) }.optical_depth(geometry, delta),
            DensityKind::NeusUnbiased { s } => NeusUnbiased { s: fixed(s) }.optical_depth(geometry, delta),
            DensityKind::Nerf => Nerf.optical_depth(geometry, delta),
        }
    }

    fn lookahead(&self) -> usize {
        match self {
            DensityKind::NeusUnbiased { .. } => 1,
            _ => 0,
        }
    }
}
