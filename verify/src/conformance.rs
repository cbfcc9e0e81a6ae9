//! One conformance suite for every implementation of [`Sdf`]: primitives, operations, placed shapes, scenes (BVH
//! and brute force), trained networks and the skipping field in front of them all run the same checks
//! (gradients against finite differences, batch against scalar, bounds, the Lipschitz bound, awkward inputs),
//! as `verify/tests/conformance.rs` does.

use nalgebra::UnitQuaternion;
use nsr_sdf::ops::SdfExt;
use nsr_sdf::primitives::*;
use nsr_sdf::scene::{Scene, Shape};
use nsr_sdf::{Aabb, Points, Sdf, Vec3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// A field under test, whether it claims to be an exact distance, and a name for messages.
pub struct Case {
    /// Named in failure messages.
    pub name: &'static str,
    /// The field.
    pub field: Box<dyn Sdf>,
    /// Whether it claims to be an exact Euclidean distance (unit gradient, tight bounds).
    pub exact: bool,
}

/// A case of `field`.
pub fn case(name: &'static str, field: impl Sdf + 'static, exact: bool) -> Case {
    Case { name, field: Box::new(field), exact }
}

/// Every primitive, off-centre and with unequal parameters so no symmetry hides a bug.
pub fn primitives() -> Vec<Case> {
    let c = Vec3::new(0.2, -0.1, 0.3);
    vec![
        case("sphere", Sphere::new(c, 0.8), true),
        case("box", Cuboid::new(c, Vec3::new(0.9, 0.5, 0.7)), true),
        case("rounded_box", RoundedBox::new(c, Vec3::new(0.9, 0.5, 0.7), 0.2), true),
        case("torus", Torus::new(c, 0.8, 0.3), true),
        case("capped_cylinder", CappedCylinder::new(c, 0.6, 0.8), true),
        case("capsule", Capsule::new(Vec3::new(-0.5, 0.2, 0.1), Vec3::new(0.6, -0.3, 0.7), 0.4), true),
        case("capped_cone", CappedCone::new(c, 0.7, 0.9, 0.3), true),
        case("pointed_cone", CappedCone::new(c, 0.8, 0.7, 0.0), true),
        case("plane", Plane::new(Vec3::new(0.3, -0.5, 0.8), 0.2), true),
        case("octahedron", Octahedron::new(c, 0.9), true),
        case("ellipsoid", Ellipsoid::new(c, Vec3::new(0.9, 0.4, 0.6)), false),
    ]
}

/// A rotation with no symmetry.
pub fn rot() -> UnitQuaternion<f32> {
    UnitQuaternion::from_euler_angles(0.4, -0.7, 1.1)
}

/// Every operation, over exact primitives and over `Box<dyn Sdf>`.
pub fn operations() -> Vec<Case> {
    let s = || Sphere::new(Vec3::new(0.3, 0.0, 0.0), 0.7);
    let b = || Cuboid::new(Vec3::new(-0.3, 0.2, 0.1), Vec3::new(0.5, 0.6, 0.4));
    let t = || Torus::new(Vec3::zeros(), 0.8, 0.25);
    let boxed = |f: Box<dyn Sdf>| f;
    vec![
        case("union", s().union(b()), false),
        case("intersection", s().intersect(b()), false),
        case("difference", b().subtract(s()), false),
        case("smooth_union", s().smooth_union(t(), 0.3), false),
        case("translate", t().translate(Vec3::new(0.5, -0.2, 0.3)), true),
        case("rotate", b().rotate(rot()), true),
        case("scale", t().scale(1.7), true),
        case("scale_small", b().scale(0.5), true),
        case("rotate_ellipsoid", Ellipsoid::new(Vec3::x() * 0.2, Vec3::new(0.9, 0.3, 0.5)).rotate(rot()), false),
        case(
            "smooth_union_ellipsoid",
            Ellipsoid::new(Vec3::zeros(), Vec3::new(0.9, 0.3, 0.5)).smooth_union(s(), 0.4),
            false,
        ),
        case(
            "nested_dyn",
            boxed(Box::new(t())).union(boxed(Box::new(s().rotate(rot())))).scale(1.2).translate(Vec3::z()),
            false,
        ),
    ]
}

/// Shapes (the scene's transformed primitives) and small scenes.
pub fn scene_fields() -> Vec<Case> {
    let placed =
        |p: nsr_sdf::scene::Primitive| Shape::new(p).rotated(rot()).scaled(1.3).translated(Vec3::new(0.1, 0.2, -0.3));
    let mut out = Vec::new();
    let prims: Vec<(&'static str, nsr_sdf::scene::Primitive)> = vec![
        ("shape_box", Cuboid::new(Vec3::new(0.1, 0.0, 0.2), Vec3::new(0.5, 0.3, 0.4)).into()),
        ("shape_torus", Torus::new(Vec3::new(0.1, 0.0, 0.2), 0.6, 0.2).into()),
        ("shape_cone", CappedCone::new(Vec3::new(0.1, 0.0, 0.2), 0.5, 0.6, 0.2).into()),
        ("shape_cylinder", CappedCylinder::new(Vec3::new(0.1, 0.0, 0.2), 0.4, 0.6).into()),
        ("shape_octahedron", Octahedron::new(Vec3::new(0.1, 0.0, 0.2), 0.7).into()),
        ("shape_capsule", Capsule::new(Vec3::new(0.1, 0.0, 0.2), Vec3::new(0.4, 0.3, -0.2), 0.3).into()),
        ("shape_rounded_box", RoundedBox::new(Vec3::new(0.1, 0.0, 0.2), Vec3::new(0.5, 0.3, 0.4), 0.1).into()),
    ];
    for (name, p) in prims {
        out.push(case(name, placed(p), true));
    }
    out.push(case("shape_ellipsoid", placed(Ellipsoid::new(Vec3::zeros(), Vec3::new(0.7, 0.3, 0.5)).into()), false));
    out.push(case("scene_pyramid", Scene::pyramid(3, 0.4).unwrap(), false));
    out.push(case("scene_mixed", Scene::random_mixed(60, 7, 1.2).unwrap(), false));
    out
}

/// Every analytic case: [`primitives`], [`operations`] and [`scene_fields`].
pub fn all_cases() -> Vec<Case> {
    let mut v = primitives();
    v.extend(operations());
    v.extend(scene_fields());
    v
}

/// The suite's seeded generator.
pub fn rng(seed: u64) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(seed)
}

