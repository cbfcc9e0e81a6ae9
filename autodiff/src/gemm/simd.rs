//! The register tile every SIMD kernel is built from, written once over a vector type.
//!
//! A tile computes `H` rows by `V` vectors of C: at each depth step it loads `V` vectors of B,
//! broadcasts one element of A per row and issues `H x V` fused multiply-adds into
//! accumulators that stay in registers, then stores through the [`Epilogue`](super::Epilogue)
//! once. The drivers ([`super::driver`]) differ only in where A and B come from: A as rows
//! ([`RowMajor`], the training step's activations) or as columns ([`KMajor`], a packed block
//! or the `P` of `P^T U`), B as rows of a zero-padded panel or of a matrix whose last vector is
//! partial (`EDGE`).
//!
//! An instruction set implements [`Simd`] (a dozen one-instruction operations) and invokes
//! [`isa_tiles!`], which compiles the depth loop and the store with its target features and
//! maps run-time tile sizes onto the constant ones. Every kernel sums each output element over
//! k in order, one FMA per term, from zero: the AVX2 and AVX-512 kernels give the same bits.

/// Vector operations of one instruction set, plus the tile shapes tuned for it.
///
/// # Safety
/// Implementations may assume the CPU has the instruction set whenever [`Simd::available`]
/// is true; every `unsafe fn` here may be called only then, with pointers valid for the
/// lanes it touches.
pub(super) unsafe trait Simd: Copy + 'static {
    /// `LANES` floats.
    type V: Copy;
    /// The lanes an edge load or store touches.
    type Mask: Copy;
    /// Floats per vector.
    const LANES: usize;
    /// Rows of the [`rows_packed`](super::driver::rows_packed) tile.
    const ROWS_H: usize;
    /// Vectors of the `rows_packed` tile (its panel is `ROWS_V * LANES` floats wide).
    const ROWS_V: usize;
    /// Rows of the general kernel's tile on a packed A (the height of its micro-panels).
    const GEMM_H: usize;
    /// Vectors of the general kernel's tile on a packed A.
    const GEMM_V: usize;
    /// Rows of the [`at_b`](super::driver::at_b) tile.
    const GRAD_H: usize;
    /// Vectors of the `at_b` tile.
    const GRAD_V: usize;
    /// Rows of the [`rows_dot`](super::dot::rows_dot) tile.
    const DOT_H: usize;
    /// Outputs of the `rows_dot` tile (its dot products per row).
    const DOT_O: usize;

    /// Whether this CPU has the instruction set.
    fn available() -> bool;
    /// Runs a tile whose A is [`RowMajor`], `h <= ROWS_H` rows by `v <= ROWS_V` vectors.
    ///
    /// # Safety
    /// As [`Tile`] describes.
    unsafe fn rows_tile<const EDGE: bool>(t: &Tile<RowMajor>, h: usize, v: usize);
    /// Runs a tile whose A is [`KMajor`], `h <= max(GEMM_H, GRAD_H)` rows by
    /// `v <= max(GEMM_V, GRAD_V)` vectors.
    ///
    /// # Safety
    /// As [`Tile`] describes.
    unsafe fn deep_tile<const EDGE: bool>(t: &Tile<KMajor>, h: usize, v: usize);
    /// Runs a dot-product tile, `h <= DOT_H` rows by `o <= DOT_O` outputs.
    ///
    /// # Safety
    /// As [`DotTile`](super::dot::DotTile) describes.
    unsafe fn dot_tile(t: &super::dot::DotTile, h: usize, o: usize);

    /// All zeros.
    unsafe fn zero() -> Self::V;
    /// `x` in every lane.
    unsafe fn splat(x: f32) -> Self::V;
    /// `LANES` floats at `p`.
    unsafe fn load(p: *const f32) -> Self::V;
    /// The lanes of `m` from `p`, zeros elsewhere (the others are not read).
    unsafe fn load_masked(p: *const f32, m: Self::Mask) -> Self::V;
    /// `LANES` floats to `p`.
    unsafe fn store(p: *mut f32, v: Self::V);
    /// The lanes of `m` to `p` (the others are not written).
    unsafe fn store_masked(p: *mut f32, m: Self::Mask, v: Self::V);
    /// Lanes `0..live` (`live <= LANES`).
    unsafe fn mask(live: usize) -> Self::Mask;
    /// `a b + c`, rounded once.
    unsafe fn fmadd(a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    /// `a + b`.
    unsafe fn add(a: Self::V, b: Self::V) -> Self::V;
    /// `a b`.
    unsafe fn mul(a: Self::V, b: Self::V) -> Self::V;
    /// `max(a, 0)`, 0 where `a` is NaN.
    unsafe fn relu(a: Self::V) -> Self::V;
    /// `r` where `h > 0`, else 0 (NaN in `h` counts as not).
    unsafe fn keep_positive(h: Self::V, r: Self::V) -> Self::V;
    /// The sum of the lanes, by halves: lane `i` plus lane `i + LANES / 2`, and so on down to
    /// one lane (every kernel adds a dot product's partial sums in this tree).
    unsafe fn sum_halves(v: Self::V) -> f32;
}

