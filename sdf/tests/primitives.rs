//! Known distances for every primitive, worked out by hand in the comments, constructor
//! validation, and tight bounds.

use approx::assert_abs_diff_eq;
use nsr_sdf::primitives::*;
use nsr_sdf::{Error, Sdf, Vec3};

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// Closed-form values computed in f32: a few ulps of magnitude <= 10.
const TOL: f32 = 1e-5;

fn check(f: &dyn Sdf, cases: &[(Vec3, f32)]) {
    for &(p, want) in cases {
        assert_abs_diff_eq!(f.distance(p), want, epsilon = TOL);
    }
}

#[test]
fn sphere_known_distances() {
    let s = Sphere::new(v(1.0, 2.0, 3.0), 2.0);
    check(
        &s,
        &[
            (v(1.0, 2.0, 8.0), 3.0),  // |(0, 0, 5)| - 2
            (v(4.0, 6.0, 3.0), 3.0),  // |(3, 4, 0)| - 2
            (v(1.0, 2.0, 3.0), -2.0), // centre: -r
            (v(2.0, 2.0, 3.0), -1.0), // 1 from the centre
        ],
    );
}

#[test]
fn box_known_distances() {
    let b = Cuboid::new(Vec3::zeros(), v(1.0, 2.0, 3.0));
    check(
        &b,
        &[
            (v(3.0, 0.0, 0.0), 2.0),         // face: 3 - 1
            (v(2.0, 3.0, 0.0), 2f32.sqrt()), // edge: q = (1, 1, -3) -> |(1, 1)|
            (v(2.0, 4.0, 5.0), 3.0),         // corner: q = (1, 2, 2) -> 3
            (v(0.5, 0.0, 0.0), -0.5),        // inside, nearest face x = 1
            (v(0.0, 0.0, 0.0), -1.0),        // centre: -min half extent
            (v(-2.0, -4.0, -5.0), 3.0),      // mirrored corner
        ],
    );
}

#[test]
fn rounded_box_known_distances() {
    // Inner box half 0.5, radius 0.5, outer half 1.
    let b = RoundedBox::new(Vec3::zeros(), v(1.0, 1.0, 1.0), 0.5);
    check(
        &b,
        &[
            (v(2.0, 0.0, 0.0), 1.0),                     // q = (1.5, -.5, -.5): 1.5 - 0.5
            (v(2.0, 2.0, 2.0), 1.5 * 3f32.sqrt() - 0.5), // corner: |(1.5, 1.5, 1.5)| - 0.5
            (v(1.0, 1.0, 1.0), 0.5 * 3f32.sqrt() - 0.5), // the sharp box's corner lies outside
            (v(0.0, 0.0, 0.0), -1.0),                    // -0.5 - 0.5
        ],
    );
}

#[test]
fn torus_known_distances() {
    let t = Torus::new(Vec3::zeros(), 1.0, 0.25);
    check(
        &t,
        &[
            (v(2.0, 0.0, 0.0), 0.75),               // |(2 - 1, 0)| - 0.25
            (v(1.0, 0.0, 0.0), -0.25),              // on the centre line
            (v(0.0, 0.0, 0.0), 0.75),               // hole centre: |(-1, 0)| - 0.25
            (v(0.0, 0.0, 1.0), 2f32.sqrt() - 0.25), // |(-1, 1)| - 0.25
            (v(0.0, 3.0, 0.0), 1.75),               // |(3 - 1, 0)| - 0.25
        ],
    );
}

#[test]
fn capped_cylinder_known_distances() {
    let c = CappedCylinder::new(Vec3::zeros(), 1.0, 2.0);
    check(
        &c,
        &[
            (v(3.0, 0.0, 0.0), 2.0),  // side: 3 - 1
            (v(0.0, 0.0, 5.0), 3.0),  // cap: 5 - 2
            (v(4.0, 0.0, 6.0), 5.0),  // rim: |(3, 4)|
            (v(0.0, 0.0, 0.0), -1.0), // max(-1, -2)
            (v(0.5, 0.0, 1.8), -0.2), // max(-0.5, -0.2)
        ],
    );
}

