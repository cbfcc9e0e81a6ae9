//! A two-level grid over a field's bounds that marks the cells which cannot hold its surface, with a conservative
//! distance bound for points in them: what empty-space skipping needs to answer most of a sphere tracer's queries
//! without evaluating the field.
//!
//! **Samples and bounds.** The coarse level samples the field once at every cell centre `c`. If the field has
//! Lipschitz constant `L`, no zero lies within `r = |d(c)| / L` of `c`, so from any point `p` the surface is at
//! least `r - |p - c|` away. A cell is **empty** when `r > (1 + margin) h`, `h` its half diagonal; its points then
//! get the bound `sign(d(c)) (r - |p - c|)`, which inside the cell is at least `margin h`, so a ray never stops in
//! one. The field's sign is constant over an empty cell (it has no zero there), so the bound's sign is the field's.
//!
//! **Finer level.** Every coarse cell that is not empty is split into `subdivision^3` subcells, sampled and tested
//! the same way at their own scale, so the band of cells left to the field is a few fine cells thick instead of a
//! few coarse ones (the band is where the field is evaluated, and a trained network's flat regions make it wide).
//!
//! **Distance transform.** All of the surface lies in the fine cells left to the field, so the distance from a
//! point to the nearest of them bounds its distance to the surface too. The grid takes the exact Euclidean
//! distance transform from every fine cell centre to the nearest such centre (less a fine half diagonal, for the
//! cell's box), and every empty cell, fine or coarse, keeps the larger of that and its own radius. A split cell
//! whose fine cells are all empty holds no surface and becomes empty at the coarse level when its clearance
//! allows. Far from the surface the transform is close to the true distance whatever `L` is, so a ray crosses
//! empty space in one or two steps.
//!
//! **Slopes.** `L` is measured, not proven: `safety` times the steepest secant between neighbouring coarse cell
//! centres (the slope at the grid's own scale, which is the scale the bound extrapolates over) or any steeper
//! gradient the caller measured elsewhere; `safety` covers slopes steeper than those between samples. Each cell
//! (at either level) also has a local slope, the steepest secant to its 26 neighbours: times `safety` it bounds
//! the field over the 3 x 3 x 3 block around the cell, so `r` is also at least `min(|d(c)| / (safety local), 1.5
//! cells)`. Trained networks are flat in places (slopes of 0.2 - 0.5), where the local radius is what makes cells
//! empty. In the fine cells left to the field its value is scaled by the inverse local slope
//! ([`OccupancyGrid::field_scale`]) so the tracer's steps there are not shortened by the same flatness.

use nsr_sdf::{Aabb, Points, Sdf, Vec3};

/// The most a cell's slope may lengthen the field's own step: slopes measured below `1 / MAX_SCALE` are taken as
/// that (a flat plateau's secants say little about how steep it gets between samples). 8: on the 90 s bunny with
/// the single 48-cell level, 4 (on 1.25 x the slope) left 17 rays of a 64 x 64 view without a hit where the mesh
/// has one, 8 left 4 and 16 left 3 (the reference test's hit points agree to 1e-5 at all three).
pub const MAX_SCALE: f32 = 8.0;

/// The default [`GridSettings::overstep`]: the reference trace's sampling step (`tests/neural_trace.rs`), so the
/// surface the grid's answers may step over (thinner than this along a ray) is surface the reference cannot see
/// either. Measured on the 90 s bunny over the 20 turntable views at 64 x 64: without it 27 rays ran out of the 64
/// iterations where the network has a crossing (holes, off the silhouette's edge in several views); they graze the
/// surface for long stretches where the network is flat along the ray at 1e-4 - 2e-3, or skim the band of cells
/// left to the field at ~0.01. Raising only the field's answers to at least 1e-3 / 2e-3 / 4e-3 left 27 / 18 / 6
/// such holes, adding 4e-3 to every answer left none (4 rays still run out, all true misses) and needs the fewest
/// network evaluations (172k per 256 x 256 frame, against 180k for the 1e-3 floor and 148k with no overstep, which
/// finds fewer hits).
pub const OVERSTEP: f32 = 4e-3;

