use crate::par::{SendPtr, for_ranges};
use crate::{Real, Var};
use ndarray::Array2;
use std::sync::Arc;

/// Output rows blended together, group after group.
const BLOCK_ROWS: usize = 512;

/// Rows of a table blended with fixed weights, the gather of a grid encoding: output row `n`, group `g`
/// (columns `g F .. (g + 1) F` for a table `F` wide) is `sum_t w[g, n, t] table[g R + index[g, n, t]]`, so each
/// group reads its own block of `R` table rows. Indices and weights are stored group after group (`G x N x K`),
/// so a group's work reads one contiguous stretch. The weights are fixed (data, not on the tape): the value
/// weights of an interpolation, or their derivatives with respect to the point (its slopes).
pub struct Blend<T> {
    /// Groups (grid levels) per output row.
    pub groups: usize,
    /// Table rows blended per group (8 corners for trilinear interpolation).
    pub taps: usize,
    /// Rows of the table block each group reads.
    pub group_rows: usize,
    /// `G N K` row indices within the group's block (shared between the value and slope weights).
    pub index: Arc<[u32]>,
    /// `G N K` weights.
    pub weight: Vec<T>,
}

impl<T: Real> Blend<T> {
    /// Output rows.
    pub fn rows(&self) -> usize {
        self.weight.len() / (self.groups * self.taps).max(1)
    }

    fn check(&self, table_rows: usize) {
        assert_eq!(self.index.len(), self.weight.len(), "one weight per index");
        assert_eq!(self.weight.len() % (self.groups * self.taps).max(1), 0, "weights are groups x N x taps");
        assert_eq!(table_rows, self.groups * self.group_rows, "the table is one block of rows per group");
        debug_assert!(self.index.iter().all(|&i| (i as usize) < self.group_rows), "index outside its block");
    }

    /// `sum_t w table[row]` for every output row and group: `N x G F`.
    fn gather(&self, table: &Array2<T>) -> Array2<T> {
        let f = table.ncols();
        self.check(table.nrows());
        let (g, k, r) = (self.groups, self.taps, self.group_rows);
        let n = self.rows();
        let table = table.as_standard_layout();
        let src = table.as_slice().expect("standard layout");
        let mut out = Array2::<T>::zeros((n, g * f));
        let dst = SendPtr(out.as_mut_ptr());
        for_ranges(n, 256, |rows| {
            // Group after group over a block of rows, so a group's table block stays in cache while it is read.
            for start in rows.clone().step_by(BLOCK_ROWS) {
                let end = (start + BLOCK_ROWS).min(rows.end);
                // SAFETY: each range writes only its own output rows.
                let o = unsafe { std::slice::from_raw_parts_mut(dst.get().add(start * g * f), (end - start) * g * f) };
                for level in 0..g {
                    let block = &src[level * r * f..(level + 1) * r * f];
                    let taps = (level * n + start) * k..(level * n + end) * k;
                    let (index, weight) = (&self.index[taps.clone()], &self.weight[taps]);
                    let (index, weight) = (index.chunks_exact(k), weight.chunks_exact(k));
                    // A grid's usual widths with the width known at compile time (the same sums in the same
                    // order, so the same bits as the generic loop).
                    match f {
                        2 => gather_rows::<T, 2>(block, index, weight, o, g, level),
                        4 => gather_rows::<T, 4>(block, index, weight, o, g, level),
                        _ => {
                            for (j, (idx, w)) in index.zip(weight).enumerate() {
                                let acc = &mut o[(j * g + level) * f..][..f];
                                for (&i, &w) in idx.iter().zip(w) {
                                    for (a, &v) in acc.iter_mut().zip(&block[i as usize * f..][..f]) {
                                        *a = *a + w * v;
                                    }
                                }
                            }
                        }
                    }
                }
            }
        });
        out
    }

