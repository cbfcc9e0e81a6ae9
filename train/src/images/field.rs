//! The trained networks as radiance fields for `nsr_render::volume`: on a training tape ([`TapeField`]: the
//! parameters are leaves there, so a loss on the composited colours reaches them), and frozen for images
//! ([`FrozenField`]: no tape, the fused inference path where it applies, and an occupancy grid's clearance, so
//! the image renderer skips empty space without running the networks).

use crate::model::{Activation, Harmonic, NeuralSdf, RadianceLayout, RadianceNetwork};
use nsr_autodiff::fused::{Dense, DenseStack};
use nsr_autodiff::ndarray::{Array2, ArrayView2, Axis, s};
use nsr_autodiff::{Real, Tape, Var};
use nsr_render::accel::{GridSettings, OccupancyGrid};
use nsr_render::volume::{FieldOutput, FieldValues, RadianceField, VolumeSettings};
use nsr_sdf::{Aabb, Vec3};

/// The networks on a tape, with their parameters `w` (leaves of that tape, in the network's order).
pub struct TapeField<'a, T: Real> {
    /// The networks.
    pub net: &'a RadianceNetwork,
    /// Their parameters on the tape.
    pub w: &'a [Var<T>],
}

impl<T: Real> RadianceField<T> for TapeField<'_, T> {
    fn eval(&self, points: &Var<T>, dirs: &Var<T>) -> FieldOutput<T> {
        let out = self.net.forward_var(self.w, points, dirs);
        FieldOutput { geometry: out.geometry, colour: out.colour }
    }
}

/// The geometry value given to points outside the scene box: far outside any surface, so no density (finite, so
/// no density formula meets an infinity).
pub const OUTSIDE_SCENE: f32 = 1e3;

/// Where a frozen field answers without its networks: outside the scene box, and where an occupancy grid over
/// the trunk's distance proves a point farther outside the surface than the density's margin.
pub struct EmptySpace {
    /// The grid (built from the trunk's distance network over the scene box).
    pub grid: OccupancyGrid,
    /// The scene box: the scene lies in it (`data.bounds`), so outside it there is nothing to render.
    pub scene: Aabb,
    /// Points the grid proves at least this far outside the surface get that bound as their geometry and no
    /// colour: the density there adds at most the renderer's threshold of optical depth per sample.
    pub margin: f32,
}

impl EmptySpace {
    /// A grid over `scene` for the trunk of `net`, skipping space more than `margin` outside its surface.
    pub fn build(net: &RadianceNetwork, scene: Aabb, settings: GridSettings, margin: f32) -> Self {
        let sdf = NeuralSdf::new(&net.distance_network(), scene);
        Self { grid: OccupancyGrid::build(&sdf, scene, settings, sdf.sampled_slope()), scene, margin }
    }

    /// The geometry value the grid vouches for at `p`, when `p` is in empty space.
    pub(crate) fn bound(&self, p: Vec3) -> Option<f32> {
        if !self.scene.contains(p) {
            return Some(OUTSIDE_SCENE);
        }
        self.grid.bound(p).filter(|&b| b > self.margin)
    }

    /// How far from `p` everything stays in empty space: to the scene box from outside it, else as far as the
    /// grid's distance bound stays beyond the margin (the bound shrinks by at most the distance moved).
    pub(crate) fn clearance(&self, p: Vec3) -> f32 {
        if !self.scene.contains(p) {
            return self.scene.distance(p);
        }
        self.grid.bound(p).map_or(0.0, |b| (b - self.margin).max(0.0))
    }
}

/// The SDF level beyond which a sample of `settings`' density adds less than `eps` optical depth over an interval
/// of up to `bins` bins: two for training's jittered samples, one for images' bin centres.
pub fn empty_margin(settings: &VolumeSettings, eps: f32, bins: f32) -> f32 {
    let length = bins * settings.stratified().bin_width();
    settings.density.margin(eps.max(f32::MIN_POSITIVE), length).unwrap_or(f32::INFINITY)
}

/// A copy of the networks' weights for rendering without a tape (thread-safe).
pub struct FrozenField {
    layout: RadianceLayout,
    weights: Vec<Array2<f32>>,
    /// The fused inference stacks where they apply: ReLU, no skips, no normal input.
    stacks: Option<Stacks>,
    /// Where the field is known to be empty.
    empty: Option<EmptySpace>,
    bounds: Aabb,
}

impl FrozenField {
    /// Freezes `net`; `bounds` is where its geometry lives (rays that miss it are background), `empty` where the
    /// networks need not run.
    pub fn new(net: &RadianceNetwork, bounds: Aabb, empty: Option<EmptySpace>) -> Self {
        let weights = net.values();
        let cfg = net.config();
        let plain = cfg.activation == Activation::Relu
            && cfg.trunk_skips.is_empty()
            && cfg.colour_skips.is_empty()
            && !cfg.normal_input;
        let (trunk, colour) = net.layout.param_ranges();
        let stacks = plain.then(|| Stacks::new(&weights[trunk], &weights[colour], cfg.feature_width));
        Self { layout: net.layout.clone(), weights, stacks, empty, bounds }
    }

