//! The conformance suite over every field: primitives, operations, shapes, scenes, trained networks and the
//! skipping field.

use nsr_render::accel::{GridSettings, OccupancyGrid, SkippingSdf};
use nsr_sdf::{Aabb, Sdf, Vec3};
use nsr_train::model::{Activation, HashGrid, Init, NetworkConfig, NeuralSdf, SdfNetwork};
use nsr_train::points::load_field;
use nsr_verify::conformance::*;
use proptest::prelude::*;
use rand::SeedableRng;

#[test]
fn analytic_gradients_match_finite_differences() {
    for (i, c) in all_cases().iter().enumerate() {
        check_gradient(c, 300, 100 + i as u64);
    }
}

#[test]
fn batch_equals_scalar() {
    for (i, c) in all_cases().iter().enumerate() {
        check_batch(c, 700, 200 + i as u64);
    }
}

#[test]
fn bounds_hold_every_point_inside() {
    for (i, c) in all_cases().iter().enumerate() {
        check_bounds(c, 3000, 300 + i as u64);
    }
}

#[test]
fn lipschitz_bound_is_respected() {
    for (i, c) in all_cases().iter().enumerate() {
        check_lipschitz(c, 2000, 400 + i as u64);
    }
}

#[test]
fn awkward_inputs_give_nan_or_large_values_not_panics() {
    for c in all_cases() {
        check_awkward(&c);
    }
}

/// The analytic gradient of an exact field has unit length wherever it is defined.
#[test]
fn analytic_gradient_of_exact_fields_is_unit() {
    for (i, c) in all_cases().iter().filter(|c| c.exact).enumerate() {
        let f = c.field.as_ref();
        let b = sample_box(f);
        let mut r = rng(500 + i as u64);
        for _ in 0..500 {
            let p = point_in(&mut r, &b);
            let g = f.gradient(p);
            // A unit vector computed in f32: a few ulps off 1.
            assert!((g.norm() - 1.0).abs() < 1e-5, "{}: |grad| = {} at {p:?}", c.name, g.norm());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Eikonal property of the distance values themselves: |finite-difference gradient| = 1 for
    /// exact fields at random points away from medial axes (stencil variation < `MAX_VARIATION`). Tolerance:
    /// the variation (which bounds the truncation error) plus the rounding bound.
    #[test]
    fn exact_fields_have_unit_gradient(
        which in 0usize..64, u in 0.0f32..1.0, v in 0.0f32..1.0, w in 0.0f32..1.0,
    ) {
        let cases: Vec<Case> = all_cases().into_iter().filter(|c| c.exact).collect();
        let c = &cases[which % cases.len()];
        let b = sample_box(c.field.as_ref());
        let p = b.min + (b.max - b.min).component_mul(&nsr_sdf::Vec3::new(u, v, w));
        if let Some(err) = eikonal_at(c.field.as_ref(), p) {
            let tol = stencil_variation(c.field.as_ref(), p) + 3.0f32.sqrt() * FD_ROUNDING;
            prop_assert!(err.abs() <= tol, "{}: | |grad| - 1 | = {} at {:?}", c.name, err, p);
        }
    }
}

/// The brute-force wrapper passes the same suite as the BVH scene it wraps, and its batch path
/// (shape-by-shape SIMD kernels) equals its scalar path.
#[test]
fn brute_force_wrapper_conforms() {
    for (name, scene) in brute_cases() {
        let c = Case { name, field: Box::new(ScenePtr(std::sync::Arc::new(scene))), exact: false };
        check_batch(&c, 700, 1);
        check_bounds(&c, 2000, 2);
        check_gradient(&c, 200, 3);
        check_awkward(&c);
    }
}

/// Owns a scene and answers through its brute-force view.
struct ScenePtr(std::sync::Arc<nsr_sdf::scene::Scene>);

impl nsr_sdf::Sdf for ScenePtr {
    fn distance(&self, p: nsr_sdf::Vec3) -> f32 {
        self.0.brute_force().distance(p)
    }
    fn gradient(&self, p: nsr_sdf::Vec3) -> nsr_sdf::Vec3 {
        self.0.brute_force().gradient(p)
    }
    fn bounds(&self) -> nsr_sdf::Aabb {
        self.0.brute_force().bounds()
    }
    fn sublevel_bounds(&self, level: f32) -> nsr_sdf::Aabb {
        self.0.brute_force().sublevel_bounds(level)
    }
    fn distance_batch(&self, p: nsr_sdf::Points<'_>, out: &mut [f32]) {
        self.0.brute_force().distance_batch(p, out)
    }
}

/// Tight bounds for every exact primitive, placed shape and scene (the operations' boxes are
/// only as tight as the corner rule gives, so they are held to containment alone).
#[test]
fn bounds_are_tight() {
    let mut cases = primitives();
    cases.extend(scene_fields());
    for (i, c) in cases.iter().filter(|c| c.exact || c.name.starts_with("scene")).enumerate() {
        check_tight(c, 6000, 600 + i as u64);
    }
}

/// A trained network: the committed bunny (6 x 128 ReLU, the fused inference and gradient paths), and a small
/// softplus network with a skip (the tape paths), each as a field and behind its occupancy grid.
fn networks() -> Vec<(&'static str, NeuralSdf)> {
    let bunny = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../train/tests/data/bunny_points");
    let (bunny, _) = load_field(&bunny).expect("the committed test network loads");
    let cfg = NetworkConfig {
        harmonic_freqs: 2,
        hidden_layers: 3,
        hidden_width: 24,
        skips: vec![2],
        activation: Activation::Softplus { beta: 20.0 },
        hash_grid: None,
    };
    let net = SdfNetwork::new(cfg, Init::Geometric { radius: 0.6 }, &mut rand_pcg::Pcg64::seed_from_u64(3)).unwrap();
    let bounds = Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0));
    let small = NeuralSdf::new(&net, bounds);
    // A hash grid in front of a ReLU MLP (the fused distance path over the grid, gradients on the tape), its table
    // filled so the grid's features move the sphere of the geometric initialisation by a few hundredths.
    let grid = HashGrid {
        levels: 4,
        features: 2,
        log2_table: 10,
        base_resolution: 4.0,
        growth: 1.8,
        bounds: [[-1.0; 3], [1.0; 3]],
    };
    let cfg = NetworkConfig {
        harmonic_freqs: 0,
        hidden_layers: 2,
        hidden_width: 32,
        skips: vec![],
        activation: Activation::Relu,
        hash_grid: Some(grid),
    };
    let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
    let mut net = SdfNetwork::new(cfg, Init::Geometric { radius: 0.6 }, &mut rng).unwrap();
    for p in net.params.iter_mut() {
        let v = p.value_mut();
        v.mapv_inplace(|x| x + 0.05 * (rand::Rng::random::<f32>(&mut rng) - 0.5));
    }
    let hashed = NeuralSdf::new(&net, bounds);
    vec![("network_bunny", bunny), ("network_softplus", small), ("network_hash_grid", hashed)]
}

#[test]
fn trained_networks_and_their_skipping_fields_conform() {
    for (i, (name, field)) in networks().into_iter().enumerate() {
        let grid = OccupancyGrid::build(&field, field.bounds(), GridSettings::default(), field.sampled_slope());
        let slope = grid.lipschitz();
        eprintln!("{name}: slope estimate {slope:.3} (the grid's safety times the steepest sampled gradient)");
        let fast = SkippingSdf::new(&field, grid);
        check_skipping(name, &fast, 900 + i as u64);
        check_network(&case(name, field, false), slope, 800 + 10 * i as u64);
    }
}
