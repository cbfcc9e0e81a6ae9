//! Matrix multiply kernels: one per instruction set behind one dispatch layer, [`Kernel`].
//!
//! Every kernel offers the same four operations, each with the same [`Epilogue`]
//! (accumulate, bias row, ReLU, a saved ReLU mask), applied to a register tile before it is
//! stored so that no pass re-reads the result:
//! - [`Kernel::gemm`]: `C = epi(alpha A B)` for any shapes and layouts, split over the cores by
//!   row blocks (the tape's matmuls, through [`sgemm`], [`sgemm_bias_act`] and [`sproduct`]);
//! - [`Kernel::rows_packed`]: `C = epi(A B)` on the calling thread for a chunk of rows against
//!   a weight packed once for that kernel ([`Kernel::pack`], [`Packed`]): the fused schedules'
//!   forward and backward products;
//! - [`Kernel::at_b`]: `C = epi(P^T U)` on the calling thread: their weight gradients;
//! - [`Kernel::rows_dot`]: `C = epi(A B)` from B's transpose, one dot product per element, on
//!   the calling thread: outputs too narrow for a panel (a network's last layer of 1 or 3).
//!
//! The kernels: [`Kernel::Avx512`] (AVX-512F, 32 zmm registers) and [`Kernel::Avx2`] (AVX2 +
//! FMA, 16 ymm registers: AMD Zen 1-3, older Intel) share one tile and one set of loops,
//! written over a vector type (`simd.rs`, `driver.rs`), with tile shapes sized for each
//! register file (`avx512.rs`, `avx2.rs`); both sum every element over k in the same order
//! with one FMA per term, so they give the same bits. [`Kernel::Portable`] is ndarray's
//! matrixmultiply (one thread) with the epilogue as a separate pass, for other CPUs.
//!
//! [`kernel`] picks the best the CPU has, once per process; `NSR_GEMM=avx512|avx2|portable`
//! forces one. `f64` (gradient checks) always takes matrixmultiply ([`dgemm`]).

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod dot;
mod driver;
mod epilogue;
mod packed;
mod portable;
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
mod simd;

pub use epilogue::Epilogue;
pub use packed::Packed;

use ndarray::{Array2, ArrayView2, ArrayViewMut2, linalg::general_mat_mul};
use std::fmt;
use std::sync::OnceLock;

/// The widest output [`Kernel::rows_dot`] computes faster than [`Kernel::rows_packed`] (which
/// costs the same up to 16 columns). Measured on a 128-row chunk against a 128 x n weight, one
/// thread, median of 41 x 100 calls, rows_dot against rows_packed: AVX-512 n = 1 1.0 against
/// 4.7 us, n = 3 1.9 against 4.6, n = 4 3.5 against 4.6, n = 5 4.8 against 5.0, n = 8 6.9
/// against 5.0; AVX2 n = 1 1.5 against 5.6, n = 3 2.7 against 5.5, n = 4 4.8 against 6.5.
pub const NARROW: usize = 4;

/// An `f32` matrix multiply kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// AVX-512F, multi-threaded general GEMM.
    Avx512,
    /// AVX2 + FMA, multi-threaded general GEMM.
    Avx2,
    /// ndarray's (matrixmultiply) portable kernel, one thread, the epilogue a separate pass.
    Portable,
}

/// Runs `$simd` with `$S` the kernel's instruction set, or `$portable`.
macro_rules! by_isa {
    ($kernel:expr, $S:ident => $simd:expr, portable => $portable:expr) => {
        match $kernel {
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => {
                type $S = avx512::Avx512;
                $simd
            }
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                type $S = avx2::Avx2;
                $simd
            }
            Kernel::Portable => $portable,
            #[allow(unreachable_patterns)]
            k => panic!("the {k} kernel needs an x86-64 CPU"),
        }
    };
}

impl Kernel {
    /// Every kernel, fastest first.
    pub const ALL: [Kernel; 3] = [Kernel::Avx512, Kernel::Avx2, Kernel::Portable];

    /// Whether this CPU can run the kernel.
    pub fn available(self) -> bool {
        #[cfg(not(target_arch = "x86_64"))]
        if self != Kernel::Portable {
            return false;
        }
        by_isa!(self, S => <S as simd::Simd>::available(), portable => true)
    }

    /// The fastest kernel this CPU can run.
    pub fn detect() -> Kernel {
        Kernel::ALL.into_iter().find(|k| k.available()).unwrap_or(Kernel::Portable)
    }

