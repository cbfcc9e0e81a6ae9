//! Every f32 kernel this CPU can run, each selected explicitly ([`Kernel::ALL`] filtered by
//! [`Kernel::available`], not `NSR_GEMM`), against an f64 reference: the four operations
//! (general, packed-B rows, `P^T U`, dot products), every epilogue combination, m, n and k over
//! {0, 1, 5, 17, 63, 64, 65, 129} (edges of every tile and panel width), contiguous and
//! strided views, transposed operands, and several thread counts.
//!
//! Tolerance: each kernel sums `k` products in some order, scales by alpha, then adds C and
//! the bias: at most `k + 3` roundings, so `|err| <= gamma_(k+3) (|alpha| sum |a||b| + |c| +
//! |bias|)` with `gamma_n = n u / (1 - n u)`, u = 2^-24 (Higham, Accuracy and Stability of
//! Numerical Algorithms, 3.1 and 3.5). ReLU is 1-Lipschitz and the mask exact, so the bound
//! carries through both. With entries on a coarse grid (multiples of 1/8, small k) every
//! partial sum is exact in f32 and the kernels must match the reference exactly.

use ndarray::{Array2, ArrayView2, ArrayViewMut2, ShapeBuilder, s};
use nsr_autodiff::gemm::{self, Epilogue, Kernel};

const SIZES: [usize; 8] = [0, 1, 5, 17, 63, 64, 65, 129];

fn kernels() -> Vec<Kernel> {
    let have: Vec<Kernel> = Kernel::ALL.into_iter().filter(|k| k.available()).collect();
    eprintln!("kernels on this CPU: {have:?}");
    have
}

/// Deterministic values (xorshift): uniform in [-1, 1], or multiples of 1/8 in [-11/8, 11/8].
fn fill(shape: (usize, usize), seed: u32, coarse: bool) -> Array2<f32> {
    let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
    Array2::from_shape_simple_fn(shape, || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        if coarse { (state % 23) as f32 / 8.0 - 11.0 / 8.0 } else { (state % 2001) as f32 / 1000.0 - 1.0 }
    })
}

/// A ReLU output to mask by: signed values, exact zeros and NaNs (both count as "not > 0").
fn mask_values(m: usize, n: usize) -> Array2<f32> {
    let mut h = fill((m, n), 9, false);
    h.iter_mut().enumerate().for_each(|(i, v)| {
        if i % 7 == 3 {
            *v = f32::NAN;
        } else if i % 11 == 5 {
            *v = 0.0;
        }
    });
    h
}

/// `m x n` storage whose `view` is the operand: the array itself, or a window of a wider
/// buffer (row stride above the width), whose outside is filled with a sentinel.
struct Buffer {
    data: Array2<f32>,
    strided: bool,
}

const SENTINEL: f32 = 7.25;

impl Buffer {
    fn new(x: &Array2<f32>, strided: bool) -> Buffer {
        let (m, n) = x.dim();
        let mut data = Array2::from_elem((m, n + if strided { 3 } else { 0 }), SENTINEL);
        data.slice_mut(s![.., ..n]).assign(x);
        Buffer { data, strided }
    }
    fn view(&self) -> ArrayView2<'_, f32> {
        let n = self.data.ncols() - if self.strided { 3 } else { 0 };
        self.data.slice(s![.., ..n])
    }
    fn view_mut(&mut self) -> ArrayViewMut2<'_, f32> {
        let n = self.data.ncols() - if self.strided { 3 } else { 0 };
        self.data.slice_mut(s![.., ..n])
    }
    /// The columns outside the window still hold the sentinel.
    fn untouched(&self) -> bool {
        let n = self.data.ncols() - if self.strided { 3 } else { 0 };
        self.data.slice(s![.., n..]).iter().all(|&v| v == SENTINEL)
    }
}

