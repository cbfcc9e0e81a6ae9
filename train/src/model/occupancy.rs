//! A coarse grid over a field's bounds that marks the cells which cannot hold its surface, with a conservative
//! distance bound for points in them: what empty-space skipping needs to answer most of a sphere tracer's queries
//! without evaluating the field.
//!
//! The grid samples the field once at every cell centre `c`. If the field has Lipschitz constant `L`, no zero lies
//! within `r = |d(c)| / L` of `c`, so from any point `p` the surface is at least `r - |p - c|` away. A cell is
//! **empty** when `r > (1 + margin) h`, `h` its half diagonal; its points then get the bound
//! `sign(d(c)) (r - |p - c|)`, which inside the cell is at least `margin h`, so a ray crosses an empty cell in a
//! few steps and never stops in one. The field's sign is constant over an empty cell (it has no zero there), so
//! the bound's sign is the field's.
//!
//! `L` is measured, not proven: `safety` times the steepest secant between neighbouring cell centres (the slope
//! at the grid's own scale, which is the scale the bound extrapolates over) or any steeper gradient the caller
//! measured elsewhere; `safety` covers slopes steeper than those between samples. Each cell also has a local slope,
//! the steepest secant to its 26 neighbours: times `safety` it bounds the field over the 3 x 3 x 3 block around the
//! cell, so `r` is also at least `min(|d(c)| / (safety local), 1.5 cells)`. Trained networks are flat in places
//! (slopes of 0.2 - 0.5), where the local radius is what makes cells empty. In the cells left to the field, its
//! value is scaled by the inverse local slope ([`OccupancyGrid::field_scale`]) so the tracer's steps there are
//! not shortened by the same flatness.

use nsr_sdf::{Aabb, Points, Sdf, Vec3};

/// The most a cell's slope may lengthen the field's own step: slopes measured below `1 / MAX_SCALE` are taken as
/// that (a flat plateau's secants say little about how steep it gets between samples). 8: on the 90 s bunny, 4 (on
/// 1.25 x the slope) left 17 rays of a 64 x 64 view without a hit where the mesh has one, 8 left 4 and 16 left 3 (the reference
/// test's hit points agree to 1e-5 at all three).
pub const MAX_SCALE: f32 = 8.0;

/// How the grid is laid out and how much margin its emptiness test keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSettings {
    /// Cells along the longest side of the bounds (cells are cubes; the other sides get as many as fit).
    pub resolution: usize,
    /// Factor (>= 1) on the measured Lipschitz constant.
    pub safety: f32,
    /// The least distance bound (> 0) in an empty cell, in half diagonals: how thick the band of cells left to the
    /// field is beyond the cells the surface passes through.
    pub margin: f32,
}

impl Default for GridSettings {
    /// 48 cells: on the bunny (bounds ~1.9 across) a cell is 0.04 wide and about 16% of them are left to the
    /// network; the build (48^3 evaluations, ~0.4 s on 2 loaded cores) costs a fraction of a frame, while 64 cells
    /// saved 8% of the frame's network evaluations for 3x the build (measured on the 90 s bunny). Safety 1.25: a zero can hide in an empty cell only where the slope is a quarter steeper than any
    /// measured. Margin 0.5: a ray steps at least a quarter of a cell at a time through empty cells, so crossing
    /// the band's neighbourhood costs a few of the tracer's iterations, not dozens.
    fn default() -> Self {
        Self { resolution: 48, safety: 1.25, margin: 0.5 }
    }
}

/// The grid: per cell, the signed radius `d(c) / L` of the ball around its centre that holds no surface, or NaN
/// where the cell may hold surface.
#[derive(Clone, Debug)]
pub struct OccupancyGrid {
    /// Corner of cell (0, 0, 0).
    origin: Vec3,
    /// Cell side.
    cell: f32,
    /// Cells per axis.
    dims: [usize; 3],
    /// x fastest, then y, then z.
    radius: Vec<f32>,
    /// Per cell, the factor on the field's value that makes it a distance bound by the cell's local slope.
    scale: Vec<f32>,
    lipschitz: f32,
}

