//! Chamfer distance: the bunny floor figure, and mesh Chamfer against a brute-force scan; SSIM against
//! scikit-image.
mod common;

use nsr_render::mesh::MarchingCubes;
use nsr_sdf::{Aabb, Vec3, primitives::Sphere};
use nsr_train::data::{LoadOptions, load_point_cloud};
use nsr_train::eval::{ChamferOptions, EvalError, chamfer_mesh, chamfer_points, ssim};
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

/// The integer hash of `train/tests/data/ssim_reference.py` (a 32-bit mix, wrapping like its `& MASK`).
fn hash32(i: u64, j: u64, c: u64, seed: u64) -> u64 {
    const MASK: u64 = 0xFFFF_FFFF;
    let mut x = ((i * 73856093) ^ (j * 19349663) ^ (c * 83492791) ^ (seed * 2654435761)) & MASK;
    x ^= x >> 13;
    x = (x * 0x5BD1E995) & MASK;
    x ^ (x >> 15)
}

/// A `w x h` RGB image, row-major and interleaved, of `f(i, j, c)`.
fn image(w: usize, h: usize, f: impl Fn(u64, u64, u64) -> f32) -> Vec<f32> {
    (0..h)
        .flat_map(|j| (0..w).flat_map(move |i| (0..3).map(move |c| (i as u64, j as u64, c))))
        .map(|(i, j, c)| f(i, j, c))
        .collect()
}

fn noise(w: usize, h: usize, seed: u64) -> Vec<f32> {
    image(w, h, |i, j, c| (hash32(i, j, c, seed) >> 24) as f32 / 256.0)
}

fn smooth(w: usize, h: usize) -> Vec<f32> {
    image(w, h, |i, j, c| ((4 * i + 3 * j + 40 * c) % 256) as f32 / 256.0)
}

#[test]
fn ssim_matches_skimage() {
    // `~/torchenv/bin/python train/tests/data/ssim_reference.py` (scikit-image 0.26.0, float64) printed these, for
    // the same images (every value a multiple of 1/2048, so exact in f32 and float64 alike).
    let noisy = |w, h, seed| {
        let (s, n) = (smooth(w, h), noise(w, h, seed));
        s.iter().zip(n).map(|(s, n)| (s + (n - 0.5) / 8.0).clamp(0.0, 1.0)).collect::<Vec<f32>>()
    };
    let halves = |w: usize, h, shift| {
        image(w, h, move |i, _, c| if i < (w / 2 + shift) as u64 { 0.25 } else { 0.75 - 0.125 * c as f32 })
    };
    let contrast: Vec<f32> = noise(17, 40, 4).iter().map(|v| 0.5 * v + 0.25).collect();
    let cases = [
        ("noise_vs_noise", noise(32, 24, 1), noise(32, 24, 2), 32, 24, -0.01909538772262555),
        ("smooth_vs_noisy", smooth(32, 24), noisy(32, 24, 3), 32, 24, 0.6809939258182648),
        ("contrast", contrast, noise(17, 40, 4), 17, 40, 0.800095675821939),
        ("window_sized", noise(11, 11, 5), smooth(11, 11), 11, 11, 0.03207205683214694),
        ("edge_shifted", halves(20, 20, 0), halves(20, 20, 1), 20, 20, 0.5339169160660404),
    ];
    let mut worst = 0.0f64;
    for (name, a, b, w, h, expected) in cases {
        let got = ssim(&a, &b, w, h).unwrap();
        eprintln!("{name}: {got} (skimage {expected}, error {:.1e})", (got - expected).abs());
        worst = worst.max((got - expected).abs());
    }
    // Both sides filter the same exact inputs in f64 and differ only in summation order (scipy's correlate1d over
    // reflected borders against valid-region sums here): rounding of ~1e-16 per term, amplified at most by the
    // variance's cancellation (mu^2 ~ 1 against variances down to ~1e-4) to ~1e-12. 1e-9 leaves room and still
    // catches any wrong window, constant or covariance normalisation (those move SSIM by > 1e-3).
    eprintln!("worst SSIM error against skimage: {worst:.1e}");
    assert!(worst < 1e-9, "worst error {worst}");
}
