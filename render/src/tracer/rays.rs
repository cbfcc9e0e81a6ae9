//! The rays of one band as a dense stream, one array per quantity, so every pass over them runs full SIMD lanes.
//!
//! Rays finish at very different times (a ray grazing a silhouette marches many times longer than one that hits
//! head-on), so fixed packets of neighbouring rays soon run mostly empty. Here finished rays are dropped from the
//! stream by compaction once they are a quarter of it, so field evaluations go almost only to rays that still need
//! them; compacting only past that share keeps its copying to a small multiple of the rays' number.

use crate::Camera;
use nsr_sdf::{Aabb, Vec3};

pub(super) const MARCH: u32 = 0;
pub(super) const BISECT: u32 = 1;
pub(super) const HIT: u32 = 2;
pub(super) const MISS: u32 = 3;

/// Rays set up per vector pass of [`init_row`]: one 512-bit register of f32.
const LANES: usize = 16;

/// The state of the band's rays still in the stream: entry `i` of every array belongs to ray `i < len`. The arrays
/// only grow (to the largest band seen), so a warm frame allocates nothing.
#[derive(Default)]
pub(super) struct Rays {
    /// Rays in the stream.
    pub len: usize,
    /// Pixel index within the band (row-major).
    pub px: Vec<u32>,
    pub dx: Vec<f32>,
    pub dy: Vec<f32>,
    pub dz: Vec<f32>,
    /// Current distance along the ray.
    pub t: Vec<f32>,
    /// Last distance known to be on the starting side of the surface.
    pub lo: Vec<f32>,
    /// First distance known to be on the other side (valid while bisecting).
    pub hi: Vec<f32>,
    /// Where the ray leaves the bounds or passes `far`.
    pub exit: Vec<f32>,
    /// +1 when the ray started outside, -1 inside: distances times `side` are >= 0 on the starting side.
    pub side: Vec<f32>,
    /// The last distance measured towards the starting side (`distance * side`).
    pub last: Vec<f32>,
    pub state: Vec<u32>,
    pub iters: Vec<u32>,
}

/// One vector's worth of freshly set-up rays, for [`Rays::append`].
#[derive(Default)]
struct Fresh {
    px: [u32; LANES],
    dx: [f32; LANES],
    dy: [f32; LANES],
    dz: [f32; LANES],
    /// Where each ray enters the bounds (and `[near, far]`) and where it leaves.
    t0: [f32; LANES],
    t1: [f32; LANES],
}

impl Rays {
    /// Empties the stream and makes room for `cap` rays, plus the slack the vector paths read and write past the
    /// last ray (up to a full vector).
    pub fn reset(&mut self, cap: usize) {
        self.len = 0;
        let cap = cap.next_multiple_of(LANES) + LANES;
        if self.px.len() < cap {
            self.px.resize(cap, 0);
            for v in [
                &mut self.dx,
                &mut self.dy,
                &mut self.dz,
                &mut self.t,
                &mut self.lo,
                &mut self.hi,
                &mut self.exit,
                &mut self.side,
                &mut self.last,
            ] {
                v.resize(cap, 0.0);
            }
            self.state.resize(cap, MISS);
            self.iters.resize(cap, 0);
        }
    }

