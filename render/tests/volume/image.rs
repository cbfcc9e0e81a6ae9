//! The image path against the training path, early termination, bounds.

use crate::common::*;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{Tape, Var};
use nsr_render::volume::{
    Density, DensityKind, FieldOutput, RadianceField, SdfField, VolumeSettings, render_batch, render_rays,
};
use nsr_sdf::primitives::Sphere;
use nsr_sdf::{Aabb, Vec3};

const KINDS: [DensityKind; 4] = [
    DensityKind::VolSdf { alpha: 20.0, beta: 0.05 },
    DensityKind::NeusNaive { s: 30.0 },
    DensityKind::NeusUnbiased { s: 30.0 },
    DensityKind::Nerf,
];

/// The unit sphere with a colour that varies in space; its geometry is the SDF `f`, or for NeRF the raw density
/// `10 (1 - f)` (10 on the surface, 0 from 1 outside it on).
struct Sharp {
    sphere: SdfField<Sphere>,
    nerf: bool,
    /// Whether it vouches for empty space ([`RadianceField::clearance`], the sphere's distance past the margin).
    skips: bool,
}

impl RadianceField<f32> for Sharp {
    fn eval(&self, points: &Var<f32>, dirs: &Var<f32>) -> FieldOutput<f32> {
        let out = self.sphere.eval(points, dirs);
        // Colour varies with position so that the test sees where the weight is; raw density 10 (1 - f) for NeRF.
        let colour = points.scale(0.3).shift(0.5).clamp(0.0, 1.0);
        let geometry = if self.nerf { out.geometry.affine(-10.0, 10.0) } else { out.geometry };
        FieldOutput { geometry, colour }
    }
    fn bounds(&self) -> Aabb {
        self.sphere.bounds()
    }
    fn clearance(&self, p: Vec3) -> f32 {
        if self.skips { RadianceField::<f32>::clearance(&self.sphere, p) } else { 0.0 }
    }
    fn normals(&self, points: &Array2<f32>) -> Option<Array2<f32>> {
        self.sphere.normals(points)
    }
}

fn sharp(kind: DensityKind) -> Sharp {
    let margin = kind.margin(1e-7, FAR - NEAR).unwrap_or(f32::INFINITY);
    let nerf = kind == DensityKind::Nerf;
    let sphere = SdfField::new(Sphere::new(Vec3::zeros(), 1.0), [0.0; 3], if nerf { 2.0 } else { margin });
    Sharp { sphere, nerf, skips: false }
}

#[test]
fn skipping_empty_space_changes_less_than_the_margin_and_evaluates_less() {
    let rays = camera_rays(3.0);
    let bg = [0.0f32, 0.0, 1.0];
    for kind in KINDS {
        for group_size in [1, 7, 32] {
            let set = VolumeSettings { group_size, background: bg, ..settings(kind, 128) };
            let plain = Counting::new(sharp(kind));
            let full = render_rays(&plain, &rays, &set);
            let skipping = Counting::new(Sharp { skips: true, ..sharp(kind) });
            let skipped = render_rays(&skipping, &rays, &set);
            let (all, some) = (plain.take(), skipping.take());
            // The skipped samples lie beyond the margin, where the whole ray gathers at most 1e-7 of optical depth
            // (VolSDF, naive NeuS; NeRF's raw density is 0 there): weights move by at most that. The groups differ
            // (each is the next `group_size` samples not skipped), so transmittance is multiplied in a different
            // order: a few f32 ulps per group product, over at most 128 groups, of values <= 6 (depth).
            let bound = 1e-7 + 128.0 * 4.0 * EPS32 * 6.0;
            for k in 0..rays.len() {
                let d = [
                    (skipped.colour[k] - full.colour[k]).amax(),
                    (skipped.depth[k] - full.depth[k]).abs(),
                    (skipped.opacity[k] - full.opacity[k]).abs(),
                    (skipped.normal.as_ref().unwrap()[k] - full.normal.as_ref().unwrap()[k]).amax(),
                ];
                let d = d.iter().fold(0.0f32, |a, &b| a.max(b)) as f64;
                assert!(d <= bound, "{kind:?} group {group_size} ray {k}: skipping changed a value by {d}");
            }
            if Density::<f32>::lookahead(&kind) > 0 {
                // A density that reads the next sample cannot skip: it evaluates as before, to the bit.
                assert_eq!((some, &skipped), (all, &full), "{kind:?}");
            } else if kind == DensityKind::Nerf {
                // Its margin of 2 reaches past every sample of these rays (t in [2, 6], 4 from the centre).
                assert_eq!(some, all);
            } else {
                // Only the samples beyond the margin (~1 for VolSDF at 1e-7) can go: the empty space in front.
                assert!(some < all, "{kind:?} group {group_size}: {some} of {all} points evaluated");
                eprintln!("{kind:?} group {group_size}: {some} of {all} points evaluated");
            }
        }
    }
}