/// The operands of one shape and their f64 product.
struct Case {
    m: usize,
    k: usize,
    n: usize,
    a: Array2<f32>,
    b: Array2<f32>,
    c0: Array2<f32>,
    bias: Vec<f32>,
    h: Array2<f32>,
    /// `sum_q a_iq b_qj` and `sum_q |a_iq b_qj|`, in f64.
    exact: Array2<f64>,
    mag: Array2<f64>,
    coarse: bool,
}

impl Case {
    fn new(m: usize, k: usize, n: usize, coarse: bool) -> Case {
        let a = fill((m, k), 1 + (m * 7 + k) as u32, coarse);
        let b = fill((k, n), 2 + (k * 5 + n) as u32, coarse);
        let (mut exact, mut mag) = (Array2::zeros((m, n)), Array2::zeros((m, n)));
        for i in 0..m {
            for j in 0..n {
                for q in 0..k {
                    let p = f64::from(a[[i, q]]) * f64::from(b[[q, j]]);
                    exact[[i, j]] += p;
                    mag[[i, j]] += p.abs();
                }
            }
        }
        let c0 = fill((m, n), 3, coarse);
        let bias = fill((1, n), 4, coarse).into_raw_vec_and_offset().0;
        Case { m, k, n, a, b, c0, bias, h: mask_values(m, n), exact, mag, coarse }
    }

    /// Checks `got` against `epi(alpha A B)` elementwise (see the module comment).
    fn check(&self, got: ArrayView2<'_, f32>, alpha: f32, flags: Flags, what: &str) {
        let u = f64::from(f32::EPSILON) / 2.0;
        let nk = (self.k + 3) as f64 * u;
        let gamma = if self.coarse { 0.0 } else { nk / (1.0 - nk) };
        for ((i, j), &g) in got.indexed_iter() {
            let (c0, bias) = (f64::from(self.c0[[i, j]]), f64::from(self.bias[j]));
            let mut want = f64::from(alpha) * self.exact[[i, j]];
            let mut scale = f64::from(alpha).abs() * self.mag[[i, j]];
            if flags.accumulate {
                want += c0;
                scale += c0.abs();
            }
            if flags.bias {
                want += bias;
                scale += bias.abs();
            }
            if flags.relu {
                want = want.max(0.0);
            }
            let live = self.h[[i, j]] > 0.0;
            if flags.mask && !live {
                want = 0.0;
            }
            let err = (f64::from(g) - want).abs();
            assert!(
                err <= gamma * scale,
                "{what} {}x{}x{} {flags:?} alpha {alpha}: C[{i},{j}] = {g}, want {want}, err {err:e} > {:e}",
                self.m,
                self.k,
                self.n,
                gamma * scale
            );
        }
    }
}

/// Which parts of the epilogue are on.
#[derive(Clone, Copy, Debug)]
struct Flags {
    accumulate: bool,
    bias: bool,
    relu: bool,
    mask: bool,
}

impl Flags {
    /// All 16 combinations.
    fn all() -> impl Iterator<Item = Flags> {
        (0..16).map(|b| Flags { accumulate: b & 1 != 0, bias: b & 2 != 0, relu: b & 4 != 0, mask: b & 8 != 0 })
    }
}

/// Runs `op` into a fresh C (a copy of `c0` when accumulating, else NaN, which a kernel
/// that only writes C never sees) for every epilogue, checks it, and returns the results.
fn sweep(
    case: &Case,
    strided: bool,
    alpha: f32,
    what: &str,
    op: &mut dyn FnMut(ArrayViewMut2<'_, f32>, Epilogue<'_>),
) -> Vec<Array2<f32>> {
    let mask = Buffer::new(&case.h, strided);
    Flags::all()
        .map(|flags| {
            let start = if flags.accumulate { case.c0.clone() } else { Array2::from_elem(case.c0.dim(), f32::NAN) };
            let mut c = Buffer::new(&start, strided);
            let epi = Epilogue {
                accumulate: flags.accumulate,
                bias: flags.bias.then_some(&case.bias[..]),
                relu: flags.relu,
                mask: flags.mask.then(|| mask.view()),
            };
            op(c.view_mut(), epi);
            assert!(c.untouched(), "{what} {}x{}x{} {flags:?}: wrote outside C", case.m, case.k, case.n);
            case.check(c.view(), alpha, flags, what);
            c.view().to_owned()
        })
        .collect()
}