    /// The networks frozen for images rendered with `settings`: for a surface, empty space (where the density adds
    /// less than the renderer's termination threshold of optical depth per sample) answered by an occupancy grid.
    pub fn for_images(net: &RadianceNetwork, scene: Aabb, settings: &VolumeSettings, surface: bool) -> Self {
        let empty = surface.then(|| {
            let margin = empty_margin(settings, settings.termination, 1.0);
            EmptySpace::build(net, scene, GridSettings::default(), margin)
        });
        Self::new(net, scene, empty)
    }

    /// Geometry at `points` and colour at the rows `needs_colour` picks from it (the others 0), as the renderer's
    /// [`FieldValues`]: the colour head runs on the picked rows only.
    fn evaluate(
        &self,
        points: Array2<f32>,
        dirs: Array2<f32>,
        needs_colour: &mut dyn FnMut(&Array2<f32>) -> Vec<bool>,
    ) -> FieldValues<f32> {
        let Some(Stacks { trunk, colour }) = &self.stacks else {
            let tape = Tape::new();
            // A normal input needs the gradient of the geometry with respect to the points: record only then.
            let _recording = tape.set_recording(self.layout.config.normal_input);
            let w: Vec<_> = self.weights.iter().map(|a| tape.constant(a.clone())).collect();
            let p = tape.var(points);
            let out = self.layout.forward_var(&w, &p, &tape.constant(dirs));
            let geometry = out.geometry.value().clone();
            needs_colour(&geometry);
            return FieldValues { geometry, colour: out.colour.value().clone() };
        };
        let cfg = &self.layout.config;
        let encoded = cfg.point_encoding().encode(&self.weights, points.view());
        // The geometry, and what the colour head reads of each row: `width` columns from `offset` of `from`.
        let (geometry, from, offset, width) = match trunk {
            Trunk::Whole(whole) => {
                let mut out = Array2::zeros((points.nrows(), whole.outputs()));
                whole.forward(encoded.view(), out.view_mut());
                (out.slice(s![.., 0..1]).to_owned(), out, 1, cfg.feature_width)
            }
            Trunk::Split { hidden, geometry } => {
                let mut h = Array2::zeros((points.nrows(), hidden.outputs()));
                hidden.forward(encoded.view(), h.view_mut());
                let mut g = Array2::zeros((points.nrows(), 1));
                geometry.forward(h.view(), g.view_mut());
                let width = h.ncols();
                (g, h, 0, width)
            }
        };
        let rows: Vec<usize> =
            needs_colour(&geometry).iter().enumerate().filter(|(_, c)| **c).map(|(k, _)| k).collect();
        // The colour head's input, row by row: the trunk's features (or last hidden layer), then the view
        // direction's encoding.
        let stride = from.ncols();
        let from = from.as_slice().expect("fresh");
        let directions = cfg.direction_freqs.map(|freqs| {
            let picked = Array2::from_shape_fn((rows.len(), 3), |(i, c)| dirs[[rows[i], c]]);
            direction_codes(Harmonic { freqs }, picked.view())
        });
        let mut x = Vec::with_capacity(rows.len() * colour.inputs());
        for (i, &k) in rows.iter().enumerate() {
            x.extend_from_slice(&from[k * stride + offset..][..width]);
            if let Some((codes, run)) = &directions {
                x.extend_from_slice(codes.row(run[i]).as_slice().expect("fresh"));
            }
        }
        let x = Array2::from_shape_vec((rows.len(), colour.inputs()), x).expect("one input row a colour");
        let mut rgb = Array2::zeros((rows.len(), 3));
        colour.forward(x.view(), rgb.view_mut());
        rgb.mapv_inplace(|z| 1.0 / (1.0 + (-z).exp()));
        let mut all = Array2::zeros((points.nrows(), 3));
        let (from, to) = (rgb.as_slice().expect("fresh"), all.as_slice_mut().expect("fresh"));
        for (rgb, &k) in from.chunks_exact(3).zip(&rows) {
            to[3 * k..][..3].copy_from_slice(rgb);
        }
        FieldValues { geometry, colour: all }
    }
}

/// The networks as fused inference stacks.
struct Stacks {
    trunk: Trunk,
    /// The colour head, on what [`Trunk`] hands it and the view direction's encoding.
    colour: DenseStack,
}

/// How the trunk runs.
enum Trunk {
    /// In one stack, to the geometry and the features.
    Whole(DenseStack),
    /// To its last hidden layer `h`, then to the geometry alone; the colour head reads `h`, its first layer
    /// composed with the trunk's last.
    Split { hidden: DenseStack, geometry: DenseStack },
}

