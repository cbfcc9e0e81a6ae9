//! The closed-form ray hits of every primitive, alone, placed by a similarity transform and in a random scene of
//! all kinds, checked against the primitives' own distance fields: a hit lies on the surface, nothing of the solid
//! comes before it, a miss never passes through the solid, and a ray starting inside has no hit.

mod common;

use common::{point_in, rng, rot};
use nsr_sdf::primitives::{
    CappedCone, CappedCylinder, Capsule, Cuboid, Ellipsoid, Octahedron, Plane, RoundedBox, Sphere, Torus,
};
use nsr_sdf::ray::{ExactHits, Vec3d};
use nsr_sdf::scene::{Primitive, Scene, Shape};
use nsr_sdf::{Aabb, Sdf, Vec3};
use rand::Rng;

/// The f32 fields near |p| ~ 5 round to about 5e-7: a hit's distance is within this of zero, and no point of a
/// ray before its hit (or on a miss) is deeper inside than this.
const ROUNDING: f32 = 2e-6;

/// Samples along a missing ray and before a hit: 4000 over a miss's [0, 10] (a step of 2.5e-3, so a solid the
/// ray crosses for longer than that shows up).
const STEPS: usize = 4000;

fn primitives() -> Vec<Primitive> {
    let c = Vec3::new(0.1, -0.2, 0.15);
    vec![
        Sphere::new(c, 0.7).into(),
        Ellipsoid::new(c, Vec3::new(0.9, 0.4, 0.6)).into(),
        Cuboid::new(c, Vec3::new(0.5, 0.8, 0.3)).into(),
        RoundedBox::new(c, Vec3::new(0.5, 0.8, 0.35), 0.2).into(),
        // The radius at its largest: the inner box is flat along z.
        RoundedBox::new(c, Vec3::new(0.5, 0.8, 0.3), 0.3).into(),
        Torus::new(c, 0.7, 0.2).into(),
        CappedCylinder::new(c, 0.5, 0.7).into(),
        Capsule::new(Vec3::new(-0.3, 0.2, -0.5), Vec3::new(0.4, -0.1, 0.6), 0.3).into(),
        // A capsule whose ends coincide: a ball.
        Capsule::new(c, c, 0.5).into(),
        // A spindle torus (minor > major), whose tube sweeps through the axis.
        Torus::new(c, 0.3, 0.5).into(),
        // A cone to a point, a frustum and one widening upwards.
        CappedCone::new(c, 0.7, 0.6, 0.0).into(),
        CappedCone::new(c, 0.7, 0.6, 0.25).into(),
        CappedCone::new(c, 0.5, 0.2, 0.7).into(),
        Octahedron::new(c, 0.8).into(),
        Plane::new(Vec3::new(0.3, -0.4, 1.0), 0.2).into(),
    ]
}

/// A field's value at `o + t d`, in f32 as the renderers see it.
fn at(sdf: &dyn Sdf, o: Vec3d, d: Vec3d, t: f64) -> f32 {
    sdf.distance((o + d * t).cast::<f32>())
}