    /// Whether a product without accumulation on this kernel stores every element of a
    /// row-major C (for k > 0) and reads none: true for the SIMD kernels; the portable kernel's
    /// matrixmultiply is not promised to leave C unread.
    pub(crate) fn writes_every_element(self) -> bool {
        self != Kernel::Portable
    }

    /// The name `NSR_GEMM` takes.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Avx512 => "avx512",
            Kernel::Avx2 => "avx2",
            Kernel::Portable => "portable",
        }
    }

    /// The kernel named `name` (as [`Kernel::name`] gives it).
    pub fn from_name(name: &str) -> Option<Kernel> {
        Kernel::ALL.into_iter().find(|k| k.name() == name)
    }

    /// `C = epi(alpha A B)` for any shapes and layouts, split over the cores by row blocks
    /// unless `parallel` is false (for callers that already split work).
    ///
    /// # Panics
    /// If the CPU lacks the kernel, the shapes disagree, or the epilogue does not fit C.
    pub fn gemm(
        self,
        alpha: f32,
        a: ArrayView2<'_, f32>,
        b: ArrayView2<'_, f32>,
        c: ArrayViewMut2<'_, f32>,
        epi: Epilogue<'_>,
        parallel: bool,
    ) {
        by_isa!(self, S => driver::gemm::<S>(alpha, a, b, c, epi, parallel), portable => portable::gemm(alpha, a, b, c, epi))
    }

    /// `b` (`k x n`, any layout) packed for [`Kernel::rows_packed`] on this kernel.
    pub fn pack(self, b: ArrayView2<'_, f32>) -> Packed {
        use simd::Simd;
        let width = by_isa!(self, S => S::ROWS_V * S::LANES, portable => b.ncols());
        Packed::new(self, b, width)
    }

    /// `C = epi(A B)` with B packed by [`Kernel::pack`], on the calling thread (the caller
    /// splits rows over the cores). A may have any layout (copied unless its rows are
    /// contiguous); C and the mask need unit column strides.
    ///
    /// # Panics
    /// If `b` was packed for another kernel, or as [`Kernel::gemm`].
    pub fn rows_packed(self, a: ArrayView2<'_, f32>, b: &Packed, c: ArrayViewMut2<'_, f32>, epi: Epilogue<'_>) {
        assert_eq!(b.kernel, self, "B was packed for another kernel");
        by_isa!(self, S => driver::rows_packed::<S>(a, b, c, epi), portable => portable::rows_packed(a, b, c, epi))
    }

    /// `C = epi(A B)` with B given as its transpose `bt` (`n x k`), each element one dot
    /// product of a row of A and a row of `bt`, on the calling thread: for outputs too narrow
    /// for [`Kernel::rows_packed`], whose tile spreads C's columns over the lanes (n = 3 leaves
    /// 13 of 16 idle, and every multiply-add costs a broadcast of A). A and `bt` may have any
    /// layout (copied unless their rows are contiguous); C and the mask need unit column
    /// strides. [`NARROW`] is the widest C it is the faster kernel for.
    ///
    /// # Panics
    /// As [`Kernel::gemm`].
    pub fn rows_dot(
        self,
        a: ArrayView2<'_, f32>,
        bt: ArrayView2<'_, f32>,
        c: ArrayViewMut2<'_, f32>,
        epi: Epilogue<'_>,
    ) {
        by_isa!(self, S => dot::rows_dot::<S>(a, bt, c, epi), portable => portable::gemm(1.0, a, bt.t(), c, epi))
    }

    /// `C = epi(P^T U)` with P `k x m` and U `k x n` (weight gradients: rows of inputs and of
    /// output cotangents), on the calling thread; C and the mask need unit column strides.
    ///
    /// # Panics
    /// As [`Kernel::gemm`].
    pub fn at_b(self, p: ArrayView2<'_, f32>, u: ArrayView2<'_, f32>, c: ArrayViewMut2<'_, f32>, epi: Epilogue<'_>) {
        by_isa!(self, S => driver::at_b::<S>(p, u, c, epi), portable => portable::gemm(1.0, p.t(), u, c, epi))
    }
}

impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The kernel chosen for this process: `NSR_GEMM` when set, else [`Kernel::detect`]. Read
/// once.
///
/// # Panics
/// If `NSR_GEMM` names no kernel, or one this CPU cannot run (a benchmark that asked for a
/// kernel should not quietly measure another).
pub fn kernel() -> Kernel {
    static CHOICE: OnceLock<Kernel> = OnceLock::new();
    *CHOICE.get_or_init(|| match std::env::var("NSR_GEMM") {
        Ok(name) => {
            let names = Kernel::ALL.map(Kernel::name).join(", ");
            let k =
                Kernel::from_name(name.trim()).unwrap_or_else(|| panic!("NSR_GEMM={name:?}: expected one of {names}"));
            let have: Vec<_> = Kernel::ALL.into_iter().filter(|k| k.available()).map(Kernel::name).collect();
            assert!(k.available(), "NSR_GEMM={name}: this CPU cannot run it (it can run {})", have.join(", "));
            k
        }
        Err(_) => Kernel::detect(),
    })
}

/// `C = alpha A B + beta C` in `f32` on [`kernel`], over the cores.
pub fn sgemm(alpha: f32, a: ArrayView2<'_, f32>, b: ArrayView2<'_, f32>, beta: f32, mut c: ArrayViewMut2<'_, f32>) {
    let epi = if beta == 0.0 {
        Epilogue::default()
    } else {
        if beta != 1.0 {
            c.map_inplace(|v| *v *= beta);
        }
        Epilogue::ACCUMULATE
    };
    kernel().gemm(alpha, a, b, c, epi, true)
}

/// `C = act(A B + bias)` in `f32` on [`kernel`], the bias and ReLU in its epilogue.
pub fn sgemm_bias_act(
    a: ArrayView2<'_, f32>,
    b: ArrayView2<'_, f32>,
    bias: &[f32],
    relu: bool,
    c: ArrayViewMut2<'_, f32>,
) {
    kernel().gemm(1.0, a, b, c, Epilogue { bias: Some(bias), relu, ..Epilogue::default() }, true)
}

/// A fresh `act(A B + bias)` in `f32`; the SIMD kernels write every element, so the output is
/// never zero-filled first (a 2 MiB memset per layer otherwise).
pub fn sproduct(a: ArrayView2<'_, f32>, b: ArrayView2<'_, f32>, bias: Option<&[f32]>, relu: bool) -> Array2<f32> {
    let (m, n) = (a.nrows(), b.ncols());
    let epi = Epilogue { bias, relu, ..Epilogue::default() };
    let kernel = kernel();
    let every = kernel.writes_every_element() && a.ncols() == b.nrows() && a.ncols() > 0;
    // SAFETY: with no accumulation, k > 0 and a row-major C a SIMD kernel stores every element
    // of C and never reads it.
    unsafe { fresh((m, n), every, |c| kernel.gemm(1.0, a, b, c, epi, true)) }
}

/// A fresh row-major `f32` array that `write` fills: left uninitialised when `every` says
/// `write` stores every element (a large `calloc` from a warm heap clears every byte first),
/// else zeroed.
///
/// # Safety
/// With `every`, `write` must store every element and read none before storing it.
pub(crate) unsafe fn fresh(
    shape: (usize, usize),
    every: bool,
    write: impl FnOnce(ArrayViewMut2<'_, f32>),
) -> Array2<f32> {
    if !every {
        let mut c = Array2::zeros(shape);
        write(c.view_mut());
        return c;
    }
    let mut c = Array2::<f32>::uninit(shape);
    // SAFETY: MaybeUninit<f32> has f32's layout; the caller stores every element before any
    // is read.
    unsafe {
        write(ArrayViewMut2::from_shape_ptr(shape, c.as_mut_ptr() as *mut f32));
        c.assume_init()
    }
}

/// Portable `C = act(A B + bias)` for any [`crate::Real`]: GEMM, then one pass for bias and
/// activation (the `f64` path).
pub fn gemm_bias_act_portable<T: crate::Real>(
    a: ArrayView2<'_, T>,
    b: ArrayView2<'_, T>,
    bias: &[T],
    relu: bool,
    c: ArrayViewMut2<'_, T>,
) {
    portable::gemm_bias_act(a, b, bias, relu, c)
}

/// `C = alpha A B + beta C` in `f64` (matrixmultiply).
pub fn dgemm(alpha: f64, a: ArrayView2<'_, f64>, b: ArrayView2<'_, f64>, beta: f64, mut c: ArrayViewMut2<'_, f64>) {
    general_mat_mul(alpha, &a, &b, beta, &mut c);
}
