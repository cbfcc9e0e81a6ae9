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

/// Rays per vector pass: one 512-bit register of f32. The stream's arrays, and the distances passed to
/// [`advance`], are read (never written) up to the next multiple of this past their last ray.
pub(super) const LANES: usize = 16;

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
    /// While marching, where the ray leaves the bounds or passes `far`; while bisecting, the first distance known
    /// to be on the other side. (A marching ray never has a far end, so one array holds both.)
    pub hi: Vec<f32>,
    /// +1 when the ray started outside, -1 inside: distances times `side` are >= 0 on the starting side.
    pub side: Vec<f32>,
    /// The last distance measured towards the starting side (`distance * side`).
    pub last: Vec<f32>,
    pub state: Vec<u32>,
    pub iters: Vec<u32>,
    /// The point at `t`, where the field is evaluated next (kept current by [`advance`]).
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
}

/// Whether the CPU runs the AVX-512 paths (which count mask bits with `popcnt`).
#[inline(always)]
fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("popcnt");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Pixel blocks set up per pass of [`init_strip`]: their lanes are independent, so the passes' long chains of
/// square roots and divisions overlap instead of running one block after another.
const GROUP: usize = 4;

/// [`GROUP`] vectors' worth of freshly set-up rays, for [`Rays::append`].
struct Fresh {
    px: [u32; GROUP * LANES],
    dx: [f32; GROUP * LANES],
    dy: [f32; GROUP * LANES],
    dz: [f32; GROUP * LANES],
    /// Where each ray enters the bounds (and `[near, far]`) and where it leaves.
    t0: [f32; GROUP * LANES],
    t1: [f32; GROUP * LANES],
    /// The point at `t0`.
    x: [f32; GROUP * LANES],
    y: [f32; GROUP * LANES],
    z: [f32; GROUP * LANES],
}

