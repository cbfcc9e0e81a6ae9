//! NeRF's density: the field's geometry output is a raw density, activated by ReLU as the course's NeRF
//! (and the original) did: `sigma = max(raw, 0)`, `tau = sigma delta`. A softplus activation, if a model wants one,
//! belongs in the model's head, where it is part of what is trained.

use super::Density;
use nsr_autodiff::{Real, Var};

/// NeRF: `tau = relu(raw) delta`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Nerf;

impl<T: Real> Density<T> for Nerf {
    fn optical_depth(&self, raw: &Var<T>, delta: &Var<T>) -> Var<T> {
        raw.relu().mul(delta)
    }
}
