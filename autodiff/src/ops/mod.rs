//! The ops, one per file. Each defines its forward value and its backward rule side by side;
//! every backward rule is written in these same ops, so gradients are differentiable again.

mod abs;
mod add;
mod affine;
mod blend;
mod broadcast_to;
mod clamp;
mod concat;
mod cos;
mod cumsum;
mod div;
mod embed;
mod exp;
mod expm1;
mod index_add;
mod index_select;
mod linear;
mod log;
mod matmul;
mod maximum;
mod minimum;
mod mul;
mod neg;
mod norm;
mod operators;
mod relu;
mod relu_grad;
mod relu_mlp;
mod reshape;
mod select;
mod sigmoid;
mod sin;
mod slice;
mod softplus;
mod sqrt;
mod square;
mod sub;
mod sum;
mod transpose;

pub use blend::{Blend, Interpolator};
pub use concat::concat;
pub use relu_mlp::{relu_mlp, relu_mlp_fused, relu_mlp_ops};
pub use select::where_;

use crate::Real;
use crate::par::{PAR_MIN_ELEMS, SendPtr, for_ranges};
use ndarray::{Array2, Zip};

/// Numpy broadcasting of two 2-D shapes.
///
/// # Panics
/// If an axis differs and neither side is 1.
pub(crate) fn broadcast_shape(a: (usize, usize), b: (usize, usize)) -> (usize, usize) {
    let axis = |x: usize, y: usize| match (x, y) {
        _ if x == y => x,
        (1, _) => y,
        (_, 1) => x,
        _ => panic!("shapes {a:?} and {b:?} do not broadcast"),
    };
    (axis(a.0, b.0), axis(a.1, b.1))
}

/// `f` applied elementwise; split over the cores for large contiguous inputs.
pub(crate) fn map<T: Real>(x: &Array2<T>, f: impl Fn(T) -> T + Sync) -> Array2<T> {
    match x.as_slice() {
        Some(src) if src.len() >= PAR_MIN_ELEMS => {
            let mut out = Array2::<T>::uninit(x.dim());
            let dst = SendPtr(out.as_mut_ptr() as *mut T);
            for_ranges(src.len(), PAR_MIN_ELEMS / 2, |r| {
                for i in r {
                    // SAFETY: ranges are disjoint and within the freshly allocated output.
                    unsafe { dst.get().add(i).write(f(src[i])) };
                }
            });
            // SAFETY: every element was written above.
            unsafe { out.assume_init() }
        }
        _ => x.mapv(f),
    }
}

/// `f(a, b)` elementwise with broadcasting.
pub(crate) fn zip_map<T: Real>(a: &Array2<T>, b: &Array2<T>, f: impl Fn(T, T) -> T + Sync) -> Array2<T> {
    let shape = broadcast_shape(a.dim(), b.dim());
    if a.dim() == b.dim()
        && let (Some(sa), Some(sb)) = (a.as_slice(), b.as_slice())
        && sa.len() >= PAR_MIN_ELEMS
    {
        let mut out = Array2::<T>::uninit(shape);
        let dst = SendPtr(out.as_mut_ptr() as *mut T);
        for_ranges(sa.len(), PAR_MIN_ELEMS / 2, |r| {
            for i in r {
                // SAFETY: ranges are disjoint and within the freshly allocated output.
                unsafe { dst.get().add(i).write(f(sa[i], sb[i])) };
            }
        });
        // SAFETY: every element was written above.
        return unsafe { out.assume_init() };
    }
    let av = a.broadcast(shape).expect("broadcast checked");
    let bv = b.broadcast(shape).expect("broadcast checked");
    Zip::from(&av).and(&bv).map_collect(|&x, &y| f(x, y))
}

/// 1 where `p` holds, else 0: the derivative masks of the piecewise ops (constants, whose own
/// derivative is zero almost everywhere).
pub(crate) fn mask<T: Real>(x: &Array2<T>, p: impl Fn(T) -> bool + Sync) -> Array2<T> {
    map(x, |v| if p(v) { T::one() } else { T::zero() })
}