impl Stacks {
    /// The stacks of a trunk and a colour head given as `w0, b0, w1, b1, ...` (`in x out` weights, `1 x out`
    /// biases), the trunk's outputs the geometry then `feature_width` features.
    ///
    /// The trunk's last layer is linear, so the colour head's first layer on its features `W h + b` is the layer
    /// `(C W) h + C b` on `h`. Where the features are at least as wide as `h` (the course network: 128 and 128),
    /// the colour head costs no more on `h`, and the trunk's last layer, run on every sample, shrinks to the
    /// geometry's one column: 16% of the course trunk's multiply-adds. The product is formed once, in f64.
    fn new(trunk: &[Array2<f32>], colour: &[Array2<f32>], feature_width: usize) -> Self {
        let (last_w, last_b) = (&trunk[trunk.len() - 2], &trunk[trunk.len() - 1]);
        let hidden_width = last_w.nrows();
        if feature_width < hidden_width {
            return Self { trunk: Trunk::Whole(stack(trunk, false)), colour: stack(colour, false) };
        }
        // Every trunk has a hidden layer (`implicit_function.n_layers_distance` >= 1).
        let hidden = stack(&trunk[..trunk.len() - 2], true);
        let geometry = stack(&[last_w.slice(s![.., 0..1]).to_owned(), last_b.slice(s![.., 0..1]).to_owned()], false);
        let f64s = |a: ArrayView2<'_, f32>| a.mapv(f64::from);
        let features_in = f64s(colour[0].slice(s![..feature_width, ..]));
        let folded_w = f64s(last_w.slice(s![.., 1..])).dot(&features_in);
        let folded_b = f64s(last_b.slice(s![.., 1..])).dot(&features_in) + f64s(colour[1].view());
        let first = nsr_autodiff::ndarray::concatenate(
            Axis(0),
            &[folded_w.mapv(|v| v as f32).view(), colour[0].slice(s![feature_width.., ..])],
        )
        .expect("the colour head's first layer: one column per unit");
        let mut head = vec![first, folded_b.mapv(|v| v as f32)];
        head.extend(colour[2..].iter().cloned());
        Self { trunk: Trunk::Split { hidden, geometry }, colour: stack(&head, false) }
    }
}

/// `w0, b0, w1, b1, ...` as a stack, ReLU after every layer but the last, and after the last too when
/// `relu_last` (the trunk's hidden layers on their own).
fn stack(w: &[Array2<f32>], relu_last: bool) -> DenseStack {
    let last = w.len() / 2 - 1;
    let layers: Vec<Dense<'_>> = w
        .chunks_exact(2)
        .enumerate()
        .map(|(l, wb)| Dense {
            weight: wb[0].view(),
            bias: wb[1].as_slice().expect("biases are standard layout"),
            relu: l < last || relu_last,
        })
        .collect();
    DenseStack::new(&layers)
}

/// The encodings of `dirs`, computed once per run of equal rows, and each row's run: the renderer hands each
/// ray's samples together, all with the ray's direction, so a view encodes one direction a ray instead of one a
/// sample.
fn direction_codes(encoding: Harmonic, dirs: ArrayView2<'_, f32>) -> (Array2<f32>, Vec<usize>) {
    let n = dirs.nrows();
    let starts: Vec<usize> = (0..n).filter(|&i| i == 0 || dirs.row(i) != dirs.row(i - 1)).collect();
    let mut run = Vec::with_capacity(n);
    for (r, &start) in starts.iter().enumerate() {
        let end = starts.get(r + 1).copied().unwrap_or(n);
        run.extend(std::iter::repeat_n(r, end - start));
    }
    (encoding.encode(dirs.select(Axis(0), &starts).view()), run)
}

impl RadianceField<f32> for FrozenField {
    fn eval(&self, points: &Var<f32>, dirs: &Var<f32>) -> FieldOutput<f32> {
        let v = self.eval_values(points.value().clone(), dirs.value().clone());
        FieldOutput { geometry: points.constant(v.geometry), colour: points.constant(v.colour) }
    }

    /// Every point through the networks: the image renderer has already passed over the samples the grid
    /// vouches for ([`RadianceField::clearance`]), so asking the grid again here would find none.
    fn eval_values(&self, points: Array2<f32>, dirs: Array2<f32>) -> FieldValues<f32> {
        let n = points.nrows();
        self.evaluate(points, dirs, &mut |_| vec![true; n])
    }

    /// The colour head on the rows asked for only.
    fn eval_values_where(
        &self,
        points: Array2<f32>,
        dirs: Array2<f32>,
        needs_colour: &mut dyn FnMut(&Array2<f32>) -> Vec<bool>,
    ) -> FieldValues<f32> {
        self.evaluate(points, dirs, needs_colour)
    }

    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn clearance(&self, p: Vec3) -> f32 {
        self.empty.as_ref().map_or(0.0, |e| e.clearance(p))
    }
}
