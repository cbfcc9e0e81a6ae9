//! One optimisation step of image training: a batch of rays with their target colours, rendered on the tape, and
//! the losses (SPEC section 1): the colour's mean squared error, and for a surface the `inter` and eikonal terms
//! on random points in the bounds, as the course trains VolSDF.

use super::field::TapeField;
use crate::RunRng;
use crate::data::posed::PosedDataset;
use crate::model::RadianceNetwork;
use crate::points::{INTER_SHARPNESS, uniform_points};
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{Real, Tape, Var, grad};
use nsr_render::Ray;
use nsr_render::volume::{DensityKind, RaySamples, Stratified, render_batch};
use nsr_sdf::{Aabb, Vec3};
use serde::Serialize;

/// One step's loss terms (unweighted) and the weighted total.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ImageLosses {
    /// Mean squared error of the rendered colours.
    pub colour: f32,
    /// The batch's PSNR, `-10 log10(colour)`.
    pub psnr: f32,
    /// Mean `exp(-100 |d|)` on random points (0 without a surface).
    pub inter: f32,
    /// Mean `| |grad d| - 1 |` on random points (0 without a surface).
    pub eikonal: f32,
    /// The weighted sum that is minimised.
    pub total: f32,
}

/// The weights of the geometry terms (the colour term has weight 1); both 0 for a raw density.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometryWeights {
    /// Weight of the inter term.
    pub inter: f32,
    /// Weight of the eikonal term.
    pub eikonal: f32,
}

/// What a step trains on.
pub struct ImageBatch {
    /// Camera rays (unit directions).
    pub rays: Vec<Ray>,
    /// Their target colours, `R x 3`.
    pub colours: Array2<f32>,
    /// Depths along each ray, `R x S`.
    pub samples: RaySamples,
    /// Random points in the bounds for the geometry terms, `M x 3` (none for a raw density).
    pub random: Array2<f32>,
}

impl ImageBatch {
    /// `rays` rays drawn from the training views, jittered stratified samples along them, and `random` points in
    /// `bounds`, in that order from `rng`.
    pub fn draw(
        data: &PosedDataset,
        sampler: &Stratified,
        bounds: &Aabb,
        rays: usize,
        random: usize,
        rng: &mut RunRng,
    ) -> Self {
        let b = data.sample(rng, rays);
        let rays: Vec<Ray> = (0..b.len())
            .map(|k| {
                let (o, d) = (b.origins.row(k), b.directions.row(k));
                Ray { origin: Vec3::new(o[0], o[1], o[2]), dir: Vec3::new(d[0], d[1], d[2]) }
            })
            .collect();
        let samples = sampler.jittered(rays.len(), rng);
        let random = uniform_points(rng, bounds, random);
        Self { rays, colours: b.colors, samples, random }
    }
}

/// The losses of `batch` on the tape of `w` (the network's parameters there): the total to differentiate and
/// the terms. Generic over the float so the f64 gradient checks run this code.
pub fn loss_var<T: Real>(
    net: &RadianceNetwork,
    w: &[Var<T>],
    batch: &ImageBatch,
    density: &DensityKind,
    weights: &GeometryWeights,
    background: [f32; 3],
) -> (Var<T>, ImageLosses) {
    let tape = w[0].tape().clone();
    let c = |v: f32| T::from_f64(v as f64);
    let field = TapeField { net, w };
    let rendered = render_batch(&tape, &field, density, &batch.rays, &batch.samples, background.map(c));
    let target = tape.constant(batch.colours.mapv(c));
    let colour = rendered.composited.colour.sub(&target).square().mean();
    let value = |v: &Var<T>| v.item().to_f64() as f32;
    let mut terms = ImageLosses { colour: value(&colour), ..ImageLosses::default() };
    terms.psnr = -10.0 * terms.colour.max(1e-10).log10();
    let mut total = colour;
    if batch.random.nrows() > 0 {
        let x = tape.var(batch.random.mapv(c));
        let d = net.layout.geometry_var(w, &x);
        let [g] = grad(&[&d.sum()], &[&x], true).expect("x is on the tape").try_into().expect("one input");
        let inter = d.abs().scale(c(-INTER_SHARPNESS)).exp().mean();
        let eikonal = g.norm(1).shift(-T::one()).abs().mean();
        (terms.inter, terms.eikonal) = (value(&inter), value(&eikonal));
        total = total.add(&inter.scale(c(weights.inter))).add(&eikonal.scale(c(weights.eikonal)));
    }
    terms.total = value(&total);
    (total, terms)
}

/// The losses and their gradients on the generic tape, left in the network's parameters.
pub fn tape_step(
    net: &mut RadianceNetwork,
    batch: &ImageBatch,
    density: &DensityKind,
    weights: &GeometryWeights,
    background: [f32; 3],
) -> ImageLosses {
    let tape = Tape::new();
    let w = net.params.leaves(&tape);
    let (total, terms) = loss_var(net, &w, batch, density, weights, background);
    let grads = grad(&[&total], &w.iter().collect::<Vec<_>>(), false).expect("weights are on the tape");
    drop(w);
    net.params.zero_grad();
    net.params.accumulate(&grads);
    terms
}

/// One step of the course's sphere pretraining of the trunk, `mean (d(p) - (|p| - 1))^2` on `points`; returns
/// the loss.
pub fn pretrain_step(net: &mut RadianceNetwork, points: &Array2<f32>) -> f32 {
    let tape = Tape::new();
    let w = net.params.leaves(&tape);
    let d = net.layout.geometry_var(&w, &tape.constant(points.clone()));
    let target: Vec<f32> = points.outer_iter().map(|p| p.dot(&p).sqrt() - 1.0).collect();
    let t = tape.constant(Array2::from_shape_vec((target.len(), 1), target).expect("N x 1"));
    let loss = d.sub(&t).square().mean();
    let grads = grad(&[&loss], &w.iter().collect::<Vec<_>>(), false).expect("weights are on the tape");
    drop(w);
    net.params.zero_grad();
    net.params.accumulate(&grads);
    loss.item()
}
