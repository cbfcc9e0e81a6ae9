//! The multiresolution hash encoding (Müller et al. 2022, instant-NGP): `levels` grids over a box, from
//! `base_resolution` cells along each side growing by `growth` per level; each grid corner owns `features`
//! learned numbers in one table block per level (a corner's own row while the level's corners fit the block,
//! a spatial hash of its integer coordinates after that), and a point's encoding is the trilinear blend of its
//! cell's 8 corners, level after level.
//!
//! The encoding is linear in the table, so its derivatives with respect to the table are the blend's adjoint
//! (`nsr_autodiff::Blend`); its gradient with respect to the point uses the derivatives of the same 8 weights
//! (no extra lookups), which is what normals and the eikonal term need.

use nsr_autodiff::ndarray::parallel::prelude::*;
use nsr_autodiff::ndarray::{Array2, ArrayView2, ArrayViewMut2, Axis};
use nsr_autodiff::{Blend, Interpolator, Real, Var};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Points encoded together, level after level (a level's table block is read by all of them in turn).
const ENCODE_BLOCK: usize = 512;

/// Corners blended per level.
const CORNERS: usize = 8;

/// One level's constants.
struct Level {
    /// Cells along each side.
    res: u64,
    /// Whether its corners fit its table block one to a row.
    dense: bool,
    /// Per axis, what a corner's coordinate is multiplied by in its row: the axis's stride when dense, else its
    /// hash prime.
    mult: [u64; 3],
    /// Cells per unit length along each axis (the slope of a corner's weight).
    scale: [f64; 3],
}

/// One level's trilinear blend for the untaped encoding: the corners of [`HashGrid::for_corners`], the weights
/// as the tape's (the product of the same f64 factors, rounded to f32), `F` features summed in f32.
struct Blend8<'a> {
    grid: &'a HashGrid,
    level: &'a Level,
    /// The level's table block, `rows x features`.
    rows: &'a [f32],
}

impl Blend8<'_> {
    /// Level `l`'s `F` features of every point, into its columns of `out` (`points x width`); `u` holds the
    /// points' unit coordinates axis by axis, padded to whole runs.
    ///
    /// In runs of [`GATHER_RUN`] points: every corner's row and weight for the whole run first
    /// ([`run_corners`], vectorised), then the blends, whose loads no longer wait behind each point's corner
    /// arithmetic (1.5-2x faster than finding and blending the corners point by point).
    fn level<const F: usize>(&self, u: &[Vec<f64>; 3], out: &mut [f32], width: usize, l: usize) {
        let level = self.level;
        let run = RunLevel {
            res: level.res as f64,
            last: (level.res - 1) as u32,
            mult: level.mult.map(|m| m as u32),
            dense: level.dense,
            mask: (self.grid.table_rows() - 1) as u32,
        };
        let mut rows = [[0u32; GATHER_RUN]; CORNERS];
        let mut weights = [[0.0f32; GATHER_RUN]; CORNERS];
        for (r, out) in out.chunks_mut(GATHER_RUN * width).enumerate() {
            let at = |a: usize| -> &[f64; GATHER_RUN] {
                u[a][r * GATHER_RUN..][..GATHER_RUN].try_into().expect("u is padded to whole runs")
            };
            run_corners([at(0), at(1), at(2)], &run, &mut rows, &mut weights);
            for (k, o) in out.chunks_exact_mut(width).enumerate() {
                let mut acc = [0.0f32; F];
                for c in 0..CORNERS {
                    let entry: &[f32; F] = self.rows[rows[c][k] as usize * F..][..F].try_into().expect("F features");
                    for f in 0..F {
                        acc[f] += weights[c][k] * entry[f];
                    }
                }
                o[l * F..][..F].copy_from_slice(&acc);
            }
        }
    }
}

/// Points whose corners are found before any of them is blended.
const GATHER_RUN: usize = 32;

/// A level's constants for [`run_corners`], rows in u32: a dense row is below the block's 2^24 rows at most,
/// and a hashed one keeps only the bits under the mask, which the low 32 bits of each product decide.
struct RunLevel {
    res: f64,
    last: u32,
    mult: [u32; 3],
    dense: bool,
    mask: u32,
}