    /// The adjoint of [`Blend::gather`]: `table[row] += w grad[n, group]`, a `G R x F` table.
    fn scatter(&self, grad: &Array2<T>) -> Array2<T> {
        let (g, k, r) = (self.groups, self.taps, self.group_rows);
        let n = self.rows();
        assert_eq!(grad.nrows(), n, "one gradient row per output row");
        assert_eq!(grad.ncols() % g.max(1), 0, "gradient columns are groups x features");
        let f = grad.ncols() / g.max(1);
        let grad = grad.as_standard_layout();
        let src = grad.as_slice().expect("standard layout");
        let mut table = Array2::<T>::zeros((g * r, f));
        let dst = SendPtr(table.as_mut_ptr());
        // Groups write disjoint blocks of the table, so the work splits by group.
        for_ranges(g, 1, |levels| {
            for level in levels {
                // SAFETY: each range writes only its own groups' blocks.
                let block = unsafe { std::slice::from_raw_parts_mut(dst.get().add(level * r * f), r * f) };
                let taps = level * n * k..(level + 1) * n * k;
                let (index, weight) = (&self.index[taps.clone()], &self.weight[taps]);
                let (index, weight) = (index.chunks_exact(k), weight.chunks_exact(k));
                match f {
                    2 => scatter_rows::<T, 2>(src, index, weight, block, g, level),
                    4 => scatter_rows::<T, 4>(src, index, weight, block, g, level),
                    _ => {
                        for (row, (idx, w)) in index.zip(weight).enumerate() {
                            let gr = &src[(row * g + level) * f..][..f];
                            for (&i, &w) in idx.iter().zip(w) {
                                for (a, &v) in block[i as usize * f..][..f].iter_mut().zip(gr) {
                                    *a = *a + w * v;
                                }
                            }
                        }
                    }
                }
            }
        });
        table
    }
}

/// [`Blend::gather`]'s rows of one group for a table `F` wide: output row `j`'s group `level` in `out` (rows of `G F`)
/// is the weighted sum of its taps' rows of `block`.
fn gather_rows<T: Real, const F: usize>(
    block: &[T],
    index: std::slice::ChunksExact<'_, u32>,
    weight: std::slice::ChunksExact<'_, T>,
    out: &mut [T],
    groups: usize,
    level: usize,
) {
    for (j, (idx, w)) in index.zip(weight).enumerate() {
        let mut acc = [T::zero(); F];
        for (&i, &w) in idx.iter().zip(w) {
            let v: &[T; F] = block[i as usize * F..][..F].try_into().expect("F wide");
            for q in 0..F {
                acc[q] = acc[q] + w * v[q];
            }
        }
        out[(j * groups + level) * F..][..F].copy_from_slice(&acc);
    }
}

/// [`Blend::scatter`]'s rows of one group for a table `F` wide: each gradient row's group `level` (in `grad`, rows
/// of `G F`) added to its taps' rows of `block`, weighted.
fn scatter_rows<T: Real, const F: usize>(
    grad: &[T],
    index: std::slice::ChunksExact<'_, u32>,
    weight: std::slice::ChunksExact<'_, T>,
    block: &mut [T],
    groups: usize,
    level: usize,
) {
    for (row, (idx, w)) in index.zip(weight).enumerate() {
        let g: &[T; F] = grad[(row * groups + level) * F..][..F].try_into().expect("F wide");
        for (&i, &w) in idx.iter().zip(w) {
            let a: &mut [T; F] = (&mut block[i as usize * F..][..F]).try_into().expect("F wide");
            for q in 0..F {
                a[q] = a[q] + w * g[q];
            }
        }
    }
}

/// How a table is interpolated at points: the value weights and, for gradients with respect to the points, their
/// derivatives with respect to each coordinate on the same rows (a grid encoding implements it).
pub trait Interpolator<T>: Send + Sync {
    /// The value weights at `points` (`N x 3`).
    fn value(&self, points: &Array2<T>) -> Blend<T>;
    /// `d weight / d x_i` for `i = 0, 1, 2` at `points`.
    fn slopes(&self, points: &Array2<T>) -> [Blend<T>; 3];
}