/// A uniform point in the box.
pub fn point_in(rng: &mut Pcg64Mcg, b: &Aabb) -> Vec3 {
    Vec3::from_fn(|i, _| b.min[i] + (b.max[i] - b.min[i]) * rng.random::<f32>())
}

/// The region to sample: the field's bounds grown by half their size, or `[-2, 2]^3` where
/// they are infinite.
pub fn sample_box(f: &dyn Sdf) -> Aabb {
    let b = f.bounds();
    if b.is_finite() {
        let m = 0.5 * (b.max - b.min).max() + 0.1;
        b.padded(m)
    } else {
        Aabb::new(Vec3::repeat(-2.0), Vec3::repeat(2.0))
    }
}

/// Finite-difference step. With distances rounded to within about 8 ulps of coordinates of
/// magnitude <= 4 (4e-6), the rounding part of a central difference is <= 4e-6 / h = 4e-4; the
/// truncation part is below the gradient's variation over the stencil, which is measured.
pub const H: f32 = 1e-2;
/// The rounding part of a central difference at step [`H`].
pub const FD_ROUNDING: f32 = 4e-4;
/// Points whose stencil sees the gradient turn by more than this are treated as near a kink.
/// The check stays rigorous for the rest: the tolerance is the measured variation itself.
pub const MAX_VARIATION: f32 = 0.05;

/// Central differences of the distance.
pub fn fd_gradient(f: &dyn Sdf, p: Vec3) -> Vec3 {
    Vec3::from_fn(|i, _| {
        let mut e = Vec3::zeros();
        e[i] = H;
        (f.distance(p + e) - f.distance(p - e)) / (2.0 * H)
    })
}

/// Largest change of the analytic gradient along the three stencil segments (9 samples each).
/// A central difference is the mean of the partial derivative over its segment, so it differs
/// from the gradient at `p` by at most this much plus rounding; a kink (medial axis) inside the
/// stencil shows up as a large variation, and such points are skipped.
pub fn stencil_variation(f: &dyn Sdf, p: Vec3) -> f32 {
    let g = f.gradient(p);
    let mut worst = 0.0f32;
    for i in 0..3 {
        for k in -4..=4 {
            let mut e = Vec3::zeros();
            e[i] = H * k as f32 / 4.0;
            worst = worst.max((f.gradient(p + e) - g).amax());
        }
    }
    worst
}