/// Fine-level points per field call while building (bounds the field's scratch memory, ~7 MiB for a 27-wide
/// encoding).
const BUILD_CHUNK: usize = 1 << 16;

/// How the grid is laid out and how much margin its emptiness test keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSettings {
    /// Coarse cells along the longest side of the bounds (cells are cubes; the other sides get as many as fit).
    pub resolution: usize,
    /// Fine cells per coarse cell along each axis (1: no finer level).
    pub subdivision: usize,
    /// Factor (>= 1) on the measured Lipschitz constant.
    pub safety: f32,
    /// The least distance bound (> 0) in an empty cell, in half diagonals: how thick the band of cells left to the
    /// field is beyond the cells the surface passes through.
    pub margin: f32,
    /// How much longer than its estimate every answer of a [`SkippingSdf`](super::SkippingSdf) is, in distance
    /// units (`OccupancyGrid::lengthen`): a step may pass the surface by this much, which the tracer's sign test
    /// catches and bisects, so rays that graze the surface cross it or pass it instead of crawling along it.
    pub overstep: f32,
}

impl Default for GridSettings {
    /// 48 x 3: on the bunny (bounds ~1.9 across) a coarse cell is 0.04 wide and about 16% of them are split, a
    /// fine cell 0.013; the build (48^3 + 27 per split cell network evaluations) costs a few frames once per
    /// network. Safety 1.25: a zero can hide in an empty cell only where the slope is a quarter steeper than any
    /// measured. Margin 0.5: a ray steps at least a quarter of a cell at a time through empty cells.
    fn default() -> Self {
        Self { resolution: 48, subdivision: 3, safety: 1.25, margin: 0.5, overstep: OVERSTEP }
    }
}

/// What the grid says about a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Answer {
    /// The point lies in an empty cell: a signed lower bound on the distance to the surface, with the field's sign.
    Bound(f32),
    /// The field must answer (a cell that may hold surface, outside the grid, NaN); its value times `scale` (>= 1)
    /// is the step estimate there.
    Field {
        /// [`OccupancyGrid::field_scale`] at the point.
        scale: f32,
    },
}

/// The grid: per coarse cell, the signed radius of the ball around its centre that holds no surface, or NaN where
/// the finer level decides; per fine cell of the split coarse cells, the same and the field scale.
#[derive(Clone, Debug)]
pub struct OccupancyGrid {
    /// Corner of cell (0, 0, 0).
    origin: Vec3,
    /// Coarse cell side.
    cell: f32,
    /// Coarse cells per axis.
    dims: [usize; 3],
    /// Fine cells per coarse cell and axis.
    sub: usize,
    /// Coarse cells, x fastest, then y, then z.
    radius: Vec<f32>,
    /// Per coarse cell, the index of its block of `sub^3` fine cells (`u32::MAX` for none).
    block: Vec<u32>,
    /// Fine cells by block, x fastest within a block: the signed empty radius or NaN.
    fine_radius: Vec<f32>,
    /// Per fine cell, the factor on the field's value that makes it a distance estimate by the cell's local slope.
    fine_scale: Vec<f32>,
    lipschitz: f32,
    overstep: f32,
}

/// Index of `(i, j, k)` in an x-fastest array of `dims`.
#[inline]
fn flat(dims: [usize; 3], i: usize, j: usize, k: usize) -> usize {
    (k * dims[1] + j) * dims[0] + i
}

/// Centres of an x-fastest `dims` lattice of cells of side `cell` from `origin`, as coordinate columns.
fn centres(origin: Vec3, cell: f32, cells: impl Iterator<Item = [usize; 3]>) -> [Vec<f32>; 3] {
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for c in cells {
        for a in 0..3 {
            out[a].push(origin[a] + (c[a] as f32 + 0.5) * cell);
        }
    }
    out
}

