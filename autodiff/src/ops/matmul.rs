use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// Matrix product `C = A B` (`m x k` times `k x n`).
    ///
    /// Derivative: `dA = G B^T`, `dB = A^T G`.
    pub fn matmul(&self, other: &Var<T>) -> Var<T> {
        self.matmul_t(other, false, false)
    }

    /// `C = op(A) op(B)` where `op` transposes when the flag says so, without copying the
    /// transpose (the backward rules use this).
    ///
    /// Derivative, with `A' = op(A)` and `B' = op(B)`: `dA' = G B'^T`, `dB' = A'^T G`, which
    /// become `matmul_t` calls with flipped flags:
    /// `dA = G op(B)^T` or `op(B) G^T`; `dB = op(A)^T G` or `G^T op(A)`.
    pub fn matmul_t(&self, other: &Var<T>, ta: bool, tb: bool) -> Var<T> {
        let a = if ta { self.value.t() } else { self.value.view() };
        let b = if tb { other.value.t() } else { other.value.view() };
        assert_eq!(a.ncols(), b.nrows(), "matmul of {:?} and {:?}", a.dim(), b.dim());
        let value = T::product(a, b, None, false);
        Var::from_op(&[self, other], value, move |ctx| {
            let g = ctx.grad();
            let (a, b) = (ctx.input(0), ctx.input(1));
            let da = ctx.needs(0).then(|| if ta { b.matmul_t(&g, tb, true) } else { g.matmul_t(&b, false, !tb) });
            let db = ctx.needs(1).then(|| if tb { g.matmul_t(&a, true, ta) } else { a.matmul_t(&g, !ta, false) });
            vec![da, db]
        })
    }
}
