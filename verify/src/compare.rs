//! Every comparison of one view: our sphere tracer's frame against the view's references, pixel by pixel, with
//! the tolerances of `crate::tolerance`.

use crate::fixture::ViewFixture;
use crate::report::Row;
use crate::spec::{Build, ScenesFile};
use crate::tolerance::{Bounds, Reference};
use anyhow::Result;
use nsr_render::{Shading, TraceImage, TraceSettings, trace};
use nsr_sdf::Vec3;

/// Lowest colour PSNR (dB) against Mitsuba: the bar. Float32 normals and the rare near-silhouette pixel
/// keep us far above it (a single wholly wrong pixel of a 96x96 image alone costs ~44 dB).
pub const MIN_PSNR_DB: f64 = 40.0;

/// Tracer settings for verification: the SPEC's `eps`, `far` past every view's scene, and an iteration cap high
/// enough that no ray that hits is cut off (the cap is a speed setting; the comparison is of converged answers).
pub fn settings() -> TraceSettings {
    TraceSettings { near: 0.0, far: 20.0, max_iters: 4000, eps: 1e-5, ..TraceSettings::default() }
}

/// Our frame of a view, traced through the field built the `build` way.
pub fn trace_view(view: &ViewFixture, scenes: &ScenesFile, build: Build) -> Result<TraceImage> {
    let field = scenes.scene(&view.note.scene)?.field(build)?;
    Ok(trace(&field, &view.camera()?, &settings()))
}

/// Per-pixel data shared by the comparisons of one view.
struct Pixels<'a> {
    view: &'a ViewFixture,
    frame: &'a TraceImage,
    dirs: Vec<Vec3>,
    origin: Vec3,
    bounds: Bounds,
}

/// Accumulates one comparison.
struct Tally {
    row: Row,
    sum: f64,
    tols: Vec<f64>,
}

impl Tally {
    fn new(p: &Pixels, build: Build, r: Reference, quantity: &str) -> Self {
        let row = Row {
            view: p.view.note.view.clone(),
            build: build.name().into(),
            reference: r.name().into(),
            quantity: quantity.into(),
            compared: 0,
            max_err: 0.0,
            mean_err: 0.0,
            tol: 0.0,
            worst_ratio: 0.0,
            exempt: 0,
            band: 0,
            failures: 0,
            pass: false,
            note: String::new(),
        };
        Self { row, sum: 0.0, tols: Vec::new() }
    }

    /// A pixel in the near-silhouette band: counted, and a disagreement there is allowed.
    fn in_band(&mut self, disagrees: bool) {
        self.row.band += 1;
        if disagrees {
            self.row.exempt += 1;
        }
    }

    fn value(&mut self, err: f64, tol: f64) {
        self.row.compared += 1;
        self.row.max_err = self.row.max_err.max(err);
        self.sum += err;
        self.tols.push(tol);
        self.row.worst_ratio = self.row.worst_ratio.max(err / tol);
        if err.is_nan() || err > tol {
            self.row.failures += 1;
        }
    }

    fn mismatch(&mut self) {
        self.row.failures += 1;
    }

    fn finish(mut self) -> Row {
        if self.row.compared > 0 {
            self.row.mean_err = self.sum / self.row.compared as f64;
            self.tols.sort_by(f64::total_cmp);
            self.row.tol = self.tols[self.tols.len() / 2];
        }
        self.row.pass = self.row.failures == 0 && self.row.compared > 0;
        self.row
    }
}

fn angle(a: Vec3, b: Vec3) -> f64 {
    let a = a.cast::<f64>();
    let b = b.cast::<f64>();
    a.cross(&b).norm().atan2(a.dot(&b))
}

