//! The harmonic (positional) encoding of points, as PyTorch3D's `HarmonicEmbedding` lays it out.
//!
//! For `n` frequencies `2^0 .. 2^(n-1)` a point `x` becomes `[sin(e), cos(e), x]` with
//! `e[j n + k] = 2^k x_j`: `6 n + 3` features. Besides the tape form, the encoding's Jacobian is
//! offered in both directions without a tape: [`Harmonic::pullback`] (feature gradient to point
//! gradient, for normals and the eikonal term) and [`Harmonic::pushforward`] (a point cotangent
//! to a feature cotangent, for differentiating that term again).

use super::sincos::sin_cos_into;
use nsr_autodiff::ndarray::parallel::prelude::*;
use nsr_autodiff::ndarray::{Array2, ArrayView1, ArrayView2, ArrayViewMut1, ArrayViewMut2, Axis, Zip, s};
use nsr_autodiff::{Real, Var, concat};

/// Rows from which the encoding and its Jacobian split over the cores (below, a fork costs more than it saves).
const PARALLEL_ROWS: usize = 2048;

/// Rows one task encodes (a task's arguments, sines and cosines: 36 KiB at 4 frequencies).
const ENCODE_BLOCK_ROWS: usize = 256;

/// The encoding with `freqs` frequencies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Harmonic {
    /// Number of frequencies (0 gives the raw point).
    pub freqs: usize,
}

impl Harmonic {
    /// Features per point: `6 freqs + 3`.
    pub fn width(&self) -> usize {
        6 * self.freqs + 3
    }

    /// Encodes `points` (`N x 3`) into `out` (`N x width`), rows split over the cores when there are many.
    pub fn encode_into(&self, points: ArrayView2<'_, f32>, mut out: ArrayViewMut2<'_, f32>) {
        assert_eq!(out.dim(), (points.nrows(), self.width()), "encoding output shape");
        if points.nrows() >= PARALLEL_ROWS {
            let blocks = points.axis_chunks_iter(Axis(0), ENCODE_BLOCK_ROWS).into_par_iter();
            blocks.zip(out.axis_chunks_iter_mut(Axis(0), ENCODE_BLOCK_ROWS)).for_each(|(p, o)| self.encode_block(p, o));
        } else {
            self.encode_block(points, out.view_mut());
        }
    }

    /// [`Harmonic::encode_into`] on one thread: the block's arguments `2^k x_j`, then all their
    /// sines and cosines in one vectorised call.
    fn encode_block(&self, points: ArrayView2<'_, f32>, mut out: ArrayViewMut2<'_, f32>) {
        if self.freqs == 0 {
            return out.assign(&points); // the raw point, as hash-grid networks take it
        }
        let n = self.freqs;
        let m = 3 * n;
        let args: Vec<f32> =
            points.rows().into_iter().flat_map(|p| (0..m).map(move |q| (1u32 << (q % n)) as f32 * p[q / n])).collect();
        let (mut sin, mut cos) = (vec![0.0; args.len()], vec![0.0; args.len()]);
        sin_cos_into(&args, &mut sin, &mut cos);
        // Any output layout (a strided view too), as before the vectorised path.
        for (i, (p, mut o)) in points.rows().into_iter().zip(out.rows_mut()).enumerate() {
            let row = i * m..(i + 1) * m;
            o.slice_mut(s![..m]).assign(&ArrayView1::from(&sin[row.clone()]));
            o.slice_mut(s![m..2 * m]).assign(&ArrayView1::from(&cos[row]));
            o.slice_mut(s![2 * m..]).assign(&p);
        }
    }

    /// Encodes `points` (`N x 3`) into a new array.
    pub fn encode(&self, points: ArrayView2<'_, f32>) -> Array2<f32> {
        let mut out = Array2::zeros((points.nrows(), self.width()));
        self.encode_into(points, out.view_mut());
        out
    }

