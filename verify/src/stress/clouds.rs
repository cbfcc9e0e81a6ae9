//! Degenerate point clouds (empty, one point, all equal, non-finite, huge coordinates, 1e6 points) read as training
//! reads them, then one fused and one tape step with an Adam update each.

use super::{Grid, Outcome, Row, check_params, outcome, push, require};
use nsr_autodiff::ndarray::Array2;
use nsr_sdf::Vec3;
use nsr_train::data::PointCloud;
use nsr_train::model::{Init, NetworkConfig, SdfNetwork};
use nsr_train::points::{Batch, LossWeights, fused_step, tape_step as points_step, uniform_points};
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn points_network() -> SdfNetwork {
    let cfg = NetworkConfig { harmonic_freqs: 3, hidden_layers: 2, hidden_width: 32, ..NetworkConfig::spec_points() };
    SdfNetwork::new(cfg, Init::Geometric { radius: 0.8 }, &mut Pcg64::seed_from_u64(2)).expect("a valid network")
}

/// The cloud read and centred as training does, then one fused and one tape step on it with 1000 random points
/// (a batch of at most 4096 of its points), each followed by an Adam update.
fn cloud_case(points: Vec<Vec3>) -> Outcome {
    let mut cloud = match PointCloud::new(points, None) {
        Ok(c) => c,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let centre = cloud.centre();
    let n = cloud.len().min(4096);
    let stride = cloud.len().div_ceil(n).max(1);
    let surface = cloud.strided(0, stride);
    let pts = Array2::from_shape_fn((surface.len(), 3), |(i, d)| surface.points[i][d]);
    let mut rng = Pcg64::seed_from_u64(1);
    let random = uniform_points(&mut rng, &nsr_sdf::Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0)), 1000);
    let batch = Batch { surface: pts.view(), normals: None, random: random.view() };
    let weights = LossWeights { inter: 0.1, eikonal: 0.02, normal: 0.0 };
    outcome((|| {
        let mut losses = Vec::new();
        for fused in [true, false] {
            let mut net = points_network();
            let l =
                if fused { fused_step(&mut net, &batch, &weights) } else { points_step(&mut net, &batch, &weights) };
            require(l.total.is_finite(), || format!("loss {l:?}"))?;
            check_params(&mut net.params)?;
            losses.push(l.total);
        }
        let agree = (losses[0] - losses[1]).abs() <= 1e-4 * losses[0].abs().max(1.0);
        require(agree, || format!("fused loss {} against tape {}", losses[0], losses[1]))?;
        Ok(Outcome::Finite(format!("{} points, centred by {:.2}; loss {:.3e}", cloud.len(), centre.norm(), losses[0])))
    })())
}

pub(super) fn cases(grid: Grid, rows: &mut Vec<Row>) {
    const AREA: &str = "point clouds (centre + fused and tape step)";
    const CHECKED: &str = "a clear refusal, or finite loss, gradients, parameters; fused = tape";
    let big = if grid == Grid::Quick { 100_000 } else { 1_000_000 };
    let sphere = |n: usize| -> Vec<Vec3> {
        (0..n)
            .map(|i| {
                let (u, v) = (i as f32 * 0.618_034 % 1.0, (i as f32 + 0.5) / n as f32);
                let (phi, z) = (u * std::f32::consts::TAU, 1.0 - 2.0 * v);
                let r = (1.0 - z * z).max(0.0).sqrt();
                Vec3::new(r * phi.cos(), r * phi.sin(), z) * 0.8
            })
            .collect()
    };
    let cases: Vec<(String, Vec<Vec3>)> = vec![
        ("empty".into(), vec![]),
        ("one point".into(), vec![Vec3::new(0.3, -0.2, 0.1)]),
        ("1000 equal points".into(), vec![Vec3::new(0.5, 0.5, 0.5); 1000]),
        ("a NaN point".into(), vec![Vec3::zeros(), Vec3::new(f32::NAN, 0.0, 0.0)]),
        ("an infinite point".into(), vec![Vec3::zeros(), Vec3::new(0.0, f32::INFINITY, 0.0)]),
        ("points at 1e30".into(), vec![Vec3::repeat(1e30), Vec3::repeat(-1e30)]),
        // Squares underflow (1e-60), and 1e-40 is itself denormal: a denormal storm through the encoding and steps.
        ("points at 1e-30".into(), vec![Vec3::repeat(1e-30), Vec3::repeat(-1e-30)]),
        ("denormal points (1e-40)".into(), (0..64).map(|i| Vec3::repeat(1e-40 * (i as f32 - 32.0))).collect()),
        (format!("{big} points on a sphere"), sphere(big)),
    ];
    for (name, points) in cases {
        push(rows, AREA, name, CHECKED, || cloud_case(points));
    }
}
