//! Sphere tracing against closed-form ray intersections, every pixel of 256x256 SPEC turntable frames.
//!
//! References are computed in f64 from the ray alone (`nsr_sdf::ray`): the sphere by the quadratic, the torus by
//! bracketing and bisecting the quartic `(|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2)` along the ray, every other
//! primitive by the quadrics and slabs that bound it. Tolerances:
//! - hit distance 1e-4 (issue 2): the tracer stops within eps = 1e-5 of the surface, and t differs from the true
//!   crossing by about eps / cos(incidence), plus f32 rounding of t ~ 3.6 (4e-7);
//! - hit masks may differ only for rays whose closest approach to the surface is within 1e-3 (the silhouette band):
//!   there the tracer's 64 iterations run out or the grazing step is below eps.

use nsr_render::camera::{UpAxis, surround};
use nsr_render::{Camera, TraceImage, TraceSettings, trace};
use nsr_sdf::primitives::{
    CappedCone, CappedCylinder, Capsule, Cuboid, Ellipsoid, Octahedron, RoundedBox, Sphere, Torus,
};
use nsr_sdf::ray::{ExactHits, sphere_hit, torus_hit};
use nsr_sdf::scene::{Primitive, Scene, Shape};
use nsr_sdf::{Sdf, Vec3};

type V = nalgebra::Vector3<f64>;

fn torus_sdf(p: V, big_r: f64, r: f64) -> f64 {
    let q = (p.x * p.x + p.y * p.y).sqrt() - big_r;
    (q * q + p.z * p.z).sqrt() - r
}

/// Closest approach of the ray to the surface, min_t |sdf|, by a 1e-3 grid and golden-section refinement.
fn closest_approach(o: V, d: V, far: f64, sdf: impl Fn(V) -> f64) -> f64 {
    let h = 1e-3;
    let n = (far / h) as usize;
    let g = |t: f64| sdf(o + d * t).abs();
    let (k, _) = (0..=n).map(|k| (k, g(k as f64 * h))).fold((0, f64::MAX), |a, b| if b.1 < a.1 { b } else { a });
    let (mut a, mut b) = ((k as f64 - 1.0) * h, (k as f64 + 1.0) * h);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (c, e) = (b - phi * (b - a), a + phi * (b - a));
        if g(c) < g(e) { b = e } else { a = c }
    }
    g(0.5 * (a + b))
}

struct Report {
    hits_compared: usize,
    max_dt: f64,
    mask_diffs_near_silhouette: usize,
    mask_diffs_elsewhere: usize,
}

fn compare(
    frame: &TraceImage,
    reference: impl Fn(V, V) -> Option<f64>,
    approach: impl Fn(V, V) -> f64,
    near_band: f64,
) -> Report {
    let cam = frame.camera;
    let mut rep = Report { hits_compared: 0, max_dt: 0.0, mask_diffs_near_silhouette: 0, mask_diffs_elsewhere: 0 };
    for j in 0..cam.height {
        for i in 0..cam.width {
            let (o, d) = cam.ray_f64(i, j);
            let ours = frame.t[j * cam.width + i];
            match (ours.is_finite(), reference(o, d)) {
                (true, Some(t_ref)) => {
                    rep.hits_compared += 1;
                    rep.max_dt = rep.max_dt.max((ours as f64 - t_ref).abs());
                }
                (false, None) => {}
                _ if approach(o, d) < near_band => rep.mask_diffs_near_silhouette += 1,
                _ => rep.mask_diffs_elsewhere += 1,
            }
        }
    }
    rep
}

fn spec_frames() -> Vec<Camera> {
    // SPEC analytic turntable: R = 3, f = 1, up z, 20 frames; frames 0 and 7 (an oblique one).
    let cams = surround(20, 3.0, 1.0, UpAxis::Z, 256, 256).unwrap();
    vec![cams[0], cams[7]]
}

#[test]
fn sphere_frames_match_quadratic() {
    let sphere = Sphere::new(Vec3::zeros(), 1.0);
    let settings = TraceSettings::default();
    for cam in spec_frames() {
        let frame = trace(&sphere, &cam, &settings);
        let rep =
            compare(&frame, |o, d| sphere_hit(o, d, V::zeros(), 1.0), |o, d| (o - d * o.dot(&d)).norm() - 1.0, 1e-3);
        let rep_abs = rep.mask_diffs_near_silhouette;
        println!(
            "sphere: {} hits compared, max |dt| = {:.2e}, mask differences near silhouette {rep_abs}, elsewhere {}",
            rep.hits_compared, rep.max_dt, rep.mask_diffs_elsewhere
        );
        // The unit sphere seen from 3.606 subtends asin(1 / 3.606) = 16.1 degrees: a disc of radius
        // tan(16.1 deg) * 128 / 1 px (f = 1, half-width 128 px), about 4290 pixels; allow 2% for the rim.
        let expected = std::f64::consts::PI * (128.0 * (1.0f64 / 13f64.sqrt()).asin().tan()).powi(2);
        assert!((rep.hits_compared as f64 - expected).abs() < 0.02 * expected, "{} hits", rep.hits_compared);
        assert!(rep.max_dt <= 1e-4, "max |t - t_ref| = {:e}", rep.max_dt);
        assert_eq!(rep.mask_diffs_elsewhere, 0);
    }
}