/// The field at the given coordinate columns, in chunks of [`BUILD_CHUNK`].
fn sample<S: Sdf + ?Sized>(field: &S, [x, y, z]: &[Vec<f32>; 3]) -> Vec<f32> {
    let mut d = vec![0.0; x.len()];
    for s in (0..x.len()).step_by(BUILD_CHUNK) {
        let e = (s + BUILD_CHUNK).min(x.len());
        field.distance_batch(Points::new(&x[s..e], &y[s..e], &z[s..e]), &mut d[s..e]);
    }
    d
}

/// The signed empty radius of a cell of half diagonal `half_diag` and side `cell` whose centre sample is `v` with
/// local slope `slope`, or NaN when the cell may hold surface.
fn empty_radius(v: f32, slope: f32, lipschitz: f32, cell: f32, settings: &GridSettings) -> f32 {
    let half_diag = 0.5 * 3f32.sqrt() * cell;
    // The global constant bounds the whole ball of radius |d| / L; the cell's own slope (times the safety factor)
    // only the 3 x 3 x 3 block around it, whose inscribed ball has radius 1.5 cells.
    let global = v.abs() / lipschitz;
    let near = (v.abs() / (settings.safety * slope)).min(1.5 * cell);
    let r = global.max(near).copysign(v);
    // NaN and infinite samples say nothing about their cell: keep it for the field to answer.
    if r.is_finite() && r.abs() > (1.0 + settings.margin) * half_diag { r } else { f32::NAN }
}

impl OccupancyGrid {
    /// Samples `field` at the coarse cell centres of a grid over `bounds`, then at the fine cell centres of every
    /// coarse cell that is not empty. `lipschitz` is a slope the caller measured (0 when none); the grid uses the
    /// larger of it and its own steepest coarse secant.
    ///
    /// # Panics
    /// If `bounds` is empty or not finite, `resolution` or `subdivision` is 0, `safety < 1` or `margin <= 0`.
    pub fn build<S: Sdf + ?Sized>(field: &S, bounds: Aabb, settings: GridSettings, lipschitz: f32) -> Self {
        assert!(bounds.is_finite() && !bounds.is_empty(), "occupancy grid: bounds must be a finite box");
        assert!(settings.resolution > 0, "occupancy grid: resolution must be > 0");
        assert!(settings.subdivision > 0, "occupancy grid: subdivision must be > 0");
        assert!(settings.safety >= 1.0, "occupancy grid: safety must be >= 1");
        assert!(settings.margin > 0.0, "occupancy grid: margin must be > 0");
        assert!(settings.overstep >= 0.0, "occupancy grid: overstep must be >= 0");
        let extent = bounds.max - bounds.min;
        let cell = extent.max() / settings.resolution as f32;
        let dims = [0, 1, 2].map(|a| ((extent[a] / cell).ceil() as usize).max(1));
        // Centre the cells on the box (the rounded-up sides overhang it equally).
        let size = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) * cell;
        let origin = bounds.center() - size * 0.5;
        let all = |dims: [usize; 3]| {
            (0..dims[2]).flat_map(move |k| (0..dims[1]).flat_map(move |j| (0..dims[0]).map(move |i| [i, j, k])))
        };
        let d = sample(field, &centres(origin, cell, all(dims)));
        let lipschitz = settings.safety * lipschitz.max(max_secant(&d, dims, cell));
        let local = local_slopes(dims, cell, |i, j, k| Some(d[flat(dims, i, j, k)]));
        let mut radius: Vec<f32> =
            d.iter().zip(&local).map(|(&v, &s)| empty_radius(v, s, lipschitz, cell, &settings)).collect();

