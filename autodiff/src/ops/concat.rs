use crate::{Real, Var};
use ndarray::Axis;

/// Joins `parts` along `axis` (0: stack rows, 1: side by side); one part is returned as it is, not copied.
///
/// Derivative: each part gets its slice of `g`, see [`Var::slice`].
///
/// # Panics
/// If `parts` is empty or the other axis differs.
pub fn concat<T: Real>(parts: &[&Var<T>], axis: usize) -> Var<T> {
    assert!(!parts.is_empty(), "concat of nothing");
    assert!(axis < 2, "axis {axis} out of range for a 2-D value");
    if let [only] = parts {
        return (*only).clone();
    }
    let views: Vec<_> = parts.iter().map(|p| p.value.view()).collect();
    let value = ndarray::concatenate(Axis(axis), &views).expect("concat: the other axis must agree");
    let lens: Vec<usize> = parts.iter().map(|p| if axis == 0 { p.shape().0 } else { p.shape().1 }).collect();
    Var::from_op(parts, value, move |ctx| {
        let g = ctx.grad();
        let mut start = 0;
        lens.iter()
            .enumerate()
            .map(|(i, &len)| {
                let r = ctx.needs(i).then(|| g.slice(axis, start, start + len));
                start += len;
                r
            })
            .collect()
    })
}
