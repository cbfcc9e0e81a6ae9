//! Scenes: the BVH gives exactly the brute-force minimum (inside shapes too), the builders
//! make the scenes their docs describe, and queries get cheaper than brute force.

mod common;

use common::*;
use nsr_sdf::primitives::{Cuboid, Ellipsoid, Plane, Sphere};
use nsr_sdf::scene::{Primitive, Scene, Shape};
use nsr_sdf::{Error, Sdf, Vec3};
use proptest::prelude::*;
use rand::Rng;

/// BVH and brute force agree bit for bit, and the index names a shape with that distance.
fn assert_same(scene: &Scene, p: Vec3) -> Result<(), TestCaseError> {
    let (d, i) = scene.nearest(p);
    let (db, _) = scene.nearest_brute(p);
    prop_assert_eq!(d.to_bits(), db.to_bits(), "bvh {} != brute {} at {:?}", d, db, p);
    prop_assert_eq!(scene.shapes()[i].distance(p).to_bits(), d.to_bits());
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Random scenes (with and without an unbounded plane), random points around them, points
    /// inside shapes (negative distances, where pruning must use the boxes' signed distance),
    /// and far away points.
    #[test]
    fn bvh_distance_equals_brute_force(n in 1usize..300, seed in 0u64..1000, extent in 0.3f32..3.0, plane in any::<bool>()) {
        let base = Scene::random_mixed(n, seed, extent).unwrap();
        let mut items: Vec<_> = base.shapes().iter().enumerate().map(|(i, s)| (*s, base.color(i))).collect();
        if plane {
            items.push((Shape::new(Plane::new(Vec3::new(0.2, 0.1, 1.0), -0.5 * extent)), [0.5, 0.5, 0.5]));
        }
        let scene = Scene::new(items).unwrap();
        let mut r = rng(seed);
        let b = scene.shapes()[0].bounds().union(&base.bounds()).padded(0.5 * extent);
        for _ in 0..40 {
            assert_same(&scene, point_in(&mut r, &b))?;
        }
        for s in scene.shapes().iter().take(40) {
            // Near each shape's origin, usually inside it.
            let jitter = Vec3::new(r.random::<f32>() - 0.5, r.random::<f32>() - 0.5, r.random::<f32>() - 0.5) * 0.05 * extent;
            assert_same(&scene, s.translation() + jitter)?;
        }
        for scale in [1e3, 1e18, 1e19, 3e19, 1e30] {
            // Far away, up to and past where squared coordinates overflow f32.
            assert_same(&scene, point_in(&mut r, &b) * scale)?;
        }
        // The packet batch path: clusters of nearby points (as neighbouring rays give), points
        // inside shapes and far ones, in one batch whose length is not a multiple of the packet.
        let mut pts = Vec::new();
        for k in 0..45 {
            let centre = if k % 3 == 0 { scene.shapes()[k % scene.len()].translation() } else { point_in(&mut r, &b) };
            for _ in 0..8 {
                pts.push(centre + Vec3::new(r.random::<f32>(), r.random::<f32>(), r.random::<f32>()) * 0.02 * extent);
            }
        }
        pts.push(point_in(&mut r, &b) * 1e19);
        pts.push(Vec3::new(f32::NAN, 0.0, 0.0));
        pts.push(point_in(&mut r, &b));
        let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) =
            (pts.iter().map(|p| p.x).collect(), pts.iter().map(|p| p.y).collect(), pts.iter().map(|p| p.z).collect());
        let mut out = vec![0.0; pts.len()];
        scene.distance_batch(nsr_sdf::Points::new(&x, &y, &z), &mut out);
        for (p, d) in pts.iter().zip(&out) {
            let want = scene.distance_brute(*p);
            prop_assert!(d.to_bits() == want.to_bits() || (d.is_nan() && want.is_nan()), "batch {} != brute {} at {:?}", d, want, p);
        }
    }
}

#[test]
fn nested_negative_distances_find_the_deepest_shape() {
    // A point at the centre of a small sphere inside a big one: -2 (big) vs -0.1 (small), and
    // many small spheres elsewhere so the tree has depth. Pruning on unsigned box distance
    // (0 inside every box) would stop at whichever negative value it met first.
    let mut items = vec![(Shape::new(Sphere::new(Vec3::new(0.5, 0.0, 0.0), 0.1)), [1.0, 0.0, 0.0])];
    for i in 0..200 {
        let x = -3.0 + 0.03 * i as f32;
        items.push((Shape::new(Sphere::new(Vec3::new(x, 4.0, 0.0), 0.01)), [0.0, 1.0, 0.0]));
    }
    items.push((Shape::new(Sphere::new(Vec3::zeros(), 2.5)), [0.0, 0.0, 1.0]));
    let s = Scene::new(items).unwrap();
    let p = Vec3::new(0.5, 0.0, 0.0);
    assert_eq!(s.nearest(p), (-2.0, 201)); // |p| - 2.5 = -2
    assert_eq!(s.distance(p), s.distance_brute(p));
}

