//! The image-training networks as radiance fields: after sphere pretraining the trunk is the unit sphere, so a
//! volume render of it is opaque in the middle and empty at the corners, with and without empty-space skipping,
//! and the frozen field (fused inference) equals the tape field; with and without a hash grid.

use nsr_autodiff::Tape;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::optim::Adam;
use nsr_render::Camera;
use nsr_render::volume::{RadianceField, VolumeSettings, render_image};
use nsr_sdf::{Aabb, Vec3};
use nsr_train::images::{FrozenField, TapeField, pretrain_step};
use nsr_train::model::{HashGrid, Init, RadianceConfig, RadianceNetwork};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Networks pretrained to the unit sphere; with `hash_grid` the trunk reads a 6-level grid (dense, then hashed)
/// before its harmonic encoding, as `volsdf_fast`'s does.
fn sphere_network(hash_grid: bool) -> RadianceNetwork {
    sphere_network_seeing(hash_grid, None)
}

/// [`sphere_network`] whose colour head also sees the view direction's encoding (`direction_freqs`).
fn sphere_network_seeing(hash_grid: bool, direction_freqs: Option<usize>) -> RadianceNetwork {
    sphere_network_shaped(hash_grid, direction_freqs, 3, 48)
}

/// [`sphere_network_seeing`] with a trunk of `trunk_layers` hidden layers of `trunk_width`.
fn sphere_network_shaped(
    hash_grid: bool,
    direction_freqs: Option<usize>,
    trunk_layers: usize,
    trunk_width: usize,
) -> RadianceNetwork {
    let grid = HashGrid {
        levels: 6,
        features: 2,
        log2_table: 10,
        base_resolution: 4.0,
        growth: 1.6,
        bounds: [[-1.5; 3], [1.5; 3]],
    };
    let cfg = RadianceConfig {
        hash_grid: hash_grid.then_some(grid),
        harmonic_freqs: 3,
        trunk_layers,
        trunk_width,
        feature_width: 16,
        colour_layers: 1,
        colour_width: 16,
        direction_freqs,
        ..RadianceConfig::spec_volsdf()
    };
    let mut rng = Pcg64::seed_from_u64(7);
    let mut net = RadianceNetwork::new(cfg, Init::Default, &mut rng).unwrap();
    let mut adam = Adam::new(1e-3);
    for _ in 0..300 {
        let x = Array2::from_shape_simple_fn((512, 3), || rng.random_range(-2.0f32..2.0));
        pretrain_step(&mut net, &x);
        adam.step(&mut net.params);
    }
    net
}

#[test]
fn a_pretrained_trunk_renders_its_sphere_with_and_without_skipping() {
    for hash_grid in [false, true] {
        renders_its_sphere(&sphere_network(hash_grid));
    }
}

fn renders_its_sphere(net: &RadianceNetwork) {
    let scene = Aabb::new(Vec3::repeat(-1.5), Vec3::repeat(1.5));
    let camera = Camera::look_at(Vec3::new(0.0, -4.0, 0.0), Vec3::zeros(), Vec3::z(), 2.0, 24, 24).unwrap();
    let settings = VolumeSettings::default();
    let plain = FrozenField::new(net, scene, None);
    let fast = FrozenField::for_images(net, scene, &settings, true);
    for (name, field) in [("plain", &plain), ("skipping", &fast)] {
        let img = render_image(field, &camera, &settings);
        let (centre, corner) = (img.pixels.opacity[12 * 24 + 12], img.pixels.opacity[0]);
        eprintln!("{name}: opacity {centre} in the middle, {corner} in the corner");
        assert!(centre > 0.99 && corner < 0.01, "{name}: {centre} / {corner}");
    }
    // The grid does skip: empty space towards the box's corner (1.25 from the sphere) is cleared by the grid's
    // bound less the density's margin (0.70 measured; 0.3 leaves room for the bound's Lipschitz factor), the surface
    // is not, and the plain field clears nothing.
    let (corner, surface) = (Vec3::repeat(1.3), Vec3::new(1.0, 0.0, 0.0));
    let cleared = fast.clearance(corner);
    eprintln!("clearance {cleared} at the corner, {} on the surface", fast.clearance(surface));
    assert!(cleared > 0.3 && fast.clearance(surface) == 0.0 && plain.clearance(corner) == 0.0, "{cleared}");
    let (a, b) = (render_image(&plain, &camera, &settings), render_image(&fast, &camera, &settings));
    // Skipping leaves out samples of optical depth below the threshold (1e-4) each: colours agree to a few of them.
    let worst = a.pixels.colour.iter().zip(&b.pixels.colour).map(|(x, y)| (x - y).amax()).fold(0.0, f32::max);
    assert!(worst < 1e-2, "skipping changed a colour by {worst}");
}