/// Checks `hits` against `sdf` for 600 rays from a sphere of radius 5 around `aim` aimed at points in `aim`,
/// and for 100 rays from points inside; returns how many of the first hit.
fn check(name: &str, sdf: &dyn Sdf, hits: &ExactHits, aim: &Aabb, seed: u64) -> usize {
    let mut rng = rng(seed);
    let far = 10.0;
    let mut hit = 0;
    for k in 0..600 {
        let target = point_in(&mut rng, aim).cast::<f64>();
        let from = Vec3d::from_fn(|_, _| rng.random::<f64>() - 0.5).normalize() * 5.0;
        let o = aim.center().cast::<f64>() + from;
        let d = (target - o).normalize();
        if at(sdf, o, d, 0.0) < 0.0 {
            // Only a half-space reaches out here; such a ray starts inside.
            assert_eq!(hits.first_hit(o, d, far), None, "{name}, ray {k} starts inside");
            continue;
        }
        match hits.first_hit(o, d, far) {
            Some(t) => {
                hit += 1;
                let v = at(sdf, o, d, t);
                assert!(v.abs() < ROUNDING, "{name}, ray {k}: distance {v} at its hit {t}");
                let before = (0..STEPS).map(|j| at(sdf, o, d, t * j as f64 / STEPS as f64)).fold(f32::MAX, f32::min);
                assert!(before > -ROUNDING, "{name}, ray {k}: the ray is inside ({before}) before its hit at {t}");
            }
            None => {
                let deepest =
                    (0..=STEPS).map(|j| at(sdf, o, d, far * j as f64 / STEPS as f64)).fold(f32::MAX, f32::min);
                assert!(deepest > -ROUNDING, "{name}, ray {k}: a miss passes {deepest} inside");
            }
        }
    }
    let mut inside = 0;
    for _ in 0..100_000 {
        if inside == 100 {
            break;
        }
        let p = point_in(&mut rng, aim);
        if sdf.distance(p) < -1e-3 {
            inside += 1;
            let d = Vec3d::from_fn(|_, _| rng.random::<f64>() - 0.5).normalize();
            assert_eq!(hits.first_hit(p.cast(), d, far), None, "{name}: a ray from inside at {p:?}");
        }
    }
    assert_eq!(inside, 100, "{name}: too few points of the aim box inside");
    hit
}

/// The box rays are aimed into: the primitive's bounds grown by a fifth, or a box at the origin for a plane.
fn aim_of(sdf: &dyn Sdf) -> Aabb {
    let b = sdf.bounds();
    if b.is_finite() { b.padded(0.2 * (b.max - b.min).max()) } else { Aabb::around(Vec3::zeros(), Vec3::repeat(1.0)) }
}

#[test]
fn every_primitive_alone_and_placed_hits_its_own_surface_first() {
    for (i, primitive) in primitives().into_iter().enumerate() {
        let name = primitive.kind();
        let hit = check(name, &primitive, &ExactHits::primitive(&primitive), &aim_of(&primitive), i as u64);
        assert!((100..550).contains(&hit), "{name}: {hit} of 600 rays hit");
        if matches!(primitive, Primitive::Plane(_)) {
            continue;
        }
        let placed = Shape::new(primitive).rotated(rot()).scaled(1.3).translated(Vec3::new(0.4, -0.3, 0.2));
        let scene = Scene::new(vec![(placed, [1.0; 3])]).unwrap();
        let hit = check(&format!("placed {name}"), &scene, &ExactHits::scene(&scene), &aim_of(&scene), 100 + i as u64);
        assert!((100..550).contains(&hit), "placed {name}: {hit} of 600 rays hit");
    }
}

#[test]
fn a_random_scene_of_every_kind_is_hit_where_its_nearest_shape_is() {
    let scene = Scene::random_mixed(45, 7, 1.5).unwrap();
    let hit = check("random_mixed(45)", &scene, &ExactHits::scene(&scene), &aim_of(&scene), 3);
    assert!((100..550).contains(&hit), "{hit} of 600 rays hit");
}

#[test]
fn rays_into_a_plane_and_along_a_cone_axis() {
    // A plane z <= 0.5 from above: straight down it is 2.5 away; parallel to it, never; from below, inside.
    let plane = ExactHits::primitive(&Plane::new(Vec3::z(), 0.5).into());
    let down = -Vec3d::z();
    assert!((plane.first_hit(Vec3d::new(0.3, 0.1, 3.0), down, 10.0).unwrap() - 2.5).abs() < 1e-12);
    assert_eq!(plane.first_hit(Vec3d::new(0.0, 0.0, 3.0), Vec3d::x(), 10.0), None);
    assert_eq!(plane.first_hit(Vec3d::new(0.0, 0.0, 0.0), Vec3d::z(), 10.0), None);
    // Down the axis of a cone pointing up (apex at z = 1): the apex; from below, the base at z = -1.
    let cone = ExactHits::primitive(&CappedCone::new(Vec3::zeros(), 1.0, 0.5, 0.0).into());
    assert!((cone.first_hit(Vec3d::new(0.0, 0.0, 3.0), down, 10.0).unwrap() - 2.0).abs() < 1e-12);
    assert!((cone.first_hit(Vec3d::new(0.0, 0.0, -3.0), Vec3d::z(), 10.0).unwrap() - 2.0).abs() < 1e-12);
    // Sideways through the middle (radius 0.25 at z = 0).
    let t = cone.first_hit(Vec3d::new(-3.0, 0.0, 0.0), Vec3d::x(), 10.0).unwrap();
    assert!((t - 2.75).abs() < 1e-12, "{t}");
    // An octahedron of size 1 along a diagonal: the face at |x| + |y| + |z| = 1, i.e. t = 3 - 1 / sqrt(3).
    let oct = ExactHits::primitive(&Octahedron::new(Vec3::zeros(), 1.0).into());
    let diag = Vec3d::repeat(1.0).normalize();
    let t = oct.first_hit(diag * 3.0, -diag, 10.0).unwrap();
    assert!((t - (3.0 - 1.0 / 3f64.sqrt())).abs() < 1e-12, "{t}");
}

