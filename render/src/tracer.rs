//! Sphere tracing over any [`Sdf`], in packets of rays that march together.
//!
//! Each thread takes a band of image rows. Rays are grouped 16 to a packet (a 4x4 block of pixels, one AVX-512
//! register per quantity); only pixels inside the screen rectangle of the field's bounds are traced at all; a ray that misses the field's bounds never marches, a packet whose rays
//! have all finished leaves the active list, and every iteration evaluates the field once for all active
//! packets of the band in one [`Sdf::distance_batch`] call, so analytic and neural fields alike see large batches.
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

/// Rays per packet: one 512-bit register of f32.
const LANES: usize = 16;
/// A packet is a `BLOCK x BLOCK` square of pixels: compact blocks straddle fewer silhouette edges than strips,
/// and a packet marches as long as its slowest ray.
const BLOCK: usize = 4;

const MARCH: u32 = 0;
const BISECT: u32 = 1;
const HIT: u32 = 2;
const MISS: u32 = 3;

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
        if !(self.far > self.near) || self.far.is_nan() {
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
    // work stealing to even out rows full of surface against rows with little; whole 4-row packet blocks.
    let by_batch = (settings.batch_rays / w).max(1);
    let by_balance = (rect.3 - rect.2).max(1).div_ceil(4 * rayon::current_num_threads());
    let rows = by_batch.min(by_balance).next_multiple_of(BLOCK).min(h);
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
        if !(c.z > 1e-9) {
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

/// The state of 16 rays, one array per quantity so each update is a few vector instructions.
#[derive(Clone, Copy, Default)]
#[repr(C, align(64))]
struct Packet {
    dx: [f32; LANES],
    dy: [f32; LANES],
    dz: [f32; LANES],
    /// Current distance along the ray.
    t: [f32; LANES],
    /// Last distance known to be on the starting side of the surface.
    lo: [f32; LANES],
    /// First distance known to be on the other side (valid while bisecting).
    hi: [f32; LANES],
    /// Where the ray leaves the bounds or passes `far`.
    exit: [f32; LANES],
    /// +1 when the ray started outside, -1 inside: distances times `side` are >= 0 on the starting side.
    side: [f32; LANES],
    /// The last distance measured towards the starting side (`distance * side`).
    last: [f32; LANES],
    state: [u32; LANES],
    iters: [u32; LANES],
}

/// Per-thread buffers, kept between frames so a frame allocates nothing once warm.
#[derive(Default)]
struct Scratch {
    packets: Vec<Packet>,
    active: Vec<u32>,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    dist: Vec<f32>,
    hit_pixel: Vec<u32>,
    hit_normal: Vec<Vec3>,
    /// Per hit: t, the start-side distance there, `side`, and the unit ray direction.
    hit_t: Vec<f32>,
    hit_dist: Vec<f32>,
    hit_side: Vec<f32>,
    hit_dir: Vec<Vec3>,
    /// Per refinement candidate: the hit it refines and its Newton-stepped t.
    candidate: Vec<u32>,
    candidate_t: Vec<f32>,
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
        let per_row = (c1 - c0).div_ceil(BLOCK);
        let block_rows = (r1 - r0).div_ceil(BLOCK);
        s.packets.resize(block_rows * per_row, Packet::default());
        s.active.clear();
        for br in 0..block_rows {
            for bc in 0..per_row {
                let k = br * per_row + bc;
                let corner = (c0 + bc * BLOCK, r0 + br * BLOCK);
                if init_packet(&mut s.packets[k], &self.camera, &self.bounds, &self.settings, corner, (c1, r1)) {
                    s.active.push(k as u32);
                }
            }
        }

        for _ in 0..self.settings.max_iters {
            if s.active.is_empty() {
                break;
            }
            let n = s.active.len() * LANES;
            for v in [&mut s.x, &mut s.y, &mut s.z, &mut s.dist] {
                v.resize(n, 0.0);
            }
            gather_positions(&s.packets, &s.active, self.camera.eye.into(), &mut s.x, &mut s.y, &mut s.z);
            sdf.distance_batch(Points::new(&s.x[..n], &s.y[..n], &s.z[..n]), &mut s.dist[..n]);
            advance(&mut s.packets, &s.active, &s.dist[..n], self.settings.eps, self.inv_lipschitz);
            let packets = &s.packets;
            s.active.retain(|&k| packets[k as usize].state.iter().any(|&st| st < HIT));
        }

        // Write t and iterations; collect the hits for one batched normal query and the final refinement.
        for v in [&mut s.x, &mut s.y, &mut s.z, &mut s.hit_t, &mut s.hit_dist, &mut s.hit_side] {
            v.clear();
        }
        s.hit_pixel.clear();
        s.hit_dir.clear();
        let eye = self.camera.eye;
        for (k, p) in s.packets.iter().enumerate() {
            if p.iters == [0; LANES] {
                continue; // never marched: the background written above stands
            }
            let (col0, r) = (c0 + (k % per_row) * BLOCK, r0 + (k / per_row) * BLOCK);
            for l in 0..LANES {
                let (col, row) = (col0 + l % BLOCK, r + l / BLOCK);
                if col < c1 && row < r1 {
                    let px = (row - row0) * w + col;
                    // A ray still bisecting when the budget ran out has a known crossing: its bracket's near end.
                    let (t, dist) = match p.state[l] {
                        HIT => (p.t[l], p.last[l]),
                        BISECT => (p.lo[l], f32::NAN),
                        _ => (f32::INFINITY, f32::NAN),
                    };
                    out.t[px] = t;
                    out.iterations[px] = p.iters[l] as u16;
                    if t.is_finite() {
                        let dir = Vec3::new(p.dx[l], p.dy[l], p.dz[l]);
                        let q = eye + dir * t;
                        s.hit_pixel.push(px as u32);
                        s.x.push(q.x);
                        s.y.push(q.y);
                        s.z.push(q.z);
                        s.hit_t.push(t);
                        s.hit_dist.push(dist);
                        s.hit_side.push(p.side[l]);
                        s.hit_dir.push(dir);
                    }
                }
            }
        }
        let hits = s.hit_pixel.len();
        if hits == 0 {
            return;
        }
        s.hit_normal.resize(hits, Vec3::zeros());
        sdf.normal_batch(Points::new(&s.x, &s.y, &s.z), &mut s.hit_normal[..hits]);
        self.refine_hits(sdf, s);
        for k in 0..hits {
            let px = s.hit_pixel[k] as usize;
            out.t[px] = s.hit_t[k];
            out.normal[px] = s.hit_normal[k];
            out.hits.push((row0 * w + px) as u32);
        }
    }

    /// One Newton step along each hit ray: a hit stops up to `eps` short of the surface, which at incidence
    /// angle theta is `eps / cos(theta)` along the ray; `t + d / cos(theta)` removes that first-order error.
    /// The step is kept only where the new point is still on the starting side (never inside the surface),
    /// and only where the ray meets the surface at more than ~0.6 degrees, where the linear model holds.
    fn refine_hits<S: Sdf + ?Sized>(&self, sdf: &S, s: &mut Scratch) {
        const MIN_COS: f32 = 0.01;
        let hits = s.hit_pixel.len();
        let eye = self.camera.eye;
        s.candidate.clear();
        s.candidate_t.clear();
        for k in 0..hits {
            let cos = -s.hit_side[k] * s.hit_normal[k].dot(&s.hit_dir[k]);
            // Aim a tenth of `eps` short of the surface, so f32 rounding of the new point (~1e-7 at unit scale)
            // does not put it inside.
            let step = (s.hit_dist[k] - 0.1 * self.settings.eps) / cos;
            if cos > MIN_COS && step > 0.0 && step.is_finite() {
                let t = s.hit_t[k] + step;
                let q = eye + s.hit_dir[k] * t;
                let j = s.candidate.len();
                (s.x[j], s.y[j], s.z[j]) = (q.x, q.y, q.z); // j <= k: the hit points are no longer needed
                s.candidate.push(k as u32);
                s.candidate_t.push(t);
            }
        }
        let n = s.candidate.len();
        s.dist.resize(n.max(s.dist.len()), 0.0);
        sdf.distance_batch(Points::new(&s.x[..n], &s.y[..n], &s.z[..n]), &mut s.dist[..n]);
        for (j, &k) in s.candidate.iter().enumerate() {
            let k = k as usize;
            if s.dist[j] * s.hit_side[k] >= 0.0 {
                s.hit_t[k] = s.candidate_t[j];
            }
        }
    }
}

/// Sets up the rays of the 4x4 block of pixels whose top-left pixel is `(col0, row0)`: unit directions and the
/// interval where each is inside the bounds and `[near, far]`. Pixels at or past `(col_end, row_end)` are marked
/// missed. Returns whether any ray has something to march through.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn init_packet(
    p: &mut Packet,
    cam: &Camera,
    bounds: &Aabb,
    set: &TraceSettings,
    (col0, row0): (usize, usize),
    (col_end, row_end): (usize, usize),
) -> bool {
    let (o, lo, hi) = (cam.eye, bounds.min, bounds.max);
    let mut any = false;
    for l in 0..LANES {
        let (col, row) = (col0 + l % BLOCK, row0 + l / BLOCK);
        let (u, v) = (col as f32 + 0.5, row as f32 + 0.5);
        let (x, y, z) = (
            cam.corner.x + u * cam.du.x + v * cam.dv.x,
            cam.corner.y + u * cam.du.y + v * cam.dv.y,
            cam.corner.z + u * cam.du.z + v * cam.dv.z,
        );
        let inv_len = 1.0 / (x * x + y * y + z * z).sqrt();
        let d = [x * inv_len, y * inv_len, z * inv_len];
        let mut t0 = set.near;
        let mut t1 = set.far;
        for a in 0..3 {
            let inv = 1.0 / d[a];
            let ta = (lo[a] - o[a]) * inv;
            let tb = (hi[a] - o[a]) * inv;
            // NaN (0 * inf: the eye on a slab plane, looking along it) is dropped by min/max.
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        let live = t0 <= t1 && col < col_end && row < row_end;
        any |= live;
        p.dx[l] = d[0];
        p.dy[l] = d[1];
        p.dz[l] = d[2];
        p.t[l] = t0;
        p.lo[l] = t0;
        p.hi[l] = t1;
        p.exit[l] = t1;
        p.side[l] = 1.0;
        p.last[l] = f32::INFINITY;
        p.state[l] = if live { MARCH } else { MISS };
        p.iters[l] = 0;
    }
    any
}

/// Writes the current sample point of every ray of the active packets, packet by packet, into `x, y, z`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn gather_positions(packets: &[Packet], active: &[u32], eye: [f32; 3], x: &mut [f32], y: &mut [f32], z: &mut [f32]) {
    let chunks = x.chunks_exact_mut(LANES).zip(y.chunks_exact_mut(LANES)).zip(z.chunks_exact_mut(LANES));
    for (&pi, ((x, y), z)) in active.iter().zip(chunks) {
        let p = &packets[pi as usize];
        for l in 0..LANES {
            x[l] = eye[0] + p.t[l] * p.dx[l];
            y[l] = eye[1] + p.t[l] * p.dy[l];
            z[l] = eye[2] + p.t[l] * p.dz[l];
        }
    }
}