impl Default for Fresh {
    fn default() -> Self {
        let (u, f) = ([0; GROUP * LANES], [0.0; GROUP * LANES]);
        Self { px: u, dx: f, dy: f, dz: f, t0: f, t1: f, x: f, y: f, z: f }
    }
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
                &mut self.side,
                &mut self.last,
                &mut self.x,
                &mut self.y,
                &mut self.z,
            ] {
                v.resize(cap, 0.0);
            }
            self.state.resize(cap, MISS);
            self.iters.resize(cap, 0);
        }
    }

    /// Appends the rays of vector `g` of `fresh` whose bit is set in `lanes` (bit `l` for lane `l`) and that
    /// are inside the bounds somewhere (`t0 <= t1`), marching from `t0`.
    fn append(&mut self, lanes: u16, fresh: &Fresh, g: usize) {
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            // SAFETY: the CPU has AVX-512F and POPCNT; `reset` left a full vector of room past the stream's
            // capacity.
            unsafe { self.append_avx512(lanes, fresh, g) };
            return;
        }
        self.append_scalar(lanes, fresh, g);
    }

    /// [`Rays::append`] one ray at a time, for CPUs without AVX-512.
    fn append_scalar(&mut self, lanes: u16, fresh: &Fresh, g: usize) {
        for l in g * LANES..(g + 1) * LANES {
            if lanes >> (l % LANES) & 1 == 1 && fresh.t0[l] <= fresh.t1[l] {
                let k = self.len;
                self.px[k] = fresh.px[l];
                (self.dx[k], self.dy[k], self.dz[k]) = (fresh.dx[l], fresh.dy[l], fresh.dz[l]);
                (self.t[k], self.lo[k], self.hi[k]) = (fresh.t0[l], fresh.t0[l], fresh.t1[l]);
                (self.x[k], self.y[k], self.z[k]) = (fresh.x[l], fresh.y[l], fresh.z[l]);
                (self.side[k], self.last[k], self.state[k], self.iters[k]) = (1.0, f32::INFINITY, MARCH, 0);
                self.len += 1;
            }
        }
    }

    /// [`Rays::append`] with AVX-512 compress stores: each array takes one full-vector store at `len`, of which
    /// only the kept lanes count.
    ///
    /// # Safety
    /// The CPU must support AVX-512F and POPCNT, every array must hold at least `len + LANES` entries, and `g`
    /// must be below [`GROUP`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,popcnt")]
    unsafe fn append_avx512(&mut self, lanes: u16, fresh: &Fresh, g: usize) {
        use std::arch::x86_64::*;
        assert!(g < GROUP);
        let o = g * LANES;
        // SAFETY: `t0` and `t1` are arrays of GROUP * LANES f32, and `o + LANES` is at most that.
        let (t0, t1) =
            unsafe { (_mm512_loadu_ps(fresh.t0.as_ptr().add(o)), _mm512_loadu_ps(fresh.t1.as_ptr().add(o))) };
        // Ordered `<=`: false where either is NaN, as the scalar path's comparison.
        let keep = lanes & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(t0, t1);
        let k = self.len;
        assert!(self.px.len() >= k + LANES);
        macro_rules! put {
            ($($dst:ident <- $src:expr),*) => { $(
                // SAFETY: the source is an array of GROUP * LANES 4-byte values, read at `o .. o + LANES`; `k + LANES`
                // entries of the destination are in bounds (asserted; every array has `px`'s length).
                unsafe {
                    let v = _mm512_loadu_si512($src.as_ptr().add(o).cast());
                    _mm512_storeu_si512(self.$dst.as_mut_ptr().add(k).cast(), _mm512_maskz_compress_epi32(keep, v));
                }
            )* };
        }
        put!(px <- fresh.px, dx <- fresh.dx, dy <- fresh.dy, dz <- fresh.dz, t <- fresh.t0, lo <- fresh.t0,
             hi <- fresh.t1, x <- fresh.x, y <- fresh.y, z <- fresh.z);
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
    /// in order. Each dropped ray's pixel and iteration count go to `done`, and the hits among them to `hits`. A
    /// ray still bisecting when the budget ran out has a known crossing: its bracket's near end. A ray still
    /// marching then is a miss.
    pub fn compact(&mut self, all: bool, hits: &mut Hits, done: &mut Done) {
        hits.reserve(hits.len + self.len);
        done.reserve(done.len + self.len);
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            // SAFETY: the CPU has AVX-512F and POPCNT; `reset` left a full vector of room past the stream's capacity, and
            // `hits` and `done` have room for every ray of the stream and a vector more.
            unsafe { self.compact_avx512(all, hits, done) };
            return;
        }
        self.compact_scalar(all, hits, done);
    }

    /// [`Rays::compact`] one ray at a time, for CPUs without AVX-512.
    fn compact_scalar(&mut self, all: bool, hits: &mut Hits, done: &mut Done) {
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
                self.side[j] = self.side[i];
                self.last[j] = self.last[i];
                self.state[j] = state;
                self.iters[j] = self.iters[i];
                self.x[j] = self.x[i];
                self.y[j] = self.y[i];
                self.z[j] = self.z[i];
                j += 1;
                continue;
            }
            let (t, dist) = match state {
                HIT => (self.t[i], self.last[i]),
                BISECT => (self.lo[i], f32::NAN),
                _ => (f32::INFINITY, f32::NAN),
            };
            let px = self.px[i];
            (done.px[done.len], done.iters[done.len]) = (px, self.iters[i]);
            done.len += 1;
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
    /// The CPU must support AVX-512F and POPCNT, every array of the stream must hold at least `len.next_multiple_of(LANES)`
    /// entries and every array of `hits` and `done` at least their `len + self.len + LANES`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,popcnt")]
    unsafe fn compact_avx512(&mut self, all: bool, hits: &mut Hits, done: &mut Done) {
        use std::arch::x86_64::*;
        let n = self.len;
        assert!(
            self.px.len() >= n.next_multiple_of(LANES)
                && hits.pixel.len() >= hits.len + n + LANES
                && done.px.len() >= done.len + n + LANES
        );
        let (mut i, mut j) = (0, 0);
        while i < n {
            let valid = if n - i >= LANES { u16::MAX } else { (1u16 << (n - i)) - 1 };
            // SAFETY (this and each load and store below): entries `i .. i + LANES` and `j .. j + LANES` of the
            // stream, and `len .. len + LANES` of `hits` and `done`, are in bounds, as asserted (`j <= i < n`, `i`
            // a multiple of LANES, every array as long as `px`, and at most `n` entries added to each list).
            macro_rules! ld {
                ($a:ident) => {
                    unsafe { _mm512_loadu_ps(self.$a.as_ptr().add(i)) }
                };
            }
            macro_rules! ldi {
                ($a:ident) => {
                    unsafe { _mm512_loadu_si512(self.$a.as_ptr().add(i).cast()) }
                };
            }
            let state = ldi!(state);
            let keep = if all { 0 } else { _mm512_cmplt_epu32_mask(state, _mm512_set1_epi32(HIT as i32)) & valid };
            let finished = !keep & valid;
            if finished != 0 {
                let is_hit = _mm512_cmpeq_epi32_mask(state, _mm512_set1_epi32(HIT as i32));
                let is_bisect = _mm512_cmpeq_epi32_mask(state, _mm512_set1_epi32(BISECT as i32));
                let t = _mm512_mask_blend_ps(is_hit, _mm512_set1_ps(f32::INFINITY), ld!(t));
                let t = _mm512_mask_blend_ps(is_bisect, t, ld!(lo));
                let dist = _mm512_mask_blend_ps(is_hit, _mm512_set1_ps(f32::NAN), ld!(last));
                let px = ldi!(px);
                let (d, iters) = (done.len, ldi!(iters));
                unsafe {
                    _mm512_storeu_si512(done.px.as_mut_ptr().add(d).cast(), _mm512_maskz_compress_epi32(finished, px));
                    let iters = _mm512_maskz_compress_epi32(finished, iters);
                    _mm512_storeu_si512(done.iters.as_mut_ptr().add(d).cast(), iters);
                }
                done.len += finished.count_ones() as usize;
                let finite = _mm512_cmplt_ps_mask(t, _mm512_set1_ps(f32::INFINITY)) & finished;
                if finite != 0 {
                    let k = hits.len;
                    macro_rules! put {
                        ($($dst:ident <- $v:expr),*) => { $(
                            let v = $v;
                            unsafe {
                                _mm512_storeu_ps(hits.$dst.as_mut_ptr().add(k), _mm512_maskz_compress_ps(finite, v))
                            };
                        )* };
                    }
                    put!(t <- t, dist <- dist, side <- ld!(side), dx <- ld!(dx), dy <- ld!(dy), dz <- ld!(dz));
                    unsafe {
                        let px = _mm512_maskz_compress_epi32(finite, px);
                        _mm512_storeu_si512(hits.pixel.as_mut_ptr().add(k).cast(), px);
                    }
                    hits.len += finite.count_ones() as usize;
                }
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
                shift!(px, dx, dy, dz, t, lo, hi, side, last, state, iters, x, y, z);
            } else if i != j {
                macro_rules! shift {
                    ($($a:ident),*) => { $(
                        let p = self.$a.as_mut_ptr().cast::<i32>();
                        unsafe { _mm512_storeu_si512(p.add(j).cast(), _mm512_loadu_si512(p.add(i).cast())) };
                    )* };
                }
                shift!(px, dx, dy, dz, t, lo, hi, side, last, state, iters, x, y, z);
            }
            j += keep.count_ones() as usize;
            i += LANES;
        }
        self.len = j;
    }
}

