//! The shared machinery behind batch evaluation: a point kernel that both the scalar and the
//! vectorised paths call, so `distance_batch` equals `distance` bit for bit.

use crate::{Points, Sdf, Vec3};

/// A distance formula on bare coordinates, `#[inline(always)]` in implementations so it is
/// compiled into each SIMD clone of [`eval_batch`].
pub(crate) trait Kernel: Sync {
    /// Signed distance at `(x, y, z)`.
    fn eval(&self, x: f32, y: f32, z: f32) -> f32;
}

/// `out[i] = k.eval(x[i], y[i], z[i])`, compiled for AVX-512 and AVX2+FMA with runtime dispatch.
/// Rust never contracts `a * b + c` into FMA by itself, so every clone rounds as the scalar path.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
pub(crate) fn eval_batch<K: Kernel>(k: &K, x: &[f32], y: &[f32], z: &[f32], out: &mut [f32]) {
    let n = out.len();
    let (x, y, z) = (&x[..n], &y[..n], &z[..n]);
    for i in 0..n {
        out[i] = k.eval(x[i], y[i], z[i]);
    }
}

/// Batch entry point for kernels: checks lengths, then runs [`eval_batch`].
pub(crate) fn kernel_batch<K: Kernel>(k: &K, p: Points<'_>, out: &mut [f32]) {
    assert_eq!(p.len(), out.len(), "distance_batch: output length differs from the batch");
    eval_batch(k, p.x, p.y, p.z, out);
}

/// An unnormalised gradient formula on bare coordinates, for vectorised normals. It may return non-finite
/// or zero vectors at degenerate points (medial axes, overflow); [`normal_kernel_batch`] sends those to the
/// robust gradient ([`kernel_normal`]).
pub(crate) trait GradKernel: Sdf {
    /// A vector parallel to the gradient at `(x, y, z)`.
    fn grad(&self, x: f32, y: f32, z: f32) -> [f32; 3];
}