impl Pixels<'_> {
    fn len(&self) -> usize {
        self.dirs.len()
    }

    fn at2(a: &ndarray::Array2<f32>, w: usize, k: usize) -> f32 {
        a[[k / w, k % w]]
    }

    fn at3(a: &ndarray::Array3<f32>, w: usize, k: usize) -> Vec3 {
        let (j, i) = (k / w, k % w);
        Vec3::new(a[[j, i, 0]], a[[j, i, 1]], a[[j, i, 2]])
    }

    fn w(&self) -> usize {
        self.view.note.width
    }

    /// |cos incidence| from the reference's normal where it has one, else from ours.
    fn cos(&self, k: usize, ref_normal: Vec3) -> f64 {
        let n = if ref_normal.norm() > 0.5 { ref_normal } else { self.frame.normal[k] };
        (n.dot(&self.dirs[k]) as f64).abs()
    }

    fn scale(&self, t: f64) -> f64 {
        self.origin.norm() as f64 + if t.is_finite() { t } else { 0.0 }
    }

    fn margin(&self, k: usize) -> f64 {
        Self::at2(&self.view.margin, self.w(), k) as f64
    }

    /// Near an edge, where the normal is undefined: the exact hit within the band (over `c`) of a crease.
    fn near_crease(&self, k: usize, band: f64, cos: f64) -> bool {
        (Self::at2(&self.view.crease, self.w(), k) as f64) <= band / cos.max(1e-9) + band
    }

    /// Hit distance (and, with it, the hit mask) against a reference distance image.
    fn hit_distance(&self, build: Build, r: Reference, t_ref: &[f64], normals: &ndarray::Array3<f32>) -> Row {
        let mut tally = Tally::new(self, build, r, "t");
        for (k, &tr) in t_ref.iter().enumerate() {
            let to = self.frame.t[k] as f64;
            let scale = self.scale(tr.min(to));
            let band = self.bounds.band(r, scale);
            let cos = self.cos(k, Self::at3(normals, self.w(), k));
            let tol = self.bounds.t_tol(r, scale, cos, tr.min(to));
            let agree = match (to.is_finite(), tr.is_finite()) {
                (true, true) => (to - tr).abs() <= tol,
                (false, false) => true,
                _ => false,
            };
            if self.margin(k) <= band {
                tally.in_band(!agree);
            } else if to.is_finite() && tr.is_finite() {
                tally.value((to - tr).abs(), tol);
            } else if to.is_finite() != tr.is_finite() {
                tally.mismatch();
            }
        }
        let mut row = tally.finish();
        row.note = "hit masks equal outside the band".into();
        row
    }

    /// Normal angle against a reference normal image (pixels hit by both, outside the band and edges).
    fn normals(&self, build: Build, r: Reference, t_ref: &[f64], normals: &ndarray::Array3<f32>) -> Row {
        let mut tally = Tally::new(self, build, r, "normal");
        for (k, &tr) in t_ref.iter().enumerate() {
            let to = self.frame.t[k] as f64;
            if !(to.is_finite() && tr.is_finite()) {
                continue;
            }
            let scale = self.scale(tr);
            let band = self.bounds.band(r, scale);
            let nr = Self::at3(normals, self.w(), k);
            let cos = self.cos(k, nr);
            let t_tol = self.bounds.t_tol(r, scale, cos, tr);
            let tol = self.bounds.angle_tol(r, scale, t_tol);
            let err = angle(self.frame.normal[k], nr);
            if self.margin(k) <= band || self.near_crease(k, band, cos) {
                tally.in_band(err > tol);
            } else {
                tally.value(err, tol);
            }
        }
        let mut row = tally.finish();
        row.note = "radians".into();
        row
    }

    /// Hit points against Mitsuba's position AOV.
    fn positions(&self, build: Build, t_ref: &[f64]) -> Row {
        let r = Reference::MitsubaCamera;
        let mut tally = Tally::new(self, build, r, "position");
        let w = self.w();
        for (k, &tr) in t_ref.iter().enumerate() {
            let to = self.frame.t[k] as f64;
            let scale = self.scale(tr.min(to));
            let band = self.bounds.band(r, scale);
            if !(to.is_finite() && tr.is_finite()) {
                if self.margin(k) <= band {
                    tally.in_band(to.is_finite() != tr.is_finite());
                } else if to.is_finite() != tr.is_finite() {
                    tally.mismatch();
                }
                continue;
            }
            let cos = self.cos(k, Self::at3(&self.view.sh_normal_mitsuba, w, k));
            // A point moved along the ray by at most t_tol, plus float32 rounding of both points' coordinates.
            let tol = self.bounds.t_tol(r, scale, cos, tr) + 4.0 * crate::tolerance::U * scale;
            let ours = self.origin + self.dirs[k] * self.frame.t[k];
            let err = (ours - Self::at3(&self.view.position_mitsuba, w, k)).cast::<f64>().norm();
            if self.margin(k) <= band {
                tally.in_band(err > tol);
            } else {
                tally.value(err, tol);
            }
        }
        tally.finish()
    }

    /// Colour under the light model of the note, as PSNR over all pixels.
    fn colour(&self, build: Build) -> Row {
        let light = &self.view.note.light;
        let shading = Shading::Lambert { to_light: Vec3::from(light.to_light), ambient: light.ambient };
        let albedo = Vec3::from(light.albedo);
        let mut tally = Tally::new(self, build, Reference::MitsubaCamera, "colour");
        let mut sq = 0.0;
        let w = self.w();
        for k in 0..self.len() {
            // The renderer casts no shadows: where Mitsuba's shadow ray is blocked, the light model says black.
            let lit = Self::at2(&self.view.shadow_mitsuba, w, k) == 0.0;
            let ours = if self.frame.t[k].is_finite() && lit {
                shading.color(albedo, self.frame.normal[k], -self.dirs[k])
            } else {
                Vec3::zeros()
            };
            let diff = (ours - Self::at3(&self.view.colour_mitsuba, w, k)).cast::<f64>();
            sq += diff.norm_squared();
            tally.row.compared += 1;
            tally.row.max_err = tally.row.max_err.max(diff.abs().max());
            tally.sum += diff.abs().sum() / 3.0;
        }
        let mse = sq / (3 * self.len()) as f64;
        let psnr = if mse > 0.0 { -10.0 * mse.log10() } else { f64::INFINITY };
        let mut row = tally.row;
        row.mean_err = tally.sum / self.len() as f64;
        row.tol = MIN_PSNR_DB;
        row.worst_ratio = MIN_PSNR_DB / psnr;
        row.pass = psnr >= MIN_PSNR_DB;
        row.failures = usize::from(!row.pass);
        let shadowed = self.view.shadow_mitsuba.iter().filter(|&&s| s != 0.0).count();
        row.note = format!("PSNR {psnr:.1} dB (>= {MIN_PSNR_DB}), {shadowed} shadowed px");
        row
    }
}