    /// Appends the rays of `fresh` whose bit is set in `keep` (bit `l` for lane `l`), marching from `t0`.
    fn append(&mut self, keep: u16, fresh: &Fresh) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F; `reset` left a full vector of room past the stream's capacity.
            unsafe { self.append_avx512(keep, fresh) };
            return;
        }
        self.append_scalar(keep, fresh);
    }

    /// [`Rays::append`] one ray at a time, for CPUs without AVX-512.
    fn append_scalar(&mut self, keep: u16, fresh: &Fresh) {
        for l in 0..LANES {
            if keep >> l & 1 == 1 {
                let k = self.len;
                self.px[k] = fresh.px[l];
                (self.dx[k], self.dy[k], self.dz[k]) = (fresh.dx[l], fresh.dy[l], fresh.dz[l]);
                (self.t[k], self.lo[k], self.hi[k], self.exit[k]) =
                    (fresh.t0[l], fresh.t0[l], fresh.t1[l], fresh.t1[l]);
                (self.side[k], self.last[k], self.state[k], self.iters[k]) = (1.0, f32::INFINITY, MARCH, 0);
                self.len += 1;
            }
        }
    }

    /// [`Rays::append`] with AVX-512 compress stores: each array takes one full-vector store at `len`, of which
    /// only the kept lanes count.
    ///
    /// # Safety
    /// The CPU must support AVX-512F and every array must hold at least `len + LANES` entries.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn append_avx512(&mut self, keep: u16, fresh: &Fresh) {
        use std::arch::x86_64::*;
        let k = self.len;
        assert!(self.px.len() >= k + LANES);
        macro_rules! put {
            ($($dst:ident <- $src:expr),*) => { $(
                // SAFETY: the source is an array of LANES 4-byte values; `k + LANES` entries of the destination are
                // in bounds (asserted; every array has `px`'s length).
                unsafe {
                    let v = _mm512_loadu_si512($src.as_ptr().cast());
                    _mm512_storeu_si512(self.$dst.as_mut_ptr().add(k).cast(), _mm512_maskz_compress_epi32(keep, v));
                }
            )* };
        }
        put!(px <- fresh.px, dx <- fresh.dx, dy <- fresh.dy, dz <- fresh.dz, t <- fresh.t0, lo <- fresh.t0,
             hi <- fresh.t1, exit <- fresh.t1);
        macro_rules! splat {
            ($($dst:ident <- $value:expr),*) => { $(
                // SAFETY: as above.
                unsafe { _mm512_storeu_si512(self.$dst.as_mut_ptr().add(k).cast(), _mm512_set1_epi32($value)) };
            )* };
        }
        splat!(side <- 1.0f32.to_bits() as i32, last <- f32::INFINITY.to_bits() as i32, state <- MARCH as i32,
               iters <- 0);
        self.len += keep.count_ones() as usize;
    }

    /// Drops the finished rays from the stream (all rays when `all`, at the end of the march), keeping the others
    /// in order. Each dropped ray's final t and iteration count go to `t_out` and `iters_out` at its pixel, and the
    /// hits among them to `hits`. A ray still bisecting when the budget ran out has a known crossing: its bracket's
    /// near end. A ray still marching then is a miss.
    pub fn compact(&mut self, all: bool, hits: &mut Hits, t_out: &mut [f32], iters_out: &mut [u16]) {
        hits.reserve(hits.len + self.len);
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F; `reset` left a full vector of room past the stream's capacity, and
            // `hits` has room for every ray of the stream and a vector more.
            unsafe { self.compact_avx512(all, hits, t_out, iters_out) };
            return;
        }
        self.compact_scalar(all, hits, t_out, iters_out);
    }

    /// [`Rays::compact`] one ray at a time, for CPUs without AVX-512.
    fn compact_scalar(&mut self, all: bool, hits: &mut Hits, t_out: &mut [f32], iters_out: &mut [u16]) {
        let mut j = 0;
        for i in 0..self.len {
            let state = self.state[i];
            if state < HIT && !all {
                self.px[j] = self.px[i];
                self.dx[j] = self.dx[i];
                self.dy[j] = self.dy[i];
                self.dz[j] = self.dz[i];
                self.t[j] = self.t[i];
                self.lo[j] = self.lo[i];
                self.hi[j] = self.hi[i];
                self.exit[j] = self.exit[i];
                self.side[j] = self.side[i];
                self.last[j] = self.last[i];
                self.state[j] = state;
                self.iters[j] = self.iters[i];
                j += 1;
                continue;
            }
            let (t, dist) = match state {
                HIT => (self.t[i], self.last[i]),
                BISECT => (self.lo[i], f32::NAN),
                _ => (f32::INFINITY, f32::NAN),
            };
            let px = self.px[i];
            t_out[px as usize] = t;
            iters_out[px as usize] = self.iters[i] as u16;
            if t.is_finite() {
                let k = hits.len;
                (hits.pixel[k], hits.t[k], hits.dist[k], hits.side[k]) = (px, t, dist, self.side[i]);
                (hits.dx[k], hits.dy[k], hits.dz[k]) = (self.dx[i], self.dy[i], self.dz[i]);
                hits.len += 1;
            }
        }
        self.len = j;
    }

    /// [`Rays::compact`] a vector at a time with AVX-512 compress: the kept lanes of entries `i .. i + 16` go, in
    /// order, to `j ..` with `j <= i`, so a store never reaches entries not yet read.
    ///
    /// # Safety
    /// The CPU must support AVX-512F, every array of the stream must hold at least `len.next_multiple_of(LANES)`
    /// entries and every array of `hits` at least `hits.len + len + LANES`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn compact_avx512(&mut self, all: bool, hits: &mut Hits, t_out: &mut [f32], iters_out: &mut [u16]) {
        use std::arch::x86_64::*;
        let n = self.len;
        assert!(self.px.len() >= n.next_multiple_of(LANES) && hits.pixel.len() >= hits.len + n + LANES);
        let (mut i, mut j) = (0, 0);
        let mut t_done = [0.0f32; LANES];
        while i < n {
            let valid = if n - i >= LANES { u16::MAX } else { (1u16 << (n - i)) - 1 };
            // SAFETY (this and each load and store below): entries `i .. i + LANES` and `j .. j + LANES` of the
            // stream, and `hits.len .. hits.len + LANES` of `hits`, are in bounds, as asserted (`j <= i < n`, `i`
            // a multiple of LANES, every array as long as `px`, and at most `n` hits added).
            macro_rules! ld {
                ($a:ident) => {
                    unsafe { _mm512_loadu_ps(self.$a.as_ptr().add(i)) }
                };
            }
            let state = unsafe { _mm512_loadu_si512(self.state.as_ptr().add(i).cast()) };
            let keep = if all { 0 } else { _mm512_cmplt_epu32_mask(state, _mm512_set1_epi32(HIT as i32)) & valid };
            let done = !keep & valid;
            if done != 0 {
                let is_hit = _mm512_cmpeq_epi32_mask(state, _mm512_set1_epi32(HIT as i32));
                let is_bisect = _mm512_cmpeq_epi32_mask(state, _mm512_set1_epi32(BISECT as i32));
                let t = _mm512_mask_blend_ps(is_hit, _mm512_set1_ps(f32::INFINITY), ld!(t));
                let t = _mm512_mask_blend_ps(is_bisect, t, ld!(lo));
                let dist = _mm512_mask_blend_ps(is_hit, _mm512_set1_ps(f32::NAN), ld!(last));
                unsafe { _mm512_storeu_ps(t_done.as_mut_ptr(), t) };
                let mut bits = done;
                while bits != 0 {
                    let l = bits.trailing_zeros() as usize;
                    let px = self.px[i + l] as usize;
                    t_out[px] = t_done[l];
                    iters_out[px] = self.iters[i + l] as u16;
                    bits &= bits - 1;
                }
                let finite = _mm512_cmplt_ps_mask(t, _mm512_set1_ps(f32::INFINITY)) & done;
                let k = hits.len;
                macro_rules! put {
                    ($($dst:ident <- $v:expr),*) => { $(
                        let v = $v;
                        unsafe { _mm512_storeu_ps(hits.$dst.as_mut_ptr().add(k), _mm512_maskz_compress_ps(finite, v)) };
                    )* };
                }
                put!(t <- t, dist <- dist, side <- ld!(side), dx <- ld!(dx), dy <- ld!(dy), dz <- ld!(dz));
                unsafe {
                    let px = _mm512_loadu_si512(self.px.as_ptr().add(i).cast());
                    _mm512_storeu_si512(hits.pixel.as_mut_ptr().add(k).cast(), _mm512_maskz_compress_epi32(finite, px));
                }
                hits.len += finite.count_ones() as usize;
            }
            if keep != valid {
                macro_rules! shift {
                    ($($a:ident),*) => { $(
                        let p = self.$a.as_mut_ptr().cast::<i32>();
                        unsafe {
                            let v = _mm512_loadu_si512(p.add(i).cast());
                            _mm512_storeu_si512(p.add(j).cast(), _mm512_maskz_compress_epi32(keep, v));
                        }
                    )* };
                }
                shift!(px, dx, dy, dz, t, lo, hi, exit, side, last, state, iters);
            } else if i != j {
                macro_rules! shift {
                    ($($a:ident),*) => { $(
                        let p = self.$a.as_mut_ptr().cast::<i32>();
                        unsafe { _mm512_storeu_si512(p.add(j).cast(), _mm512_loadu_si512(p.add(i).cast())) };
                    )* };
                }
                shift!(px, dx, dy, dz, t, lo, hi, exit, side, last, state, iters);
            }
            j += keep.count_ones() as usize;
            i += LANES;
        }
        self.len = j;
    }
}