/// The rows and trilinear weights of the 8 corners of every point of a run at one level, as
/// [`HashGrid::for_corners`] finds them (the same f64 factors, multiplied in the same order, then rounded): each
/// step over the whole run, in loops the compiler vectorises.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq", "x86_64+avx2+fma"))]
fn run_corners(
    u: [&[f64; GATHER_RUN]; 3],
    level: &RunLevel,
    rows: &mut [[u32; GATHER_RUN]; CORNERS],
    weights: &mut [[f32; GATHER_RUN]; CORNERS],
) {
    let mut cell = [[0u32; GATHER_RUN]; 3];
    let mut factor = [[[0.0f64; GATHER_RUN]; 2]; 3];
    for a in 0..3 {
        for k in 0..GATHER_RUN {
            // `u` is in [0, 1], so the cell index fits an i32 and truncation is the floor.
            let x = u[a][k] * level.res;
            let c = (x as i32 as u32).min(level.last);
            let frac = x - c as f64;
            (cell[a][k], factor[a][0][k], factor[a][1][k]) = (c, 1.0 - frac, frac);
        }
    }
    for corner in 0..CORNERS {
        let (i, j, q) = (corner & 1, (corner >> 1) & 1, corner >> 2);
        let term = |a: usize, k: usize, o: usize| (cell[a][k] + o as u32).wrapping_mul(level.mult[a]);
        if level.dense {
            for (k, row) in rows[corner].iter_mut().enumerate() {
                *row = term(0, k, i) + term(1, k, j) + term(2, k, q);
            }
        } else {
            for (k, row) in rows[corner].iter_mut().enumerate() {
                *row = (term(0, k, i) ^ term(1, k, j) ^ term(2, k, q)) & level.mask;
            }
        }
        for k in 0..GATHER_RUN {
            weights[corner][k] = (factor[0][i][k] * factor[1][j][k] * factor[2][q][k]) as f32;
        }
    }
}

/// Instant-NGP's hash primes (the first is 1, so a row of the x axis stays coherent in memory).
const PRIMES: [u64; 3] = [1, 2_654_435_761, 805_459_861];

/// The encoding's shape and the box it covers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HashGrid {
    /// Grid levels.
    pub levels: usize,
    /// Learned features per corner (and level).
    pub features: usize,
    /// `log2` of the rows of each level's table block.
    pub log2_table: u32,
    /// Cells along each side of the box at the coarsest level.
    pub base_resolution: f64,
    /// Factor between the resolutions of consecutive levels.
    pub growth: f64,
    /// The box the grids span; points outside take the features of its nearest point.
    pub bounds: [[f32; 3]; 2],
}

impl HashGrid {
    /// Encoding width: `levels x features`.
    pub fn width(&self) -> usize {
        self.levels * self.features
    }

    /// Rows of each level's table block.
    pub fn table_rows(&self) -> usize {
        1 << self.log2_table
    }

    /// The table's shape: one block of rows per level, `features` wide.
    pub fn table_shape(&self) -> (usize, usize) {
        (self.levels * self.table_rows(), self.features)
    }

    /// Cells along each side at `level`.
    pub fn resolution(&self, level: usize) -> usize {
        (self.base_resolution * self.growth.powi(level as i32)).floor().max(1.0) as usize
    }

    /// Checks the ranges, naming the config keys under `prefix`.
    pub fn validate(&self, prefix: &str) -> crate::Result<()> {
        let bad = |key: &str, expected: &str| {
            Err(crate::Error::Config { key: format!("{prefix}.{key}"), expected: expected.into() })
        };
        if !(1..=32).contains(&self.levels) {
            return bad("n_levels", "1 to 32 levels");
        }
        if !(1..=8).contains(&self.features) {
            return bad("n_features_per_level", "1 to 8 features");
        }
        if !(4..=24).contains(&self.log2_table) {
            return bad("log2_hashmap_size", "4 to 24 (a table block of 2^k rows)");
        }
        if !(self.base_resolution.is_finite() && self.base_resolution >= 1.0) {
            return bad("base_resolution", "a finite number >= 1");
        }
        if !(self.growth.is_finite() && (1.0..=4.0).contains(&self.growth)) {
            return bad("per_level_scale", "a finite number in [1, 4]");
        }
        if self.resolution(self.levels - 1) > 1 << 20 {
            return bad("per_level_scale", "finest resolution at most 2^20 cells");
        }
        let [lo, hi] = self.bounds;
        if (0..3).any(|a| !(lo[a].is_finite() && hi[a].is_finite() && lo[a] < hi[a])) {
            return bad("bounds", "a finite box with min < max on every axis");
        }
        Ok(())
    }