/// The band's finished rays, in the order they left the stream: pixel (band-local) and iteration count, for the
/// output's iteration counts. Entries `.. len` are valid; the arrays only grow.
#[derive(Default)]
pub(super) struct Done {
    pub len: usize,
    pub px: Vec<u32>,
    pub iters: Vec<u32>,
}

impl Done {
    /// Makes room for `n` entries and a vector more (the slack [`Rays::compact`]'s stores write into).
    fn reserve(&mut self, n: usize) {
        let cap = n + LANES;
        if self.px.len() < cap {
            self.px.resize(cap, 0);
            self.iters.resize(cap, 0);
        }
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
/// meet `bounds` within `[near, far]`: unit directions, the interval where each is inside, and the first sample
/// point. They go in blocks of `BLOCK x BLOCK` pixels, each row-major, so neighbours in the stream are neighbours
/// on screen (compact groups of sample points, which fields with packet paths, like a BVH scene, evaluate
/// faster). `width` is the image width and `row0` the band's first row, for the band-local pixel index. Each
/// pass sets up [`GROUP`] blocks in straight-line lane loops, which compile to vectors.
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
    let (o, corner, du, dv) = (cam.eye, cam.corner, cam.du, cam.dv);
    // Slab offsets `bound - eye` per axis (the same f32 values for every ray).
    let lo = [bounds.min.x - o.x, bounds.min.y - o.y, bounds.min.z - o.z];
    let hi = [bounds.max.x - o.x, bounds.max.y - o.y, bounds.max.z - o.z];
    const N: usize = GROUP * LANES;
    // Lane `l` is pixel `(col0 + BLOCK g + k % BLOCK, rows.start + k / BLOCK)` for block `g = l / LANES` and
    // `k = l % LANES`. Pixel indices and coordinates are exact small integers in f32, so the column may be summed
    // in either type.
    let row_lanes = (0..LANES).filter(|k| k / BLOCK < rows.len()).fold(0u16, |m, k| m | 1 << k);
    let v: [f32; N] = std::array::from_fn(|l| (rows.start + l % LANES / BLOCK) as f32 + 0.5);
    let col_lane = |l: usize| l / LANES * BLOCK + l % BLOCK;
    let du_lane: [f32; N] = std::array::from_fn(|l| col_lane(l) as f32);
    let px_lane: [u32; N] = std::array::from_fn(|l| (l % LANES / BLOCK * width + col_lane(l)) as u32);
    let px_row = ((rows.start - row0) * width) as u32;
    let mut fresh = Fresh::default();
    for col0 in cols.clone().step_by(GROUP * BLOCK) {
        let c = col0 as f32;
        for l in 0..N {
            let u = c + du_lane[l] + 0.5;
            // `corner + u du + v dv`, summed in this order as everywhere rays are made from pixels.
            let x = corner.x + u * du.x + v[l] * dv.x;
            let y = corner.y + u * du.y + v[l] * dv.y;
            let z = corner.z + u * du.z + v[l] * dv.z;
            let inv_len = 1.0 / (x * x + y * y + z * z).sqrt();
            let (dx, dy, dz) = (x * inv_len, y * inv_len, z * inv_len);
            // NaN (0 * inf: the eye on a slab plane, looking along it) is dropped by min/max.
            let (inv_x, inv_y, inv_z) = (1.0 / dx, 1.0 / dy, 1.0 / dz);
            let (ta, tb) = (lo[0] * inv_x, hi[0] * inv_x);
            let (a0, a1) = (near.max(ta.min(tb)), far.min(ta.max(tb)));
            let (ta, tb) = (lo[1] * inv_y, hi[1] * inv_y);
            let (a0, a1) = (a0.max(ta.min(tb)), a1.min(ta.max(tb)));
            let (ta, tb) = (lo[2] * inv_z, hi[2] * inv_z);
            let (a0, a1) = (a0.max(ta.min(tb)), a1.min(ta.max(tb)));
            fresh.px[l] = px_row + col0 as u32 + px_lane[l];
            (fresh.dx[l], fresh.dy[l], fresh.dz[l], fresh.t0[l], fresh.t1[l]) = (dx, dy, dz, a0, a1);
            (fresh.x[l], fresh.y[l], fresh.z[l]) = (o.x + a0 * dx, o.y + a0 * dy, o.z + a0 * dz);
        }
        for g in 0..GROUP {
            let first = col0 + g * BLOCK;
            if first >= cols.end {
                break;
            }
            let col_lanes = (0..LANES).filter(|k| first + k % BLOCK < cols.end).fold(0u16, |m, k| m | 1 << k);
            rays.append(row_lanes & col_lanes, &fresh, g);
        }
    }
}

/// One step of the per-ray state machine (tracer module docs) for every ray, given the field's distance at each
/// ray's current point, and the point at each ray's new `t` (`eye + t dir`). Written as selects so it compiles
/// to vector blends, not branches. Returns how many rays are still marching or bisecting.
pub(super) fn advance(rays: &mut Rays, dist: &[f32], eps: f32, inv_lipschitz: f32, eye: [f32; 3]) -> usize {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the CPU has AVX-512F and POPCNT; `reset` left every array a full vector longer than the stream.
        return unsafe { advance_avx512(rays, dist, eps, inv_lipschitz, eye) };
    }
    advance_lanes(rays, dist, eps, inv_lipschitz, eye)
}