/// Analytic gradient against central differences at `n` random points; at least half the
/// points must be away from kinks (stencil variation < `MAX_VARIATION`) and be checked.
pub fn check_gradient(c: &Case, n: usize, seed: u64) {
    check_gradient_away_from_kinks(c, n, seed, 2);
}

/// [`check_gradient`] where at least `n / share` points must be away from kinks (a ReLU network is kinked on
/// every face of its activation regions, which at the stencil's scale are a few times its width).
fn check_gradient_away_from_kinks(c: &Case, n: usize, seed: u64, share: usize) {
    let f = c.field.as_ref();
    let b = sample_box(f);
    let mut r = rng(seed);
    let mut checked = 0;
    for _ in 0..n {
        let p = point_in(&mut r, &b);
        let var = stencil_variation(f, p);
        if var >= MAX_VARIATION {
            continue;
        }
        let (g, fd) = (f.gradient(p), fd_gradient(f, p));
        let tol = var + FD_ROUNDING;
        assert!((g - fd).amax() <= tol, "{}: gradient {g:?} vs finite differences {fd:?} at {p:?} (tol {tol})", c.name);
        checked += 1;
    }
    assert!(checked * share >= n, "{}: only {checked} of {n} points away from kinks", c.name);
}

/// `distance_batch` equals `distance` bit for bit (the same kernel runs in both), over a batch
/// long enough to cross the operations' stack chunks, with NaN kept.
pub fn check_batch(c: &Case, n: usize, seed: u64) {
    let f = c.field.as_ref();
    let b = sample_box(f);
    let mut r = rng(seed);
    let pts: Vec<Vec3> = (0..n).map(|i| if i == 7 { Vec3::repeat(f32::NAN) } else { point_in(&mut r, &b) }).collect();
    let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) =
        (pts.iter().map(|p| p.x).collect(), pts.iter().map(|p| p.y).collect(), pts.iter().map(|p| p.z).collect());
    let mut out = vec![0.0; n];
    f.distance_batch(Points::new(&x, &y, &z), &mut out);
    for (p, o) in pts.iter().zip(&out) {
        let s = f.distance(*p);
        assert!(
            s.to_bits() == o.to_bits() || (s.is_nan() && o.is_nan()),
            "{}: batch {o} != scalar {s} at {p:?}",
            c.name
        );
    }
    let mut normals = vec![Vec3::zeros(); n];
    f.normal_batch(Points::new(&x, &y, &z), &mut normals);
    for (p, nb) in pts.iter().zip(&normals).skip(8) {
        assert_eq!(*nb, f.normal(*p), "{}: normal_batch differs at {p:?}", c.name);
    }
}

/// Every sampled point with `distance <= level` lies in `sublevel_bounds(level)` (`bounds()` for
/// level 0), up to f32 rounding of the box itself (1e-5 of the coordinates' magnitude).
pub fn check_bounds(c: &Case, n: usize, seed: u64) {
    check_bounds_at(c, n, seed, &[0.0, 0.1, 0.4]);
}

/// [`check_bounds`] at the given levels.
fn check_bounds_at(c: &Case, n: usize, seed: u64, levels: &[f32]) {
    let f = c.field.as_ref();
    let b = sample_box(f);
    let mut r = rng(seed);
    for &level in levels {
        let lb = if level == 0.0 { f.bounds() } else { f.sublevel_bounds(level) };
        let mut inside = 0;
        for _ in 0..n {
            let p = point_in(&mut r, &b.padded(level));
            if f.distance(p) <= level {
                inside += 1;
                let tol = 1e-5 * (1.0 + p.amax());
                let ok = (0..3).all(|i| p[i] >= lb.min[i] - tol && p[i] <= lb.max[i] + tol);
                assert!(ok, "{}: point {p:?} with distance {} <= {level} outside {lb:?}", c.name, f.distance(p));
            }
        }
        assert!(inside > 0, "{}: no sampled point inside at level {level}", c.name);
    }
}

