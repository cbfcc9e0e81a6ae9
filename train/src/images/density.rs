//! The density a run trains with: the config's fixed numbers, or VolSDF's with its beta learned, as VolSDF itself
//! does (`beta = |b| + beta_min`, `b` a parameter beside the networks', named [`BETA_PARAM`], initialised so beta
//! starts at `renderer.beta`).

use crate::Result;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{ParamSet, Real, Var};
use nsr_render::config::VolumeRendererSection;
use nsr_render::volume::{Density, DensityKind, Positive, VolSdf};

/// The name of a learned beta's parameter.
pub const BETA_PARAM: &str = "density.beta";

/// The run's density and, when beta is learned, where its parameter sits in the parameter set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrainedDensity {
    /// The density with the config's numbers.
    pub kind: DensityKind,
    /// The learned beta: the parameter's position and beta's floor.
    pub learned_beta: Option<(usize, f32)>,
}

impl From<DensityKind> for TrainedDensity {
    fn from(kind: DensityKind) -> Self {
        Self { kind, learned_beta: None }
    }
}

impl TrainedDensity {
    /// The density `renderer` asks for (`kind` its fixed form), registering a learned beta's parameter in `params`.
    pub fn new(renderer: &VolumeRendererSection, kind: DensityKind, params: &mut ParamSet<f32>) -> Result<Self> {
        if !renderer.learn_beta {
            return Ok(kind.into());
        }
        let raw = Array2::from_elem((1, 1), renderer.beta - renderer.beta_min);
        let index = params
            .add(BETA_PARAM, raw)
            .map_err(|e| crate::Error::Config { key: "renderer.learn_beta".into(), expected: e.to_string() })?;
        Ok(Self { kind, learned_beta: Some((index, renderer.beta_min)) })
    }

    /// Beta now: the learned one, or the config's.
    pub fn beta(&self, params: &ParamSet<f32>) -> Option<f32> {
        match (self.learned_beta, self.kind) {
            (Some((index, min)), _) => Some(params.at(index).value()[[0, 0]].abs() + min),
            (None, DensityKind::VolSdf { beta, .. }) => Some(beta),
            (None, _) => None,
        }
    }

    /// The density as it stands (beta at its current value), for passes without a tape and for images.
    pub fn current(&self, params: &ParamSet<f32>) -> DensityKind {
        match (self.kind, self.beta(params)) {
            (DensityKind::VolSdf { alpha, .. }, Some(beta)) => DensityKind::VolSdf { alpha, beta },
            (kind, _) => kind,
        }
    }

    /// The density on the tape of the parameters `w` (a learned beta tracked, so it gets its gradient).
    pub fn on_tape<'a, T: Real>(&'a self, w: &[Var<T>]) -> Box<dyn Density<T> + 'a> {
        match (self.learned_beta, self.kind) {
            (Some((index, min)), DensityKind::VolSdf { alpha, .. }) => Box::new(VolSdf {
                alpha: T::from_f64(alpha as f64),
                beta: Positive::abs_plus(&w[index], T::from_f64(min as f64)),
            }),
            _ => Box::new(self.kind),
        }
    }

    /// The density of a loaded run whose renderer is `renderer` (`kind` its fixed form) and whose networks `net`
    /// came from [`super::load_networks`], which registered a learned beta among their parameters.
    pub fn of(renderer: &VolumeRendererSection, kind: DensityKind, net: &crate::model::RadianceNetwork) -> Self {
        let index = net.params.iter().position(|p| p.name() == BETA_PARAM);
        match (renderer.learn_beta, index) {
            (true, Some(index)) => Self { kind, learned_beta: Some((index, renderer.beta_min)) },
            _ => kind.into(),
        }
    }
}