    /// The encoding on a tape (differentiable to any order): `e = x F` with a constant frequency
    /// matrix, then `[sin e, cos e, x]`.
    pub fn encode_var<T: Real>(&self, x: &Var<T>) -> Var<T> {
        if self.freqs == 0 {
            return x.clone();
        }
        let n = self.freqs;
        let mut f = Array2::zeros((3, 3 * n));
        for j in 0..3 {
            for k in 0..n {
                f[[j, j * n + k]] = T::from_f64((1u64 << k) as f64);
            }
        }
        let e = x.matmul(&x.constant(f));
        concat(&[&e.sin(), &e.cos(), x], 1)
    }

    /// `dL/dx` from `dL/dfeatures` (`N x width`) at `points`: the Jacobian transposed.
    pub fn pullback(&self, points: ArrayView2<'_, f32>, feature_grad: ArrayView2<'_, f32>) -> Array2<f32> {
        self.pullback_encoded(self.encode(points).view(), feature_grad)
    }

    /// [`Harmonic::pullback`] at points already encoded (`features`, `N x width`): the Jacobian's
    /// sines and cosines are the features themselves, so none is computed again.
    pub fn pullback_encoded(&self, features: ArrayView2<'_, f32>, feature_grad: ArrayView2<'_, f32>) -> Array2<f32> {
        let n = self.freqs;
        assert_eq!(features.dim(), feature_grad.dim(), "features and their gradient differ in shape");
        let mut out = Array2::zeros((features.nrows(), 3));
        let row = |e: ArrayView1<'_, f32>, g: ArrayView1<'_, f32>, mut o: ArrayViewMut1<'_, f32>| {
            for j in 0..3 {
                let mut acc = g[6 * n + j];
                let mut f = 1.0f32;
                for k in 0..n {
                    let (s, c) = (e[j * n + k], e[3 * n + j * n + k]);
                    acc += f * (c * g[j * n + k] - s * g[3 * n + j * n + k]);
                    f *= 2.0;
                }
                o[j] = acc;
            }
        };
        let zip = Zip::from(features.rows()).and(feature_grad.rows()).and(out.rows_mut());
        if features.nrows() >= PARALLEL_ROWS {
            zip.par_for_each(row);
        } else {
            zip.for_each(row);
        }
        out
    }

    /// The feature cotangent that a point cotangent `c` (`N x 3`) becomes: the Jacobian applied to it.
    pub fn pushforward(&self, points: ArrayView2<'_, f32>, c: ArrayView2<'_, f32>) -> Array2<f32> {
        self.pushforward_encoded(self.encode(points).view(), c)
    }

    /// [`Harmonic::pushforward`] at points already encoded (`features`, `N x width`).
    pub fn pushforward_encoded(&self, features: ArrayView2<'_, f32>, c: ArrayView2<'_, f32>) -> Array2<f32> {
        let n = self.freqs;
        assert_eq!(c.dim(), (features.nrows(), 3), "one 3-vector cotangent per point");
        let mut out = Array2::zeros(features.dim());
        let row = |e: ArrayView1<'_, f32>, c: ArrayView1<'_, f32>, mut o: ArrayViewMut1<'_, f32>| {
            for j in 0..3 {
                let mut f = 1.0f32;
                for k in 0..n {
                    let (s, cs) = (e[j * n + k], e[3 * n + j * n + k]);
                    o[j * n + k] = f * cs * c[j];
                    o[3 * n + j * n + k] = -f * s * c[j];
                    f *= 2.0;
                }
                o[6 * n + j] = c[j];
            }
        };
        let zip = Zip::from(features.rows()).and(c.rows()).and(out.rows_mut());
        if features.nrows() >= PARALLEL_ROWS {
            zip.par_for_each(row);
        } else {
            zip.for_each(row);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::ndarray::array;
    use nsr_autodiff::{Tape, grad};

    fn points() -> Array2<f32> {
        array![[0.3, -1.2, 2.5], [-0.7, 0.05, 1.1]]
    }

    #[test]
    fn layout_follows_pytorch3d() {
        let h = Harmonic { freqs: 2 };
        let e = h.encode(points().view());
        assert_eq!(e.ncols(), 15);
        // e[j n + k] = sin(2^k x_j): coordinate y (j = 1), frequency 2 (k = 1).
        assert_eq!(e[[0, 3]], (2.0f32 * -1.2).sin());
        assert_eq!(e[[0, 6 + 3]], (2.0f32 * -1.2).cos());
        assert_eq!(e[[1, 12]], -0.7);
    }

    #[test]
    fn tape_form_equals_direct_form() {
        let h = Harmonic { freqs: 4 };
        let tape = Tape::<f32>::new();
        let e = h.encode_var(&tape.constant(points()));
        let direct = h.encode(points().view());
        // sin/cos of the same f32 products; the tape's product goes through a 3-term dot whose two other terms are
        // exact zeros, so the arguments are bit-identical and the values agree to the libm's rounding.
        for (a, b) in e.value().iter().zip(direct.iter()) {
            assert!((a - b).abs() <= 1e-6, "{a} vs {b}");
        }
    }

    #[test]
    fn jacobian_directions_match_the_tape() {
        let h = Harmonic { freqs: 3 };
        let x = points();
        let g = Array2::from_shape_fn((2, h.width()), |(i, j)| ((i * 7 + j * 3) % 5) as f32 * 0.25 - 0.5);
        let tape = Tape::<f32>::new();
        let xv = tape.var(x.clone());
        let e = h.encode_var(&xv);
        let [dx] = grad(&[&e.mul(&tape.constant(g.clone())).sum()], &[&xv], false).unwrap().try_into().unwrap();
        let pulled = h.pullback(x.view(), g.view());
        // f32 sums of <= 10 terms of size <= 2^2: a few ulps of 8.
        for (a, b) in dx.value().iter().zip(pulled.iter()) {
            assert!((a - b).abs() <= 1e-5, "pullback {a} vs {b}");
        }
        // <J c, g> = <c, J^T g> for any c.
        let c = array![[0.5, -1.0, 2.0], [1.5, 0.25, -0.75]];
        let pushed = h.pushforward(x.view(), c.view());
        let lhs: f32 = (&pushed * &g).sum();
        let rhs: f32 = (&c * &pulled).sum();
        assert!((lhs - rhs).abs() <= 1e-5 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
    }

    #[test]
    fn many_rows_split_over_the_cores_give_the_same_bits() {
        let h = Harmonic { freqs: 4 };
        let n = PARALLEL_ROWS + 37;
        let x = Array2::from_shape_fn((n, 3), |(i, j)| ((i * 13 + j * 7) % 101) as f32 * 0.07 - 3.5);
        let g = Array2::from_shape_fn((n, h.width()), |(i, j)| ((i * 7 + j * 3) % 5) as f32 * 0.25 - 0.5);
        let c = Array2::from_shape_fn((n, 3), |(i, j)| ((i + 2 * j) % 9) as f32 * 0.5 - 2.0);
        let (e, pulled, pushed) =
            (h.encode(x.view()), h.pullback(x.view(), g.view()), h.pushforward(x.view(), c.view()));
        // The same rows in calls too small to split.
        for r0 in (0..n).step_by(PARALLEL_ROWS / 2) {
            let rows = nsr_autodiff::ndarray::s![r0..(r0 + PARALLEL_ROWS / 2).min(n), ..];
            assert_eq!(h.encode(x.slice(rows)), e.slice(rows));
            assert_eq!(h.pullback(x.slice(rows), g.slice(rows)), pulled.slice(rows));
            assert_eq!(h.pushforward(x.slice(rows), c.slice(rows)), pushed.slice(rows));
        }
    }
}
