//! Chunked, no-gradient volume rendering of rays and camera images, with early termination.
//!
//! Rays are cut into chunks of at most `renderer.chunk_size` (fewer when that gives every thread several chunks)
//! and the chunks rendered in parallel with rayon; a field that is itself multi-threaded (an MLP's GEMMs fork on
//! the same rayon pool) then shares the cores by work stealing, as the sphere tracer's bands do, instead of the
//! two levels oversubscribing. Within a chunk:
//!
//! 1. rays whose `[min_depth, max_depth]` segment misses the field's [`bounds`](RadianceField::bounds) get the
//!    background and are never evaluated;
//! 2. the others are sampled at the stratified bin centres and **marched in groups** of `renderer.group_size`
//!    samples: one field call per group for all rays still alive, **skipping empty space**: a sample where the
//!    field vouches for a clearance ([`RadianceField::clearance`], e.g. an occupancy grid's distance bound past
//!    the density's margin) is passed over with every later sample within that distance, unevaluated and with no
//!    optical depth, so a group is the ray's next `group_size` samples that may matter. Each group is composited
//!    by [`composite`](super::composite) (the training compositor, here on constants) and folded into the ray's
//!    running sums with the transmittance it entered with (`T_in`): colour `+= T_in C_g`, and so on, and
//!    `T_out = T_in T_g`. That is exactly the full composite, since `T` factorises over groups.
//! 3. A ray whose transmittance has fallen below `renderer.termination_threshold` is dropped before the next
//!    group (**early termination**). Its remaining weight, at most the threshold, goes to the background as if
//!    the rest of the ray were empty, so colour, opacity and normal differ from the full render by at most the
//!    threshold (times `max |c - bg|` for colour, `max_depth` for depth).
//!    Within a group, **colour is evaluated only where a sample's weight matters**: the field is handed the
//!    group's geometry first ([`RadianceField::eval_values_where`]) and runs its colour head only for the samples
//!    that matter: the others, reached with transmittance below the threshold or weighing so little that all a
//!    ray leaves out this way stays within the threshold, take the background's colour. So colour differs from
//!    the full render by at most twice the threshold (times `max |c - bg|`); opacity, depth and normals are as in
//!    3. About half the samples of a trained lego view weigh next to nothing (under the density's margin in
//!    front of the surface), so half the colour head's work goes.
//! 4. With `sampler.n_importance > 0` that march is the coarse pass; its weights place the fine samples
//!    ([`importance`](super::importance), deterministic quantiles) and the merged samples are marched again.
//!
//! A density that reads past a sample ([`Density::lookahead`], unbiased NeuS) gets that many more samples at the
//! end of each group, whose own intervals are zeroed there (they belong to the next group); it skips nothing, since
//! its optical depth reads the samples next to each.
//! Normals are composited where the field provides them ([`RadianceField::normals`]: analytic fields); a
//! trained field's normals are left to the caller (the gradient of its geometry at the expected depth).

use super::composite::composite;
use super::density::Density;
use super::field::RadianceField;
use super::importance::importance;
use super::sampler::RaySamples;
use super::settings::VolumeSettings;
use crate::{Camera, Ray};
use nsr_autodiff::Tape;
use nsr_autodiff::ndarray::{Array2, ArrayView2, s};
use nsr_sdf::{Aabb, Vec3};
use rayon::prelude::*;

/// Fewest rays in a chunk when chunks are made smaller to balance threads.
const MIN_CHUNK: usize = 64;

/// What rendering a list of rays gives, one entry per ray.
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeRays {
    /// Composited colour, background included.
    pub colour: Vec<Vec3>,
    /// `sum w t` (unnormalised: divide by the opacity for the expected depth of what was hit).
    pub depth: Vec<f32>,
    /// `sum w`.
    pub opacity: Vec<f32>,
    /// The standard deviation of the depths the ray's weights fall at, `sqrt(sum w t^2 / sum w - (sum w t /
    /// sum w)^2)` (0 where `sum w` is 0): how thick the surface the ray sees is along it.
    pub spread: Vec<f32>,
    /// `sum w n`, for fields that provide normals.
    pub normal: Option<Vec<Vec3>>,
}