    /// A fresh table: uniform in `[-1e-4, 1e-4]`, as instant-NGP starts (small, so a geometric initialisation of
    /// the MLP after it still starts as a sphere).
    pub fn init_table<R: Rng + ?Sized>(&self, rng: &mut R) -> Array2<f32> {
        let (r, f) = self.table_shape();
        Array2::from_shape_simple_fn((r, f), || rng.random_range(-1e-4f32..1e-4))
    }

    /// The encoding of `x` (`N x 3`, on the tape of `table`): `N x width`.
    pub fn encode_var<T: Real + 'static>(&self, table: &Var<T>, x: &Var<T>) -> Var<T> {
        table.interpolate(x, Arc::new(self.clone()))
    }

    /// Every level's constants.
    fn level_table(&self) -> Vec<Level> {
        let rows = self.table_rows() as u64;
        let [lo, hi] = self.bounds;
        (0..self.levels)
            .map(|level| {
                let res = self.resolution(level) as u64;
                let dense = (res + 1).pow(3) <= rows;
                Level {
                    res,
                    dense,
                    mult: std::array::from_fn(|a| if dense { (res + 1).pow(a as u32) } else { PRIMES[a] }),
                    scale: std::array::from_fn(|a| res as f64 / (hi[a] as f64 - lo[a] as f64)),
                }
            })
            .collect()
    }

    /// Point `p` in the box's unit cube (clamped to it; NaN lands on a corner, so the encoding stays finite), and
    /// whether each coordinate was inside (outside, the encoding does not change along that axis).
    fn unit(&self, p: [f64; 3]) -> ([f64; 3], [bool; 3]) {
        let [lo, hi] = self.bounds;
        let v: [f64; 3] = std::array::from_fn(|a| (p[a] - lo[a] as f64) / (hi[a] as f64 - lo[a] as f64));
        (v.map(|v| if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }), v.map(|v| (0.0..=1.0).contains(&v)))
    }

    /// Calls `f(corner, row, factors)` for the 8 corners of the cell of `level` that holds `u`: the corner's row
    /// in the level's block and its linear weights along each axis (their product is its trilinear weight).
    #[inline(always)]
    fn for_corners(&self, level: &Level, u: [f64; 3], mut f: impl FnMut(usize, u32, [f64; 3])) {
        let mask = self.table_rows() as u64 - 1;
        let mut cell = [0u64; 3];
        let mut frac = [0.0f64; 3];
        for a in 0..3 {
            let x = u[a] * level.res as f64;
            cell[a] = (x as u64).min(level.res - 1);
            frac[a] = x - cell[a] as f64;
        }
        // Per axis: the two corners' terms of the row (dense: the coordinate times the axis's stride; hashed: times
        // its prime) and their linear weights.
        let terms: [[u64; 2]; 3] = std::array::from_fn(|a| [cell[a] * level.mult[a], (cell[a] + 1) * level.mult[a]]);
        let weights: [[f64; 2]; 3] = std::array::from_fn(|a| [1.0 - frac[a], frac[a]]);
        for corner in 0..CORNERS {
            let (i, j, k) = (corner & 1, (corner >> 1) & 1, corner >> 2);
            let row = if level.dense {
                terms[0][i] + terms[1][j] + terms[2][k]
            } else {
                (terms[0][i] ^ terms[1][j] ^ terms[2][k]) & mask
            };
            f(corner, row as u32, [weights[0][i], weights[1][j], weights[2][k]]);
        }
    }

    /// The encoding of `points` (`N x 3`) with `table`, without a tape and without storing the corners: the path
    /// of rendering and of the no-tape passes of training, equal to the tape's to f32 rounding (the same f64
    /// coordinates and weights, summed in f32).
    pub fn encode_into(
        &self,
        table: ArrayView2<'_, f32>,
        points: ArrayView2<'_, f32>,
        mut out: ArrayViewMut2<'_, f32>,
    ) {
        assert_eq!(table.dim(), self.table_shape(), "the grid's table");
        assert_eq!(out.dim(), (points.nrows(), self.width()), "encoding output shape");
        let table = table.as_standard_layout();
        let src = table.as_slice().expect("standard layout");
        let levels = self.level_table();
        let rows = self.table_rows();
        let width = self.width();
        // Level after level over a block of points, so one level's table block stays in cache while the block's
        // corners are read from it.
        let block = |points: ArrayView2<'_, f32>, mut out: ArrayViewMut2<'_, f32>| {
            // The unit coordinates axis by axis, padded with 0 (a corner like any other) to whole runs.
            let padded = points.nrows().next_multiple_of(GATHER_RUN);
            let mut u: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; padded]);
            for (k, p) in points.rows().into_iter().enumerate() {
                let unit = self.unit([p[0] as f64, p[1] as f64, p[2] as f64]).0;
                (u[0][k], u[1][k], u[2][k]) = (unit[0], unit[1], unit[2]);
            }
            let mut encoded = vec![0.0f32; points.nrows() * width];
            for (l, level) in levels.iter().enumerate() {
                let rows = &src[l * rows * self.features..][..rows * self.features];
                let blend = Blend8 { grid: self, level, rows };
                // Every count `validate` allows (1 to 8) is compiled on its own.
                match self.features {
                    1 => blend.level::<1>(&u, &mut encoded, width, l),
                    2 => blend.level::<2>(&u, &mut encoded, width, l),
                    3 => blend.level::<3>(&u, &mut encoded, width, l),
                    4 => blend.level::<4>(&u, &mut encoded, width, l),
                    5 => blend.level::<5>(&u, &mut encoded, width, l),
                    6 => blend.level::<6>(&u, &mut encoded, width, l),
                    7 => blend.level::<7>(&u, &mut encoded, width, l),
                    8 => blend.level::<8>(&u, &mut encoded, width, l),
                    f => panic!("hash grid: {f} features per level, expected 1 to 8 (HashGrid::validate)"),
                }
            }
            for (o, e) in out.rows_mut().into_iter().zip(encoded.chunks_exact(width)) {
                o.into_iter().zip(e).for_each(|(o, &e)| *o = e);
            }
        };
        points
            .axis_chunks_iter(Axis(0), ENCODE_BLOCK)
            .into_par_iter()
            .zip(out.axis_chunks_iter_mut(Axis(0), ENCODE_BLOCK))
            .for_each(|(p, o)| block(p, o));
    }

    /// The corners and weights of every point at every level, level after level (`levels x N x 8` entries, the
    /// layout [`Blend`] reads): `(index, value weights, slopes)`, the slopes (`d weight / d x_i`) only when
    /// `slopes`.
    fn corners<T: Real>(&self, points: &Array2<T>, slopes: bool) -> (Vec<u32>, Vec<T>, Option<[Vec<T>; 3]>) {
        let n = points.nrows();
        let len = n * self.levels * CORNERS;
        let mut index = vec![0u32; len];
        let mut weight = vec![T::zero(); len];
        let mut slope = if slopes { vec![[T::zero(); 3]; len] } else { Vec::new() };
        let levels = self.level_table();
        let unit: Vec<_> =
            points.rows().into_iter().map(|p| self.unit(std::array::from_fn(|a| p[a].to_f64()))).collect();
        let fill = |level: &Level, idx: &mut [u32], w: &mut [T], mut s: Option<&mut [[T; 3]]>| {
            for (p, &(u, inside)) in unit.iter().enumerate() {
                self.for_corners(level, u, |corner, row, f| {
                    let at = p * CORNERS + corner;
                    idx[at] = row;
                    w[at] = T::from_f64(f[0] * f[1] * f[2]);
                    if let Some(s) = s.as_deref_mut() {
                        let d = |a: usize| match (inside[a], (corner >> a) & 1 == 1) {
                            (false, _) => 0.0,
                            (true, up) => {
                                if up {
                                    level.scale[a]
                                } else {
                                    -level.scale[a]
                                }
                            }
                        };
                        s[at] = [d(0) * f[1] * f[2], f[0] * d(1) * f[2], f[0] * f[1] * d(2)].map(T::from_f64);
                    }
                });
            }
        };
        let per_level = (n * CORNERS).max(1);
        let rows = index.par_chunks_mut(per_level).zip(weight.par_chunks_mut(per_level));
        if slopes {
            let rows = rows.zip(slope.par_chunks_mut(per_level));
            rows.zip(&levels).for_each(|(((i, w), s), level)| fill(level, i, w, Some(s)));
        } else {
            rows.zip(&levels).for_each(|((i, w), level)| fill(level, i, w, None));
        }
        let slopes = slopes.then(|| std::array::from_fn(|a| slope.iter().map(|s| s[a]).collect()));
        (index, weight, slopes)
    }

    fn blend<T: Real>(&self, index: &Arc<[u32]>, weight: Vec<T>) -> Blend<T> {
        Blend { groups: self.levels, taps: CORNERS, group_rows: self.table_rows(), index: Arc::clone(index), weight }
    }
}