/// Implements the vector operations of [`Simd`] (inside an `unsafe impl Simd`) from a table:
/// each operation's arguments and the expression of intrinsics that computes it, in the
/// trait's order.
macro_rules! simd_ops {
    (
        zero() = $zero:expr,
        splat($x:ident) = $splat:expr,
        load($lp:ident) = $load:expr,
        load_masked($mp:ident, $mm:ident) = $load_masked:expr,
        store($sp:ident, $sv:ident) = $store:expr,
        store_masked($tp:ident, $tm:ident, $tv:ident) = $store_masked:expr,
        mask($live:ident) = $mask:expr,
        fmadd($fa:ident, $fb:ident, $fc:ident) = $fmadd:expr,
        add($aa:ident, $ab:ident) = $add:expr,
        mul($ma:ident, $mb:ident) = $mul:expr,
        relu($ra:ident) = $relu:expr,
        keep_positive($kh:ident, $kr:ident) = $keep:expr,
        sum_halves($hv:ident) = $halves:expr $(,)?
    ) => {
        // SAFETY (every operation): the CPU has the instruction set (the trait's contract), and
        // pointers are valid for the lanes touched (the caller's).
        #[inline(always)]
        unsafe fn zero() -> Self::V {
            unsafe { $zero }
        }
        #[inline(always)]
        unsafe fn splat($x: f32) -> Self::V {
            unsafe { $splat }
        }
        #[inline(always)]
        unsafe fn load($lp: *const f32) -> Self::V {
            unsafe { $load }
        }
        #[inline(always)]
        unsafe fn load_masked($mp: *const f32, $mm: Self::Mask) -> Self::V {
            unsafe { $load_masked }
        }
        #[inline(always)]
        unsafe fn store($sp: *mut f32, $sv: Self::V) {
            unsafe { $store }
        }
        #[inline(always)]
        unsafe fn store_masked($tp: *mut f32, $tm: Self::Mask, $tv: Self::V) {
            unsafe { $store_masked }
        }
        #[inline(always)]
        #[allow(unused_unsafe)] // AVX-512's is integer arithmetic
        unsafe fn mask($live: usize) -> Self::Mask {
            unsafe { $mask }
        }
        #[inline(always)]
        unsafe fn fmadd($fa: Self::V, $fb: Self::V, $fc: Self::V) -> Self::V {
            unsafe { $fmadd }
        }
        #[inline(always)]
        unsafe fn add($aa: Self::V, $ab: Self::V) -> Self::V {
            unsafe { $add }
        }
        #[inline(always)]
        unsafe fn mul($ma: Self::V, $mb: Self::V) -> Self::V {
            unsafe { $mul }
        }
        #[inline(always)]
        unsafe fn relu($ra: Self::V) -> Self::V {
            unsafe { $relu }
        }
        #[inline(always)]
        unsafe fn keep_positive($kh: Self::V, $kr: Self::V) -> Self::V {
            unsafe { $keep }
        }
        #[inline(always)]
        unsafe fn sum_halves($hv: Self::V) -> f32 {
            unsafe { $halves }
        }
    };
}
pub(super) use simd_ops;