impl OccupancyGrid {
    /// Samples `field` at the cell centres of a grid over `bounds`. `lipschitz` is a slope the caller measured (0
    /// when none); the grid uses the larger of it and its own steepest secant.
    ///
    /// # Panics
    /// If `bounds` is empty or not finite, `resolution` is 0, `safety < 1` or `margin <= 0`.
    pub fn build<S: Sdf + ?Sized>(field: &S, bounds: Aabb, settings: GridSettings, lipschitz: f32) -> Self {
        assert!(bounds.is_finite() && !bounds.is_empty(), "occupancy grid: bounds must be a finite box");
        assert!(settings.resolution > 0, "occupancy grid: resolution must be > 0");
        assert!(settings.safety >= 1.0, "occupancy grid: safety must be >= 1");
        assert!(settings.margin > 0.0, "occupancy grid: margin must be > 0");
        let extent = bounds.max - bounds.min;
        let cell = extent.max() / settings.resolution as f32;
        let dims = [0, 1, 2].map(|a| ((extent[a] / cell).ceil() as usize).max(1));
        // Centre the cells on the box (the rounded-up sides overhang it equally).
        let size = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) * cell;
        let origin = bounds.center() - size * 0.5;
        let n = dims[0] * dims[1] * dims[2];
        let (mut x, mut y, mut z) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    x.push(origin.x + (i as f32 + 0.5) * cell);
                    y.push(origin.y + (j as f32 + 0.5) * cell);
                    z.push(origin.z + (k as f32 + 0.5) * cell);
                }
            }
        }
        let mut d = vec![0.0; n];
        field.distance_batch(Points::new(&x, &y, &z), &mut d);
        let lipschitz = settings.safety * lipschitz.max(max_secant(&d, dims, cell));
        let half_diag = 0.5 * 3f32.sqrt() * cell;
        let local = local_slopes(&d, dims, cell);
        let radius = d
            .iter()
            .zip(&local)
            .map(|(&v, &slope)| {
                // The global constant bounds the whole ball of radius |d| / L; the cell's own slope (times the
                // safety factor) only the 3 x 3 x 3 block around it, whose inscribed ball has radius 1.5 cells.
                let global = v.abs() / lipschitz;
                let near = (v.abs() / (settings.safety * slope)).min(1.5 * cell);
                let r = global.max(near).copysign(v);
                // NaN and infinite samples say nothing about their cell: keep it for the field to answer.
                if r.is_finite() && r.abs() > (1.0 + settings.margin) * half_diag { r } else { f32::NAN }
            })
            .collect();
        // In cells left to the field, its value over the cell's own measured slope estimates the distance there
        // (a step past the surface is caught by the tracer's sign test and bisected); never below the field's own
        // value (the tracer's default step), at most MAX_SCALE times it.
        let scale = local.iter().map(|&slope| (1.0 / slope).clamp(1.0, MAX_SCALE)).collect();
        Self { origin, cell, dims, radius, scale, lipschitz }
    }

    /// The Lipschitz constant the bounds assume (the measured slope times the safety factor).
    pub fn lipschitz(&self) -> f32 {
        self.lipschitz
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The share of cells that may hold surface.
    pub fn occupied_fraction(&self) -> f64 {
        self.radius.iter().filter(|r| r.is_nan()).count() as f64 / self.radius.len() as f64
    }

    /// The conservative signed distance bound at `p` when `p` lies in an empty cell; `None` where the field itself
    /// must answer (possibly occupied cells, outside the grid, NaN).
    #[inline]
    pub fn bound(&self, p: Vec3) -> Option<f32> {
        let (cell, c) = self.cell_of(p)?;
        let r = self.radius[cell];
        if r.is_nan() {
            return None;
        }
        Some(r - r.signum() * (p - c).norm())
    }

    /// The factor to apply to the field's value at `p` where [`OccupancyGrid::bound`] gives none: `1 / local
    /// slope`, clamped to `1 ..= MAX_SCALE` (1 outside the grid). Fields trained with a weak eikonal term
    /// underestimate distances (slopes of 0.3 - 0.7 are common), so this lengthens the steps near the surface.
    #[inline]
    pub fn field_scale(&self, p: Vec3) -> f32 {
        self.cell_of(p).map_or(1.0, |(cell, _)| self.scale[cell])
    }

    /// The index and centre of the cell holding `p`, `None` outside the grid (or for NaN).
    #[inline]
    fn cell_of(&self, p: Vec3) -> Option<(usize, Vec3)> {
        let u = (p - self.origin) / self.cell;
        // Written so NaN coordinates fail the range test.
        if !(u.x >= 0.0 && u.y >= 0.0 && u.z >= 0.0) {
            return None;
        }
        let (i, j, k) = (u.x as usize, u.y as usize, u.z as usize);
        if i >= self.dims[0] || j >= self.dims[1] || k >= self.dims[2] {
            return None;
        }
        let c = self.origin + Vec3::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * self.cell;
        Some(((k * self.dims[1] + j) * self.dims[0] + i, c))
    }
}

