//! Marching cubes against analytic surfaces and adversarial fields.
use nsr_sdf::primitives::{Sphere, Torus};
use nsr_sdf::{Aabb, Sdf, Vec3};

use super::{MarchingCubes, MeshError};

fn cube(h: f32) -> Aabb {
    Aabb::new(Vec3::repeat(-h), Vec3::repeat(h))
}

#[test]
fn sphere_res64_is_accurate_closed_and_outward() {
    let sphere = Sphere::new(Vec3::zeros(), 1.0);
    let mc = MarchingCubes::new(64, cube(1.5));
    let mesh = mc.extract(&sphere).unwrap();
    let h = mc.spacing().max();
    // Linear interpolation along an edge of length h misplaces the root of d by at most
    // h^2/8 * max|d''|; for |p| - 1 the second derivative along a line is at most 1/|p| <= 1/(1 - h)
    // within a cell of the surface. Plus f32 rounding of coordinates ~1.5 (ulp at 1.5 ~ 1.2e-7).
    let delta = h * h / 8.0 / (1.0 - h) + 1e-6;
    let worst = mesh.vertices.iter().map(|p| sphere.distance(*p).abs()).fold(0.0f32, f32::max);
    assert!(worst <= delta, "vertex {worst} off the surface, bound {delta}");

    let topo = mesh.topology();
    assert!(topo.is_watertight(), "{topo:?}");
    assert_eq!(mesh.euler_characteristic(), 2);
    assert_eq!(topo.used_vertices, mesh.vertices.len(), "every vertex is used");

    // Every mesh point is a convex combination of vertices within delta of the sphere, at most
    // D = h sqrt 3 apart (a cell's diagonal). |.| is convex, so the mesh is within 1 + delta; and
    // |sum l_i v_i|^2 = sum l_i |v_i|^2 - sum_{i<j} l_i l_j |v_i - v_j|^2 >= (1 - delta)^2 - D^2/3,
    // so it lies outside sqrt((1 - delta)^2 - h^2). An embedded closed surface in that shell
    // encloses a volume between the two balls'.
    let (r_in, r_out) = ((((1.0 - delta) as f64).powi(2) - (h as f64).powi(2)).sqrt(), 1.0 + delta as f64);
    let ball = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let vol = mesh.signed_volume();
    assert!(vol > ball(r_in) && vol < ball(r_out), "volume {vol} outside [{}, {}]", ball(r_in), ball(r_out));

    // Normals come from the field: for the sphere, the unit position.
    let worst_n = mesh.vertices.iter().zip(&mesh.normals).map(|(p, n)| (p.normalize() - n).norm()).fold(0.0, f32::max);
    assert!(worst_n < 1e-5, "normal error {worst_n}");
}

#[test]
fn torus_has_genus_one() {
    let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
    let mesh = MarchingCubes::new(64, cube(1.5)).extract(&torus).unwrap();
    assert!(mesh.topology().is_watertight());
    assert_eq!(mesh.euler_characteristic(), 0);
    // Volume 2 pi^2 R r^2 ~ 1.2337; the tube is ~10 cells across, so a loose 3% (the inscribed-shell
    // argument of the sphere test gives ~2.6% for this tube radius and spacing).
    let expect = 2.0 * std::f64::consts::PI.powi(2) * 0.25f64.powi(2);
    assert!((mesh.signed_volume() / expect - 1.0).abs() < 0.03, "{}", mesh.signed_volume());
}

/// Independent pseudo-random values at the integer lattice points (positive on the outer layer),
/// so nearly every cell pattern and ambiguous face occurs.
struct LatticeNoise {
    n: i32,
}