/// Where a tile reads its A operand: element `(i, kk)` of an `H x k` block at `ptr`, either
/// as rows (`KMAJOR = false`: at `ptr + i ld + kk`, A broadcast straight from its rows) or as
/// columns (`KMAJOR = true`: at `ptr + kk ld + i`, a packed micro-panel or the `P` of `P^T U`).
#[derive(Clone, Copy)]
pub(super) struct Lhs<const KMAJOR: bool> {
    pub ptr: *const f32,
    pub ld: usize,
}

/// A as rows.
pub(super) type RowMajor = Lhs<false>;
/// A as columns.
pub(super) type KMajor = Lhs<true>;

impl<const KMAJOR: bool> Lhs<KMAJOR> {
    /// # Safety
    /// `(i, kk)` must lie in the block the tile was given.
    #[inline(always)]
    unsafe fn at(self, i: usize, kk: usize) -> f32 {
        let offset = if KMAJOR { kk * self.ld + i } else { i * self.ld + kk };
        // SAFETY: as the caller guarantees.
        unsafe { *self.ptr.add(offset) }
    }
}

/// One register tile's work: `C[0..H, 0..w] = epi(alpha sum_kk A[.., kk] B[kk, ..])`.
///
/// Valid when: `H` rows of A over depth `k` are readable through `a`; `k` rows of B at `b`
/// (row stride `ldb`) hold `V * LANES` readable floats each (zero padding past `w`), or,
/// with `EDGE`, `w` floats (the last vector loaded masked); `H` rows of C at `out.c` (row
/// stride `out.ldc`) hold `w` floats, as do the bias and mask rows when given.
pub(super) struct Tile<A> {
    pub k: usize,
    pub a: A,
    pub b: *const f32,
    pub ldb: usize,
    pub out: Out,
}

/// Where and how a tile stores: C, its live width, and the epilogue as raw pointers.
#[derive(Clone, Copy)]
pub(super) struct Out {
    pub c: *mut f32,
    pub ldc: usize,
    /// Live columns (`(V - 1) LANES < w <= V LANES`).
    pub w: usize,
    /// Scale of the product (1 skips the multiply).
    pub alpha: f32,
    pub accumulate: bool,
    /// The bias at the tile's first column.
    pub bias: Option<*const f32>,
    pub relu: bool,
    /// The mask at the tile's first element, and its row stride.
    pub mask: Option<(*const f32, usize)>,
}

// SAFETY: an `Out` is handed to worker threads whose tiles write disjoint rows of C and only
// read the bias and mask (the drivers guarantee it).
unsafe impl Send for Out {}
// SAFETY: as above.
unsafe impl Sync for Out {}

impl Out {
    /// The same store `r` rows down and `j` columns right, `w` wide.
    ///
    /// # Safety
    /// The moved pointers must stay inside C (and the bias and mask).
    #[inline(always)]
    pub unsafe fn at(self, r: usize, j: usize, w: usize) -> Out {
        // SAFETY: as the caller guarantees.
        unsafe {
            Out {
                c: self.c.add(r * self.ldc + j),
                w,
                bias: self.bias.map(|b| b.add(j)),
                mask: self.mask.map(|(h, ld)| (h.add(r * ld + j), ld)),
                ..self
            }
        }
    }
}