#[test]
fn elongated_ellipsoids_prune_on_their_bounding_ball() {
    // The ellipsoid bound underestimates the distance to its own tight box (by r_min / r_max
    // along the long axis), so pruning on that box would skip the minimum; the ball box keeps it exact.
    let mut r = rng(11);
    let mut items = Vec::new();
    for _ in 0..300 {
        let c = Vec3::new(r.random::<f32>(), r.random::<f32>(), r.random::<f32>()) * 4.0;
        let e = Ellipsoid::new(Vec3::zeros(), Vec3::new(0.5, 0.05, 0.02));
        items.push((Shape::new(e).rotated(rot()).translated(c), [0.5, 0.5, 0.5]));
    }
    let s = Scene::new(items).unwrap();
    for _ in 0..3000 {
        let p = Vec3::new(r.random::<f32>(), r.random::<f32>(), r.random::<f32>()) * 5.0 - Vec3::repeat(0.5);
        assert_eq!(s.distance(p).to_bits(), s.distance_brute(p).to_bits(), "at {p:?}");
    }
}

#[test]
fn pyramid_has_55_touching_spheres_centred_in_the_view() {
    let s = Scene::pyramid(5, 0.3).unwrap();
    assert_eq!(s.len(), 55);
    let b = s.bounds();
    // Base 5 spheres of diameter 0.6 wide: x, y in [-1.5, 1.5]. Height 2 r + 4 r sqrt2 = 2.297,
    // centred: z in [-1.1485, 1.1485].
    let h = 0.5 * (0.6 + 4.0 * 0.3 * 2f32.sqrt());
    for (got, want) in [(b.min.x, -1.5), (b.max.y, 1.5), (b.min.z, -h), (b.max.z, h)] {
        assert!((got - want).abs() < 1e-5, "bounds {b:?}");
    }
    // Touching: every sphere's nearest other sphere is 2 r away centre to centre, and each upper
    // sphere rests on exactly 4 below.
    let centres: Vec<Vec3> = s
        .shapes()
        .iter()
        .map(|sh| match sh.primitive() {
            Primitive::Sphere(sp) => sp.center,
            other => panic!("not a sphere: {other:?}"),
        })
        .collect();
    for (i, c) in centres.iter().enumerate() {
        let nearest =
            centres.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, o)| (o - c).norm()).fold(f32::MAX, f32::min);
        assert!((nearest - 0.6).abs() < 1e-5);
        let below = centres.iter().filter(|o| o.z < c.z - 1e-3 && ((*o - c).norm() - 0.6).abs() < 1e-5).count();
        assert!(c.z < b.min.z + 0.3 + 1e-5 || below == 4, "sphere {i} rests on {below}");
    }
    assert!(Scene::pyramid(0, 0.3).is_err());
    assert!(Scene::pyramid(5, -0.3).is_err());
    // A count with too many zeros is refused before anything is built (it once tried to allocate 7.5 GB).
    let e = Scene::pyramid(1_000_000, 0.3).unwrap_err();
    assert!(matches!(e, Error::TooManyPrimitives { count: 333_333_833_333_500_000, .. }), "{e}");
    assert!(e.to_string().starts_with("levels 1000000 would build 333333833333500000 primitives"), "{e}");
    let e = Scene::random_mixed(usize::MAX, 0, 1.5).unwrap_err();
    assert!(matches!(e, Error::TooManyPrimitives { .. }), "{e}");
}

#[test]
fn random_mixed_is_deterministic_varied_and_inside_the_extent() {
    let a = Scene::random_mixed(1000, 42, 1.5).unwrap();
    let b = Scene::random_mixed(1000, 42, 1.5).unwrap();
    let c = Scene::random_mixed(1000, 43, 1.5).unwrap();
    assert_eq!(a.shapes(), b.shapes());
    assert_ne!(a.shapes(), c.shapes());
    let bounds = a.bounds();
    assert!(bounds.min.min() >= -1.5 && bounds.max.max() <= 1.5, "{bounds:?}");
    // Fills most of the cube (a dense picture), not a clump.
    assert!(bounds.min.max() < -1.2 && bounds.max.min() > 1.2, "{bounds:?}");
    let mut kinds: Vec<&str> = a.shapes().iter().map(|s| s.primitive().kind()).collect();
    kinds.sort_unstable();
    kinds.dedup();
    assert_eq!(kinds.len(), 9, "{kinds:?}");
    assert!(!kinds.contains(&"plane"));
    assert!((0..a.len()).all(|i| a.color(i).iter().all(|c| (0.0..=1.0).contains(c))));
    assert_eq!(Scene::random_mixed(10000, 1, 1.5).unwrap().len(), 10000);
    assert!(matches!(Scene::random_mixed(0, 1, 1.5), Err(Error::EmptyScene)));
    assert!(Scene::random_mixed(10, 1, 0.0).is_err());
}

