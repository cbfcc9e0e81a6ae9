//! The numerical stability stress grid: the toolkit's shipped code at extreme parameters (tiny beta, huge s and
//! alpha, far planes at 1e6), extreme scene scales and offsets, hostile rays and cameras, and degenerate point
//! clouds and images, through sphere tracing, volume rendering, one training step, its gradients and the
//! optimiser's update. Every case either gives finite outputs, gradients and parameters ([`Outcome::Finite`],
//! with what was measured) or is refused with a clear error ([`Outcome::Refused`]); anything else
//! ([`Outcome::Broken`]: a NaN or Inf, a panic, an accepted impossible input) fails `tests/stress.rs`.
//!
//! [`Grid::Quick`] is the CI grid (seconds in a debug build); [`Grid::Full`] is the README's table
//! (`cargo run --release -p nsr-verify --example stress`).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use nalgebra::Matrix4;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::optim::Adam;
use nsr_render::volume::{DensityKind, SdfField, Stratified, VolumeSettings, render_rays};
use nsr_render::{Camera, Ray, TraceSettings, trace};
use nsr_sdf::primitives::{Sphere, Torus};
use nsr_sdf::{Sdf, Vec3};
use nsr_train::data::PointCloud;
use nsr_train::images::{GeometryWeights, ImageBatch, tape_step as image_step};
use nsr_train::model::{Harmonic, Init, NetworkConfig, RadianceConfig, RadianceNetwork, SdfNetwork};
use nsr_train::points::{Batch, LossWeights, fused_step, tape_step as points_step, uniform_points};
use rand::SeedableRng;
use rand_pcg::Pcg64;

/// How much of the grid to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grid {
    /// The corners of every range: CI.
    Quick,
    /// Every decade of every range, and the large cases (1e6-point clouds, an 8192 x 8192 image).
    Full,
}

impl Grid {
    fn pick<T: Clone>(self, quick: &[T], full: &[T]) -> Vec<T> {
        match self {
            Grid::Quick => quick.to_vec(),
            Grid::Full => full.to_vec(),
        }
    }
}

/// What one case gave.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Everything checked was finite (and in range); the text says what was measured.
    Finite(String),
    /// The input was refused with this error, as it should be.
    Refused(String),
    /// A NaN/Inf escaped, a check failed, or the code panicked: a bug.
    Broken(String),
}

/// One case of the grid.
#[derive(Clone, Debug)]
pub struct Row {
    /// Which part of the toolkit and which family of extremes.
    pub area: &'static str,
    /// The parameters of this case.
    pub case: String,
    /// What was checked.
    pub checked: &'static str,
    /// The result.
    pub outcome: Outcome,
}

/// Runs the grid.
pub fn run(grid: Grid) -> Vec<Row> {
    let mut rows = Vec::new();
    sharpness(grid, &mut rows);
    scales(grid, &mut rows);
    rays(&mut rows);
    cameras(grid, &mut rows);
    clouds(grid, &mut rows);
    images(&mut rows);
    rows
}

/// Runs `case`, turning a panic into [`Outcome::Broken`].
fn guarded(case: impl FnOnce() -> Outcome) -> Outcome {
    match catch_unwind(AssertUnwindSafe(case)) {
        Ok(o) => o,
        Err(p) => {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
            Outcome::Broken(format!("panicked: {}", msg.unwrap_or_default()))
        }
    }
}

fn push(
    rows: &mut Vec<Row>,
    area: &'static str,
    case: String,
    checked: &'static str,
    outcome: impl FnOnce() -> Outcome,
) {
    rows.push(Row { area, case, checked, outcome: guarded(outcome) });
}

fn finite(values: impl IntoIterator<Item = f32>) -> bool {
    values.into_iter().all(f32::is_finite)
}

/// `Broken(what)` unless `ok`.
fn require(ok: bool, what: impl FnOnce() -> String) -> Result<(), Outcome> {
    if ok { Ok(()) } else { Err(Outcome::Broken(what())) }
}

fn outcome(r: Result<Outcome, Outcome>) -> Outcome {
    r.unwrap_or_else(|o| o)
}

// ---- densities: beta, s, alpha and far --------------------------------------------------------------------------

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