        // The finer level in every coarse cell that is not empty.
        let sub = settings.subdivision;
        let fine = cell / sub as f32;
        let per_block = sub * sub * sub;
        let mut block = vec![u32::MAX; radius.len()];
        let split: Vec<[usize; 3]> = all(dims).filter(|&[i, j, k]| radius[flat(dims, i, j, k)].is_nan()).collect();
        for (b, &[i, j, k]) in split.iter().enumerate() {
            block[flat(dims, i, j, k)] = b as u32;
        }
        // Fine lattice indices of the split cells' fine cells, block by block, x fastest within a block: the order
        // of `fd`, `fine_local`, `fine_radius` and `fine_scale`.
        let fine_cells = || {
            split
                .iter()
                .flat_map(move |&[i, j, k]| all([sub; 3]).map(move |[a, b, c]| [i * sub + a, j * sub + b, k * sub + c]))
        };
        let fd = sample(field, &centres(origin, fine, fine_cells()));
        let fine_dims = dims.map(|n| n * sub);
        // A fine sample by fine lattice index; `None` in coarse cells that were not split (their neighbours'
        // secants are left out: those cells are empty, far from the surface at the coarse scale).
        let fine_at = |fi: usize, fj: usize, fk: usize| {
            let b = block[flat(dims, fi / sub, fj / sub, fk / sub)];
            (b != u32::MAX).then(|| fd[b as usize * per_block + flat([sub; 3], fi % sub, fj % sub, fk % sub)])
        };
        let fine_local: Vec<f32> = fine_cells().map(|f| local_slope_at(fine_dims, fine, f, &fine_at)).collect();
        let mut fine_radius: Vec<f32> =
            fd.iter().zip(&fine_local).map(|(&v, &s)| empty_radius(v, s, lipschitz, fine, &settings)).collect();
        // In fine cells left to the field, its value over the cell's own measured slope estimates the distance
        // there (a step past the surface is caught by the tracer's sign test and bisected); never below the
        // field's own value (the tracer's default step), at most MAX_SCALE times it.
        let fine_scale = fine_local.iter().map(|&slope| (1.0 / slope).clamp(1.0, MAX_SCALE)).collect();