/// All three operations of `kernel` on `case`, every epilogue; returns every result.
fn run_kernel(kernel: Kernel, case: &Case, strided: bool) -> Vec<Array2<f32>> {
    let a = Buffer::new(&case.a, strided);
    // P^T U with P = A^T (stored k x m, so the rows of P are contiguous) and U = B.
    let p = Buffer::new(&case.a.t().to_owned(), strided);
    let b = Buffer::new(&case.b, strided);
    let packed = kernel.pack(b.view());
    let mut out = Vec::new();
    for alpha in [1.0, -0.75] {
        out.extend(sweep(case, strided, alpha, &format!("{kernel} gemm"), &mut |c, epi| {
            kernel.gemm(alpha, a.view(), b.view(), c, epi, true)
        }));
    }
    out.extend(sweep(case, strided, 1.0, &format!("{kernel} rows_packed"), &mut |c, epi| {
        kernel.rows_packed(a.view(), &packed, c, epi)
    }));
    out.extend(sweep(case, strided, 1.0, &format!("{kernel} at_b"), &mut |c, epi| {
        kernel.at_b(p.view(), b.view(), c, epi)
    }));
    // A B with B given as its transpose (stored n x k, so its rows are contiguous).
    let bt = Buffer::new(&case.b.t().to_owned(), strided);
    out.extend(sweep(case, strided, 1.0, &format!("{kernel} rows_dot"), &mut |c, epi| {
        kernel.rows_dot(a.view(), bt.view(), c, epi)
    }));
    out
}

/// Bitwise equality, NaN-aware (the results hold no NaN, but a wrong kernel might).
fn same_bits(x: &Array2<f32>, y: &Array2<f32>) -> bool {
    x.dim() == y.dim() && x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits())
}

#[test]
fn every_kernel_matches_reference_on_every_epilogue_and_edge() {
    let kernels = kernels();
    for (index, (&m, &k, &n)) in
        SIZES.iter().flat_map(|m| SIZES.iter().flat_map(move |k| SIZES.iter().map(move |n| (m, k, n)))).enumerate()
    {
        let case = Case::new(m, k, n, false);
        let strided = index % 2 == 1;
        let mut simd: Option<(Kernel, Vec<Array2<f32>>)> = None;
        for &kernel in &kernels {
            let got = run_kernel(kernel, &case, strided);
            if kernel == Kernel::Portable {
                continue;
            }
            // The SIMD kernels sum in the same order with the same depth blocks (and the dot
            // products in the same 16 partial sums): same bits.
            match &simd {
                None => simd = Some((kernel, got)),
                Some((first, want)) => {
                    for (i, (x, y)) in got.iter().zip(want).enumerate() {
                        assert!(same_bits(x, y), "{m}x{k}x{n}: {kernel} differs from {first} in result {i}");
                    }
                }
            }
        }
    }
}

#[test]
fn every_kernel_is_exact_on_exact_sums() {
    // Multiples of 1/8 below 1.4 in size, k <= 65: every product is a multiple of 1/64 below
    // 2, every partial sum one below 2^7, times alpha (0.75) a multiple of 1/256: at most 15
    // significant bits, exact in f32.
    for kernel in kernels() {
        for &(m, k, n) in &[(1, 1, 1), (11, 7, 33), (12, 27, 32), (25, 40, 65), (13, 3, 17), (7, 5, 100), (6, 65, 64)] {
            for strided in [false, true] {
                run_kernel(kernel, &Case::new(m, k, n, true), strided);
            }
        }
    }
}