/// The depth loop: `H x V` accumulators over `k` steps. Each ISA wraps it in a function of its
/// own that is compiled with the ISA's features and never inlined, so that the accumulators
/// live in registers whatever the store does with them (inlined, LLVM kept a memory copy of
/// the array when it did not unroll the epilogue, and stored all of it on every depth step:
/// 2.5x slower).
///
/// # Safety
/// As [`Tile`] describes; the CPU has `S`.
#[inline(always)]
pub(super) unsafe fn products<S: Simd, const KMAJOR: bool, const EDGE: bool, const H: usize, const V: usize>(
    k: usize,
    a: Lhs<KMAJOR>,
    b: *const f32,
    ldb: usize,
    w: usize,
) -> [[S::V; V]; H] {
    // SAFETY (whole body): as the caller guarantees.
    unsafe {
        let mut acc = [[S::zero(); V]; H];
        let last = if EDGE { S::mask(w - (V - 1) * S::LANES) } else { S::mask(0) };
        let mut bp = b;
        for kk in 0..k {
            let bv: [S::V; V] = std::array::from_fn(|v| {
                if EDGE && v + 1 == V {
                    S::load_masked(bp.add(v * S::LANES), last)
                } else {
                    S::load(bp.add(v * S::LANES))
                }
            });
            for (i, acc) in acc.iter_mut().enumerate() {
                let x = S::splat(a.at(i, kk));
                for (acc, &bv) in acc.iter_mut().zip(&bv) {
                    *acc = S::fmadd(x, bv, *acc);
                }
            }
            bp = bp.add(ldb);
        }
        acc
    }
}

/// Stores a finished tile through its epilogue: `alpha`, `+ C`, `+ bias`, ReLU, mask, in that
/// order (as [`Epilogue::pointwise`](super::Epilogue) does on the portable path). Full vectors
/// use plain loads and stores, the partial last one masked ones (AVX2's masked store is
/// microcoded on AMD).
///
/// # Safety
/// As [`Tile`] describes; the CPU has `S`.
#[inline(always)]
pub(super) unsafe fn store<S: Simd, const H: usize, const V: usize>(acc: [[S::V; V]; H], out: &Out) {
    // SAFETY (whole body): as the caller guarantees; every access of the partial vector is
    // masked to the live columns.
    unsafe {
        let edge = S::mask(out.w % S::LANES);
        let full = out.w / S::LANES;
        let bias: [S::V; V] = std::array::from_fn(|v| match out.bias {
            Some(b) => load::<S>(b.add(v * S::LANES), v < full, edge),
            None => S::zero(),
        });
        let alpha = S::splat(out.alpha);
        for (i, acc) in acc.iter().enumerate() {
            let p = out.c.add(i * out.ldc);
            for (v, &r) in acc.iter().enumerate() {
                let at = v * S::LANES;
                let mut r = if out.alpha == 1.0 { r } else { S::mul(r, alpha) };
                if out.accumulate {
                    r = S::add(r, load::<S>(p.add(at), v < full, edge));
                }
                if out.bias.is_some() {
                    r = S::add(r, bias[v]);
                }
                if out.relu {
                    r = S::relu(r);
                }
                if let Some((h, ld)) = out.mask {
                    r = S::keep_positive(load::<S>(h.add(i * ld + at), v < full, edge), r);
                }
                if v < full { S::store(p.add(at), r) } else { S::store_masked(p.add(at), edge, r) }
            }
        }
    }
}

/// A full vector, or the live lanes of a partial one.
///
/// # Safety
/// As [`Simd::load`] or [`Simd::load_masked`].
#[inline(always)]
unsafe fn load<S: Simd>(p: *const f32, full: bool, edge: S::Mask) -> S::V {
    // SAFETY: as the caller guarantees.
    unsafe { if full { S::load(p) } else { S::load_masked(p, edge) } }
}