impl Sdf for LatticeNoise {
    fn distance(&self, p: Vec3) -> f32 {
        let [i, j, k] = [p.x, p.y, p.z].map(|c| c.round() as i32);
        if [i, j, k].iter().any(|&c| c <= 0 || c >= self.n - 1) {
            return 1.0;
        }
        let mut hsh =
            (i as u32).wrapping_mul(73856093) ^ (j as u32).wrapping_mul(19349663) ^ (k as u32).wrapping_mul(83492791);
        hsh ^= hsh >> 13;
        hsh = hsh.wrapping_mul(0x5bd1e995);
        hsh ^= hsh >> 15;
        (hsh % 2001) as f32 / 1000.0 - 1.0
    }
    fn bounds(&self) -> Aabb {
        Aabb::infinite()
    }
}

#[test]
fn random_field_gives_closed_oriented_manifold() {
    let n = 24;
    let field = LatticeNoise { n };
    let mc = MarchingCubes::new(n as usize, Aabb::new(Vec3::zeros(), Vec3::repeat((n - 1) as f32)));
    let mesh = mc.extract(&field).unwrap();
    assert!(mesh.len() > 10_000, "the noise crosses most cells");
    let topo = mesh.topology();
    assert!(topo.is_watertight(), "{topo:?}");
    // Closed orientable surfaces have even Euler characteristic.
    assert_eq!(mesh.euler_characteristic() % 2, 0);
}

#[test]
fn open_where_the_surface_leaves_the_bounds() {
    let sphere = Sphere::new(Vec3::zeros(), 1.0);
    let bounds = Aabb::new(Vec3::new(-1.5, -1.5, 0.0), Vec3::repeat(1.5));
    let mesh = MarchingCubes::new(32, bounds).extract(&sphere).unwrap();
    let topo = mesh.topology();
    assert!(topo.boundary_edges > 0 && topo.non_manifold_edges == 0 && topo.misoriented_edges == 0);
    // A hemisphere is a disc: chi = 1.
    assert_eq!(mesh.euler_characteristic(), 1);
}

#[test]
fn deterministic_and_level_shifts_the_surface() {
    let sphere = Sphere::new(Vec3::zeros(), 1.0);
    let mc = MarchingCubes::new(33, cube(1.5));
    assert_eq!(mc.extract(&sphere).unwrap(), mc.extract(&sphere).unwrap());
    // The level set d = 0.25 of the unit sphere is the sphere of radius 1.25.
    let mesh = mc.with_level(0.25).extract(&sphere).unwrap();
    let h = mc.spacing().max();
    let worst = mesh.vertices.iter().map(|p| (p.norm() - 1.25).abs()).fold(0.0f32, f32::max);
    assert!(worst <= h * h / 8.0 / (1.25 - h) + 1e-6, "{worst}");
}

#[test]
fn bad_settings_and_fields_are_errors() {
    let sphere = Sphere::new(Vec3::zeros(), 1.0);
    assert!(matches!(MarchingCubes::new(1, cube(1.0)).extract(&sphere), Err(MeshError::Resolution(1))));
    assert!(matches!(MarchingCubes::new(8, Aabb::empty()).extract(&sphere), Err(MeshError::Bounds { .. })));
    assert!(matches!(MarchingCubes::new(1 << 12, cube(1.0)).extract(&sphere), Err(MeshError::TooLarge(_))));
    struct Nan;
    impl Sdf for Nan {
        fn distance(&self, p: Vec3) -> f32 {
            if p.z > 0.5 { f32::NAN } else { p.norm() - 1.0 }
        }
        fn bounds(&self) -> Aabb {
            Aabb::infinite()
        }
    }
    let err = MarchingCubes::new(8, cube(1.0)).extract(&Nan).unwrap_err();
    assert!(matches!(err, MeshError::NonFinite { .. }) && err.to_string().contains("NaN"), "{err}");
}

#[test]
fn empty_when_no_surface_in_bounds() {
    let sphere = Sphere::new(Vec3::repeat(10.0), 1.0);
    let mesh = MarchingCubes::new(8, cube(1.0)).extract(&sphere).unwrap();
    assert!(mesh.is_empty() && mesh.vertices.is_empty());
}
