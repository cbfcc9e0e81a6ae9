use super::broadcast_shape;
use crate::{Real, Var};
use ndarray::{Array2, Zip};

/// `y = cond ? a : b` elementwise, all three broadcast together; `cond` is data, not a variable.
///
/// Derivative: `da = sum_to(g [cond], shape(a))`, `db = sum_to(g [!cond], shape(b))`.
pub fn where_<T: Real>(cond: &Array2<bool>, a: &Var<T>, b: &Var<T>) -> Var<T> {
    let shape = broadcast_shape(broadcast_shape(a.shape(), b.shape()), cond.dim());
    let c = cond.broadcast(shape).expect("broadcast checked");
    let av = a.value.broadcast(shape).expect("broadcast checked");
    let bv = b.value.broadcast(shape).expect("broadcast checked");
    let value = Zip::from(&c).and(&av).and(&bv).map_collect(|&c, &x, &y| if c { x } else { y });
    let mask_a: Array2<T> = c.map(|&c| if c { T::one() } else { T::zero() });
    let (sa, sb) = (a.shape(), b.shape());
    Var::from_op(&[a, b], value, move |ctx| {
        let g = ctx.grad();
        let m = ctx.tape.constant(mask_a.clone());
        vec![
            ctx.needs(0).then(|| g.mul(&m).sum_to(sa)),
            ctx.needs(1).then(|| g.mul(&m.affine(-T::one(), T::one())).sum_to(sb)),
        ]
    })
}
