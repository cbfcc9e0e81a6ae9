use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// A dense layer `y = act(x W + b)` with `b` a `1 x n` row and act ReLU (if `relu`) or the
    /// identity, computed in one fused GEMM (bias and ReLU applied in the kernel's epilogue).
    /// Equal to `x.matmul(w).add(b)` (then `.relu()`), one pass cheaper per op.
    ///
    /// Derivative, with `gz = relu_grad(g, y)` (or `g`): `dx = gz W^T`, `dW = x^T gz`,
    /// `db = sum_rows(gz)`.
    pub fn linear(&self, w: &Var<T>, b: &Var<T>, relu: bool) -> Var<T> {
        let (m, k) = self.shape();
        let (k2, n) = w.shape();
        assert_eq!(k, k2, "linear: x is {:?} but W is {:?}", self.shape(), w.shape());
        assert_eq!(b.shape(), (1, n), "linear: bias must be 1 x {n}");
        let bias = b.value.as_standard_layout();
        let value =
            T::product(self.value.view(), w.value.view(), Some(bias.as_slice().expect("standard layout")), relu);
        debug_assert_eq!(value.dim(), (m, n));
        Var::from_op(&[self, w, b], value, move |ctx| {
            let g = ctx.grad();
            let gz = if relu { g.relu_grad(&ctx.output()) } else { g };
            vec![
                ctx.needs(0).then(|| gz.matmul_t(&ctx.input(1), false, true)),
                ctx.needs(1).then(|| ctx.input(0).matmul_t(&gz, true, false)),
                ctx.needs(2).then(|| gz.sum_to((1, n))),
            ]
        })
    }
}
