//! Densities at their extremes: beta, alpha and s over their ranges, far planes up to 1e6, through a volume
//! render of a unit sphere, one image-training step and an Adam update; impossible values refused by key.

use super::{Grid, Outcome, Row, check_params, finite, outcome, push, radiance_network, require};
use nsr_autodiff::ndarray::Array2;
use nsr_render::Ray;
use nsr_render::volume::{DensityKind, SdfField, Stratified, VolumeSettings, render_rays};
use nsr_sdf::Vec3;
use nsr_sdf::primitives::Sphere;
use nsr_train::images::{GeometryWeights, ImageBatch, tape_step as image_step};
use nsr_train::points::uniform_points;
use rand::SeedableRng;
use rand_pcg::Pcg64;

/// Rays from 4 units out towards a unit sphere at the origin: through the centre, off-centre, grazing, and missing.
fn sphere_rays() -> Vec<Ray> {
    [0.0f32, 0.3, 0.7, 0.95, 0.999_999, 1.0, 1.000_001, 1.5]
        .iter()
        .flat_map(|&b| {
            [Vec3::new(-4.0, b, 0.0), Vec3::new(0.0, -4.0, b)].map(|origin| {
                let dir = if origin.x != 0.0 { Vec3::x() } else { Vec3::y() };
                Ray { origin, dir }
            })
        })
        .collect()
}

/// Renders the unit sphere with `density` over `[1, far]` (stratified and importance samples), then takes one
/// training step of a small network on the same rays and an Adam update: every output, gradient and parameter
/// finite, opacity in [0, 1].
fn density_case(density: DensityKind, far: f32, samples: usize) -> Outcome {
    let settings = VolumeSettings {
        n_pts_per_ray: samples,
        n_importance: samples / 2,
        min_depth: 1.0,
        max_depth: far,
        density,
        ..VolumeSettings::default()
    };
    if let Err(e) = settings.validate() {
        return Outcome::Refused(e.to_string());
    }
    let field = SdfField::new(Sphere::new(Vec3::zeros(), 1.0), [0.8, 0.5, 0.2], f32::INFINITY);
    let rays = sphere_rays();
    let out = render_rays(&field, &rays, &settings);
    outcome((|| {
        let colours = out.colour.iter().flat_map(|c| c.iter().copied());
        require(finite(colours) && finite(out.depth.iter().copied()), || "colour or depth not finite".into())?;
        let (lo, hi) = out.opacity.iter().fold((f32::MAX, f32::MIN), |(a, b), &o| (a.min(o), b.max(o)));
        require(lo >= 0.0 && hi <= 1.0 + 1e-5, || format!("opacity in [{lo}, {hi}]"))?;
        let centre_opacity = out.opacity[0];
        let step = train_images_once(density, &rays, far, samples)?;
        Ok(Outcome::Finite(format!("opacity {lo:.3}..{hi:.3} (centre ray {centre_opacity:.3}); {step}")))
    })())
}

/// One image-training step on `rays` (targets mid-grey) and an Adam update; the loss, or what was not finite.
fn train_images_once(density: DensityKind, rays: &[Ray], far: f32, samples: usize) -> Result<String, Outcome> {
    let mut rng = Pcg64::seed_from_u64(5);
    let mut net = radiance_network();
    let geometry = !matches!(density, DensityKind::Nerf);
    let random = if geometry {
        uniform_points(&mut rng, &nsr_sdf::Aabb::new(Vec3::repeat(-1.5), Vec3::repeat(1.5)), 64)
    } else {
        Array2::zeros((0, 3))
    };
    let batch = ImageBatch {
        rays: rays.to_vec(),
        colours: Array2::from_elem((rays.len(), 3), 0.5),
        samples: Stratified { n: samples, near: 1.0, far }.jittered(rays.len(), &mut rng),
        random,
    };
    let weights = GeometryWeights { inter: 0.1, eikonal: 0.02 };
    let fused = nsr_train::images::fused_geometry_applies(&net);
    let losses = image_step(&mut net, &batch, None, &density.into(), &weights, [0.0; 3], fused);
    require(losses.total.is_finite() && losses.colour.is_finite(), || format!("loss {losses:?}"))?;
    check_params(&mut net.params)?;
    Ok(format!("loss {:.3e}", losses.total))
}

pub(super) fn cases(grid: Grid, rows: &mut Vec<Row>) {
    const AREA: &str = "densities (render + step)";
    const CHECKED: &str = "colour, depth, opacity in [0,1], loss, gradients, parameters after Adam";
    let fars = grid.pick(&[6.0f32, 1e6], &[6.0, 1e3, 1e6]);
    let samples = if grid == Grid::Quick { 16 } else { 64 };
    let betas = grid.pick(&[1e-6f32, 1e-3, 10.0], &[1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0]);
    let alphas = grid.pick(&[1.0f32, 1e4], &[1.0, 10.0, 1e2, 1e3, 1e4]);
    let ss = grid.pick(&[1.0f32, 1e6], &[1.0, 10.0, 1e2, 1e3, 1e4, 1e5, 1e6]);
    let mut kinds = Vec::new();
    for &beta in &betas {
        for &alpha in &alphas {
            kinds.push(DensityKind::VolSdf { alpha, beta });
        }
    }
    for &s in &ss {
        kinds.push(DensityKind::NeusNaive { s });
        kinds.push(DensityKind::NeusUnbiased { s });
    }
    kinds.push(DensityKind::Nerf);
    for kind in kinds {
        for &far in &fars {
            push(rows, AREA, format!("{kind:?}, far {far:e}"), CHECKED, || density_case(kind, far, samples));
        }
    }
    // Impossible parameters are refused, naming the key.
    for kind in [
        DensityKind::VolSdf { alpha: 10.0, beta: 0.0 },
        DensityKind::VolSdf { alpha: 10.0, beta: -1.0 },
        DensityKind::VolSdf { alpha: f32::INFINITY, beta: 0.1 },
        DensityKind::NeusNaive { s: 0.0 },
        DensityKind::NeusUnbiased { s: f32::NAN },
    ] {
        push(rows, AREA, format!("{kind:?}"), "refused with the key named", || match density_case(kind, 6.0, 8) {
            Outcome::Refused(e) if e.contains("renderer.") => Outcome::Refused(e),
            other => Outcome::Broken(format!("accepted or unclear: {other:?}")),
        });
    }
}