impl VolumeRays {
    /// The colours as one list, ray after ray and channel fastest (`3 k + c`): the layout images are compared in.
    pub fn rgb(&self) -> Vec<f32> {
        self.colour.iter().flat_map(|c| [c.x, c.y, c.z]).collect()
    }
}

/// A volume-rendered camera image (row-major, row 0 at the top).
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeImage {
    /// The camera that made the rays.
    pub camera: Camera,
    /// The per-pixel results.
    pub pixels: VolumeRays,
}

/// Renders every pixel of `camera` through `field` (see the module docs).
///
/// Panics if `settings` are out of range; call [`VolumeSettings::validate`] first on user input.
pub fn render_image<F: RadianceField<f32> + Sync + ?Sized>(
    field: &F,
    camera: &Camera,
    settings: &VolumeSettings,
) -> VolumeImage {
    let rays: Vec<Ray> = (0..camera.height).flat_map(|j| (0..camera.width).map(move |i| camera.ray(i, j))).collect();
    VolumeImage { camera: *camera, pixels: render_rays(field, &rays, settings) }
}

/// Renders `rays` (unit directions) through `field` without gradients, in parallel chunks.
///
/// Panics if `settings` are out of range; call [`VolumeSettings::validate`] first on user input.
pub fn render_rays<F: RadianceField<f32> + Sync + ?Sized>(
    field: &F,
    rays: &[Ray],
    settings: &VolumeSettings,
) -> VolumeRays {
    if let Err(e) = settings.validate() {
        panic!("render_rays: {e}");
    }
    let n = rays.len();
    let with_normals = field.normals(&Array2::zeros((0, 3))).is_some();
    let (mut colour, mut depth, mut opacity, mut spread, mut normal) =
        (vec![Vec3::zeros(); n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![Vec3::zeros(); n]);
    let balanced = n.div_ceil(4 * rayon::current_num_threads()).max(MIN_CHUNK);
    let chunk = settings.chunk_size.min(balanced);
    let bounds = field.bounds();
    rays.par_chunks(chunk)
        .zip(colour.par_chunks_mut(chunk))
        .zip(depth.par_chunks_mut(chunk))
        .zip(opacity.par_chunks_mut(chunk))
        .zip(spread.par_chunks_mut(chunk))
        .zip(normal.par_chunks_mut(chunk))
        .for_each(|(((((rays, colour), depth), opacity), spread), normal)| {
            let out = Chunk { colour, depth, opacity, spread, normal: with_normals.then_some(normal) };
            render_chunk(field, rays, settings, &bounds, out);
        });
    VolumeRays { colour, depth, opacity, spread, normal: with_normals.then_some(normal) }
}

/// One chunk's slices of the output (`normal` when the field has normals).
struct Chunk<'a> {
    colour: &'a mut [Vec3],
    depth: &'a mut [f32],
    opacity: &'a mut [f32],
    spread: &'a mut [f32],
    normal: Option<&'a mut [Vec3]>,
}

fn render_chunk<F: RadianceField<f32> + ?Sized>(
    field: &F,
    rays: &[Ray],
    settings: &VolumeSettings,
    bounds: &Aabb,
    out: Chunk<'_>,
) {
    let bg = Vec3::from(settings.background);
    let (near, far) = (settings.min_depth, settings.max_depth);
    let active: Vec<usize> = (0..rays.len()).filter(|&k| meets(bounds, &rays[k], near, far)).collect();
    let live: Vec<Ray> = active.iter().map(|&k| rays[k]).collect();
    // Every ray has the same bin centres: one row, broadcast to all of them.
    let centres = settings.stratified().centres(1);
    let shared = Depths::of(&centres, live.len());
    let fine = (settings.n_importance > 0 && !live.is_empty()).then(|| {
        let coarse = march(field, &live, shared, settings, false, true);
        let every = RaySamples { t: shared.t.to_owned(), delta: shared.delta.to_owned() };
        importance(&every, &coarse.weights, settings.n_importance, near, far, None)
    });
    let depths = fine.as_ref().map_or(shared, |fine| Depths::of(fine, live.len()));
    let marched = march(field, &live, depths, settings, out.normal.is_some(), false);
    out.colour.fill(bg);
    out.depth.fill(0.0);
    out.opacity.fill(0.0);
    out.spread.fill(0.0);
    for (a, &k) in active.iter().enumerate() {
        out.colour[k] = marched.colour[a] + bg * marched.transmittance[a];
        out.depth[k] = marched.depth[a];
        out.opacity[k] = marched.opacity[a];
        out.spread[k] = marched.moments[a].spread();
    }
    if let Some(normal) = out.normal {
        normal.fill(Vec3::zeros());
        for (a, &k) in active.iter().enumerate() {
            normal[k] = marched.normal[a];
        }
    }
}