/// `g / |g|` for the kernel's gradient formula at one point: the shared arithmetic of the scalar and the
/// vectorised normals, so both round alike.
#[inline(always)]
fn fast_normal<K: GradKernel>(k: &K, x: f32, y: f32, z: f32) -> Vec3 {
    let [gx, gy, gz] = k.grad(x, y, z);
    let inv = 1.0 / (gx * gx + gy * gy + gz * gz).sqrt();
    Vec3::new(gx * inv, gy * inv, gz * inv)
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn normal_lanes<K: GradKernel>(k: &K, x: &[f32], y: &[f32], z: &[f32], out: &mut [Vec3]) {
    let n = out.len();
    let (x, y, z) = (&x[..n], &y[..n], &z[..n]);
    for i in 0..n {
        out[i] = fast_normal(k, x[i], y[i], z[i]);
    }
}

/// The unit normal at `p` for kernels: the fast formula, or the normalised robust gradient where that is not
/// finite. Implementations of [`Sdf::normal`] call this so scalar and batch normals agree bit for bit.
pub(crate) fn kernel_normal<K: GradKernel>(k: &K, p: Vec3) -> Vec3 {
    let n = fast_normal(k, p.x, p.y, p.z);
    if n.iter().all(|c| c.is_finite()) {
        return n;
    }
    let g = k.gradient(p);
    let len = g.norm();
    if len > 0.0 && len.is_finite() { g / len } else { Vec3::zeros() }
}

/// Unit normals for a batch: the vectorised formula, then the robust path wherever it was not finite.
pub(crate) fn normal_kernel_batch<K: GradKernel>(k: &K, p: Points<'_>, out: &mut [Vec3]) {
    assert_eq!(p.len(), out.len(), "normal_batch: output length differs from the batch");
    normal_lanes(k, p.x, p.y, p.z, out);
    for (i, o) in out.iter_mut().enumerate() {
        if !o.iter().all(|c| c.is_finite()) {
            *o = kernel_normal(k, p.get(i));
        }
    }
}

/// Points per stack chunk in the operations' batch paths (3 x 256 f32 = 3 KiB of stack).
pub(crate) const CHUNK: usize = 256;

/// Evaluates `inner` at `map(p)` for every point of the batch, through stack buffers of
/// [`CHUNK`] points so the inner field's vectorised batch path still runs and nothing is allocated.
pub(crate) fn mapped_batch<S: Sdf + ?Sized>(
    inner: &S,
    p: Points<'_>,
    out: &mut [f32],
    map: impl Fn(f32, f32, f32) -> (f32, f32, f32),
) {
    assert_eq!(p.len(), out.len(), "distance_batch: output length differs from the batch");
    let (mut xs, mut ys, mut zs) = ([0.0f32; CHUNK], [0.0f32; CHUNK], [0.0f32; CHUNK]);
    for (c, o) in out.chunks_mut(CHUNK).enumerate() {
        let start = c * CHUNK;
        let m = o.len();
        for j in 0..m {
            let (a, b, d) = map(p.x[start + j], p.y[start + j], p.z[start + j]);
            (xs[j], ys[j], zs[j]) = (a, b, d);
        }
        inner.distance_batch(Points::new(&xs[..m], &ys[..m], &zs[..m]), o);
    }
}

/// Evaluates `b` on the batch chunk by chunk and folds it into `out` (which already holds the
/// first operand's distances) with `combine(out, b)`.
pub(crate) fn combine_batch<S: Sdf + ?Sized>(b: &S, p: Points<'_>, out: &mut [f32], combine: impl Fn(f32, f32) -> f32) {
    let mut tmp = [0.0f32; CHUNK];
    for (c, o) in out.chunks_mut(CHUNK).enumerate() {
        let start = c * CHUNK;
        let m = o.len();
        let end = start + m;
        b.distance_batch(Points::new(&p.x[start..end], &p.y[start..end], &p.z[start..end]), &mut tmp[..m]);
        for j in 0..m {
            o[j] = combine(o[j], tmp[j]);
        }
    }
}

/// Length of `(x, y, z)` written out so scalar and batch paths sum in the same order.
#[inline(always)]
pub(crate) fn len3(x: f32, y: f32, z: f32) -> f32 {
    (x * x + y * y + z * z).sqrt()
}

/// Length of `(x, y)` without overflow or underflow: the plain square root where the squares are in range
/// (nearly always), `hypot` otherwise. Much cheaper than `hypot` alone, which does not vectorise.
#[inline]
pub(crate) fn hypot2(x: f32, y: f32) -> f32 {
    let r2 = x * x + y * y;
    if r2.is_normal() && r2 < f32::MAX { r2.sqrt() } else { x.hypot(y) }
}

/// Length of `(x, y)`.
#[inline(always)]
pub(crate) fn len2(x: f32, y: f32) -> f32 {
    (x * x + y * y).sqrt()
}

/// `v / |v|`; `fallback` where `v` is zero (a medial point: any unit vector is a valid
/// subgradient there); NaN where `v` holds NaN. Divides by the largest component first so huge
/// vectors do not overflow the squared norm.
#[inline]
pub(crate) fn unit_or(v: Vec3, fallback: Vec3) -> Vec3 {
    // Fast path for the usual case (renderers ask for normals at moderate points): a normal, finite squared norm.
    let n2 = v.norm_squared();
    if n2.is_normal() && n2 < f32::MAX {
        return v / n2.sqrt();
    }
    let m = v.amax();
    if m.is_nan() || v.iter().any(|c| c.is_nan()) {
        return Vec3::repeat(f32::NAN);
    }
    if m == 0.0 {
        return fallback;
    }
    if m.is_infinite() {
        // Keep only the infinite components' directions.
        return unit_or(v.map(|c| if c.is_infinite() { c.signum() } else { 0.0 }), fallback);
    }
    let w = v / m;
    w / w.norm()
}

/// A 3x3 matrix applied with a fixed summation order, so scalar and batch paths agree exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rows(pub [[f32; 3]; 3]);

impl Rows {
    pub(crate) fn from_matrix(m: &crate::Mat3) -> Self {
        Rows(std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])))
    }

    #[inline(always)]
    pub(crate) fn apply(&self, x: f32, y: f32, z: f32) -> (f32, f32, f32) {
        let r = &self.0;
        (
            r[0][0] * x + r[0][1] * y + r[0][2] * z,
            r[1][0] * x + r[1][1] * y + r[1][2] * z,
            r[2][0] * x + r[2][1] * y + r[2][2] * z,
        )
    }
}