#[test]
fn the_frozen_field_equals_the_tape_field() {
    for (hash_grid, direction) in [(false, None), (true, None), (true, Some(4))] {
        frozen_equals_tape(&sphere_network_seeing(hash_grid, direction));
    }
    // Features (16) at least as wide as the trunk's last hidden layer, so the frozen colour head reads that layer
    // through its first layer composed with the trunk's last.
    for (hash_grid, direction, layers, width) in [(false, Some(4), 3, 16), (true, None, 2, 12), (false, None, 1, 16)] {
        frozen_equals_tape(&sphere_network_shaped(hash_grid, direction, layers, width));
    }
}

fn frozen_equals_tape(net: &RadianceNetwork) {
    let mut rng = Pcg64::seed_from_u64(3);
    let points = Array2::from_shape_simple_fn((300, 3), || rng.random_range(-1.5f32..1.5));
    // Runs of equal directions, as a renderer hands a ray's samples (the frozen field encodes a direction once a
    // run), of 1 to 7 rows, a direction now and then coming back after another.
    let mut dirs = Array2::zeros((300, 3));
    let mut seen: Vec<[f32; 3]> = Vec::new();
    let mut row = 0;
    while row < 300 {
        let d = match seen.len() {
            n if n > 1 && rng.random_bool(0.2) => seen[n - 2],
            _ => {
                let v = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.5).normalize();
                [v.x, v.y, v.z]
            }
        };
        seen.push(d);
        for _ in 0..rng.random_range(1..8usize).min(300 - row) {
            dirs.row_mut(row).assign(&nsr_autodiff::ndarray::arr1(&d));
            row += 1;
        }
    }
    let frozen = FrozenField::new(net, Aabb::new(Vec3::repeat(-2.0), Vec3::repeat(2.0)), None);
    let fast = frozen.eval_values(points.clone(), dirs.clone());
    // Colour asked for at some rows only (runs of directions cut anywhere): the same geometry, handed over before
    // any colour, and the same colours at those rows.
    let pick: Vec<bool> = (0..300).map(|_| rng.random_bool(0.4)).collect();
    let mut handed = None;
    let some = frozen.eval_values_where(points.clone(), dirs.clone(), &mut |g| {
        handed = Some(g.clone());
        pick.clone()
    });
    assert_eq!(handed.as_ref(), Some(&fast.geometry), "the geometry handed over");
    assert_eq!(some.geometry, fast.geometry);
    for (k, _) in pick.iter().enumerate().filter(|(_, p)| **p) {
        assert_eq!(some.colour.row(k), fast.colour.row(k), "row {k}");
    }
    let tape = Tape::<f32>::new();
    let w = net.params.leaves(&tape);
    let slow = TapeField { net, w: &w }.eval(&tape.constant(points), &tape.constant(dirs));
    // The same f32 sums in another order, through 4 layers of <= 48: a few hundred ulps of O(1) values.
    for (x, y) in fast.geometry.iter().zip(slow.geometry.value()).chain(fast.colour.iter().zip(slow.colour.value())) {
        assert!((x - y).abs() <= 1e-4, "{x} vs {y}");
    }
}