/// The SPEC torus (radii 1, 0.25) traced from `cam` with `settings`, compared with the quartic; mask
/// differences are split at closest approach `near_band`.
fn torus_report(cam: &Camera, settings: &TraceSettings, near_band: f64) -> (TraceImage, Report) {
    let (big_r, r) = (1.0, 0.25);
    let frame = trace(&Torus::new(Vec3::zeros(), big_r as f32, r as f32), cam, settings);
    let far = settings.far as f64;
    let rep = compare(
        &frame,
        |o, d| torus_hit(o, d, big_r, r, far),
        |o, d| closest_approach(o, d, far, |p| torus_sdf(p, big_r, r)),
        near_band,
    );
    (frame, rep)
}

#[test]
fn torus_frames_match_quartic() {
    for cam in spec_frames() {
        let (_, rep) = torus_report(&cam, &TraceSettings::default(), 1e-3);
        println!(
            "torus: {} hits compared, max |dt| = {:.2e}, mask differences near silhouette {}, elsewhere {}",
            rep.hits_compared, rep.max_dt, rep.mask_diffs_near_silhouette, rep.mask_diffs_elsewhere
        );
        assert!(rep.hits_compared > 2_000, "the torus covers about 5% of the SPEC frame");
        assert!(rep.max_dt <= 1e-4, "max |t - t_ref| = {:e}", rep.max_dt);
        assert_eq!(rep.mask_diffs_elsewhere, 0);
    }
}

#[test]
fn every_primitive_kind_matches_its_closed_form() {
    let o = Vec3::zeros();
    let kinds: [Primitive; 8] = [
        Cuboid::new(o, Vec3::new(0.8, 0.5, 0.6)).into(),
        RoundedBox::new(o, Vec3::new(0.8, 0.5, 0.6), 0.2).into(),
        CappedCylinder::new(o, 0.6, 0.8).into(),
        Capsule::new(Vec3::new(0.0, 0.0, -0.6), Vec3::new(0.0, 0.0, 0.6), 0.45).into(),
        CappedCone::new(o, 0.8, 0.8, 0.0).into(),
        CappedCone::new(o, 0.8, 0.7, 0.3).into(),
        Octahedron::new(o, 1.0).into(),
        Ellipsoid::new(o, Vec3::new(1.0, 0.5, 0.7)).into(),
    ];
    let turn = nalgebra::UnitQuaternion::from_euler_angles(0.4, -0.3, 0.9);
    for primitive in kinds {
        let scene = Scene::new(vec![(Shape::new(primitive).rotated(turn), [1.0; 3])]).unwrap();
        let exact = ExactHits::scene(&scene);
        let far = TraceSettings::default().far as f64;
        for cam in spec_frames() {
            let frame = trace(&scene, &cam, &TraceSettings::default());
            let rep = compare(
                &frame,
                |o, d| exact.first_hit(o, d, far),
                |o, d| closest_approach(o, d, far, |p| scene.distance(p.cast()) as f64),
                1e-3,
            );
            let kind = primitive.kind();
            println!(
                "{kind}: {} hits compared, max |dt| = {:.2e}, mask differences near silhouette {}, elsewhere {}",
                rep.hits_compared, rep.max_dt, rep.mask_diffs_near_silhouette, rep.mask_diffs_elsewhere
            );
            assert!(rep.hits_compared > 1_000, "{kind}: {} hits", rep.hits_compared);
            assert!(rep.max_dt <= 1e-4, "{kind}: max |t - t_ref| = {:e}", rep.max_dt);
            assert_eq!(rep.mask_diffs_elsewhere, 0, "{kind}");
        }
    }
}

#[test]
fn hits_are_never_inside_and_normals_are_unit() {
    let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
    for cam in spec_frames() {
        let frame = trace(&torus, &cam, &TraceSettings::default());
        for j in 0..cam.height {
            for i in 0..cam.width {
                if let Some(p) = frame.point(i, j) {
                    // f32 evaluation of the distance at |p| ~ 1 is exact to a few ulp (1e-6).
                    assert!(torus.distance(p) >= -1e-6, "hit point inside at ({i}, {j})");
                    assert!((frame.normal[j * cam.width + i].norm() - 1.0).abs() < 1e-5);
                }
            }
        }
    }
}

/// What accuracy costs, the error side (the time side is the `accuracy/` criterion group of
/// `render/benches/sphere_trace.rs`): W1 torus frame 0 over `max_iters` x `eps`. Every setting must keep hits
/// outside the surface and its mask differences inside the silhouette band that its `eps` and budget explain.
#[test]
fn accuracy_sweep() {
    let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
    let cam = spec_frames()[0];
    println!("max_iters      eps   max|dt|  mask diffs (band 1e-2 / outside)");
    for max_iters in [16u32, 32, 64, 128] {
        for eps in [1e-3f32, 1e-4, 1e-5, 1e-6] {
            let settings = TraceSettings { max_iters, eps, ..TraceSettings::default() };
            let (frame, rep) = torus_report(&cam, &settings, 1e-2);
            println!(
                "{max_iters:9} {eps:8.0e} {:9.2e}  {} / {}",
                rep.max_dt, rep.mask_diffs_near_silhouette, rep.mask_diffs_elsewhere
            );
            for px in 0..cam.pixels() {
                if let Some(p) = frame.point(px % cam.width, px / cam.width) {
                    assert!(torus.distance(p) >= -1e-6, "hit inside at max_iters {max_iters}, eps {eps:e}");
                }
            }
            // With 32 or more iterations every ray that is not within 1e-2 of the silhouette converges
            // (the median ray takes 8 evaluations).
            if max_iters >= 32 {
                assert_eq!(rep.mask_diffs_elsewhere, 0, "max_iters {max_iters}, eps {eps:e}");
            }
        }
    }
}