fn distances(a: &ndarray::Array2<f32>) -> Vec<f64> {
    a.iter().map(|&v| v as f64).collect()
}

/// All comparisons of one view for the field built the `build` way.
pub fn check_view(view: &ViewFixture, scenes: &ScenesFile, build: Build) -> Result<Vec<Row>> {
    let frame = trace_view(view, scenes, build)?;
    check_frame(view, &frame, build)
}

/// All comparisons of one view against an already traced frame.
pub fn check_frame(view: &ViewFixture, frame: &TraceImage, build: Build) -> Result<Vec<Row>> {
    let camera = view.camera()?;
    let (w, h) = (camera.width, camera.height);
    let dirs: Vec<Vec3> = (0..h).flat_map(|j| (0..w).map(move |i| (i, j))).map(|(i, j)| camera.ray(i, j).dir).collect();
    let p = Pixels { view, frame, dirs, origin: camera.eye, bounds: Bounds::from_note(&view.note, settings().eps) };
    // Mitsuba's depth AOV starts at the near-clip point o + d near_clip / (d . forward): add that back.
    let forward = view.forward()?;
    let near = view.note.near_clip as f64;
    let t_depth: Vec<f64> = view
        .depth_mitsuba
        .iter()
        .zip(&p.dirs)
        .map(|(&d, dir)| if d > 0.0 { d as f64 + near / dir.dot(&forward) as f64 } else { f64::INFINITY })
        .collect();
    let t_exact = distances(&view.t_exact);
    let t_trimesh = distances(&view.t_trimesh);
    let t_mitsuba = distances(&view.t_mitsuba);
    let mut depth_row = p.hit_distance(build, Reference::MitsubaCamera, &t_depth, &view.sh_normal_mitsuba);
    depth_row.quantity = "depth".into();
    depth_row.note = "AOV + near_clip / cos".into();
    Ok(vec![
        p.hit_distance(build, Reference::Exact, &t_exact, &view.normal_mitsuba),
        p.hit_distance(build, Reference::Trimesh, &t_trimesh, &view.normal_mitsuba),
        p.hit_distance(build, Reference::Mitsuba, &t_mitsuba, &view.normal_mitsuba),
        p.normals(build, Reference::Mitsuba, &t_mitsuba, &view.normal_mitsuba),
        depth_row,
        p.positions(build, &t_depth),
        p.normals(build, Reference::MitsubaCamera, &t_depth, &view.sh_normal_mitsuba),
        p.colour(build),
    ])
}