/// Per sample, the steepest secant to its 26 neighbours (`|d_a - d_b| / |a - b|`); infinite where a neighbour is
/// not finite, so such cells get no local bound.
fn local_slopes(d: &[f32], dims: [usize; 3], cell: f32) -> Vec<f32> {
    let mut out = vec![0.0f32; d.len()];
    let at = |i: usize, j: usize, k: usize| (k * dims[1] + j) * dims[0] + i;
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let c = d[at(i, j, k)];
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
                            let len = ((di * di + dj * dj + dk * dk) as f32).sqrt() * cell;
                            let s = (d[at(ni as usize, nj as usize, nk as usize)] - c).abs() / len;
                            worst = if s.is_nan() { f32::INFINITY } else { worst.max(s) };
                        }
                    }
                }
                out[at(i, j, k)] = worst;
            }
        }
    }
    out
}

/// The largest `|d_a - d_b| / cell` over neighbouring samples along each axis (finite samples only).
fn max_secant(d: &[f32], dims: [usize; 3], cell: f32) -> f32 {
    let strides = [1, dims[0], dims[0] * dims[1]];
    let mut worst = 0.0f32;
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let at = (k * dims[1] + j) * dims[0] + i;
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

    #[test]
    fn bounds_never_exceed_the_distance_and_keep_its_sign() {
        let s = sphere();
        let settings = GridSettings { resolution: 16, ..GridSettings::default() };
        let grid = OccupancyGrid::build(&s, s.bounds().padded(0.3), settings, 0.0);
        // The secant slope of an exact distance is at most 1 and close to it along the axes away from the centre,
        // so with the safety factor the assumed constant is above the true one (1).
        let measured = grid.lipschitz() / settings.safety;
        assert!((0.9..=1.0 + 1e-5).contains(&measured), "L = {measured}");
        let occupied = grid.occupied_fraction();
        assert!(occupied > 0.0 && occupied < 0.5, "occupied {occupied}");
        let mut rng = Pcg64::seed_from_u64(3);
        let mut answered = 0;
        let h = 0.5 * 3f32.sqrt() * grid.cell;
        for _ in 0..20000 {
            let p = Vec3::from_fn(|_, _| rng.random_range(-1.2f32..1.2));
            let d = s.distance(p);
            if let Some(b) = grid.bound(p) {
                answered += 1;
                // A lower bound on |d| with d's sign; 1e-6 is f32 rounding of values ~1.
                assert!(b * d > 0.0 && b.abs() <= d.abs() + 1e-6, "bound {b} vs distance {d} at {p:?}");
                // Inside an empty cell the bound is at least `margin` half diagonals.
                assert!(b.abs() >= settings.margin * h - 1e-6);
            } else if grid.cell_of(p).is_some() {
                // Unanswered points inside the grid lie in cells near the surface: their centre within
                // (1 + margin) h L of it, and the point a further half diagonal away.
                assert!(d.abs() <= (1.0 + settings.margin) * h * grid.lipschitz() + h + 1e-6, "{d} at {p:?}");
            }
        }
        assert!(answered > 5000, "{answered} answered");
    }

    #[test]
    fn outside_and_nan_points_go_to_the_field() {
        let s = sphere();
        let grid = OccupancyGrid::build(&s, s.bounds(), GridSettings::default(), 0.0);
        assert_eq!(grid.bound(Vec3::new(5.0, 0.0, 0.0)), None);
        assert_eq!(grid.bound(Vec3::new(-5.0, 0.0, 0.0)), None);
        assert_eq!(grid.bound(Vec3::new(f32::NAN, 0.0, 0.0)), None);
    }

    #[test]
    fn a_measured_slope_above_the_secants_is_kept() {
        let s = sphere();
        let settings = GridSettings { resolution: 8, ..GridSettings::default() };
        let grid = OccupancyGrid::build(&s, s.bounds(), settings, 3.0);
        assert_eq!(grid.lipschitz(), 3.0 * settings.safety);
    }
}