#[test]
fn scene_construction_errors() {
    assert!(matches!(Scene::new(vec![]), Err(Error::EmptyScene)));
    let s = Shape::new(Cuboid::new(Vec3::zeros(), Vec3::repeat(1.0)));
    let e = Scene::new(vec![(s, [0.0, 1.5, 0.0])]).unwrap_err();
    assert_eq!(e.to_string(), "color must be in [0, 1], got 1.5");
    assert!(s.try_scaled(0.0).is_err());
}

#[test]
fn query_cost_grows_far_slower_than_the_scene() {
    // Average shapes evaluated per query at random points in the scene's cube. Brute force
    // evaluates all n; the BVH must evaluate a small share, shrinking as n grows.
    let mut r = rng(3);
    let mut share = Vec::new();
    for n in [55usize, 1000, 10000] {
        let s = Scene::random_mixed(n, 9, 1.5).unwrap();
        let q = 400;
        let total: usize =
            (0..q).map(|_| s.query_cost(Vec3::new(r.random(), r.random(), r.random()) * 3.0 - Vec3::repeat(1.5))).sum();
        share.push(total as f64 / q as f64 / n as f64);
    }
    assert!(share[1] < 0.1 && share[2] < 0.02, "share of shapes evaluated: {share:?}");
    assert!(share[2] < share[1] && share[1] < share[0], "{share:?}");
}

#[test]
fn scene_colour_and_gradient_follow_the_nearest_shape() {
    let s = Scene::new(vec![
        (Shape::new(Sphere::new(Vec3::zeros(), 1.0)), [1.0, 0.0, 0.0]),
        (Shape::new(Cuboid::new(Vec3::new(4.0, 0.0, 0.0), Vec3::repeat(1.0))), [0.0, 1.0, 0.0]),
    ])
    .unwrap();
    let p = Vec3::new(2.5, 0.0, 0.0);
    let (d, i) = s.nearest(p);
    assert_eq!((d, i), (0.5, 1)); // box face at x = 3, sphere surface at x = 1 (1.5 away)
    assert_eq!(s.color(i), [0.0, 1.0, 0.0]);
    assert_eq!(s.gradient(p), Vec3::new(-1.0, 0.0, 0.0));
    assert!(s.nearest(Vec3::new(f32::NAN, 0.0, 0.0)).0.is_nan());
    assert!(s.brute_force().distance(Vec3::new(0.0, f32::NAN, 0.0)).is_nan());
}

/// A primitive inside the scene's enum keeps its own normals: the closed forms and batches of the sphere and the
/// torus (which pick a direction at their centre and axis), not the normalised gradient, bit for bit.
#[test]
fn primitives_in_the_enum_keep_their_own_normals() {
    use nsr_sdf::Points;
    use nsr_sdf::primitives::Torus;
    let sphere = Sphere::new(Vec3::new(0.1, 0.0, 0.0), 0.5);
    let torus = Torus::new(Vec3::zeros(), 0.6, 0.2);
    let box_ = Cuboid::new(Vec3::zeros(), Vec3::new(0.3, 0.4, 0.5));
    let points = [
        Vec3::new(0.1, 0.0, 0.0), // the sphere's centre
        Vec3::new(0.0, 0.0, 0.3), // the torus's axis
        Vec3::new(0.7, -0.2, 0.3),
        Vec3::new(-0.4, 0.9, -0.1),
    ];
    let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) = (
        points.iter().map(|p| p.x).collect(),
        points.iter().map(|p| p.y).collect(),
        points.iter().map(|p| p.z).collect(),
    );
    let batch = |s: &dyn Sdf| {
        let mut out = vec![Vec3::zeros(); points.len()];
        s.normal_batch(Points::new(&x, &y, &z), &mut out);
        out
    };
    let fields: [(&dyn Sdf, Primitive); 3] =
        [(&sphere, Primitive::from(sphere)), (&torus, Primitive::from(torus)), (&box_, Primitive::from(box_))];
    for (own, wrapped) in fields {
        assert_eq!(batch(own), batch(&wrapped), "{}", wrapped.kind());
        for &p in &points {
            assert_eq!(own.normal(p), wrapped.normal(p), "{} at {p:?}", wrapped.kind());
        }
    }
    // At the centre and on the axis the closed forms pick a unit direction where the normalised gradient has none.
    assert!((Primitive::from(sphere).normal(points[0]).norm() - 1.0).abs() < 1e-6);
    assert!((Primitive::from(torus).normal(points[1]).norm() - 1.0).abs() < 1e-6);
}