        // The distance from every fine cell centre to the nearest fine cell that may hold surface, which is a
        // bound wherever the cell is empty (all of the surface lies in those cells). The exact transform is to
        // that cell's centre; its box is at most a fine half diagonal nearer.
        let half_fine = 0.5 * 3f32.sqrt() * fine;
        let mut occupied = vec![false; fine_dims.iter().product()];
        for (at, [fi, fj, fk]) in fine_cells().enumerate() {
            if fine_radius[at].is_nan() {
                occupied[flat(fine_dims, fi, fj, fk)] = true;
            }
        }
        let transform = squared_distance_transform(&occupied, fine_dims);
        let clearance = |f: usize| transform[f].sqrt() * fine - half_fine;
        for (at, [fi, fj, fk]) in fine_cells().enumerate() {
            let r = fine_radius[at];
            if !r.is_nan() {
                fine_radius[at] = r.abs().max(clearance(flat(fine_dims, fi, fj, fk))).copysign(r);
            }
        }
        // Coarse cells: the clearance of the fine cell holding the centre, less the centre's offset from it
        // (none for odd subdivisions). A split cell with no fine cell that may hold surface becomes empty when
        // that clears its half diagonal with the margin.
        let half_diag = 0.5 * 3f32.sqrt() * cell;
        let offset = if sub % 2 == 1 { 0.0 } else { half_fine };
        for [i, j, k] in all(dims) {
            let c = flat(dims, i, j, k);
            let mid = flat(fine_dims, i * sub + sub / 2, j * sub + sub / 2, k * sub + sub / 2);
            let b = block[c];
            let holds = b != u32::MAX && fine_radius[b as usize * per_block..][..per_block].iter().any(|r| r.is_nan());
            if holds || !d[c].is_finite() || d[c] == 0.0 {
                continue;
            }
            let own = if radius[c].is_nan() { 0.0 } else { radius[c].abs() };
            let r = own.max(clearance(mid) - offset);
            if r > (1.0 + settings.margin) * half_diag {
                radius[c] = r.copysign(d[c]);
            }
        }
        Self { origin, cell, dims, sub, radius, block, fine_radius, fine_scale, lipschitz, overstep: settings.overstep }
    }

    /// The Lipschitz constant the bounds assume (the measured slope times the safety factor).
    pub fn lipschitz(&self) -> f32 {
        self.lipschitz
    }

    /// `v` (a bound, or the field's value times its scale) lengthened by [`GridSettings::overstep`], keeping its
    /// sign; 0 and NaN stay as they are (a hit, a miss).
    #[inline]
    pub fn lengthen(&self, v: f32) -> f32 {
        if v == 0.0 || v.is_nan() { v } else { v + self.overstep.copysign(v) }
    }

    /// Coarse cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The share of the grid's volume (in fine cells) that may hold surface: where the field is evaluated.
    pub fn occupied_fraction(&self) -> f64 {
        let per_block = self.sub.pow(3);
        let occupied = (0..self.radius.len())
            .filter(|&c| self.radius[c].is_nan())
            .map(|c| {
                let b = self.block[c] as usize;
                self.fine_radius[b * per_block..][..per_block].iter().filter(|r| r.is_nan()).count()
            })
            .sum::<usize>();
        occupied as f64 / (self.radius.len() * per_block) as f64
    }

    /// What the grid says about `p`: a bound in empty cells, the field (with its scale) elsewhere.
    #[inline]
    pub(crate) fn answer(&self, p: Vec3) -> Answer {
        let u = (p - self.origin) / (self.cell / self.sub as f32);
        // Written so NaN coordinates fail the range test.
        if !(u.x >= 0.0 && u.y >= 0.0 && u.z >= 0.0) {
            return Answer::Field { scale: 1.0 };
        }
        let f = [u.x as usize, u.y as usize, u.z as usize];
        let c = f.map(|v| v / self.sub);
        if c[0] >= self.dims[0] || c[1] >= self.dims[1] || c[2] >= self.dims[2] {
            return Answer::Field { scale: 1.0 };
        }
        let at = flat(self.dims, c[0], c[1], c[2]);
        let r = self.radius[at];
        if !r.is_nan() {
            let centre = self.origin + Vec3::new(c[0] as f32 + 0.5, c[1] as f32 + 0.5, c[2] as f32 + 0.5) * self.cell;
            return Answer::Bound(r - r.signum() * (p - centre).norm());
        }
        let s = self.sub;
        let k = self.block[at] as usize * s * s * s + flat([s; 3], f[0] % s, f[1] % s, f[2] % s);
        let r = self.fine_radius[k];
        if r.is_nan() {
            return Answer::Field { scale: self.fine_scale[k] };
        }
        let fine = self.cell / s as f32;
        let centre = self.origin + Vec3::new(f[0] as f32 + 0.5, f[1] as f32 + 0.5, f[2] as f32 + 0.5) * fine;
        Answer::Bound(r - r.signum() * (p - centre).norm())
    }

    /// The conservative signed distance bound at `p` when `p` lies in an empty cell; `None` where the field itself
    /// must answer (possibly occupied cells, outside the grid, NaN).
    #[inline]
    pub fn bound(&self, p: Vec3) -> Option<f32> {
        match self.answer(p) {
            Answer::Bound(b) => Some(b),
            Answer::Field { .. } => None,
        }
    }

    /// The factor to apply to the field's value at `p` where [`OccupancyGrid::bound`] gives none: `1 / local
    /// slope` of its fine cell, clamped to `1 ..= MAX_SCALE` (1 outside the grid and in empty cells). Fields
    /// trained with a weak eikonal term underestimate distances (slopes of 0.3 - 0.7 are common), so this
    /// lengthens the steps near the surface.
    #[inline]
    pub fn field_scale(&self, p: Vec3) -> f32 {
        match self.answer(p) {
            Answer::Bound(_) => 1.0,
            Answer::Field { scale } => scale,
        }
    }
}

/// Per coarse sample, the steepest secant to its 26 neighbours (see [`local_slope_at`]).
fn local_slopes(dims: [usize; 3], cell: f32, value: impl Fn(usize, usize, usize) -> Option<f32>) -> Vec<f32> {
    let mut out = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                out.push(local_slope_at(dims, cell, [i, j, k], &value));
            }
        }
    }
    out
}