/// The hits of the band as its rays finish, one array per quantity; entries `.. len` are valid. Like [`Rays`], the
/// arrays only grow.
#[derive(Default)]
pub(super) struct Hits {
    pub len: usize,
    /// Band-local pixel index.
    pub pixel: Vec<u32>,
    pub t: Vec<f32>,
    /// The start-side distance at the hit (NaN for a bisection cut short by `max_iters`).
    pub dist: Vec<f32>,
    pub side: Vec<f32>,
    /// Unit ray direction.
    pub dx: Vec<f32>,
    pub dy: Vec<f32>,
    pub dz: Vec<f32>,
}

impl Hits {
    /// Makes room for `n` hits and a vector more (the slack [`Rays::compact`]'s stores write into).
    fn reserve(&mut self, n: usize) {
        let cap = n + LANES;
        if self.pixel.len() < cap {
            self.pixel.resize(cap, 0);
            for v in [&mut self.t, &mut self.dist, &mut self.side, &mut self.dx, &mut self.dy, &mut self.dz] {
                v.resize(cap, 0.0);
            }
        }
    }
}

/// Side of the square pixel blocks the stream is laid out in: `BLOCK * BLOCK` = one vector of rays.
pub(super) const BLOCK: usize = 4;

/// Appends the rays of the pixels in `rows` x `cols` (image rows and columns; `rows` at most [`BLOCK`] long) that
/// meet `bounds` within `[near, far]`: unit directions and the interval where each is inside. They go in blocks of
/// `BLOCK x BLOCK` pixels, each row-major, so neighbours in the stream are neighbours on screen (compact groups
/// of sample points, which fields with packet paths, like a BVH scene, evaluate faster). `width` is the image
/// width and `row0` the band's first row, for the band-local pixel index.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
pub(super) fn init_strip(
    rays: &mut Rays,
    cam: &Camera,
    bounds: &Aabb,
    (near, far): (f32, f32),
    (rows, cols): (std::ops::Range<usize>, std::ops::Range<usize>),
    (width, row0): (usize, usize),
) {
    debug_assert!(rows.len() <= BLOCK);
    let (o, lo, hi) = (cam.eye, bounds.min, bounds.max);
    let mut fresh = Fresh::default();
    for col0 in cols.clone().step_by(BLOCK) {
        let mut keep = 0u16;
        for l in 0..LANES {
            let (col, row) = (col0 + l % BLOCK, rows.start + l / BLOCK);
            let (u, v) = (col as f32 + 0.5, row as f32 + 0.5);
            // `corner + u du + v dv`, summed in this order as everywhere rays are made from pixels.
            let (x, y, z) = (
                cam.corner.x + u * cam.du.x + v * cam.dv.x,
                cam.corner.y + u * cam.du.y + v * cam.dv.y,
                cam.corner.z + u * cam.du.z + v * cam.dv.z,
            );
            let inv_len = 1.0 / (x * x + y * y + z * z).sqrt();
            let dir = [x * inv_len, y * inv_len, z * inv_len];
            let (mut a0, mut a1) = (near, far);
            for a in 0..3 {
                let inv = 1.0 / dir[a];
                let ta = (lo[a] - o[a]) * inv;
                let tb = (hi[a] - o[a]) * inv;
                // NaN (0 * inf: the eye on a slab plane, looking along it) is dropped by min/max.
                a0 = a0.max(ta.min(tb));
                a1 = a1.min(ta.max(tb));
            }
            fresh.px[l] = ((row - row0) * width + col) as u32;
            (fresh.dx[l], fresh.dy[l], fresh.dz[l], fresh.t0[l], fresh.t1[l]) = (dir[0], dir[1], dir[2], a0, a1);
            keep |= ((a0 <= a1 && col < cols.end && row < rows.end) as u16) << l;
        }
        rays.append(keep, &fresh);
    }
}