impl<T: Real> Interpolator<T> for HashGrid {
    fn value(&self, points: &Array2<T>) -> Blend<T> {
        let (index, weight, _) = self.corners(points, false);
        self.blend(&index.into(), weight)
    }

    fn slopes(&self, points: &Array2<T>) -> [Blend<T>; 3] {
        let (index, _, slopes) = self.corners(points, true);
        let index: Arc<[u32]> = index.into();
        slopes.expect("asked for").map(|s| self.blend(&index, s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::{Tape, grad};
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    fn small() -> HashGrid {
        HashGrid {
            levels: 4,
            features: 2,
            log2_table: 6,
            base_resolution: 2.0,
            growth: 1.7,
            bounds: [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]],
        }
    }

    fn table(grid: &HashGrid, seed: u64) -> Array2<f64> {
        let mut rng = Pcg64::seed_from_u64(seed);
        let (r, f) = grid.table_shape();
        Array2::from_shape_simple_fn((r, f), || rng.random_range(-1.0..1.0))
    }

    #[test]
    fn dense_levels_reproduce_trilinear_interpolation_of_their_corners() {
        // A table holding a linear function of the corner's position interpolates it exactly.
        let grid = HashGrid { levels: 1, features: 1, log2_table: 8, base_resolution: 4.0, ..small() };
        let mut t = Array2::<f64>::zeros(grid.table_shape());
        let side = 5;
        for z in 0..side {
            for y in 0..side {
                for x in 0..side {
                    let p = |i: usize| -1.0 + 2.0 * i as f64 / 4.0;
                    t[[x + side * (y + side * z), 0]] = 2.0 * p(x) - p(y) + 0.5 * p(z);
                }
            }
        }
        let tape = Tape::<f64>::new();
        let pts = nsr_autodiff::ndarray::array![[0.3, -0.71, 0.05], [-1.0, 1.0, 0.999]];
        let e = grid.encode_var(&tape.constant(t), &tape.constant(pts.clone()));
        for (k, p) in pts.outer_iter().enumerate() {
            approx::assert_abs_diff_eq!(e.value()[[k, 0]], 2.0 * p[0] - p[1] + 0.5 * p[2], epsilon = 1e-12);
        }
    }

    #[test]
    fn gradients_match_central_differences() {
        // Away from cell faces the encoding is smooth in the point and linear in the table: the point gradient,
        // the table gradient and the table gradient of a loss on the point gradient (the eikonal's mixed second
        // derivative) all against central differences in f64.
        let grid = small();
        let pts = nsr_autodiff::ndarray::array![[0.31, -0.47, 0.12], [-0.83, 0.55, 0.71], [0.02, 0.93, -0.66]];
        let t0 = table(&grid, 3);
        let proj = Array2::from_shape_fn((pts.nrows(), grid.width()), |(i, j)| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        // f = sum(proj * E(x)); h = sum(|grad_x f|^2).
        let f_of = |t: &Array2<f64>, x: &Array2<f64>| {
            let tape = Tape::<f64>::new();
            let e = grid.encode_var(&tape.constant(t.clone()), &tape.constant(x.clone()));
            (e.value() * &proj).sum()
        };
        let grads = |t: &Array2<f64>| {
            let tape = Tape::<f64>::new();
            let (tv, xv) = (tape.var(t.clone()), tape.var(pts.clone()));
            let f = grid.encode_var(&tv, &xv).mul(&tape.constant(proj.clone())).sum();
            let [gt, gx] = grad(&[&f], &[&tv, &xv], true).unwrap().try_into().unwrap();
            let h = gx.square().sum();
            let [ht] = grad(&[&h], &[&tv], false).unwrap().try_into().unwrap();
            (gt.value().clone(), gx.value().clone(), h.item(), ht.value().clone())
        };
        let (gt, gx, _, ht) = grads(&t0);
        let eps = 1e-6;
        for i in 0..pts.nrows() {
            for a in 0..3 {
                let (mut p, mut m) = (pts.clone(), pts.clone());
                p[[i, a]] += eps;
                m[[i, a]] -= eps;
                let fd = (f_of(&t0, &p) - f_of(&t0, &m)) / (2.0 * eps);
                approx::assert_relative_eq!(gx[[i, a]], fd, max_relative = 1e-6, epsilon = 1e-9);
            }
        }
        let touched: Vec<(usize, usize)> =
            (0..gt.nrows()).flat_map(|r| (0..gt.ncols()).map(move |c| (r, c))).filter(|&rc| gt[rc] != 0.0).collect();
        assert!(touched.len() > 50, "the points reach {} table entries", touched.len());
        for &(r, c) in touched.iter().step_by(5) {
            let (mut p, mut m) = (t0.clone(), t0.clone());
            p[[r, c]] += eps;
            m[[r, c]] -= eps;
            let fd = (f_of(&p, &pts) - f_of(&m, &pts)) / (2.0 * eps);
            approx::assert_relative_eq!(gt[[r, c]], fd, max_relative = 1e-6, epsilon = 1e-9);
            let fd = (grads(&p).2 - grads(&m).2) / (2.0 * eps);
            approx::assert_relative_eq!(ht[[r, c]], fd, max_relative = 1e-6, epsilon = 1e-9);
        }
    }

    #[test]
    fn the_untaped_encoding_equals_the_tape_s() {
        // The full instant-NGP shape (dense coarse levels, hashed fine ones), at points inside and outside.
        let grid = HashGrid { levels: 16, log2_table: 12, base_resolution: 4.0, growth: 1.45, ..small() };
        let mut rng = Pcg64::seed_from_u64(9);
        let t = table(&grid, 4).mapv(|v| v as f32);
        let x = Array2::from_shape_simple_fn((500, 3), || rng.random_range(-1.2f32..1.2));
        let tape = Tape::<f32>::new();
        let on_tape = grid.encode_var(&tape.constant(t.clone()), &tape.constant(x.clone()));
        let mut direct = Array2::zeros((500, grid.width()));
        grid.encode_into(t.view(), x.view(), direct.view_mut());
        // Each feature sums 8 products of weights <= 1 and entries <= 1, rounded in a different order: a few ulps.
        for (a, b) in on_tape.value().iter().zip(&direct) {
            approx::assert_abs_diff_eq!(a, b, epsilon = 4e-7);
        }
    }

    #[test]
    fn points_outside_the_box_are_clamped_and_finite() {
        let grid = small();
        let tape = Tape::<f64>::new();
        let pts = nsr_autodiff::ndarray::array![[5.0, 0.0, 0.0], [1.0, 0.0, 0.0], [f64::NAN, 0.2, 0.1]];
        let x = tape.var(pts);
        let e = grid.encode_var(&tape.var(table(&grid, 1)), &x);
        assert!(e.value().iter().all(|v| v.is_finite()));
        assert_eq!(e.value().row(0), e.value().row(1));
        let [g] = grad(&[&e.sum()], &[&x], false).unwrap().try_into().unwrap();
        assert!(g.value().iter().all(|v| v.is_finite()));
        assert_eq!(g.value()[[0, 0]], 0.0, "no slope across the box's face from outside");
    }
}