/// [`advance`] as a lane loop, for CPUs without AVX-512.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn advance_lanes(rays: &mut Rays, dist: &[f32], eps: f32, inv_lipschitz: f32, eye: [f32; 3]) -> usize {
    let n = rays.len;
    let dist = &dist[..n];
    let (t_, lo_, hi_) = (&mut rays.t[..n], &mut rays.lo[..n], &mut rays.hi[..n]);
    let (side_, last_) = (&mut rays.side[..n], &mut rays.last[..n]);
    let (state_, iters_) = (&mut rays.state[..n], &mut rays.iters[..n]);
    let (dx, dy, dz) = (&rays.dx[..n], &rays.dy[..n], &rays.dz[..n]);
    let (x_, y_, z_) = (&mut rays.x[..n], &mut rays.y[..n], &mut rays.z[..n]);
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
        // A marching ray's `hi` is its exit.
        let next_state = if raw.is_nan() {
            MISS
        } else if hit_now || bracket_closed {
            HIT
        } else if bisecting {
            BISECT
        } else if t_march > hi {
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
        let new_t = if alive { next_t } else { t };
        state_[i] = new_state;
        t_[i] = new_t;
        lo_[i] = if alive { lo } else { lo_[i] };
        hi_[i] = if alive { hi } else { hi_[i] };
        side_[i] = side;
        last_[i] = if alive { s } else { last_[i] };
        iters_[i] += alive as u32;
        // A finished ray's point stays `eye + t dir` of its unchanged t.
        x_[i] = if alive { eye[0] + new_t * dx[i] } else { x_[i] };
        y_[i] = if alive { eye[1] + new_t * dy[i] } else { y_[i] };
        z_[i] = if alive { eye[2] + new_t * dz[i] } else { z_[i] };
        live += (new_state < HIT) as u32;
    }
    live as usize
}

