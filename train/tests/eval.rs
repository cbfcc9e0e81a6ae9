//! Chamfer distance: the bunny floor figure, and mesh Chamfer against a brute-force scan.
mod common;

use nsr_render::mesh::MarchingCubes;
use nsr_sdf::{Aabb, Vec3, primitives::Sphere};
use nsr_train::data::{LoadOptions, load_point_cloud};
use nsr_train::eval::{ChamferOptions, EvalError, chamfer_mesh, chamfer_points};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn brute_mean(from: &[Vec3], to: &[Vec3]) -> f64 {
    from.iter().map(|q| to.iter().map(|p| (p - q).norm()).fold(f32::INFINITY, f32::min) as f64).sum::<f64>()
        / from.len() as f64
}

#[test]
fn bunny_floor_is_the_issue_figure() {
    let Some(dir) = common::data_dir("bunny_floor_is_the_issue_figure") else { return };
    let cloud = load_point_cloud(&dir.join("bunny_pointcloud.npz"), &LoadOptions::default()).unwrap();
    let (even, odd) = cloud.split_even_odd();
    let c = chamfer_points(&even.points, &odd.points).unwrap();
    // Issue 4 quotes the floor, Chamfer(verts[::2], verts[1::2]), as 0.0167: three significant
    // figures, so the figure reproduces when it rounds to that.
    eprintln!("bunny floor: {c:?}");
    assert!((c.chamfer - 0.0167).abs() <= 0.00005, "floor {c:?}");
    // Exactness of the tree on real data: the brute-force means of the same sets (sums in f64 of
    // identical f32 distances, in the same order).
    assert_eq!(c.forward, brute_mean(&even.points, &odd.points));
    assert_eq!(c.backward, brute_mean(&odd.points, &even.points));
}

#[test]
fn mesh_chamfer_matches_brute_force_and_is_seeded() {
    let mesh = MarchingCubes::new(40, Aabb::new(Vec3::repeat(-1.5), Vec3::repeat(1.5)))
        .extract(&Sphere::new(Vec3::zeros(), 1.0))
        .unwrap();
    let mut rng = Pcg64::seed_from_u64(11);
    let reference: Vec<Vec3> = (0..1500)
        .map(|_| {
            let g = Vec3::new(rng.random::<f32>() - 0.5, rng.random::<f32>() - 0.5, rng.random::<f32>() - 0.5);
            g.normalize()
        })
        .collect();
    let opts = ChamferOptions { samples: 2000, seed: 5 };
    let c = chamfer_mesh(&mesh, &reference, &opts).unwrap();
    assert_eq!(c, chamfer_mesh(&mesh, &reference, &opts).unwrap(), "same seed, same figure");
    let samples = mesh.sample_surface(opts.samples, &mut Pcg64::seed_from_u64(opts.seed)).unwrap();
    assert_eq!(c.forward, brute_mean(&samples, &reference));
    assert_eq!(c.backward, brute_mean(&reference, &samples));
    assert_eq!(c.chamfer, 0.5 * (c.forward + c.backward));
    // Both sets lie within ~1e-3 of the unit sphere, so the figure is the sampling spacing:
    // 2000 points on area 4 pi have spacing ~ sqrt(4 pi / 2000) ~ 0.08; the mean NN distance is
    // about half of that. A gross error (wrong side, unscaled) would exceed 0.1.
    assert!(c.chamfer > 0.01 && c.chamfer < 0.1, "{c:?}");
    assert_eq!(chamfer_points(&reference, &reference).unwrap().chamfer, 0.0);
}

#[test]
fn bad_inputs_are_errors() {
    assert!(matches!(chamfer_points(&[], &[Vec3::zeros()]), Err(EvalError::Empty(_))));
    assert!(matches!(
        chamfer_points(&[Vec3::zeros()], &[Vec3::new(f32::NAN, 0.0, 0.0)]),
        Err(EvalError::NonFinite { index: 0, .. })
    ));
    let empty = nsr_render::mesh::Mesh::default();
    assert!(matches!(chamfer_mesh(&empty, &[Vec3::zeros()], &ChamferOptions::default()), Err(EvalError::Mesh(_))));
}