/// Whether the ray's `[near, far]` segment meets `bounds`.
fn meets(bounds: &Aabb, ray: &Ray, near: f32, far: f32) -> bool {
    // A ray with a NaN or infinite origin or direction, or no direction, samples nothing: it shows the background
    // (opacity 0) instead of spreading NaN through its pixel.
    let usable = ray.origin.iter().chain(ray.dir.iter()).all(|v| v.is_finite()) && ray.dir != Vec3::zeros();
    if !usable || bounds.is_empty() {
        return false;
    }
    let inv = ray.dir.map(|d| 1.0 / d);
    bounds.ray_interval(ray.origin, inv).is_some_and(|(t0, t1)| t0 <= far && t1 >= near)
}

/// The depths and intervals of the rays' samples, `R x S`: a view of [`RaySamples`], whose single row stands
/// for every ray when they all share it.
#[derive(Clone, Copy)]
struct Depths<'a> {
    t: ArrayView2<'a, f32>,
    delta: ArrayView2<'a, f32>,
}

impl<'a> Depths<'a> {
    /// `samples` for `rays` rays: its rows, or its one row for all.
    fn of(samples: &'a RaySamples, rays: usize) -> Self {
        let shape = (rays, samples.per_ray());
        let all = |a: &'a Array2<f32>| a.broadcast(shape).expect("one row or one per ray");
        Self { t: all(&samples.t), delta: all(&samples.delta) }
    }
}

/// Running sums of a march, per ray (colour without the background).
struct Marched {
    colour: Vec<Vec3>,
    depth: Vec<f32>,
    opacity: Vec<f32>,
    normal: Vec<Vec3>,
    transmittance: Vec<f32>,
    /// The weights' depth moments, for [`VolumeRays::spread`].
    moments: Vec<Moments>,
    /// `R x S` weights when asked for (the coarse pass), else empty.
    weights: Array2<f32>,
}

/// `sum w`, `sum w t` and `sum w t^2` of a ray, in f64: the spread is a small difference of the last two over the
/// first (a 0.01 spread at depth 4 is 1e-4 of 16), which f32 sums would round away.
#[derive(Clone, Copy, Debug, Default)]
struct Moments([f64; 3]);

impl Moments {
    fn add(&mut self, w: f32, t: f32) {
        let (w, t) = (w as f64, t as f64);
        self.0[0] += w;
        self.0[1] += w * t;
        self.0[2] += w * t * t;
    }

    fn spread(&self) -> f32 {
        let [w, wt, wt2] = self.0;
        if w <= 0.0 {
            return 0.0;
        }
        let mean = wt / w;
        (wt2 / w - mean * mean).max(0.0).sqrt() as f32
    }
}