impl<T: Real> Var<T> {
    /// `blend` of this table (`G R x F`): `N x G F`, see [`Blend`].
    ///
    /// Linear in the table; derivative: the adjoint, [`Var::blend_adjoint`], so derivatives of every order
    /// with respect to the table are exact.
    pub fn blend(&self, blend: &Arc<Blend<T>>) -> Var<T> {
        let value = blend.gather(&self.value);
        let b = Arc::clone(blend);
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().blend_adjoint(&b))])
    }

    /// The adjoint of [`Var::blend`]: scatters this `N x G F` value into a `G R x F` table.
    ///
    /// Derivative: [`Var::blend`].
    pub fn blend_adjoint(&self, blend: &Arc<Blend<T>>) -> Var<T> {
        let value = blend.scatter(&self.value);
        let b = Arc::clone(blend);
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().blend(&b))])
    }

    /// This table (`G R x F`) interpolated at `points` (`N x 3`) by `interp`: `N x G F`.
    ///
    /// Derivatives: for the table the adjoint blend (exact to every order); for the points
    /// `dx_i = sum_cols(g * blend_{slope i}(table))` (the slopes are computed only when asked for), itself
    /// recorded, so a loss on that gradient (the eikonal term) is differentiated exactly with respect to the
    /// table. The slopes' own derivatives with respect to the points are not recorded: second derivatives with
    /// respect to the points (which are inputs, never parameters) are left out.
    pub fn interpolate(&self, points: &Var<T>, interp: Arc<dyn Interpolator<T>>) -> Var<T>
    where
        T: 'static,
    {
        assert_eq!(points.shape().1, 3, "points are N x 3");
        let value = Arc::new(interp.value(&points.value));
        let out = value.gather(&self.value);
        Var::from_op(&[self, points], out, move |ctx| {
            let g = ctx.grad();
            let table = ctx.needs(0).then(|| g.blend_adjoint(&value));
            let points = ctx.needs(1).then(|| {
                let table = ctx.input(0);
                let slopes = interp.slopes(ctx.input(1).value());
                let parts: Vec<Var<T>> =
                    slopes.into_iter().map(|s| g.mul(&table.blend(&Arc::new(s))).sum_axis(1)).collect();
                crate::concat(&parts.iter().collect::<Vec<_>>(), 1)
            });
            vec![table, points]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A blend of `G = 3` groups of `R = 16` rows, `K = 8` taps, `N = 37` output rows, from a fixed LCG.
    fn blend() -> Blend<f64> {
        let (g, k, r, n) = (3, 8, 16, 37);
        let mut state = 7u64;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            state >> 33
        };
        let index: Vec<u32> = (0..g * n * k).map(|_| (next() % r as u64) as u32).collect();
        let weight = (0..g * n * k).map(|_| next() as f64 / (1u64 << 31) as f64 - 0.5).collect();
        Blend { groups: g, taps: k, group_rows: r, index: index.into(), weight }
    }

    #[test]
    fn gather_and_scatter_follow_their_definitions_at_every_width() {
        // Widths 2 and 4 take the fixed-width loops, the others the generic one: each against the definition,
        // summed over the taps in the same order, so to the bit.
        let b = blend();
        let (g, k, r, n) = (b.groups, b.taps, b.group_rows, b.rows());
        let at = |level: usize, row: usize, t: usize| (level * n + row) * k + t;
        for f in 1..=5 {
            let table = Array2::from_shape_fn((g * r, f), |(i, q)| ((i * 31 + q * 7) % 11) as f64 * 0.25 - 1.0);
            let out = b.gather(&table);
            let grad = Array2::from_shape_fn((n, g * f), |(i, c)| ((i * 13 + c * 5) % 9) as f64 * 0.5 - 2.0);
            let adjoint = b.scatter(&grad);
            let mut expected = Array2::<f64>::zeros((g * r, f));
            for level in 0..g {
                for row in 0..n {
                    for q in 0..f {
                        let mut sum = 0.0;
                        for t in 0..k {
                            let (i, w) = (b.index[at(level, row, t)] as usize, b.weight[at(level, row, t)]);
                            sum += w * table[[level * r + i, q]];
                            expected[[level * r + i, q]] += w * grad[[row, level * f + q]];
                        }
                        assert_eq!(out[[row, level * f + q]], sum, "gather, width {f}");
                    }
                }
            }
            assert_eq!(adjoint, expected, "scatter, width {f}");
        }
    }
}
