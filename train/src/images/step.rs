//! One optimisation step of image training: a batch of rays with their target colours, rendered on the tape, and
//! the losses (SPEC section 1): the colour's mean squared error, and for a surface the `inter` and eikonal terms
//! on random points in the bounds, as the course trains VolSDF.

use super::density::TrainedDensity;
use super::field::TapeField;
use super::selection::Selection;
use crate::RunRng;
use crate::data::posed::PosedDataset;
use crate::model::{Activation, RadianceNetwork};
use crate::points::{Batch, INTER_SHARPNESS, LossWeights, fit_on_tape, fused_step, uniform_points};
use nsr_autodiff::ndarray::{Array2, s};
use nsr_autodiff::{Real, Tape, Var, concat, grad};
use nsr_render::Ray;
use nsr_render::volume::{Density, Passed, RadianceField, RaySamples, Stratified, composite_partial, render_batch};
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
/// the terms. Every sample is rendered on the tape, or only those `selection` keeps (the others' optical depth
/// passed as constants); the geometry terms are left out when `geometry` is false (the fused pass computes
/// them). Generic over the float so the f64 gradient checks run this code.
#[allow(clippy::too_many_arguments)]
pub fn loss_var<T: Real>(
    net: &RadianceNetwork,
    w: &[Var<T>],
    batch: &ImageBatch,
    selection: Option<&Selection>,
    density: &dyn Density<T>,
    weights: &GeometryWeights,
    background: [f32; 3],
    geometry: bool,
) -> (Var<T>, ImageLosses) {
    let tape = w[0].tape().clone();
    let c = |v: f32| T::from_f64(v as f64);
    let field = TapeField { net, w };
    let bg = background.map(c);
    let rendered = match selection {
        None => render_batch(&tape, &field, density, &batch.rays, &batch.samples, bg).composited.colour,
        Some(sel) => render_selected(&tape, &field, density, batch, sel, bg),
    };
    let target = tape.constant(batch.colours.mapv(c));
    let colour = rendered.sub(&target).square().mean();
    let value = |v: &Var<T>| v.item().to_f64() as f32;
    let mut terms = ImageLosses { colour: value(&colour), ..ImageLosses::default() };
    terms.psnr = -10.0 * terms.colour.max(1e-10).log10();
    let mut total = colour;
    if geometry && batch.random.nrows() > 0 {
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

/// The colours (`R x 3`) of `batch`'s rays from the samples `sel` keeps, on the tape: the kept samples evaluated in
/// one field call, their optical depths laid out `R x K` (empty slots hold none), composited with the passed
/// samples' optical depth.
fn render_selected<T: Real, F: RadianceField<T>>(
    tape: &Tape<T>,
    field: &F,
    density: &dyn Density<T>,
    batch: &ImageBatch,
    sel: &Selection,
    bg: [T; 3],
) -> Var<T> {
    assert_eq!(density.lookahead(), 0, "kept samples are composited without their neighbours");
    let (r, s) = batch.samples.t.dim();
    let k = sel.per_ray;
    let c = |v: f32| T::from_f64(v as f64);
    if k == 0 {
        // No ray keeps a sample: only the background, seen through the passed optical depth.
        return tape
            .constant(Array2::from_shape_fn((r, 3), |(ray, ch)| c((-sel.total[[ray, 0]]).exp() * bg_f32(bg, ch))));
    }
    let at = |index: usize| (index / s, index % s);
    // In f64 and rounded once, as `render_batch` places its points.
    let points = tape.var(Array2::from_shape_fn((sel.kept.len(), 3), |(j, ch)| {
        let (ray, i) = at(sel.kept[j]);
        let ray_ = &batch.rays[ray];
        T::from_f64(ray_.origin[ch] as f64 + batch.samples.t[[ray, i]] as f64 * ray_.dir[ch] as f64)
    }));
    let dirs =
        tape.constant(Array2::from_shape_fn((sel.kept.len(), 3), |(j, ch)| c(batch.rays[at(sel.kept[j]).0].dir[ch])));
    let out = field.eval(&points, &dirs);
    let delta = tape.constant(Array2::from_shape_fn((sel.kept.len(), 1), |(j, _)| {
        let (ray, i) = at(sel.kept[j]);
        c(batch.samples.delta[[ray, i]])
    }));
    let tau = density.optical_depth(&out.geometry, &delta);
    let pad = |v: &Var<T>, width: usize| {
        concat(&[v, &tape.constant(Array2::zeros((1, width)))], 0).index_select(0, &sel.slots)
    };
    let tau = pad(&tau, 1).reshape((r, k));
    let colour = pad(&out.colour, 3);
    let t = tape.constant(Array2::from_shape_fn((r, k), |(ray, j)| match sel.slots[ray * k + j] {
        m if m < sel.kept.len() => c(batch.samples.t[at(sel.kept[m])]),
        _ => T::zero(),
    }));
    let before = tape.constant(sel.before.mapv(c));
    let total = tape.constant(sel.total.mapv(c));
    composite_partial(&tau, &colour, &t, bg, None, Some(Passed { before: &before, total: &total })).colour
}

/// Channel `ch` of a background colour, in `f32`.
fn bg_f32<T: Real>(bg: [T; 3], ch: usize) -> f32 {
    bg[ch].to_f64() as f32
}

/// Whether the geometry terms can take the fused pass: a ReLU trunk (skips are fine).
pub fn fused_geometry_applies(net: &RadianceNetwork) -> bool {
    net.config().activation == Activation::Relu && net.config().hash_grid.is_none()
}

/// The losses and their gradients, left in the network's parameters: the colour term on the tape (every sample,
/// or those `selection` keeps), the geometry terms by the fused pass of the points fit on the trunk's distance
/// network when `fused_geometry` (else on the tape too).
///
/// A selection that keeps no sample at all (no ray comes near a surface: a field that lost its surface, or one
/// that none of the batch's views sees) would leave the colour term, and a learned beta, without any gradient;
/// the step then takes every sample as the plain step does, so the faint density everywhere still pulls a surface
/// towards what the images show.
pub fn tape_step(
    net: &mut RadianceNetwork,
    batch: &ImageBatch,
    selection: Option<&Selection>,
    density: &TrainedDensity,
    weights: &GeometryWeights,
    background: [f32; 3],
    fused_geometry: bool,
) -> ImageLosses {
    let selection = selection.filter(|s| !s.kept.is_empty());
    let tape = Tape::new();
    let w = net.params.leaves(&tape);
    let on_tape = density.on_tape(&w);
    let (total, mut terms) =
        loss_var(net, &w, batch, selection, on_tape.as_ref(), weights, background, !fused_geometry);
    drop(on_tape);
    let grads = grad(&[&total], &w.iter().collect::<Vec<_>>(), false).expect("weights are on the tape");
    drop(w);
    net.params.zero_grad();
    net.params.accumulate(&grads);
    if fused_geometry && batch.random.nrows() > 0 {
        let (inter, eikonal) = geometry_step(net, &batch.random, weights);
        (terms.inter, terms.eikonal) = (inter, eikonal);
        terms.total += weights.inter * inter + weights.eikonal * eikonal;
    }
    terms
}

/// The geometry terms at `random` by the points fit's fused step on the trunk's distance network, their
/// gradients added to the trunk's (the last layer's geometry column); returns `(inter, eikonal)`.
fn geometry_step(net: &mut RadianceNetwork, random: &Array2<f32>, weights: &GeometryWeights) -> (f32, f32) {
    let mut distance = net.distance_network();
    let none = Array2::zeros((0, 3));
    let batch = Batch { surface: none.view(), normals: None, random: random.view() };
    let lw = LossWeights { inter: weights.inter, eikonal: weights.eikonal, normal: 0.0 };
    let l = fused_step(&mut distance, &batch, &lw);
    let last = distance.params.len() - 2;
    for (k, (q, p)) in net.params.iter_mut().zip(distance.params.iter()).enumerate() {
        let mut g = q.grad_mut().view_mut();
        if k >= last {
            g = g.slice_move(s![.., 0..1]);
        }
        g += p.grad();
    }
    (l.inter, l.eikonal)
}

/// One step of the course's sphere pretraining of the trunk, `mean (d(p) - (|p| - 1))^2` on `points`; returns
/// the loss.
pub fn pretrain_step(net: &mut RadianceNetwork, points: &Array2<f32>) -> f32 {
    let target = points.outer_iter().map(|p| p.dot(&p).sqrt() - 1.0).collect();
    let layout = &net.layout;
    fit_on_tape(&mut net.params, target, |tape, w| layout.geometry_var(w, &tape.constant(points.clone())))
}
