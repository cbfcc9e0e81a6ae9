//! Sphere tracing over any [`Sdf`], each band of rows as one stream of rays that march together.
//!
//! Each thread takes a band of image rows. Only pixels inside the screen rectangle of the field's bounds are
//! traced at all, and a ray that misses the field's bounds never marches. The band's other rays form a dense
//! stream, one array per quantity (the private `rays` module), from which finished rays are compacted away, so
//! SIMD lanes and field evaluations go to rays still marching; every iteration evaluates the field once for all
//! of the band's rays in one [`Sdf::distance_batch`] call, so analytic and neural fields alike see large batches.
//!
//! Per ray the state machine is: **march** by `distance / lipschitz` while on the side of the surface the ray
//! started on; a distance within `eps` on that side is a **hit**; a distance on the other side means the step
//! crossed the surface (possible only for fields that are not exact distances, or by rounding), and the ray
//! **bisects** the last bracket until it is within `eps`, returning the end on the starting side. So no hit
//! point is ever returned on the far side of the surface, and hits are frozen once found. Finally each hit
//! takes one Newton step along its ray (kept only if it stays on the starting side), which turns the
//! `eps / cos(incidence)` error of a stopped march into a second-order one.

use crate::{Camera, Error, Result};
use nsr_sdf::{Aabb, Points, Sdf, Vec3};
use rayon::prelude::*;
use std::cell::RefCell;

mod rays;

use rays::{Done, Hits, Rays};

/// How far and how finely rays are traced. The defaults are the SPEC W1 values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceSettings {
    /// Distance along the ray where marching starts.
    pub near: f32,
    /// Distance beyond which a ray counts as a miss.
    pub far: f32,
    /// Field evaluations per ray at most; a ray still marching after them is a miss.
    pub max_iters: u32,
    /// A ray hits where the field's distance is below this (on the side the ray came from).
    pub eps: f32,
    /// Most rays evaluated in one batch call; bands are made smaller than this when that balances threads better.
    pub batch_rays: usize,
}

impl Default for TraceSettings {
    fn default() -> Self {
        Self { near: 0.0, far: 5.0, max_iters: 64, eps: 1e-5, batch_rays: 8192 }
    }
}

impl TraceSettings {
    /// Checks every setting's range, naming the config key of the first one out of range.
    pub fn validate(&self) -> Result<()> {
        let bad = |key, expected: &str| Err(Error::Setting { key, expected: expected.to_string() });
        if !(self.near.is_finite() && self.near >= 0.0) {
            return bad("renderer.near", &format!("a finite number >= 0, got {}", self.near));
        }
        if self.far.is_nan() || self.far <= self.near {
            return bad("renderer.far", &format!("a number > renderer.near ({}), got {}", self.near, self.far));
        }
        if self.max_iters == 0 || self.max_iters > u16::MAX as u32 {
            return bad("renderer.max_iters", &format!("an integer in 1..=65535, got {}", self.max_iters));
        }
        if !(self.eps.is_finite() && self.eps > 0.0) {
            return bad("renderer.eps", &format!("a finite number > 0, got {}", self.eps));
        }
        if self.batch_rays == 0 {
            return bad("renderer.chunk_size", "an integer > 0, got 0");
        }
        Ok(())
    }
}

/// What sphere tracing found at every pixel of one camera's image (row-major, row 0 at the top).
#[derive(Clone, Debug)]
pub struct TraceImage {
    /// The camera that made the rays.
    pub camera: Camera,
    /// Distance along the unit ray to the hit, `f32::INFINITY` where the ray missed.
    pub t: Vec<f32>,
    /// Unit surface normal at the hit (the field's normalised gradient), zero where missed.
    pub normal: Vec<Vec3>,
    /// Field evaluations the ray took (0 for rays that missed the bounds and never marched).
    pub iterations: Vec<u16>,
    /// The hit pixels (row-major indices) of each band of `band_rows` rows, so shading visits only hits.
    hits: Vec<Vec<u32>>,
    band_rows: usize,
}

impl TraceImage {
    /// An empty image for `camera`, to be filled by [`trace_into`].
    pub fn new(camera: Camera) -> Self {
        let n = camera.pixels();
        Self {
            camera,
            t: vec![f32::INFINITY; n],
            normal: vec![Vec3::zeros(); n],
            iterations: vec![0; n],
            hits: vec![Vec::new()],
            band_rows: camera.height,
        }
    }

    /// Whether the ray through pixel `(i, j)` hit the surface.
    pub fn is_hit(&self, i: usize, j: usize) -> bool {
        self.t[j * self.camera.width + i].is_finite()
    }

    /// The hit point of pixel `(i, j)`, `None` where the ray missed.
    pub fn point(&self, i: usize, j: usize) -> Option<Vec3> {
        let t = self.t[j * self.camera.width + i];
        t.is_finite().then(|| self.camera.ray(i, j).at(t))
    }

    /// The hit mask, row-major.
    pub fn mask(&self) -> Vec<bool> {
        self.t.iter().map(|t| t.is_finite()).collect()
    }