/// Marches `rays` through their `samples` in groups, dropping rays whose transmittance fell below the threshold.
///
/// A group is each live ray's next `group_size` samples that the field's [`RadianceField::clearance`] does not
/// skip (contiguous for a density with lookahead, which needs its neighbours and so skips nothing), followed by
/// the lookahead samples; rays that skip differently get groups of different lengths, padded to one width with
/// entries that add nothing (zero interval, the last real entry's geometry). The field computes colour only for
/// the samples whose weight matters ([`colour_needed`]; none in the coarse pass, `keep_weights`, which keeps the
/// weights to place the fine samples).
fn march<F: RadianceField<f32> + ?Sized>(
    field: &F,
    rays: &[Ray],
    samples: Depths<'_>,
    settings: &VolumeSettings,
    normals: bool,
    keep_weights: bool,
) -> Marched {
    let (r, per_ray) = samples.t.dim();
    let mut m = Marched {
        colour: vec![Vec3::zeros(); r],
        depth: vec![0.0; r],
        opacity: vec![0.0; r],
        normal: vec![Vec3::zeros(); if normals { r } else { 0 }],
        transmittance: vec![1.0; r],
        moments: vec![Moments::default(); r],
        weights: Array2::zeros(if keep_weights { (r, per_ray) } else { (0, 0) }),
    };
    let density = &settings.density;
    let lookahead = Density::<f32>::lookahead(density);
    // A group longer than a ray is the whole ray.
    let group = settings.group_size.min(per_ray.max(1));
    let width = group + lookahead;
    let mut next = vec![0usize; r];
    // Per ray, the weight given the background's colour so far (see `colour_needed`).
    let mut skipped = vec![0.0f32; r];
    let mut alive: Vec<usize> = if per_ray > 0 { (0..r).collect() } else { Vec::new() };
    while !alive.is_empty() {
        let n = alive.len();
        // Per live ray, its span `(from, count, end)` of `picked`: `count` sample indices of the group, then its
        // lookahead up to `end`.
        let mut picked: Vec<usize> = Vec::with_capacity(n * width);
        let mut spans: Vec<(usize, usize, usize)> = Vec::with_capacity(n);
        for &ray in &alive {
            let row = samples.t.row(ray);
            let from = picked.len();
            let mut i = next[ray];
            while picked.len() - from < group && i < per_ray {
                let clear = if lookahead == 0 { field.clearance(rays[ray].at(row[i])) } else { 0.0 };
                if clear > 0.0 {
                    // Every sample closer than `clear` past this one lies in the same empty space.
                    let stop = row[i] + clear;
                    i += 1;
                    while i < per_ray && row[i] < stop {
                        i += 1;
                    }
                } else {
                    picked.push(i);
                    i += 1;
                }
            }
            next[ray] = i;
            let count = picked.len() - from;
            picked.extend((i..per_ray).take(if count > 0 { lookahead } else { 0 }));
            spans.push((from, count, picked.len()));
        }
        // The picked samples' points, ray after ray, evaluated in one call.
        let total = picked.len();
        if total == 0 {
            break; // every live ray skipped to its end
        }
        let mut points = Array2::zeros((total, 3));
        let mut dirs = Array2::zeros((total, 3));
        for (&ray, &(from, _, end)) in alive.iter().zip(&spans) {
            for (k, &i) in (from..end).zip(&picked[from..end]) {
                let p = rays[ray].at(samples.t[[ray, i]]);
                for c in 0..3 {
                    points[[k, c]] = p[c];
                    dirs[[k, c]] = rays[ray].dir[c];
                }
            }
        }
        let sample_normals = if normals { field.normals(&points) } else { None };
        // Padded to `n x width`: a pad entry has no interval and repeats the geometry before it, so it adds no
        // optical depth under any density (a lookahead density differences it with its neighbour: 0).
        let mut t = Array2::zeros((n, width));
        let mut tau = Array2::zeros((0, 0));
        let mut needed = Vec::new();
        let values = field.eval_values_where(points, dirs, &mut |values: &Array2<f32>| {
            let (mut geometry, mut delta) = (Array2::zeros((n, width)), Array2::zeros((n, width)));
            assert_eq!(values.dim(), (total, 1), "a field returns one geometry value per point");
            for (a, (&ray, &(from, _, end))) in alive.iter().zip(&spans).enumerate() {
                let mut last = 0.0;
                for j in 0..width {
                    let k = from + j;
                    if k < end {
                        let i = picked[k];
                        last = values[[k, 0]];
                        (delta[[a, j]], t[[a, j]]) = (samples.delta[[ray, i]], samples.t[[ray, i]]);
                    }
                    geometry[[a, j]] = last;
                }
            }
            let tape = Tape::<f32>::new();
            tau = density.optical_depth(&tape.constant(geometry), &tape.constant(delta)).value().clone();
            // The lookahead samples only complete the group's last interval; theirs belong to the next group.
            for (a, &(_, count, _)) in spans.iter().enumerate() {
                tau.slice_mut(s![a, count..]).fill(0.0);
            }
            needed = if keep_weights {
                vec![false; total] // the coarse pass places samples by their weights alone
            } else {
                colour_needed(&tau, &spans, &alive, &m.transmittance, &mut skipped, settings.termination)
            };
            needed.clone()
        });
        assert_eq!(values.colour.dim(), (total, 3), "a field returns one colour per point");
        let mut colour = Array2::zeros((n * width, 3));
        let mut normal = sample_normals.as_ref().map(|_| Array2::zeros((n * width, 3)));
        for (a, &(from, _, end)) in spans.iter().enumerate() {
            for (k, &need) in (from..end).zip(&needed[from..end]) {
                let row = a * width + k - from;
                if need {
                    colour.row_mut(row).assign(&values.colour.row(k));
                } else {
                    for (c, &bg) in settings.background.iter().enumerate() {
                        colour[[row, c]] = bg;
                    }
                }
                if let (Some(out), Some(sn)) = (&mut normal, &sample_normals) {
                    out.row_mut(row).assign(&sn.row(k));
                }
            }
        }
        let tape = Tape::<f32>::new();
        let normal_var = normal.map(|a| tape.constant(a));
        let c =
            composite(&tape.constant(tau), &tape.constant(colour), &tape.constant(t), [0.0; 3], normal_var.as_ref());
        let (colour, depth, opacity, trans) =
            (c.colour.value(), c.depth.value(), c.opacity.value(), c.transmittance.value());
        let w = c.weights.value();
        for (a, &ray) in alive.iter().enumerate() {
            let t_in = m.transmittance[ray];
            m.colour[ray] += Vec3::new(colour[[a, 0]], colour[[a, 1]], colour[[a, 2]]) * t_in;
            m.depth[ray] += t_in * depth[[a, 0]];
            m.opacity[ray] += t_in * opacity[[a, 0]];
            if let Some(nv) = &c.normal {
                let nv = nv.value();
                m.normal[ray] += Vec3::new(nv[[a, 0]], nv[[a, 1]], nv[[a, 2]]) * t_in;
            }
            let (from, count, _) = spans[a];
            for j in 0..count {
                let i = picked[from + j];
                m.moments[ray].add(w[[a, j]] * t_in, samples.t[[ray, i]]);
                if keep_weights {
                    m.weights[[ray, i]] = w[[a, j]] * t_in;
                }
            }
            m.transmittance[ray] = t_in * trans[[a, 0]];
        }
        alive.retain(|&ray| m.transmittance[ray] >= settings.termination && next[ray] < per_ray);
    }
    m
}