#[test]
fn capsule_known_distances() {
    let c = Capsule::new(Vec3::zeros(), v(0.0, 0.0, 2.0), 0.5);
    check(
        &c,
        &[
            (v(1.0, 0.0, 1.0), 0.5),  // 1 from the axis
            (v(0.0, 0.0, 3.0), 0.5),  // 1 beyond the end b
            (v(3.0, 0.0, -4.0), 4.5), // |(3, -4)| from a, minus 0.5
            (v(0.0, 0.0, 1.0), -0.5), // on the axis
        ],
    );
    // a == b is a sphere.
    check(&Capsule::new(Vec3::zeros(), Vec3::zeros(), 1.0), &[(v(0.0, 3.0, 4.0), 4.0)]);
}

#[test]
fn capped_cone_known_distances() {
    // Pointed cone: base radius 1 at z = -1, apex at z = +1. In (rho, z) the trapezoid has the
    // bottom edge (0,-1)-(1,-1) and the side (1,-1)-(0,1), outward side normal (2, 1)/sqrt5.
    let c = CappedCone::new(Vec3::zeros(), 1.0, 1.0, 0.0);
    let s5 = 5f32.sqrt();
    check(
        &c,
        &[
            (v(0.0, 0.0, 2.0), 1.0),                 // 1 above the apex
            (v(0.0, 0.0, -3.0), 2.0),                // 2 below the base
            (v(2.0, 0.0, -1.0), 1.0),                // 1 beyond the base rim
            (v(0.5 + 2.0 / s5, 0.0, 1.0 / s5), 1.0), // 1 along the side normal from (0.5, 0)
            (v(0.0, 0.0, 0.0), -1.0 / s5),           // inside: side line 1/sqrt5 away, base 1
        ],
    );
    // A frustum with equal radii is a cylinder.
    let f = CappedCone::new(Vec3::zeros(), 2.0, 1.0, 1.0);
    check(&f, &[(v(4.0, 0.0, 6.0), 5.0), (v(0.5, 0.0, 1.8), -0.2)]);
}

#[test]
fn plane_known_distances() {
    let p = Plane::new(v(0.0, 0.0, 2.0), 1.0); // z <= 1, normal normalised to +z
    check(&p, &[(v(5.0, 5.0, 3.0), 2.0), (Vec3::zeros(), -1.0)]);
    let q = Plane::new(v(3.0, 4.0, 0.0), 0.0); // normal (0.6, 0.8, 0)
    check(&q, &[(v(3.0, 4.0, 0.0), 5.0), (v(-4.0, 3.0, 7.0), 0.0)]);
    // An axis-aligned plane bounds one side; a slanted one nothing.
    assert_eq!(p.bounds().max.z, 1.0);
    assert_eq!(p.bounds().min.z, f32::NEG_INFINITY);
    assert!(!q.bounds().is_finite());
}

#[test]
fn octahedron_known_distances() {
    let o = Octahedron::new(Vec3::zeros(), 1.0);
    let s3 = 3f32.sqrt();
    check(
        &o,
        &[
            (v(1.0, 1.0, 1.0), 2.0 / s3),       // face centre (1/3,1/3,1/3): |(2/3, 2/3, 2/3)|
            (v(2.0, 0.0, 0.0), 1.0),            // 1 beyond the vertex (1, 0, 0)
            (v(1.0, 1.0, 0.0), 0.5f32.sqrt()),  // edge midpoint (1/2, 1/2, 0), not the face plane (1/sqrt3)
            (v(3.0, 0.5, 0.0), 4.25f32.sqrt()), // nearest the vertex (1, 0, 0): |(2, 0.5, 0)|
            (v(0.0, 0.0, 0.0), -1.0 / s3),      // centre: face plane distance
            (v(-1.0, 1.0, -1.0), 2.0 / s3),     // another octant
        ],
    );
}