/// One step of the per-ray state machine (module docs) for every ray of the active packets, given the field's
/// distance at each ray's current point. Written as selects so it compiles to vector blends, not branches.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn advance(packets: &mut [Packet], active: &[u32], dist: &[f32], eps: f32, inv_lipschitz: f32) {
    for (&pi, dist) in active.iter().zip(dist.chunks_exact(LANES)) {
        let p = &mut packets[pi as usize];
        for l in 0..LANES {
            let raw = dist[l];
            let state = p.state[l];
            let alive = state < HIT;
            let side = if p.iters[l] == 0 { if raw < 0.0 { -1.0 } else { 1.0 } } else { p.side[l] };
            let s = raw * side;
            let t = p.t[l];
            let on_start_side = s >= 0.0; // false for NaN
            let hit_now = on_start_side && s < eps;
            let lo = if on_start_side { t } else { p.lo[l] };
            let hi = if on_start_side { p.hi[l] } else { t };
            let bisecting = state == BISECT || !on_start_side;
            let t_march = t + s * inv_lipschitz;
            let bracket_closed = bisecting && hi - lo <= eps;
            let next_state = if raw.is_nan() {
                MISS
            } else if hit_now || bracket_closed {
                HIT
            } else if bisecting {
                BISECT
            } else if t_march > p.exit[l] {
                MISS
            } else {
                MARCH
            };
            let next_t = if hit_now {
                t
            } else if bracket_closed {
                lo
            } else if bisecting {
                0.5 * (lo + hi)
            } else {
                t_march
            };
            p.state[l] = if alive { next_state } else { state };
            p.t[l] = if alive { next_t } else { t };
            p.lo[l] = if alive { lo } else { p.lo[l] };
            p.hi[l] = if alive { hi } else { p.hi[l] };
            p.side[l] = side;
            p.last[l] = if alive { s } else { p.last[l] };
            p.iters[l] += alive as u32;
        }
    }
}