/// Which of a group's picked samples need their colour (in the order of `picked`), and the colour budget of each
/// ray: a sample is given the background's colour instead when its ray reaches it with a transmittance below
/// `termination` (what early termination leaves out too), or while the weights so given stay within
/// `termination` in all (`skipped`, per ray, carried from group to group). `alive` names the ray of each span;
/// `transmittance` and `skipped` are indexed by ray. A ray's colour then differs from
/// evaluating every colour by at most twice the threshold (times `max |c - bg|`). Most of the samples a render
/// evaluates weigh next to nothing (in front of the surface, under the density's margin), so this leaves out
/// most colours while the error bound stays that of early termination's.
fn colour_needed(
    tau: &Array2<f32>,
    spans: &[(usize, usize, usize)],
    alive: &[usize],
    transmittance: &[f32],
    skipped: &mut [f32],
    termination: f32,
) -> Vec<bool> {
    let mut needed = vec![false; spans.last().map_or(0, |span| span.2)];
    for (a, (&(from, count, _), &ray)) in spans.iter().zip(alive).enumerate() {
        let (mut trans, skipped) = (transmittance[ray], &mut skipped[ray]);
        for j in 0..count {
            let absorbed = -(-tau[[a, j]]).exp_m1();
            let w = trans * absorbed;
            let spare = termination > 0.0 && (trans < termination || *skipped + w <= termination);
            if spare && trans >= termination {
                *skipped += w;
            }
            needed[from + j] = !spare;
            trans *= 1.0 - absorbed;
        }
    }
    needed
}