#[test]
fn grouped_image_path_equals_the_training_path() {
    let rays = camera_rays(1.0);
    let bg = [0.1f32, 0.2, 0.3];
    let mut worst = 0.0f64;
    for kind in KINDS {
        let field = sharp(kind);
        // Group sizes that split the 128 samples evenly, unevenly, and not at all.
        for group_size in [1, 7, 32, 128] {
            let set = VolumeSettings { group_size, background: bg, ..settings(kind, 128) };
            let img = render_rays(&field, &rays, &set);
            let tape = Tape::<f32>::new();
            let samples = set.stratified().centres(rays.len());
            let out = render_batch(&tape, &field, &kind, &rays, &samples, bg);
            let c = &out.composited;
            // Rays missing the bounds keep the exact background in the image path; the training path evaluates
            // them and gets at most the 1e-7 optical depth the margin leaves out. Elsewhere the two differ only by
            // rounding: group products of transmittance against one exclusive cumsum, each T_i off by at most
            // T_i n EPS32 C_i <= n EPS32 / e (C_i its exponent), summed over n = 128 samples in each of two renders:
            // 2 n^2 EPS32 / e = 1.4e-3 at worst per unit of the values summed, which are <= 6 (depth).
            let bound = 2.0 * 128.0f64.powi(2) * EPS32 / std::f64::consts::E * 6.0 + 1e-7;
            for k in 0..rays.len() {
                let diffs = [
                    (img.colour[k]
                        - Vec3::new(c.colour.value()[[k, 0]], c.colour.value()[[k, 1]], c.colour.value()[[k, 2]]))
                    .amax(),
                    (img.depth[k] - c.depth.value()[[k, 0]]).abs(),
                    (img.opacity[k] - c.opacity.value()[[k, 0]]).abs(),
                ];
                let d = diffs.iter().fold(0.0f32, |a, &b| a.max(b)) as f64;
                assert!(d <= bound, "{kind:?} group {group_size} ray {k}: differs by {d}");
                worst = worst.max(d);
            }
        }
    }
    eprintln!("grouped image path vs training path: worst difference {worst:.2e}");
}

#[test]
fn early_termination_stays_within_the_threshold_and_evaluates_less() {
    let rays = camera_rays(3.0);
    let bg = [0.0f32, 0.0, 1.0];
    for kind in KINDS {
        let field = Counting::new(sharp(kind));
        let full = render_rays(&field, &rays, &VolumeSettings { background: bg, ..settings(kind, 128) });
        let full_count = field.take();
        for threshold in [1e-2f32, 1e-3, 1e-4] {
            let set = VolumeSettings { background: bg, termination: threshold, ..settings(kind, 128) };
            let cut = render_rays(&field, &rays, &set);
            let count = field.take();
            // A ray stops once T < threshold; the weight it would still have gathered is T minus what is left
            // at the end, <= threshold, and goes to the background instead: depth moves by at most threshold far,
            // opacity and normals by threshold. Colour also gives the background's to the samples whose colour it
            // leaves out (at most threshold of a ray's weight in all), so colours (in [0, 1]) move by at most
            // 2 threshold max |c - bg| <= 2 threshold; plus
            // the rounding of the dropped groups' additions: the groups both renders evaluate are computed row by
            // row, identically, so a few f32 ulps of values <= 6 (1e-6, 1e-5 for depth).
            let th = threshold as f64;
            let mut worst = [0.0f64; 4];
            for k in 0..rays.len() {
                let dc = (cut.colour[k] - full.colour[k]).amax() as f64;
                let dd = (cut.depth[k] - full.depth[k]).abs() as f64;
                let dopa = (cut.opacity[k] - full.opacity[k]).abs() as f64;
                let dn = (cut.normal.as_ref().unwrap()[k] - full.normal.as_ref().unwrap()[k]).amax() as f64;
                assert!(
                    dc <= 2.0 * th + 1e-6 && dd <= th * FAR as f64 + 1e-5,
                    "{kind:?} {threshold} ray {k}: {dc} {dd}"
                );
                assert!(dopa <= th + 1e-6 && dn <= th + 1e-6, "{kind:?} {threshold} ray {k}: {dopa} {dn}");
                worst = [
                    worst[0].max(dc / (2.0 * th)),
                    worst[1].max(dd / (th * 6.0)),
                    worst[2].max(dopa / th),
                    worst[3].max(dn / th),
                ];
            }
            eprintln!(
                "{kind:?} threshold {threshold:e}: {count} of {full_count} points evaluated ({:.0}%), worst \
                 change / bound: colour {:.3}, depth {:.3}, opacity {:.3}, normal {:.3}",
                100.0 * count as f64 / full_count as f64,
                worst[0],
                worst[1],
                worst[2],
                worst[3]
            );
            // Naive NeuS integrates to 1 / cos(incidence) per crossing, so only grazing rays become opaque enough
            // to stop (T = e^-2 = 0.14 through the centre); the others stop early on every ray that hits.
            assert!(count <= full_count);
            if !matches!(kind, DensityKind::NeusNaive { .. }) {
                assert!(count < full_count, "{kind:?}: early termination saved nothing");
            }
        }
    }
}