/// The steepest secant `|d_a - d_b| / |a - b|` from the sample at `at` to its 26 neighbours on a lattice of
/// `dims` samples `cell` apart (neighbours `value` has no sample for are left out); infinite where a secant is NaN
/// (a sample not finite), so such cells get no local bound.
fn local_slope_at(
    dims: [usize; 3],
    cell: f32,
    [i, j, k]: [usize; 3],
    value: &impl Fn(usize, usize, usize) -> Option<f32>,
) -> f32 {
    let Some(c) = value(i, j, k) else { return f32::INFINITY };
    let mut worst = 0.0f32;
    for dk in -1i64..=1 {
        for dj in -1i64..=1 {
            for di in -1i64..=1 {
                let (ni, nj, nk) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
                let inside = (0..dims[0] as i64).contains(&ni)
                    && (0..dims[1] as i64).contains(&nj)
                    && (0..dims[2] as i64).contains(&nk);
                if (di, dj, dk) == (0, 0, 0) || !inside {
                    continue;
                }
                let Some(v) = value(ni as usize, nj as usize, nk as usize) else { continue };
                let len = ((di * di + dj * dj + dk * dk) as f32).sqrt() * cell;
                let s = (v - c).abs() / len;
                worst = if s.is_nan() { f32::INFINITY } else { worst.max(s) };
            }
        }
    }
    worst
}

/// Squared distances used for "no occupied cell at all": larger than any squared distance on a grid (its
/// square root, ~3e5 cells, is far beyond any grid), small enough to keep the envelope arithmetic finite.
const FAR: f32 = 1e11;

/// Per cell, the squared Euclidean distance (in cells) from its centre to the nearest `occupied` cell's centre
/// (0 in occupied cells, infinite when none is). Felzenszwalb and Huttenlocher's separable transform: along each
/// axis in turn, the lower envelope of the parabolas `(p - q)^2 + f(q)`, linear in the line's length.
fn squared_distance_transform(occupied: &[bool], dims: [usize; 3]) -> Vec<f32> {
    let mut g: Vec<f32> = occupied.iter().map(|&o| if o { 0.0 } else { FAR }).collect();
    let strides = [1, dims[0], dims[0] * dims[1]];
    let (mut line, mut out, mut apex, mut from) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for axis in 0..3 {
        let n = dims[axis];
        let others: Vec<usize> = (0..3).filter(|&a| a != axis).collect();
        for u in 0..dims[others[0]] {
            for v in 0..dims[others[1]] {
                let base = u * strides[others[0]] + v * strides[others[1]];
                line.clear();
                line.extend((0..n).map(|q| g[base + q * strides[axis]]));
                out.resize(n, 0.0);
                envelope_1d(&line, &mut out, &mut apex, &mut from);
                for (p, &o) in out.iter().enumerate() {
                    g[base + p * strides[axis]] = o;
                }
            }
        }
    }
    g.iter().map(|&v| if v >= 0.5 * FAR { f32::INFINITY } else { v }).collect()
}

/// `out[p] = min_q (p - q)^2 + f[q]`: the parabolas' lower envelope, `apex` the parabolas kept and `from` where
/// each starts to be the lowest.
fn envelope_1d(f: &[f32], out: &mut [f32], apex: &mut Vec<usize>, from: &mut Vec<f32>) {
    let n = f.len();
    apex.clear();
    from.clear();
    // Where the parabolas from q and r (q > r) cross.
    let cross = |q: usize, r: usize| {
        let (qf, rf) = (q as f32, r as f32);
        ((f[q] + qf * qf) - (f[r] + rf * rf)) / (2.0 * (qf - rf))
    };
    for q in 0..n {
        while let Some(&r) = apex.last() {
            if cross(q, r) <= *from.last().expect("one start per apex") {
                apex.pop();
                from.pop();
            } else {
                break;
            }
        }
        let start = apex.last().map_or(f32::NEG_INFINITY, |&r| cross(q, r));
        apex.push(q);
        from.push(start);
    }
    let mut k = 0;
    for (p, o) in out.iter_mut().enumerate() {
        while k + 1 < apex.len() && from[k + 1] <= p as f32 {
            k += 1;
        }
        let dq = p as f32 - apex[k] as f32;
        *o = dq * dq + f[apex[k]];
    }
}