#[test]
fn ellipsoid_bound_values() {
    let e = Ellipsoid::new(Vec3::zeros(), v(1.0, 2.0, 3.0));
    check(
        &e,
        &[
            (v(2.0, 0.0, 0.0), 1.0),  // along the smallest axis: exact, 1 * (2/1 - 1)
            (v(0.0, 0.0, 6.0), 3.0),  // along the largest: the ball term 6 - 3 is exact
            (v(0.0, 4.0, 0.0), 1.0),  // max(1 * (4/2 - 1), 4 - 3) = 1, under the true distance 2
            (v(0.0, 0.0, 0.0), -1.0), // centre: -r_min, exact
        ],
    );
    assert_eq!(e.lipschitz(), 1.0);
    // Equal radii: the sphere.
    let s = Ellipsoid::new(Vec3::zeros(), Vec3::repeat(2.0));
    check(&s, &[(v(0.0, 3.0, 4.0), 3.0)]);
}

#[test]
fn bounds_are_the_analytic_boxes() {
    let c = v(1.0, 2.0, 3.0);
    let r = v(0.5, 0.6, 0.7);
    assert_eq!(Sphere::new(c, 2.0).bounds().min, v(-1.0, 0.0, 1.0));
    assert_eq!(Cuboid::new(c, r).bounds().max, c + r);
    assert_eq!(Torus::new(c, 1.0, 0.25).bounds().max, c + v(1.25, 1.25, 0.25));
    assert_eq!(CappedCylinder::new(c, 0.5, 2.0).bounds().min, c - v(0.5, 0.5, 2.0));
    assert_eq!(CappedCone::new(c, 1.0, 0.2, 0.7).bounds().max, c + v(0.7, 0.7, 1.0));
    assert_eq!(Octahedron::new(c, 0.5).bounds().min, c - Vec3::repeat(0.5));
    assert_eq!(Ellipsoid::new(c, r).bounds().max, c + r);
    assert_eq!(Capsule::new(Vec3::zeros(), v(1.0, 0.0, 0.0), 0.5).bounds().max, v(1.5, 0.5, 0.5));
}

#[test]
fn constructors_reject_degenerate_parameters() {
    let z = Vec3::zeros();
    let msg = |e: Error| e.to_string();
    assert_eq!(msg(Sphere::try_new(z, 0.0).unwrap_err()), "radius must be > 0 and finite, got 0");
    assert!(Sphere::try_new(z, f32::NAN).is_err());
    assert!(Sphere::try_new(v(f32::INFINITY, 0.0, 0.0), 1.0).is_err());
    assert!(Cuboid::try_new(z, v(1.0, 0.0, 1.0)).is_err());
    assert!(Cuboid::try_new(z, v(1.0, -1.0, 1.0)).is_err());
    assert!(RoundedBox::try_new(z, v(1.0, 0.5, 1.0), 0.6).is_err(), "radius above the smallest half extent");
    assert!(RoundedBox::try_new(z, v(1.0, 0.5, 1.0), 0.0).is_err());
    assert!(Torus::try_new(z, 1.0, 0.0).is_err());
    assert!(Torus::try_new(z, -1.0, 0.2).is_err());
    assert!(CappedCylinder::try_new(z, 1.0, 0.0).is_err());
    assert!(Capsule::try_new(z, z, -0.1).is_err());
    assert!(CappedCone::try_new(z, 1.0, 0.0, 0.0).is_err(), "both radii zero is a line");
    assert!(CappedCone::try_new(z, 1.0, -0.5, 0.5).is_err());
    assert!(CappedCone::try_new(z, 0.0, 0.5, 0.5).is_err());
    assert!(Plane::try_new(z, 0.0).is_err());
    assert!(Plane::try_new(Vec3::z(), f32::NAN).is_err());
    assert!(Octahedron::try_new(z, 0.0).is_err());
    assert!(Ellipsoid::try_new(z, v(1.0, 1.0, 0.0)).is_err());
}

#[test]
#[should_panic(expected = "radius must be > 0")]
fn new_panics_on_bad_parameters() {
    let _ = Sphere::new(Vec3::zeros(), -1.0);
}