/// Writes the current sample point of every ray into `x, y, z`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
pub(super) fn positions(rays: &Rays, eye: [f32; 3], x: &mut [f32], y: &mut [f32], z: &mut [f32]) {
    let n = rays.len;
    let (x, y, z) = (&mut x[..n], &mut y[..n], &mut z[..n]);
    let (t, dx, dy, dz) = (&rays.t[..n], &rays.dx[..n], &rays.dy[..n], &rays.dz[..n]);
    for i in 0..n {
        x[i] = eye[0] + t[i] * dx[i];
        y[i] = eye[1] + t[i] * dy[i];
        z[i] = eye[2] + t[i] * dz[i];
    }
}

/// One step of the per-ray state machine (tracer module docs) for every ray, given the field's distance at each
/// ray's current point. Written as selects so it compiles to vector blends, not branches. Returns how many rays are
/// still marching or bisecting.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
pub(super) fn advance(rays: &mut Rays, dist: &[f32], eps: f32, inv_lipschitz: f32) -> usize {
    let n = rays.len;
    let dist = &dist[..n];
    let (t_, lo_, hi_) = (&mut rays.t[..n], &mut rays.lo[..n], &mut rays.hi[..n]);
    let (exit_, side_, last_) = (&rays.exit[..n], &mut rays.side[..n], &mut rays.last[..n]);
    let (state_, iters_) = (&mut rays.state[..n], &mut rays.iters[..n]);
    let mut live = 0u32;
    for i in 0..n {
        let raw = dist[i];
        let state = state_[i];
        let alive = state < HIT;
        let side = if iters_[i] == 0 { if raw < 0.0 { -1.0 } else { 1.0 } } else { side_[i] };
        let s = raw * side;
        let t = t_[i];
        let on_start_side = s >= 0.0; // false for NaN
        let hit_now = on_start_side && s < eps;
        let lo = if on_start_side { t } else { lo_[i] };
        let hi = if on_start_side { hi_[i] } else { t };
        let bisecting = state == BISECT || !on_start_side;
        let t_march = t + s * inv_lipschitz;
        let bracket_closed = bisecting && hi - lo <= eps;
        let next_state = if raw.is_nan() {
            MISS
        } else if hit_now || bracket_closed {
            HIT
        } else if bisecting {
            BISECT
        } else if t_march > exit_[i] {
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
        let new_state = if alive { next_state } else { state };
        state_[i] = new_state;
        t_[i] = if alive { next_t } else { t };
        lo_[i] = if alive { lo } else { lo_[i] };
        hi_[i] = if alive { hi } else { hi_[i] };
        side_[i] = side;
        last_[i] = if alive { s } else { last_[i] };
        iters_[i] += alive as u32;
        live += (new_state < HIT) as u32;
    }
    live as usize
}

/// Writes every hit's point into `x, y, z`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
pub(super) fn hit_points(hits: &Hits, eye: [f32; 3], x: &mut [f32], y: &mut [f32], z: &mut [f32]) {
    let n = hits.len;
    let (x, y, z) = (&mut x[..n], &mut y[..n], &mut z[..n]);
    let (t, dx, dy, dz) = (&hits.t[..n], &hits.dx[..n], &hits.dy[..n], &hits.dz[..n]);
    for i in 0..n {
        x[i] = eye[0] + t[i] * dx[i];
        y[i] = eye[1] + t[i] * dy[i];
        z[i] = eye[2] + t[i] * dz[i];
    }
}

/// The Newton step of each hit along its ray, `t + (d - eps / 10) / cos(incidence)`, into `t_new`, and the point
/// there into `points`; where the step is not taken (the ray meets the surface at under ~0.6 degrees, where the
/// linear model fails, or the step is not a finite advance) `t_new` is the hit's own t and the point its own.
/// Aiming a tenth of `eps` short of the surface keeps f32 rounding of the new point (~1e-7 at unit scale) outside.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
pub(super) fn newton_points(
    hits: &Hits,
    normals: &[Vec3],
    eps: f32,
    eye: [f32; 3],
    t_new: &mut [f32],
    [x, y, z]: [&mut Vec<f32>; 3],
) {
    const MIN_COS: f32 = 0.01;
    let n = hits.len;
    let (x, y, z, t_new, normals) = (&mut x[..n], &mut y[..n], &mut z[..n], &mut t_new[..n], &normals[..n]);
    let (t, dist, side) = (&hits.t[..n], &hits.dist[..n], &hits.side[..n]);
    let (dx, dy, dz) = (&hits.dx[..n], &hits.dy[..n], &hits.dz[..n]);
    let aim = 0.1 * eps;
    for i in 0..n {
        let nrm = normals[i];
        let cos = -side[i] * (nrm.x * dx[i] + nrm.y * dy[i] + nrm.z * dz[i]);
        let step = (dist[i] - aim) / cos;
        let take = cos > MIN_COS && step > 0.0 && step.is_finite();
        let tn = if take { t[i] + step } else { t[i] };
        t_new[i] = tn;
        x[i] = eye[0] + tn * dx[i];
        y[i] = eye[1] + tn * dy[i];
        z[i] = eye[2] + tn * dz[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A stream of `n` rays in random states, appended through `append` in vectors with random keep masks.
    fn random_stream(n: usize, seed: u64, append: impl Fn(&mut Rays, u16, &Fresh)) -> Rays {
        let mut r = rand::rngs::StdRng::seed_from_u64(seed);
        let mut rays = Rays::default();
        rays.reset(n + LANES);
        let mut px = 0;
        while rays.len + LANES <= n {
            let mut fresh = Fresh::default();
            for l in 0..LANES {
                fresh.px[l] = px;
                px += 1;
                (fresh.dx[l], fresh.dy[l], fresh.dz[l]) = (r.random(), r.random(), r.random());
                (fresh.t0[l], fresh.t1[l]) = (r.random(), 1.0 + r.random::<f32>());
            }
            append(&mut rays, r.random(), &fresh);
        }
        for i in 0..rays.len {
            rays.state[i] = r.random_range(MARCH..=MISS);
            rays.iters[i] = r.random_range(0..70);
            (rays.t[i], rays.lo[i], rays.last[i]) = (r.random(), r.random(), r.random());
            rays.side[i] = if r.random() { 1.0 } else { -1.0 };
        }
        rays
    }

    fn columns(r: &Rays) -> Vec<Vec<u32>> {
        let n = r.len;
        let f = |v: &Vec<f32>| v[..n].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        vec![
            r.px[..n].to_vec(),
            f(&r.dx),
            f(&r.dy),
            f(&r.dz),
            f(&r.t),
            f(&r.lo),
            f(&r.hi),
            f(&r.exit),
            f(&r.side),
            f(&r.last),
            r.state[..n].to_vec(),
            r.iters[..n].to_vec(),
        ]
    }

    fn hit_columns(h: &Hits) -> Vec<Vec<u32>> {
        let n = h.len;
        let f = |v: &Vec<f32>| v[..n].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        vec![h.pixel[..n].to_vec(), f(&h.t), f(&h.dist), f(&h.side), f(&h.dx), f(&h.dy), f(&h.dz)]
    }

    /// The AVX-512 and the scalar paths of `append` and `compact` give the same stream, outputs and hits (on a
    /// CPU without AVX-512 both runs take the scalar path and the test checks it against itself).
    #[test]
    fn vector_and_scalar_stream_paths_agree() {
        for (n, seed) in [(0, 1), (16, 2), (300, 3), (1000, 4)] {
            let mut a = random_stream(n, seed, Rays::append);
            let mut b = random_stream(n, seed, Rays::append_scalar);
            assert_eq!(columns(&a), columns(&b));
            let kept = (0..a.len).filter(|&i| a.state[i] < HIT).count();
            let finished = a.len - kept;
            let n = a.px[..a.len].iter().max().map_or(0, |&p| p as usize + 1);
            for all in [false, true] {
                let (mut ha, mut hb) = (Hits::default(), Hits::default());
                let (mut ta, mut tb) = (vec![-1.0f32; n], vec![-1.0f32; n]);
                let (mut ia, mut ib) = (vec![u16::MAX; n], vec![u16::MAX; n]);
                a.compact(all, &mut ha, &mut ta, &mut ia);
                hb.reserve(hb.len + b.len);
                b.compact_scalar(all, &mut hb, &mut tb, &mut ib);
                assert_eq!(columns(&a), columns(&b));
                assert_eq!(hit_columns(&ha), hit_columns(&hb));
                assert!(ta.iter().zip(&tb).all(|(x, y)| x.to_bits() == y.to_bits()));
                assert_eq!(ia, ib);
                if !all {
                    assert_eq!((a.len, ta.iter().filter(|&&t| t != -1.0).count()), (kept, finished));
                    assert!((0..a.len).all(|i| a.state[i] < HIT), "only marching and bisecting rays stay");
                } else {
                    assert_eq!(a.len, 0);
                }
            }
        }
    }

    /// Finished rays report as the tracer's module docs say: a hit its t, a bisection cut short its bracket's near
    /// end, anything else a miss; hits carry their start-side distance.
    #[test]
    fn finished_rays_report_t_by_state() {
        let mut rays = Rays::default();
        rays.reset(4);
        let fresh = Fresh { px: std::array::from_fn(|l| l as u32), ..Fresh::default() };
        rays.append(0b1111, &fresh);
        rays.state[..4].copy_from_slice(&[HIT, BISECT, MISS, MARCH]);
        rays.t[..4].copy_from_slice(&[1.0, 2.0, 3.0, 4.0]);
        rays.lo[..4].copy_from_slice(&[0.5, 1.5, 2.5, 3.5]);
        rays.last[..4].copy_from_slice(&[1e-6, 0.1, 0.2, 0.3]);
        let mut hits = Hits::default();
        let (mut t, mut iters) = (vec![0.0f32; 4], vec![0u16; 4]);
        rays.compact(false, &mut hits, &mut t, &mut iters);
        assert_eq!((rays.len, hits.len), (2, 1), "the bisecting and the marching ray stay");
        assert_eq!(&t[..], &[1.0, 0.0, f32::INFINITY, 0.0]);
        rays.compact(true, &mut hits, &mut t, &mut iters);
        assert_eq!(&t[..], &[1.0, 1.5, f32::INFINITY, f32::INFINITY]);
        assert_eq!(&hits.pixel[..hits.len], &[0, 1]);
        assert_eq!(hits.dist[0], 1e-6);
        assert!(hits.dist[1].is_nan());
    }
}