/// A small VolSDF network (the SPEC's layout, narrower), started on a sphere of radius 0.8.
fn radiance_network() -> RadianceNetwork {
    let cfg = RadianceConfig {
        harmonic_freqs: 4,
        trunk_layers: 2,
        trunk_width: 32,
        trunk_skips: vec![],
        feature_width: 8,
        colour_layers: 1,
        colour_width: 16,
        ..RadianceConfig::spec_volsdf()
    };
    RadianceNetwork::new(cfg, Init::Geometric { radius: 0.8 }, &mut Pcg64::seed_from_u64(3)).expect("a valid network")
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

/// Gradients finite, then an Adam step at the SPEC's learning rate leaves every parameter finite.
fn check_params(params: &mut nsr_autodiff::ParamSet<f32>) -> Result<(), Outcome> {
    for p in params.iter() {
        require(finite(p.grad().iter().copied()), || format!("gradient of {} not finite", p.name()))?;
    }
    Adam::new(5e-4).step(params);
    for p in params.iter() {
        require(finite(p.value().iter().copied()), || format!("parameter {} not finite after Adam", p.name()))?;
    }
    Ok(())
}

fn sharpness(grid: Grid, rows: &mut Vec<Row>) {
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

// ---- scales and offsets: sphere tracing, volume rendering and the encoding ---------------------------------------

/// The exact distance, in f64, from `p` to the torus of radii `major`, `minor` around the z axis through `c`.
fn torus_distance(p: [f64; 3], c: [f64; 3], major: f64, minor: f64) -> f64 {
    let (x, y, z) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
    ((x.hypot(y) - major).hypot(z)) - minor
}

fn sphere_distance(p: [f64; 3], c: [f64; 3], r: f64) -> f64 {
    ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt() - r
}

/// Traces a 24 x 24 view of the shape at `scale` centred `offset` from the origin, with `eps` and `far` scaled;
/// every hit finite, and its exact (f64) distance to the surface measured in units of `scale`.
fn scale_case(torus: bool, scale: f32, offset: f32) -> Outcome {
    let c = Vec3::repeat(offset / 3f32.sqrt());
    let c64 = [c.x as f64, c.y as f64, c.z as f64];
    let (major, minor) = (0.7 * scale, 0.25 * scale);
    let shape: Box<dyn Sdf> =
        if torus { Box::new(Torus::new(c, major, minor)) } else { Box::new(Sphere::new(c, scale)) };
    let exact = |p: Vec3| {
        let p = [p.x as f64, p.y as f64, p.z as f64];
        if torus { torus_distance(p, c64, major as f64, minor as f64) } else { sphere_distance(p, c64, scale as f64) }
    };
    let eye = c + Vec3::new(0.5, -3.0, 2.0) * scale;
    let camera = match Camera::look_at(eye, c, Vec3::z(), 1.5, 24, 24) {
        Ok(cam) => cam,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let settings = TraceSettings { near: 0.0, far: 8.0 * scale, max_iters: 256, eps: 1e-5 * scale, batch_rays: 4096 };
    let image = trace(shape.as_ref(), &camera, &settings);
    let mut worst = 0.0f64;
    let mut hits = 0;
    for j in 0..24 {
        for i in 0..24 {
            if let Some(p) = image.point(i, j) {
                if !finite([p.x, p.y, p.z]) {
                    return Outcome::Broken(format!("hit ({i}, {j}) is {p:?}"));
                }
                worst = worst.max(exact(p).abs() / scale as f64);
                hits += 1;
            }
        }
    }
    // The volume renderer on the same shape, its fringe scaled with it.
    let vsettings = VolumeSettings {
        n_pts_per_ray: 48,
        min_depth: 0.5 * scale,
        max_depth: 8.0 * scale,
        density: DensityKind::VolSdf { alpha: 10.0 / scale, beta: 0.05 * scale },
        ..VolumeSettings::default()
    };
    if let Err(e) = vsettings.validate() {
        return Outcome::Refused(e.to_string());
    }
    let field = SdfField::new(shape, [0.5; 3], f32::INFINITY);
    let rays: Vec<Ray> = (0..24).map(|k| camera.ray(k, 12)).collect();
    let v = render_rays(&field, &rays, &vsettings);
    if !(finite(v.opacity.iter().copied()) && finite(v.depth.iter().copied())) {
        return Outcome::Broken("volume opacity or depth not finite".into());
    }
    // The harmonic encoding at these coordinates (the networks' input).
    let pts = Array2::from_shape_fn((4, 3), |(k, d)| c[d] + (k as f32 - 1.5) * scale);
    let enc = Harmonic { freqs: 6 }.encode(pts.view());
    if !finite(enc.iter().copied()) {
        return Outcome::Broken("harmonic encoding not finite".into());
    }
    let volume_hits = v.opacity.iter().filter(|&&o| o > 0.5).count();
    Outcome::Finite(format!(
        "{hits}/576 traced hits, worst |d| {worst:.1e} x scale; volume: {volume_hits}/24 opaque rays; encoding finite"
    ))
}

fn scales(grid: Grid, rows: &mut Vec<Row>) {
    const AREA: &str = "scene scale and offset";
    const CHECKED: &str = "traced hits finite, exact f64 hit error; volume opacity/depth; encoding";
    let scales = grid.pick(&[1e-3f32, 1.0, 1e3], &[1e-3, 1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3]);
    let offsets = grid.pick(&[0.0f32, 1e4], &[0.0, 1e1, 1e2, 1e3, 1e4]);
    for torus in [false, true] {
        for &scale in &scales {
            for &offset in &offsets {
                let name = if torus { "torus" } else { "sphere" };
                push(rows, AREA, format!("{name}, scale {scale:e}, offset {offset:e}"), CHECKED, || {
                    scale_case(torus, scale, offset)
                });
            }
        }
    }
}

// ---- rays ------------------------------------------------------------------------------------------------------

/// A one-pixel camera whose single ray is `origin + t dir` (the pixel centre is the optical axis).
fn ray_camera(origin: Vec3, dir: Vec3) -> nsr_render::Result<Camera> {
    let up = if dir.z.abs() > 0.9 * dir.norm() { Vec3::x() } else { Vec3::z() };
    Camera::look_at(origin, origin + dir, up, 1.0, 1, 1)
}

fn ray_case(origin: Vec3, dir: Vec3) -> Outcome {
    let sphere = Sphere::new(Vec3::zeros(), 1.0);
    // Volume rendering takes rays directly: a zero or NaN direction must give a finite pixel (a miss).
    let settings = VolumeSettings {
        n_pts_per_ray: 32,
        n_importance: 16,
        min_depth: 0.0,
        max_depth: 8.0,
        density: DensityKind::VolSdf { alpha: 100.0, beta: 1e-4 },
        ..VolumeSettings::default()
    };
    let field = SdfField::new(sphere, [1.0; 3], f32::INFINITY);
    let v = render_rays(&field, &[Ray { origin, dir }], &settings);
    if !(finite(v.colour[0].iter().copied()) && v.depth[0].is_finite() && v.opacity[0].is_finite()) {
        return Outcome::Broken(format!(
            "volume pixel {:?} depth {} opacity {}",
            v.colour[0], v.depth[0], v.opacity[0]
        ));
    }
    let volume = format!("volume opacity {:.3}", v.opacity[0]);
    match ray_camera(origin, dir) {
        Err(e) => Outcome::Refused(format!("sphere tracing: {e}; {volume}")),
        Ok(camera) => {
            let settings = TraceSettings { far: 10.0, max_iters: 256, ..TraceSettings::default() };
            let image = trace(&sphere, &camera, &settings);
            match image.point(0, 0) {
                Some(p) if !finite([p.x, p.y, p.z]) => Outcome::Broken(format!("hit {p:?}")),
                Some(p) => Outcome::Finite(format!("hit at |p| = {:.6}; {volume}", p.norm())),
                None => Outcome::Finite(format!("miss; {volume}")),
            }
        }
    }
}

fn rays(rows: &mut Vec<Row>) {
    const AREA: &str = "rays (unit sphere)";
    const CHECKED: &str = "sphere-traced hit finite or a clear refusal; volume pixel finite";
    let cases = [
        ("grazing, 1e-6 inside the silhouette", Vec3::new(-4.0, 0.999_999, 0.0), Vec3::x()),
        ("tangent", Vec3::new(-4.0, 1.0, 0.0), Vec3::x()),
        ("grazing, 1e-6 outside", Vec3::new(-4.0, 1.000_001, 0.0), Vec3::x()),
        ("origin inside, at the centre", Vec3::zeros(), Vec3::x()),
        ("origin inside, near the surface", Vec3::new(0.0, 0.0, 0.999), Vec3::new(0.6, 0.0, 0.8)),
        ("origin on the surface, leaving", Vec3::new(1.0, 0.0, 0.0), Vec3::x()),
        ("origin on the surface, entering", Vec3::new(1.0, 0.0, 0.0), -Vec3::x()),
        ("along an axis (two zero components)", Vec3::new(0.0, 0.0, 4.0), -Vec3::z()),
        ("along an axis, missing", Vec3::new(2.0, 0.0, 4.0), -Vec3::z()),
        ("zero-length direction", Vec3::new(-4.0, 0.0, 0.0), Vec3::zeros()),
        ("NaN direction", Vec3::new(-4.0, 0.0, 0.0), Vec3::new(f32::NAN, 0.0, 0.0)),
        ("infinite direction", Vec3::new(-4.0, 0.0, 0.0), Vec3::new(f32::INFINITY, 0.0, 0.0)),
        ("denormal direction", Vec3::new(-4.0, 0.0, 0.0), Vec3::new(1e-40, 0.0, 0.0)),
        ("NaN origin", Vec3::new(f32::NAN, 0.0, 0.0), Vec3::x()),
    ];
    for (name, origin, dir) in cases {
        push(rows, AREA, name.to_string(), CHECKED, || ray_case(origin, dir));
    }
}

// ---- cameras ---------------------------------------------------------------------------------------------------

fn camera_case(result: nsr_render::Result<Camera>, trace_all: bool) -> Outcome {
    let camera = match result {
        Ok(c) => c,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let (w, h) = (camera.width, camera.height);
    let corners = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1), (w / 2, h / 2)];
    for (i, j) in corners {
        let r = camera.ray(i, j);
        if !(finite(r.origin.iter().copied()) && finite(r.dir.iter().copied()) && (r.dir.norm() - 1.0).abs() < 1e-5) {
            return Outcome::Broken(format!("ray ({i}, {j}) is {r:?}"));
        }
    }
    if !trace_all {
        return Outcome::Finite(format!("{w}x{h}: corner and centre rays unit and finite"));
    }
    let t0 = Instant::now();
    let image =
        trace(&Sphere::new(Vec3::zeros(), 1.0), &camera, &TraceSettings { far: 10.0, ..TraceSettings::default() });
    Outcome::Finite(format!("{w}x{h}: traced, {} hits in {:.1} s", image.hit_count(), t0.elapsed().as_secs_f64()))
}

fn cameras(grid: Grid, rows: &mut Vec<Row>) {
    const AREA: &str = "cameras";
    const CHECKED: &str = "a clear refusal, or unit finite rays (and a traced image)";
    let eye = Vec3::new(0.0, -4.0, 1.0);
    let at = Vec3::zeros();
    let cases: Vec<(&str, nsr_render::Result<Camera>, bool)> = vec![
        ("eye equal to target", Camera::look_at(at, at, Vec3::z(), 1.5, 16, 16), false),
        ("up parallel to the view", Camera::look_at(Vec3::new(0.0, 0.0, 4.0), at, Vec3::z(), 1.5, 16, 16), false),
        ("up zero", Camera::look_at(eye, at, Vec3::zeros(), 1.5, 16, 16), false),
        ("focal 0", Camera::look_at(eye, at, Vec3::z(), 0.0, 16, 16), false),
        ("focal negative", Camera::look_at(eye, at, Vec3::z(), -1.0, 16, 16), false),
        ("focal NaN", Camera::look_at(eye, at, Vec3::z(), f32::NAN, 16, 16), false),
        ("eye NaN", Camera::look_at(Vec3::new(f32::NAN, 0.0, 0.0), at, Vec3::z(), 1.5, 16, 16), false),
        ("zero width", Camera::look_at(eye, at, Vec3::z(), 1.5, 0, 16), false),
        ("one pixel", Camera::look_at(eye, at, Vec3::z(), 1.5, 1, 1), true),
        ("one row of 4096", Camera::look_at(eye, at, Vec3::z(), 1.5, 4096, 1), true),
        ("8192x8192", Camera::look_at(eye, at, Vec3::z(), 1.5, 8192, 8192), grid == Grid::Full),
        ("65536 wide", Camera::look_at(eye, at, Vec3::z(), 1.5, 65536, 1), false),
        ("NeRF pose singular", Camera::from_nerf(&Matrix4::zeros(), 0.69, 16, 16), false),
        ("NeRF field of view pi", Camera::from_nerf(&Matrix4::identity(), std::f32::consts::PI, 16, 16), false),
    ];
    for (name, camera, trace_all) in cases {
        push(rows, AREA, name.to_string(), CHECKED, || camera_case(camera, trace_all));
    }
}

// ---- point clouds ----------------------------------------------------------------------------------------------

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

fn clouds(grid: Grid, rows: &mut Vec<Row>) {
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
        (format!("{big} points on a sphere"), sphere(big)),
    ];
    for (name, points) in cases {
        push(rows, AREA, name, CHECKED, || cloud_case(points));
    }
}

// ---- images ----------------------------------------------------------------------------------------------------

/// A two-view dataset of `pixel` images, loaded, then one image-training step on a batch drawn from it.
fn image_case(pixel: [u8; 4]) -> Outcome {
    use nsr_train::data::posed::{PosedDataset, PosedOptions};
    let tmp = std::env::temp_dir().join(format!(
        "nsr-stress-{}-{}",
        std::process::id(),
        pixel.map(|c| c as u32).iter().sum::<u32>()
    ));
    std::fs::create_dir_all(tmp.join("train")).expect("temp dir");
    let pose = |z: f32| serde_json::json!([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, z], [0, 0, 0, 1]]);
    let frames: Vec<_> = (0..2)
        .map(|k| {
            image::RgbaImage::from_pixel(8, 8, image::Rgba(pixel)).save(tmp.join(format!("train/r_{k}.png"))).unwrap();
            serde_json::json!({"file_path": format!("./train/r_{k}"), "transform_matrix": pose(3.0 + k as f32)})
        })
        .collect();
    let json = serde_json::json!({"camera_angle_x": 0.69, "frames": frames});
    std::fs::write(tmp.join("transforms_train.json"), json.to_string()).unwrap();
    let loaded = PosedDataset::load(&tmp, &PosedOptions { image_size: [8, 8], ..PosedOptions::default() });
    let result = loaded.map_err(|e| Outcome::Refused(e.to_string())).and_then(|data| {
        let mut rng = nsr_train::RunRng::seed_from_u64(4);
        let bounds = nsr_sdf::Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0));
        let sampler = Stratified { n: 32, near: 1.0, far: 6.0 };
        let batch = ImageBatch::draw(&data, &sampler, &bounds, 64, 64, &mut rng);
        let target_range = batch.colours.iter().fold((f32::MAX, f32::MIN), |(a, b), &c| (a.min(c), b.max(c)));
        let mut net = radiance_network();
        let density = DensityKind::VolSdf { alpha: 10.0, beta: 0.05 };
        let weights = GeometryWeights { inter: 0.1, eikonal: 0.02 };
        let l = image_step(&mut net, &batch, None, &density.into(), &weights, [0.0; 3], true);
        require(l.total.is_finite(), || format!("loss {l:?}"))?;
        check_params(&mut net.params)?;
        Ok(Outcome::Finite(format!("targets {:.3}..{:.3}; loss {:.3e}", target_range.0, target_range.1, l.total)))
    });
    std::fs::remove_dir_all(&tmp).ok();
    outcome(result)
}

fn images(rows: &mut Vec<Row>) {
    const AREA: &str = "images (load + step)";
    const CHECKED: &str = "targets in [0,1]; finite loss, gradients, parameters";
    for (name, pixel) in [
        ("one colour (white, opaque)", [255, 255, 255, 255]),
        ("one colour (black, opaque)", [0, 0, 0, 255]),
        ("all transparent", [200, 10, 10, 0]),
    ] {
        push(rows, AREA, name.to_string(), CHECKED, || image_case(pixel));
    }
}

/// The rows as a Markdown table: area, case, what was checked, outcome.
pub fn markdown(rows: &[Row]) -> String {
    let mut out = String::from("| area | case | checked | outcome |\n|---|---|---|---|\n");
    for r in rows {
        let o = match &r.outcome {
            Outcome::Finite(s) => format!("finite: {s}"),
            Outcome::Refused(s) => format!("refused: {s}"),
            Outcome::Broken(s) => format!("**BROKEN**: {s}"),
        };
        out += &format!("| {} | {} | {} | {} |\n", r.area, r.case, r.checked, o.replace('|', "\\|"));
    }
    out
}
