use crate::{Real, Var};
use ndarray::{Array2, Axis};

impl<T: Real> Var<T> {
    /// Sums down to `shape`, each axis of which is either kept or reduced to 1 (the inverse of
    /// broadcasting). Returns `self` unchanged when the shapes agree.
    ///
    /// Derivative: `dx = broadcast_to(g, shape(x))`.
    ///
    /// # Panics
    /// If an axis of `shape` is neither the input's nor 1.
    pub fn sum_to(&self, shape: (usize, usize)) -> Var<T> {
        let from = self.shape();
        if from == shape {
            return self.clone();
        }
        assert!(
            (shape.0 == from.0 || shape.0 == 1) && (shape.1 == from.1 || shape.1 == 1),
            "cannot sum {from:?} to {shape:?}"
        );
        let x = &*self.value;
        let v: Array2<T> = match (shape.0 != from.0, shape.1 != from.1) {
            (true, false) => x.sum_axis(Axis(0)).insert_axis(Axis(0)),
            (false, true) => x.sum_axis(Axis(1)).insert_axis(Axis(1)),
            _ => Array2::from_elem((1, 1), x.sum()),
        };
        Var::from_op(&[self], v, move |ctx| vec![Some(ctx.grad().broadcast_to(from))])
    }

    /// Sum of all elements, as 1x1. Derivative: `dx = g` broadcast.
    pub fn sum(&self) -> Var<T> {
        self.sum_to((1, 1))
    }

    /// Sum along `axis` (0: down the rows, giving 1 x C; 1: across, giving R x 1).
    pub fn sum_axis(&self, axis: usize) -> Var<T> {
        let (r, c) = self.shape();
        match axis {
            0 => self.sum_to((1, c)),
            1 => self.sum_to((r, 1)),
            _ => panic!("axis {axis} out of range for a 2-D value"),
        }
    }

    /// Mean of all elements, as 1x1: `sum(x) / n`. Derivative: `dx = g / n` broadcast.
    pub fn mean(&self) -> Var<T> {
        self.sum().scale(T::one() / T::from_f64(self.len() as f64))
    }

    /// Mean along `axis`, keeping it with length 1.
    pub fn mean_axis(&self, axis: usize) -> Var<T> {
        let n = if axis == 0 { self.shape().0 } else { self.shape().1 };
        self.sum_axis(axis).scale(T::one() / T::from_f64(n as f64))
    }
}