#[test]
fn steep_rays_through_a_cones_apex_hit() {
    // Near the apex (real, or a frustum's virtual one beyond its top cap) a steep ray's two roots merge; every ray
    // here passes through the solid, so it must hit, on the surface, with nothing inside before.
    let c = Vec3::new(0.1, -0.2, 0.15);
    for (cone, apex) in [(CappedCone::new(c, 0.7, 0.6, 0.0), 0.7), (CappedCone::new(c, 0.7, 0.6, 0.25), 1.7)] {
        let hits = ExactHits::primitive(&cone.into());
        let mut rng = rng(11);
        for k in 0..2000 {
            // Aimed at a point on the axis at most 1e-6 below the apex, from a direction within 0.15 of the axis'
            // slope (the sides' are 0.43 and 0.25), so it goes on inside the pointed cone, and through the
            // frustum's top cap.
            let below = if k % 2 == 0 { 0.0 } else { 1e-6 * rng.random::<f64>() };
            let target = c.cast::<f64>() + Vec3d::new(0.0, 0.0, apex - below);
            let tilt = Vec3d::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, 0.0) * 0.2;
            let d = (-Vec3d::z() + tilt).normalize();
            let o = target - d * 2.0;
            let t = hits.first_hit(o, d, 10.0).unwrap_or_else(|| panic!("ray {k} through the apex region misses"));
            let v = at(&cone, o, d, t);
            assert!(v.abs() < ROUNDING, "ray {k}: distance {v} at its hit {t}");
            let before = (0..STEPS).map(|j| at(&cone, o, d, t * j as f64 / STEPS as f64)).fold(f32::MAX, f32::min);
            assert!(before > -ROUNDING, "ray {k}: inside ({before}) before its hit at {t}");
        }
    }
}

#[test]
fn nan_rays_and_box_hit() {
    use nsr_sdf::ray::box_hit;
    let (center, half) = (Vec3d::new(0.0, 0.0, 1.0), Vec3d::new(0.5, 1.0, 0.25));
    assert!((box_hit(Vec3d::new(-3.0, 0.2, 1.1), Vec3d::x(), center, half).unwrap() - 2.5).abs() < 1e-12);
    // A box flat in z (half extent 0) is still a set of slabs; NaN rays hit nothing.
    assert!(box_hit(Vec3d::new(0.0, 0.0, 3.0), -Vec3d::z(), center, Vec3d::new(0.5, 0.5, 0.0)).is_some());
    assert_eq!(box_hit(Vec3d::new(0.0, 0.0, 3.0), Vec3d::new(f64::NAN, 0.0, -1.0), center, half), None);
    for primitive in primitives() {
        let hits = ExactHits::primitive(&primitive);
        assert_eq!(hits.first_hit(Vec3d::new(0.0, 0.0, 3.0), Vec3d::new(f64::NAN, 0.0, -1.0), 10.0), None);
        assert_eq!(hits.first_hit(Vec3d::repeat(f64::NAN), -Vec3d::z(), 10.0), None);
    }
}