    /// Number of pixels whose ray hit.
    pub fn hit_count(&self) -> usize {
        self.hits.iter().map(Vec::len).sum()
    }

    /// The hit pixels as bands: `(rows per band, the row-major pixel indices of each band's hits)`. Band `b`
    /// covers rows `b * rows ..`, so work on hits can run band-parallel over disjoint rows.
    pub fn hit_bands(&self) -> (usize, &[Vec<u32>]) {
        (self.band_rows, &self.hits)
    }
}

/// Traces every pixel of `camera` against `sdf`. See [`trace_into`] to reuse the buffers between frames.
///
/// Panics if `settings` are out of range; call [`TraceSettings::validate`] first on user input.
pub fn trace<S: Sdf + ?Sized>(sdf: &S, camera: &Camera, settings: &TraceSettings) -> TraceImage {
    let mut image = TraceImage::new(*camera);
    trace_into(sdf, camera, settings, &mut image);
    image
}

/// Traces every pixel of `camera` into `image`, reusing its buffers (no allocation when the size is unchanged).
pub fn trace_into<S: Sdf + ?Sized>(sdf: &S, camera: &Camera, settings: &TraceSettings, image: &mut TraceImage) {
    if let Err(e) = settings.validate() {
        panic!("trace: {e}");
    }
    let (w, h) = (camera.width, camera.height);
    image.camera = *camera;
    image.t.resize(w * h, f32::INFINITY);
    image.normal.resize(w * h, Vec3::zeros());
    image.iterations.resize(w * h, 0);

    let bounds = sdf.bounds().padded(10.0 * settings.eps);
    let rect = screen_rect(camera, &bounds);
    // Bands of rows: at most `batch_rays` rays, and enough bands over the rows that can hit (4 per thread) for
    // work stealing to even out rows full of surface against rows with little.
    let by_batch = (settings.batch_rays / w).max(1);
    let by_balance = (rect.3 - rect.2).max(1).div_ceil(4 * rayon::current_num_threads());
    let rows = by_batch.min(by_balance).min(h);
    let job =
        Job { camera: *camera, settings: *settings, bounds, rect, inv_lipschitz: 1.0 / sdf.lipschitz().max(1e-12) };
    image.band_rows = rows;
    image.hits.resize_with(h.div_ceil(rows), Vec::new);

    image
        .t
        .par_chunks_mut(rows * w)
        .zip(image.normal.par_chunks_mut(rows * w))
        .zip(image.iterations.par_chunks_mut(rows * w))
        .zip(image.hits.par_iter_mut())
        .enumerate()
        .for_each(|(band, (((t, normal), iterations), hits))| {
            let mut scratch = SCRATCH.with(|s| s.take());
            hits.clear();
            job.trace_band(sdf, band * rows, Band { t, normal, iterations, hits }, &mut scratch);
            SCRATCH.with(|s| s.replace(scratch));
        });
}

/// What one band writes: its rows of the output image.
struct Band<'a> {
    t: &'a mut [f32],
    normal: &'a mut [Vec3],
    iterations: &'a mut [u16],
    /// Image-wide indices of the band's hit pixels.
    hits: &'a mut Vec<u32>,
}

/// Everything a band needs besides the field, copied per call so bands share nothing mutable.
#[derive(Clone, Copy)]
struct Job {
    camera: Camera,
    settings: TraceSettings,
    bounds: Aabb,
    /// Pixels whose rays can meet `bounds`: columns `rect.0 .. rect.1`, rows `rect.2 .. rect.3`.
    rect: (usize, usize, usize, usize),
    inv_lipschitz: f32,
}