#[test]
fn colour_is_asked_for_only_where_a_sample_weighs_and_never_read_elsewhere() {
    let rays = camera_rays(3.0);
    let bg = [0.2f32, 0.4, 0.6];
    for kind in KINDS {
        for threshold in [0.0f32, 1e-4, 1e-2] {
            let set = VolumeSettings { background: bg, termination: threshold, ..settings(kind, 128) };
            let field = ColourOnDemand::new(sharp(kind));
            // The NaN the wrapper leaves in every colour not asked for would reach the pixel if the renderer read
            // it: the images must be the same, to the bit, as from the field that computes every colour.
            let on_demand = render_rays(&field, &rays, &set);
            assert_eq!(on_demand, render_rays(&sharp(kind), &rays, &set), "{kind:?} {threshold}");
            let (points, colours) = field.take();
            eprintln!("{kind:?} threshold {threshold:e}: colour at {colours} of {points} points");
            if threshold == 0.0 && matches!(kind, DensityKind::NeusUnbiased { .. }) {
                // A group's lookahead samples only close its last interval: no weight there, so no colour.
                assert!(colours < points, "{kind:?}: lookahead colours asked for");
            } else if threshold == 0.0 {
                assert_eq!(colours, points, "{kind:?}: without a threshold every colour counts");
            } else {
                assert!(colours < points, "{kind:?} {threshold}: no colour left out");
            }
        }
    }
}

#[test]
fn rays_missing_the_bounds_get_the_background_unevaluated() {
    let rays = camera_rays(1.0);
    let kind = DensityKind::VolSdf { alpha: 10.0, beta: 0.05 };
    let margin = kind.margin(1e-6, FAR - NEAR).unwrap();
    let field = Counting::new(Unskipped(SdfField::new(Sphere::new(Vec3::zeros(), 1.0), [1.0; 3], margin)));
    let bg = [0.3f32, 0.6, 0.9];
    let out = render_rays(&field, &rays, &VolumeSettings { background: bg, ..settings(kind, 128) });
    // The bounds are the cube of half-side 1 + margin; a ray meets it iff its slab intervals overlap (checked here
    // in f64, independently of the renderer's f32 test, away from grazing rays by 1e-4).
    let half = 1.0 + margin as f64;
    let mut inside = 0;
    for (k, ray) in rays.iter().enumerate() {
        let (mut t0, mut t1) = (NEAR as f64, FAR as f64);
        for a in 0..3 {
            let (o, d) = (ray.origin[a] as f64, ray.dir[a] as f64);
            let (ta, tb) = ((-half - o) / d, (half - o) / d);
            (t0, t1) = (t0.max(ta.min(tb)), t1.min(ta.max(tb)));
        }
        if t1 - t0 < -1e-4 {
            assert_eq!(out.colour[k], Vec3::from(bg), "ray {k} misses the bounds: background");
            assert_eq!((out.depth[k], out.opacity[k]), (0.0, 0.0));
        } else if t1 - t0 > 1e-4 {
            inside += 1;
        } else {
            panic!("ray {k} grazes the bounds; move the camera");
        }
    }
    // Without early termination every ray that meets the bounds evaluates all 128 samples, the others none.
    assert!(inside > 0 && inside < rays.len(), "{inside} rays meet the bounds: the test needs both kinds");
    assert_eq!(field.take(), inside * 128);
}