/// Implements [`Simd::rows_tile`], [`Simd::deep_tile`] and [`Simd::dot_tile`] for an
/// instruction set (inside its `unsafe impl Simd`): the depth loop and the store compiled with
/// `$features`, and a match from run-time tile sizes to the constant ones, for the heights and
/// vector (or output) counts listed (each a function of its own; listing only the sizes a driver
/// can ask for keeps the count down). `by` is the number of vectors that hold
/// [`DOT_LANES`](super::dot::DOT_LANES) floats.
macro_rules! isa_tiles {
    ($features:literal, rows: $rh:tt x $rv:tt, deep: $dh:tt x $dv:tt, dot: $oh:tt x $oo:tt by $parts:literal) => {
        unsafe fn rows_tile<const EDGE: bool>(t: &$crate::gemm::simd::Tile<$crate::gemm::simd::RowMajor>, h: usize, v: usize) {
            $crate::gemm::simd::isa_tiles!(@match $features, t, h, v, $rh, $rv)
        }
        unsafe fn deep_tile<const EDGE: bool>(t: &$crate::gemm::simd::Tile<$crate::gemm::simd::KMajor>, h: usize, v: usize) {
            $crate::gemm::simd::isa_tiles!(@match $features, t, h, v, $dh, $dv)
        }
        unsafe fn dot_tile(t: &$crate::gemm::dot::DotTile, h: usize, o: usize) {
            $crate::gemm::simd::isa_tiles!(@dot_match t, h, o, $parts, $oh, $oo)
        }
    };
    (@dot_match $t:ident, $h:ident, $o:ident, $parts:literal, [$($hs:literal)*], $os:tt) => {
        match $h {
            $($hs => $crate::gemm::simd::isa_tiles!(@dot_outputs $t, $hs, $o, $parts, $os),)*
            _ => unreachable!("dot tile height {}", $h),
        }
    };
    (@dot_outputs $t:ident, $hs:literal, $o:ident, $parts:literal, [$($os:literal)*]) => {
        match $o {
            // SAFETY: as the caller guarantees; `Self` is available (checked by the driver).
            $($os => unsafe { dot::<$hs, $os, $parts>($t) },)*
            _ => unreachable!("dot tile outputs {}", $o),
        }
    };
    (@match $features:literal, $t:ident, $h:ident, $v:ident, [$($hs:literal)*], $vs:tt) => {
        match $h {
            $($hs => $crate::gemm::simd::isa_tiles!(@vectors $features, $t, $hs, $v, $vs),)*
            _ => unreachable!("tile height {}", $h),
        }
    };
    (@vectors $features:literal, $t:ident, $hs:literal, $v:ident, [$($vs:literal)*]) => {
        match $v {
            // SAFETY: as the caller guarantees; `Self` is available (checked by the driver).
            $($vs => unsafe { tile::<_, EDGE, $hs, $vs>($t) },)*
            _ => unreachable!("tile vectors {}", $v),
        }
    };
    (@fns $isa:ty, $features:literal) => {
        /// [`products`](crate::gemm::simd::products) compiled for this instruction set.
        #[target_feature(enable = $features)]
        #[inline(never)]
        unsafe fn products<const KMAJOR: bool, const EDGE: bool, const H: usize, const V: usize>(
            k: usize,
            a: $crate::gemm::simd::Lhs<KMAJOR>,
            b: *const f32,
            ldb: usize,
            w: usize,
        ) -> [[<$isa as $crate::gemm::simd::Simd>::V; V]; H] {
            // SAFETY: as the caller guarantees.
            unsafe { $crate::gemm::simd::products::<$isa, KMAJOR, EDGE, H, V>(k, a, b, ldb, w) }
        }

        /// One tile: the depth loop, then the store.
        #[target_feature(enable = $features)]
        unsafe fn tile<const KMAJOR: bool, const EDGE: bool, const H: usize, const V: usize>(
            t: &$crate::gemm::simd::Tile<$crate::gemm::simd::Lhs<KMAJOR>>,
        ) {
            // SAFETY: as the caller guarantees.
            unsafe {
                let acc = products::<KMAJOR, EDGE, H, V>(t.k, t.a, t.b, t.ldb, t.out.w);
                $crate::gemm::simd::store::<$isa, H, V>(acc, &t.out)
            }
        }

        /// [`dots`](crate::gemm::dot::dots) compiled for this instruction set.
        #[target_feature(enable = $features)]
        #[inline(never)]
        unsafe fn dot<const H: usize, const O: usize, const P: usize>(t: &$crate::gemm::dot::DotTile) {
            // SAFETY: as the caller guarantees.
            unsafe { $crate::gemm::dot::dots::<$isa, H, O, P>(t) }
        }
    };
}
pub(super) use isa_tiles;