/// The largest `|d_a - d_b| / cell` over neighbouring samples along each axis (finite samples only).
fn max_secant(d: &[f32], dims: [usize; 3], cell: f32) -> f32 {
    let strides = [1, dims[0], dims[0] * dims[1]];
    let mut worst = 0.0f32;
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let at = flat(dims, i, j, k);
                for (axis, idx) in [i, j, k].into_iter().enumerate() {
                    if idx + 1 < dims[axis] {
                        let s = (d[at + strides[axis]] - d[at]).abs() / cell;
                        if s.is_finite() {
                            worst = worst.max(s);
                        }
                    }
                }
            }
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_sdf::primitives::Sphere;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    fn sphere() -> Sphere {
        Sphere { center: Vec3::new(0.1, -0.2, 0.05), radius: 0.6 }
    }

    impl OccupancyGrid {
        fn inside(&self, p: Vec3) -> bool {
            let size = Vec3::new(self.dims[0] as f32, self.dims[1] as f32, self.dims[2] as f32) * self.cell;
            (0..3).all(|a| p[a] >= self.origin[a] && p[a] < self.origin[a] + size[a])
        }
    }

    /// Half diagonals of the coarse and the fine cells.
    fn half_diagonals(grid: &OccupancyGrid) -> (f32, f32) {
        let h = 0.5 * 3f32.sqrt() * grid.cell;
        (h, h / grid.sub as f32)
    }

    #[test]
    fn bounds_never_exceed_the_distance_and_keep_its_sign() {
        let s = sphere();
        for subdivision in [1, 3] {
            let settings = GridSettings { resolution: 16, subdivision, ..GridSettings::default() };
            let grid = OccupancyGrid::build(&s, s.bounds().padded(0.3), settings, 0.0);
            // The secant slope of an exact distance is at most 1 and close to it along the axes away from the
            // centre, so with the safety factor the assumed constant is above the true one (1).
            let measured = grid.lipschitz() / settings.safety;
            assert!((0.9..=1.0 + 1e-5).contains(&measured), "L = {measured}");
            let occupied = grid.occupied_fraction();
            assert!(occupied > 0.0 && occupied < 0.5, "occupied {occupied}");
            let mut rng = Pcg64::seed_from_u64(3);
            let mut answered = 0;
            let (_, h) = half_diagonals(&grid);
            for _ in 0..20000 {
                let p = Vec3::from_fn(|_, _| rng.random_range(-1.2f32..1.2));
                let d = s.distance(p);
                match grid.answer(p) {
                    Answer::Bound(b) => {
                        answered += 1;
                        // A lower bound on |d| with d's sign; 1e-6 is f32 rounding of values ~1.
                        assert!(b * d > 0.0 && b.abs() <= d.abs() + 1e-6, "bound {b} vs distance {d} at {p:?}");
                        // Inside an empty cell the bound is at least `margin` half diagonals (of a fine cell at
                        // least).
                        assert!(b.abs() >= settings.margin * h - 1e-6);
                    }
                    Answer::Field { scale } if grid.inside(p) => {
                        assert!((1.0..=MAX_SCALE).contains(&scale));
                        // Unanswered points inside the grid lie in fine cells near the surface: their centre
                        // within (1 + margin) h L of it, and the point a further half diagonal away.
                        assert!(d.abs() <= (1.0 + settings.margin) * h * grid.lipschitz() + h + 1e-6, "{d} at {p:?}");
                    }
                    Answer::Field { scale } => assert_eq!(scale, 1.0, "outside the grid"),
                }
            }
            assert!(answered > 5000, "{answered} answered");
        }
    }

    #[test]
    fn the_finer_level_thins_the_band_left_to_the_field() {
        let s = sphere();
        let grid = |subdivision| {
            let settings = GridSettings { resolution: 16, subdivision, ..GridSettings::default() };
            OccupancyGrid::build(&s, s.bounds().padded(0.3), settings, 0.0).occupied_fraction()
        };
        // The band's thickness scales with the cell, so thirds of cells leave about a third of the volume.
        let (one, three) = (grid(1), grid(3));
        assert!(three < 0.5 * one, "split {three} vs single {one}");
    }

    #[test]
    fn the_distance_transform_bounds_far_points_nearly_by_their_distance() {
        // A loose measured slope (3, so |d| / L is a fifth of the distance after the safety factor): far from the
        // surface the distance to the active cells is what bounds the steps.
        let s = sphere();
        let settings = GridSettings { resolution: 24, ..GridSettings::default() };
        let grid = OccupancyGrid::build(&s, s.bounds().padded(0.6), settings, 3.0);
        let (h, hf) = half_diagonals(&grid);
        let mut rng = Pcg64::seed_from_u64(4);
        let mut far = 0;
        for _ in 0..5000 {
            let p = Vec3::from_fn(|_, _| rng.random_range(-1.3f32..1.3));
            let (d, Some(b)) = (s.distance(p), grid.bound(p)) else { continue };
            assert!(b.abs() <= d.abs() + 1e-6);
            if d.abs() > 0.4 {
                far += 1;
                // The fine cells left to the field have their centre within (1 + margin) hf L of the surface (see
                // the test above), so the clearance of a cell centre c is at least its distance to the surface
                // less that and a fine half diagonal; the bound at p is the clearance less |p - c| <= h, and
                // |p - c| also separates the two distances to the surface.
                let slack = 2.0 * h + (1.0 + settings.margin) * hf * grid.lipschitz() + hf;
                assert!(b.abs() >= d.abs() - slack, "bound {b} at distance {d}");
            }
        }
        assert!(far > 500, "{far} far points");
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let dims = [7, 5, 4];
        let mut rng = Pcg64::seed_from_u64(6);
        let occupied: Vec<bool> = (0..140).map(|_| rng.random_range(0.0..1.0) < 0.08).collect();
        let t = squared_distance_transform(&occupied, dims);
        for k in 0..4 {
            for j in 0..5 {
                for i in 0..7 {
                    let mut want = f32::INFINITY;
                    for (c, _) in occupied.iter().enumerate().filter(|(_, o)| **o) {
                        let (ci, cj, ck) = (c % 7, c / 7 % 5, c / 35);
                        let sq = |a: usize, b: usize| (a.abs_diff(b) as f32).powi(2);
                        want = want.min(sq(i, ci) + sq(j, cj) + sq(k, ck));
                    }
                    // Integer squared distances below 2^24 are exact in f32.
                    assert_eq!(t[flat(dims, i, j, k)], want, "({i}, {j}, {k})");
                }
            }
        }
        assert!(squared_distance_transform(&[false; 8], [2, 2, 2]).iter().all(|v| v.is_infinite()));
    }

    #[test]
    fn outside_and_nan_points_go_to_the_field() {
        let s = sphere();
        let grid = OccupancyGrid::build(&s, s.bounds(), GridSettings::default(), 0.0);
        for p in [Vec3::new(5.0, 0.0, 0.0), Vec3::new(-5.0, 0.0, 0.0), Vec3::new(f32::NAN, 0.0, 0.0)] {
            assert_eq!(grid.answer(p), Answer::Field { scale: 1.0 });
        }
    }

    #[test]
    fn a_measured_slope_above_the_secants_is_kept() {
        let s = sphere();
        let settings = GridSettings { resolution: 8, ..GridSettings::default() };
        let grid = OccupancyGrid::build(&s, s.bounds(), settings, 3.0);
        assert_eq!(grid.lipschitz(), 3.0 * settings.safety);
    }
}