/// The pixel rectangle `(col_begin, col_end, row_begin, row_end)` outside which no ray can meet `bounds`: the
/// projection of the box's corners, padded by a pixel. The whole image when a corner is behind the camera (or the
/// box is infinite), where the projection does not bound the box.
fn screen_rect(cam: &Camera, bounds: &Aabb) -> (usize, usize, usize, usize) {
    let (w, h) = (cam.width, cam.height);
    let whole = (0, w, 0, h);
    if bounds.is_empty() {
        return (0, 0, 0, 0);
    }
    if !bounds.is_finite() {
        return whole;
    }
    // Pixel coordinates (u, v) of a point q solve q - eye = lambda (corner + u du + v dv), lambda > 0 in front.
    let m = nalgebra::Matrix3::from_columns(&[cam.du, cam.dv, cam.corner]).cast::<f64>();
    let Some(inv) = m.try_inverse() else { return whole };
    let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for k in 0..8 {
        let pick = |axis: usize| if k >> axis & 1 == 0 { bounds.min[axis] } else { bounds.max[axis] };
        let q = Vec3::new(pick(0), pick(1), pick(2)) - cam.eye;
        let c = inv * q.cast::<f64>();
        if c.z.is_nan() || c.z <= 1e-9 {
            return whole;
        }
        let (u, v) = (c.x / c.z, c.y / c.z);
        (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
    }
    // Pixel i's centre is at u = i + 0.5; pad by one pixel for rounding.
    let lo = |x: f64, n: usize| ((x - 1.5).floor().max(0.0) as usize).min(n);
    let hi = |x: f64, n: usize| ((x + 1.5).ceil().max(0.0) as usize).min(n);
    let rect = (lo(u0, w), hi(u1, w), lo(v0, h), hi(v1, h));
    if rect.0 >= rect.1 || rect.2 >= rect.3 { (0, 0, 0, 0) } else { rect }
}

/// Per-thread buffers, kept between frames so a frame allocates nothing once warm.
#[derive(Default)]
struct Scratch {
    rays: Rays,
    hits: Hits,
    done: Done,
    /// Field values at the stream's points; then, with `x, y, z`, the hits' points and values.
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    dist: Vec<f32>,
    hit_normal: Vec<Vec3>,
    /// Per hit: the Newton-stepped t of its refinement, or its own t where it is not refined.
    refined_t: Vec<f32>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl Job {
    fn trace_band<S: Sdf + ?Sized>(&self, sdf: &S, row0: usize, out: Band<'_>, s: &mut Scratch) {
        let w = self.camera.width;
        let rows = out.t.len() / w;
        out.t.fill(f32::INFINITY);
        crate::zero::zero(out.normal);
        out.iterations.fill(0);
        // Only the rows and columns of the screen rectangle of the bounds are traced.
        let (c0, c1, r0, r1) = self.rect;
        let (r0, r1) = (r0.clamp(row0, row0 + rows), r1.clamp(row0, row0 + rows));
        if r0 >= r1 || c0 >= c1 {
            return;
        }
        let set = &self.settings;
        s.rays.reset((r1 - r0) * (c1 - c0));
        for strip in (r0..r1).step_by(rays::BLOCK) {
            let rows = strip..(strip + rays::BLOCK).min(r1);
            rays::init_strip(&mut s.rays, &self.camera, &self.bounds, (set.near, set.far), (rows, c0..c1), (w, row0));
        }
        (s.hits.len, s.done.len) = (0, 0);
        let eye = self.camera.eye;
        let mut live = s.rays.len;
        for _ in 0..set.max_iters {
            if live == 0 {
                break;
            }
            // Compact once a quarter of the stream has finished: on the W1 torus (the cheapest field there is)
            // compacting at an eighth ran 15% slower and at a half no faster; for costlier fields it bounds the
            // evaluations spent on finished rays to a quarter.
            if 4 * live <= 3 * s.rays.len {
                s.rays.compact(false, &mut s.hits, &mut s.done);
            }
            let n = s.rays.len;
            grow(&mut [&mut s.dist], n.next_multiple_of(rays::LANES));
            let r = &s.rays;
            sdf.distance_batch(Points::new(&r.x[..n], &r.y[..n], &r.z[..n]), &mut s.dist[..n]);
            live = rays::advance(&mut s.rays, &s.dist, set.eps, self.inv_lipschitz, eye.into());
        }
        s.rays.compact(true, &mut s.hits, &mut s.done);
        // Every ray that entered the stream has finished: its iterations go out here, and a hit's t and normal
        // below (the others keep the cleared t = infinity and zero normal).
        let d = &s.done;
        for (&px, &n) in d.px[..d.len].iter().zip(&d.iters[..d.len]) {
            out.iterations[px as usize] = n as u16;
        }

        let hits = s.hits.len;
        if hits == 0 {
            return;
        }
        grow(&mut [&mut s.x, &mut s.y, &mut s.z, &mut s.dist, &mut s.refined_t], hits);
        rays::hit_points(&s.hits, eye.into(), &mut s.x, &mut s.y, &mut s.z);
        s.hit_normal.resize(hits, Vec3::zeros());
        sdf.normal_batch(Points::new(&s.x[..hits], &s.y[..hits], &s.z[..hits]), &mut s.hit_normal[..hits]);
        // One Newton step along each hit ray: a hit stops up to `eps` short of the surface, which at incidence
        // angle theta is `eps / cos(theta)` along the ray; `t + d / cos(theta)` removes that first-order error. The
        // step is kept only where the new point is still on the starting side (never inside the surface).
        rays::newton_points(
            &s.hits,
            &s.hit_normal,
            set.eps,
            eye.into(),
            &mut s.refined_t,
            [&mut s.x, &mut s.y, &mut s.z],
        );
        sdf.distance_batch(Points::new(&s.x[..hits], &s.y[..hits], &s.z[..hits]), &mut s.dist[..hits]);
        let h = &s.hits;
        for k in 0..hits {
            let px = h.pixel[k] as usize;
            let t = if s.dist[k] * h.side[k] >= 0.0 { s.refined_t[k] } else { h.t[k] };
            out.t[px] = t;
            out.normal[px] = s.hit_normal[k];
        }
        out.hits.extend(h.pixel[..hits].iter().map(|&px| (row0 * w) as u32 + px));
    }
}

/// Grows each buffer to at least `n` entries (never shrinks, so warm frames do not touch the allocator).
fn grow(buffers: &mut [&mut Vec<f32>], n: usize) {
    for v in buffers {
        if v.len() < n {
            v.resize(n, 0.0);
        }
    }
}