/// [`advance_lanes`] a vector at a time with AVX-512: the same comparisons, selects and arithmetic (separate
/// multiplies and adds, never fused, so every value is bit-identical), with finished lanes left untouched by
/// masked stores.
///
/// # Safety
/// The CPU must support AVX-512F and POPCNT; every array of the stream and `dist` must hold at least
/// `len.next_multiple_of(LANES)` entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn advance_avx512(rays: &mut Rays, dist: &[f32], eps: f32, inv_lipschitz: f32, eye: [f32; 3]) -> usize {
    use std::arch::x86_64::*;
    let n = rays.len;
    let end = n.next_multiple_of(LANES);
    assert!(rays.px.len() >= end && dist.len() >= end);
    let (eps, inv_l, half) = (_mm512_set1_ps(eps), _mm512_set1_ps(inv_lipschitz), _mm512_set1_ps(0.5));
    let (zero, one, minus_one) = (_mm512_setzero_ps(), _mm512_set1_ps(1.0), _mm512_set1_ps(-1.0));
    let (ex, ey, ez) = (_mm512_set1_ps(eye[0]), _mm512_set1_ps(eye[1]), _mm512_set1_ps(eye[2]));
    let [march, bisect, hit, miss] = [MARCH, BISECT, HIT, MISS].map(|s| _mm512_set1_epi32(s as i32));
    let mut live = 0u32;
    let mut i = 0;
    while i < n {
        let valid = if n - i >= LANES { u16::MAX } else { (1u16 << (n - i)) - 1 };
        // SAFETY (this and each load and store below): entries `i .. i + LANES` of every array are in bounds
        // (asserted: `i < n`, `i` a multiple of LANES). Lanes past `n` are loaded but masked out of every store.
        macro_rules! ld {
            ($a:expr) => {
                unsafe { _mm512_loadu_ps($a.as_ptr().add(i)) }
            };
        }
        macro_rules! st {
            ($mask:expr, $a:expr, $v:expr) => {
                let v = $v;
                unsafe { _mm512_mask_storeu_ps($a.as_mut_ptr().add(i), $mask, v) }
            };
        }
        let raw = ld!(dist);
        let state = unsafe { _mm512_loadu_si512(rays.state.as_ptr().add(i).cast()) };
        let iters = unsafe { _mm512_loadu_si512(rays.iters.as_ptr().add(i).cast()) };
        let alive = _mm512_cmplt_epu32_mask(state, hit) & valid;
        let first = _mm512_cmpeq_epi32_mask(iters, _mm512_setzero_si512()) & valid;
        let negative = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(raw, zero);
        let side = _mm512_mask_blend_ps(first, ld!(rays.side), _mm512_mask_blend_ps(negative, one, minus_one));
        let s = _mm512_mul_ps(raw, side);
        let t = ld!(rays.t);
        let on = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(s, zero);
        let hit_now = on & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(s, eps);
        let lo = _mm512_mask_blend_ps(on, ld!(rays.lo), t);
        let hi = _mm512_mask_blend_ps(on, t, ld!(rays.hi));
        let bisecting = _mm512_cmpeq_epi32_mask(state, bisect) | !on;
        let t_march = _mm512_add_ps(t, _mm512_mul_ps(s, inv_l));
        let closed = bisecting & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(_mm512_sub_ps(hi, lo), eps);
        let nan = _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(raw, raw);
        // The scalar path's if-chain, lowest priority first.
        let leaves = !bisecting & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(t_march, hi);
        let next_state = _mm512_mask_blend_epi32(leaves, march, miss);
        let next_state = _mm512_mask_blend_epi32(bisecting, next_state, bisect);
        let next_state = _mm512_mask_blend_epi32(hit_now | closed, next_state, hit);
        let next_state = _mm512_mask_blend_epi32(nan, next_state, miss);
        let next_t = _mm512_mask_blend_ps(bisecting, t_march, _mm512_mul_ps(half, _mm512_add_ps(lo, hi)));
        let next_t = _mm512_mask_blend_ps(closed, next_t, lo);
        let next_t = _mm512_mask_blend_ps(hit_now, next_t, t);
        unsafe {
            _mm512_mask_storeu_epi32(rays.state.as_mut_ptr().add(i).cast(), alive, next_state);
            let iters = _mm512_mask_add_epi32(iters, alive, iters, _mm512_set1_epi32(1));
            _mm512_mask_storeu_epi32(rays.iters.as_mut_ptr().add(i).cast(), alive, iters);
        }
        st!(alive, rays.t, next_t);
        st!(alive, rays.lo, lo);
        st!(alive, rays.hi, hi);
        st!(first, rays.side, side);
        st!(alive, rays.last, s);
        st!(alive, rays.x, _mm512_add_ps(ex, _mm512_mul_ps(next_t, ld!(rays.dx))));
        st!(alive, rays.y, _mm512_add_ps(ey, _mm512_mul_ps(next_t, ld!(rays.dy))));
        st!(alive, rays.z, _mm512_add_ps(ez, _mm512_mul_ps(next_t, ld!(rays.dz))));
        live += (alive & _mm512_cmplt_epu32_mask(next_state, hit)).count_ones();
        i += LANES;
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

    /// A stream of up to `n` rays in random states, appended through `append` in vectors with random lane masks
    /// and entry intervals, some empty (`t0 > t1`) or NaN, which must not enter.
    fn random_stream(n: usize, seed: u64, append: impl Fn(&mut Rays, u16, &Fresh, usize)) -> Rays {
        let mut r = rand::rngs::StdRng::seed_from_u64(seed);
        let mut rays = Rays::default();
        rays.reset(n + LANES);
        let mut px = 0;
        while rays.len + LANES <= n {
            let mut fresh = Fresh::default();
            for l in 0..GROUP * LANES {
                fresh.px[l] = px;
                px += 1;
                (fresh.dx[l], fresh.dy[l], fresh.dz[l]) = (r.random(), r.random(), r.random());
                (fresh.x[l], fresh.y[l], fresh.z[l]) = (r.random(), r.random(), r.random());
                (fresh.t0[l], fresh.t1[l]) = match r.random_range(0..8) {
                    0 => (1.5, 1.0),
                    1 => (f32::NAN, 1.0),
                    _ => (r.random(), 1.0 + r.random::<f32>()),
                };
            }
            append(&mut rays, r.random(), &fresh, r.random_range(0..GROUP));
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
            f(&r.side),
            f(&r.last),
            r.state[..n].to_vec(),
            r.iters[..n].to_vec(),
            f(&r.x),
            f(&r.y),
            f(&r.z),
        ]
    }

    fn hit_columns(h: &Hits) -> Vec<Vec<u32>> {
        let n = h.len;
        let f = |v: &Vec<f32>| v[..n].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        vec![h.pixel[..n].to_vec(), f(&h.t), f(&h.dist), f(&h.side), f(&h.dx), f(&h.dy), f(&h.dz)]
    }

    /// The AVX-512 and the scalar paths of `append` and `compact` give the same stream, finished rays and hits
    /// (on a CPU without AVX-512 both runs take the scalar path and the test checks it against itself).
    #[test]
    fn vector_and_scalar_stream_paths_agree() {
        for (n, seed) in [(0, 1), (16, 2), (300, 3), (1000, 4)] {
            let mut a = random_stream(n, seed, Rays::append);
            let mut b = random_stream(n, seed, Rays::append_scalar);
            assert_eq!(columns(&a), columns(&b));
            assert!((0..a.len).all(|i| a.t[i] <= a.hi[i]), "only rays with a non-empty interval enter");
            let kept = (0..a.len).filter(|&i| a.state[i] < HIT).count();
            let finished = a.len - kept;
            let (mut ha, mut hb) = (Hits::default(), Hits::default());
            let (mut da, mut db) = (Done::default(), Done::default());
            for all in [false, true] {
                a.compact(all, &mut ha, &mut da);
                hb.reserve(hb.len + b.len);
                db.reserve(db.len + b.len);
                b.compact_scalar(all, &mut hb, &mut db);
                assert_eq!(columns(&a), columns(&b));
                assert_eq!(hit_columns(&ha), hit_columns(&hb));
                assert_eq!((&da.px[..da.len], &da.iters[..da.len]), (&db.px[..db.len], &db.iters[..db.len]));
                if !all {
                    assert_eq!((a.len, da.len), (kept, finished));
                    assert!((0..a.len).all(|i| a.state[i] < HIT), "only marching and bisecting rays stay");
                } else {
                    assert_eq!((a.len, da.len), (0, kept + finished));
                }
            }
        }
    }

    /// The AVX-512 and the lane-loop `advance` take every ray to the same state, bit for bit, from random states,
    /// distances (NaN, zero, negative, tiny, past the exit) and brackets (on a CPU without AVX-512 both runs take
    /// the lane loop).
    #[test]
    fn vector_and_scalar_advance_agree() {
        let mut r = rand::rngs::StdRng::seed_from_u64(9);
        for (n, seed) in [(1, 5), (16, 6), (37, 7), (500, 8)] {
            let (mut a, mut b) =
                (random_stream(n + LANES, seed, Rays::append), random_stream(n + LANES, seed, Rays::append));
            let n = a.len;
            for i in 0..n {
                a.iters[i] = [0, 0, 1, 7][r.random_range(0..4)];
                a.hi[i] = a.t[i] + [1e-6, 0.5, 2.0][r.random_range(0..3)];
            }
            (b.iters, b.hi) = (a.iters.clone(), a.hi.clone());
            let mut dist: Vec<f32> = (0..n.next_multiple_of(LANES))
                .map(|_| match r.random_range(0..8) {
                    0 => f32::NAN,
                    1 => 0.0,
                    2 => -r.random::<f32>(),
                    3 => 1e-6 * r.random::<f32>(),
                    4 => 3.0,
                    _ => r.random(),
                })
                .collect();
            for step in 0..3 {
                let eye = [0.5, -1.0, 2.0];
                let la = advance(&mut a, &dist, 1e-5, 0.9, eye);
                let lb = advance_lanes(&mut b, &dist, 1e-5, 0.9, eye);
                assert_eq!((columns(&a), la), (columns(&b), lb), "step {step}");
                dist.iter_mut().for_each(|d| *d *= -0.5);
            }
        }
    }

    /// Finished rays report as the tracer's module docs say: a hit its t, a bisection cut short its bracket's near
    /// end, anything else a miss; hits carry their start-side distance, and every finished ray its iterations.
    #[test]
    fn finished_rays_report_t_by_state() {
        let mut rays = Rays::default();
        rays.reset(4);
        let fresh = Fresh { px: std::array::from_fn(|l| l as u32), ..Fresh::default() };
        rays.append(0b1111, &fresh, 0);
        rays.state[..4].copy_from_slice(&[HIT, BISECT, MISS, MARCH]);
        rays.iters[..4].copy_from_slice(&[5, 6, 7, 8]);
        rays.t[..4].copy_from_slice(&[1.0, 2.0, 3.0, 4.0]);
        rays.lo[..4].copy_from_slice(&[0.5, 1.5, 2.5, 3.5]);
        rays.last[..4].copy_from_slice(&[1e-6, 0.1, 0.2, 0.3]);
        let (mut hits, mut done) = (Hits::default(), Done::default());
        rays.compact(false, &mut hits, &mut done);
        assert_eq!((rays.len, hits.len), (2, 1), "the bisecting and the marching ray stay");
        assert_eq!((&done.px[..done.len], &done.iters[..done.len]), (&[0, 2][..], &[5, 7][..]));
        rays.compact(true, &mut hits, &mut done);
        assert_eq!(&hits.pixel[..hits.len], &[0, 1]);
        assert_eq!(&hits.t[..hits.len], &[1.0, 1.5]);
        assert_eq!(hits.dist[0], 1e-6);
        assert!(hits.dist[1].is_nan());
        assert_eq!((&done.px[..done.len], &done.iters[..done.len]), (&[0, 2, 1, 3][..], &[5, 7, 6, 8][..]));
    }
}