#[test]
fn general_kernel_on_transposes_long_depths_and_thread_counts() {
    // Depths straddling the 256-deep blocks, transposed operands (the tape's backward
    // products), a column-major C (computed aside, then folded in), over 1 and 3 threads.
    for kernel in kernels() {
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                for &(m, k, n) in &[(37, 300, 65), (257, 513, 31), (128, 1000, 128), (300, 27, 129)] {
                    let case = Case::new(m, k, n, false);
                    let at = case.a.t().to_owned();
                    let bt = case.b.t().to_owned();
                    for flags in Flags::all().step_by(3) {
                        let epi = Epilogue {
                            accumulate: flags.accumulate,
                            bias: flags.bias.then_some(&case.bias[..]),
                            relu: flags.relu,
                            mask: flags.mask.then(|| case.h.view()),
                        };
                        let mut c = case.c0.clone();
                        kernel.gemm(0.5, at.t(), bt.t(), c.view_mut(), epi, true);
                        case.check(c.view(), 0.5, flags, &format!("{kernel} gemm transposed, {threads} threads"));
                        let mut cf = Array2::<f32>::zeros((m, n).f());
                        cf.assign(&case.c0);
                        kernel.gemm(0.5, case.a.view(), case.b.view(), cf.view_mut(), epi, true);
                        case.check(cf.view(), 0.5, flags, &format!("{kernel} gemm into column-major C"));
                    }
                    // rows_packed, at_b and rows_dot take transposed inputs too (copied row-major first).
                    let packed = kernel.pack(bt.t());
                    let mut c = Array2::zeros((m, n));
                    kernel.rows_packed(at.t(), &packed, c.view_mut(), Epilogue::default());
                    case.check(
                        c.view(),
                        1.0,
                        Flags::all().next().unwrap(),
                        &format!("{kernel} rows_packed transposed"),
                    );
                    kernel.at_b(case.a.t(), bt.t(), c.view_mut(), Epilogue::default());
                    case.check(c.view(), 1.0, Flags::all().next().unwrap(), &format!("{kernel} at_b transposed"));
                    kernel.rows_dot(at.t(), case.b.t(), c.view_mut(), Epilogue::default());
                    case.check(c.view(), 1.0, Flags::all().next().unwrap(), &format!("{kernel} rows_dot transposed"));
                }
            });
        }
    }
}

#[test]
fn public_entry_points_match_reference() {
    // sgemm (beta 0, 1 and -0.5), sgemm_bias_act and sproduct on the process's kernel.
    let case = Case::new(37, 65, 66, false);
    for beta in [0.0f32, 1.0, -0.5] {
        let mut c = case.c0.clone();
        gemm::sgemm(0.75, case.a.view(), case.b.view(), beta, c.view_mut());
        let u = f64::from(f32::EPSILON) / 2.0;
        let gamma = (case.k + 3) as f64 * u / (1.0 - (case.k + 3) as f64 * u);
        for ((i, j), &g) in c.indexed_iter() {
            let c0 = f64::from(beta) * f64::from(case.c0[[i, j]]);
            let want = 0.75 * case.exact[[i, j]] + c0;
            let bound = gamma * (0.75 * case.mag[[i, j]] + c0.abs());
            assert!((f64::from(g) - want).abs() <= bound, "sgemm beta {beta}: C[{i},{j}]");
        }
    }
    for relu in [false, true] {
        let flags = Flags { accumulate: false, bias: true, relu, mask: false };
        let mut c = Array2::zeros((case.m, case.n));
        gemm::sgemm_bias_act(case.a.view(), case.b.view(), &case.bias, relu, c.view_mut());
        case.check(c.view(), 1.0, flags, "sgemm_bias_act");
        let fresh = gemm::sproduct(case.a.view(), case.b.view(), Some(&case.bias), relu);
        case.check(fresh.view(), 1.0, flags, "sproduct");
    }
    let plain = gemm::sproduct(case.a.view(), case.b.view(), None, false);
    case.check(plain.view(), 1.0, Flags::all().next().unwrap(), "sproduct without bias");
}

#[test]
fn kernel_names_round_trip() {
    for k in Kernel::ALL {
        assert_eq!(Kernel::from_name(k.name()), Some(k));
    }
    assert_eq!(Kernel::from_name("sse"), None);
    assert!(Kernel::Portable.available());
    assert!(Kernel::detect().available());
}
