//! Volume rendering of radiance fields: the base of VolSDF, NeuS and NeRF training and their images.
//!
//! A ray `o + t d` through a field of density `sigma` and colour `c` has colour
//! `C = int T(t) sigma(t) c(t) dt + T(far) bg` with transmittance `T(t) = exp(-int_near^t sigma)`. Sampling the
//! ray at depths `t_i` ([`Stratified`], refined by [`importance`]) with interval lengths `delta_i` turns this into
//! the quadrature `C = sum_i T_i alpha_i c_i + T_S bg` with `tau_i = sigma_i delta_i`, `alpha_i = 1 - e^{-tau_i}`,
//! `T_i = exp(-sum_{j<i} tau_j)` ([`composite`]). The pieces:
//!
//! - [`RadianceField`]: geometry (SDF value or raw density) and colour at points, as tape variables; trained
//!   models implement it in `train`, and [`SdfField`] makes any analytic [`nsr_sdf::Sdf`] one;
//! - [`Density`]: geometry to `tau`, a small strategy per method ([`VolSdf`], [`NeusNaive`], [`NeusUnbiased`],
//!   [`Nerf`]; [`DensityKind`] for the config's fixed numbers), all in stable forms (see [`density`]);
//! - one sampler and one compositor for every density;
//! - [`render_batch`] for training (everything on the tape, so a learnable beta or s gets its gradient too), and
//!   [`render_rays`] / [`render_image`] for evaluation: chunked, parallel, no tape recording, with early
//!   termination and skipping of rays that miss the field's bounds.
//!
//! Geometry and colours are generic over [`nsr_autodiff::Real`], so the `f64` gradient checks run this code.

mod batch;
mod composite;
pub mod density;
mod field;
mod image;
mod importance;
mod sampler;
mod sdf_field;
mod settings;

pub use batch::{BatchRender, render_batch};
pub use composite::{Composited, Passed, composite, composite_partial};
pub use density::{Density, DensityKind, Nerf, NeusNaive, NeusUnbiased, Positive, VolSdf};
pub use field::{FieldOutput, FieldValues, RadianceField};
pub use image::{VolumeImage, VolumeRays, render_image, render_rays};
pub use importance::importance;
pub use sampler::{RaySamples, Stratified};
pub use sdf_field::SdfField;
pub use settings::VolumeSettings;