/// `|d(p) - d(q)| <= L |p - q|` over random pairs at distances 1e-3 to 1, with f32 rounding of
/// both distances (8 ulps of magnitude <= 8, 1e-5) allowed.
pub fn check_lipschitz(c: &Case, n: usize, seed: u64) {
    let f = c.field.as_ref();
    let l = f.lipschitz();
    assert!(l >= 1.0 && l.is_finite(), "{}: lipschitz {l}", c.name);
    let b = sample_box(f);
    let mut r = rng(seed);
    for _ in 0..n {
        let p = point_in(&mut r, &b);
        let dir = Vec3::new(r.random::<f32>() - 0.5, r.random::<f32>() - 0.5, r.random::<f32>() - 0.5);
        let q = p + dir * 10f32.powf(-3.0 * r.random::<f32>());
        let (dp, dq) = (f.distance(p), f.distance(q));
        assert!((dp - dq).abs() <= l * (p - q).norm() + 1e-5, "{}: |{dp} - {dq}| > {l} |{p:?} - {q:?}|", c.name);
    }
}

/// NaN in, NaN out (distance, batch, gradient), and huge coordinates give a large positive
/// distance (or +inf once squares overflow f32), never NaN.
pub fn check_awkward(c: &Case) {
    let f = c.field.as_ref();
    for p in [Vec3::new(f32::NAN, 0.0, 0.0), Vec3::new(0.0, f32::NAN, 0.0), Vec3::new(0.0, 0.0, f32::NAN)] {
        assert!(f.distance(p).is_nan(), "{}: distance at {p:?} is {}", c.name, f.distance(p));
        assert!(f.gradient(p).iter().any(|v| v.is_nan()), "{}: gradient at NaN point is {:?}", c.name, f.gradient(p));
    }
    for s in [1e6f32, 1e15, 1e30] {
        // A direction with every component non-zero, on the outside of the plane case.
        let p = Vec3::new(0.3, -0.5, 0.8) * s;
        let d = f.distance(p);
        assert!(!d.is_nan() && d > 0.0, "{}: distance {d} at {p:?}", c.name);
        if s <= 1e15 {
            // Far away every field here is |p| to within its size: the bounds (ellipsoid, smooth
            // union) lie between |p| - size and the true distance.
            let rel = (d as f64 - (p.cast::<f64>().norm())).abs() / (p.cast::<f64>().norm());
            assert!(rel < 1e-3, "{}: distance {d} at {p:?}", c.name);
        }
        let g = f.gradient(p);
        assert!(g.iter().all(|v| v.is_finite()), "{}: gradient {g:?} at {p:?}", c.name);
    }
}

/// A point with an exact-distance field's finite-difference gradient norm checked against 1,
/// unless the point is near a kink. Returns whether it was checked.
pub fn eikonal_at(f: &dyn Sdf, p: Vec3) -> Option<f32> {
    let var = stencil_variation(f, p);
    if var >= MAX_VARIATION {
        return None;
    }
    Some(fd_gradient(f, p).norm() - 1.0)
}

/// The brute-force view of a scene as its own case, so the conformance suite covers it too.
pub fn brute_cases() -> Vec<(&'static str, Scene)> {
    vec![("brute_mixed", Scene::random_mixed(80, 5, 1.0).unwrap())]
}

/// Bounds are tight: points projected onto the surface (`p - d grad d`, the nearest surface point
/// of an exact field) reach every side of the box to within 3% of its size. Returns nothing for
/// unbounded fields.
pub fn check_tight(c: &Case, n: usize, seed: u64) {
    let f = c.field.as_ref();
    let b = f.bounds();
    if !b.is_finite() {
        return;
    }
    let mut r = rng(seed);
    let region = sample_box(f);
    let reached = Aabb::from_points((0..n).map(|_| {
        let p = point_in(&mut r, &region);
        p - f.gradient(p) * f.distance(p)
    }));
    let tol = 0.03 * (b.max - b.min).max();
    for i in 0..3 {
        assert!(
            reached.min[i] - b.min[i] <= tol && b.max[i] - reached.max[i] <= tol,
            "{}: bounds {b:?}, surface reaches {reached:?}",
            c.name
        );
    }
}

