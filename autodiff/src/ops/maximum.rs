use super::{broadcast_shape, where_};
use crate::{Real, Var};
use ndarray::Zip;

impl<T: Real> Var<T> {
    /// Broadcasting elementwise `y = max(a, b)`.
    ///
    /// Derivative: `da = sum_to(g [a >= b])`, `db = sum_to(g [a < b])` (ties go to `a`); it is
    /// [`where_`] with the comparison as condition.
    pub fn maximum(&self, other: &Var<T>) -> Var<T> {
        let shape = broadcast_shape(self.shape(), other.shape());
        let a = self.value.broadcast(shape).expect("broadcast checked");
        let b = other.value.broadcast(shape).expect("broadcast checked");
        let cond = Zip::from(&a).and(&b).map_collect(|&x, &y| x >= y);
        where_(&cond, self, other)
    }
}