/// The suite for a trained network, which is not a distance: its gradient against finite differences, batch
/// against scalar, bounds (every sampled point with `d <= 0` inside `bounds()`), and, in place of a proven
/// Lipschitz bound, the slope estimate `slope` that the occupancy grid relies on (its safety 1.25 times the
/// steepest gradient sampled): `|d(p) - d(q)| <= slope |p - q|` at random pairs. Awkward inputs: NaN gives NaN,
/// huge coordinates give no NaN and no panic (a network extrapolates, it does not approach `|p|`).
pub fn check_network(c: &Case, slope: f32, seed: u64) {
    check_gradient_away_from_kinks(c, 300, seed, 4);
    check_batch(c, 700, seed + 1);
    // A network's bounds are where its surface of interest lies; above zero its values do not grow like a
    // distance, so only the zero level is held to them.
    check_bounds_at(c, 1500, seed + 2, &[0.0]);
    let f = c.field.as_ref();
    let b = sample_box(f);
    let mut r = rng(seed + 3);
    for _ in 0..1000 {
        let p = point_in(&mut r, &b);
        let dir = Vec3::new(r.random::<f32>() - 0.5, r.random::<f32>() - 0.5, r.random::<f32>() - 0.5);
        let q = p + dir * 10f32.powf(-3.0 * r.random::<f32>());
        let (dp, dq) = (f.distance(p), f.distance(q));
        assert!(
            (dp - dq).abs() <= slope * (p - q).norm() + 1e-5,
            "{}: |{dp} - {dq}| > {slope} |{p:?} - {q:?}|",
            c.name
        );
    }
    for p in [Vec3::new(f32::NAN, 0.0, 0.0), Vec3::new(0.0, 0.0, f32::NAN)] {
        assert!(f.distance(p).is_nan(), "{}: distance at {p:?} is {}", c.name, f.distance(p));
    }
    for s in [1e6f32, 1e15, 1e30] {
        let p = Vec3::new(0.3, -0.5, 0.8) * s;
        assert!(!f.distance(p).is_nan() && !f.gradient(p).iter().any(|v| v.is_nan()), "{}: NaN at {p:?}", c.name);
    }
}

/// The suite for a field behind an occupancy grid ([`nsr_render::accel::SkippingSdf`]), whose answers are step
/// bounds for tracing, not the field's values: batch equals scalar; the answer's sign is the field's wherever
/// the field is not within rounding of zero; where the grid hands the point to the field the answer is the
/// field's value times the cell's scale, lengthened by the overstep; bounds, normals and gradients are the
/// field's; NaN gives NaN.
pub fn check_skipping<S: Sdf>(name: &str, fast: &nsr_render::accel::SkippingSdf<S>, seed: u64) {
    let field = fast.field();
    let grid = fast.grid();
    assert_eq!(fast.bounds(), field.bounds(), "{name}: bounds");
    let b = sample_box(field);
    let mut r = rng(seed);
    let pts: Vec<Vec3> = (0..2000).map(|_| point_in(&mut r, &b)).collect();
    let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) =
        (pts.iter().map(|p| p.x).collect(), pts.iter().map(|p| p.y).collect(), pts.iter().map(|p| p.z).collect());
    let mut out = vec![0.0; pts.len()];
    fast.distance_batch(Points::new(&x, &y, &z), &mut out);
    let mut handed = 0;
    for (p, &a) in pts.iter().zip(&out) {
        assert_eq!(a.to_bits(), fast.distance(*p).to_bits(), "{name}: batch {a} != scalar at {p:?}");
        let d = field.distance(*p);
        if d.abs() > 1e-6 {
            assert_eq!(a.signum(), d.signum(), "{name}: answer {a} and field {d} differ in sign at {p:?}");
        }
        if grid.bound(*p).is_none() {
            handed += 1;
            assert_eq!(a, grid.lengthen(d * grid.field_scale(*p)), "{name}: field answer at {p:?}");
        }
        assert_eq!(fast.normal(*p), field.normal(*p), "{name}: normal at {p:?}");
    }
    assert!(handed > 0 && handed < pts.len(), "{name}: {handed} of {} points handed to the field", pts.len());
    assert!(fast.distance(Vec3::new(f32::NAN, 0.0, 0.0)).is_nan(), "{name}: NaN in, NaN out");
}
