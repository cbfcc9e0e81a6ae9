use crate::{ParamSet, Real};
use ndarray::{Array2, Zip};

/// Adam (Kingma & Ba 2015) with PyTorch's defaults and bias correction:
/// `m = b1 m + (1 - b1) g`, `v = b2 v + (1 - b2) g^2`,
/// `p -= lr (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)`.
///
/// A sparse parameter ([`crate::Param::is_sparse`]) is updated lazily, as PyTorch's `SparseAdam`: a row whose
/// gradient is zero this step keeps its value and moments (so the rows of a hash table that a step did not
/// touch cost one read of their gradient, no arithmetic and no writes).
pub struct Adam<T: Real> {
    /// Learning rate.
    pub lr: T,
    /// First-moment decay.
    pub beta1: T,
    /// Second-moment decay.
    pub beta2: T,
    /// Denominator guard.
    pub eps: T,
    t: i32,
    m: Vec<Array2<T>>,
    v: Vec<Array2<T>>,
}

impl<T: Real> Adam<T> {
    /// Adam with `beta1 = 0.9`, `beta2 = 0.999`, `eps = 1e-8`.
    pub fn new(lr: T) -> Self {
        Adam {
            lr,
            beta1: T::from_f64(0.9),
            beta2: T::from_f64(0.999),
            eps: T::from_f64(1e-8),
            t: 0,
            m: Vec::new(),
            v: Vec::new(),
        }
    }

    /// Steps taken so far.
    pub fn steps(&self) -> i32 {
        self.t
    }

    /// The moment estimates `(m, v)`, one pair per parameter in order (empty before the first step), for
    /// checkpoints.
    pub fn moments(&self) -> (&[Array2<T>], &[Array2<T>]) {
        (&self.m, &self.v)
    }

    /// Continues from a checkpoint: `steps` taken so far and the moments [`Adam::moments`] returned.
    ///
    /// # Panics
    /// If `m` and `v` differ in count or shapes.
    pub fn restore(&mut self, steps: i32, m: Vec<Array2<T>>, v: Vec<Array2<T>>) {
        assert_eq!(m.len(), v.len(), "one m and one v per parameter");
        assert!(m.iter().zip(&v).all(|(a, b)| a.dim() == b.dim()), "m and v shapes differ");
        self.t = steps;
        self.m = m;
        self.v = v;
    }

    /// One update of every parameter from its accumulated gradient.
    pub fn step(&mut self, params: &mut ParamSet<T>) {
        if self.m.len() != params.len() {
            self.m = params.iter().map(|p| Array2::zeros(p.value().dim())).collect();
            self.v = self.m.clone();
        }
        self.t += 1;
        let (b1, b2, eps, one) = (self.beta1, self.beta2, self.eps, T::one());
        let c1 = T::from_f64(1.0 - b1.to_f64().powi(self.t));
        let c2 = T::from_f64(1.0 - b2.to_f64().powi(self.t));
        let step = self.lr / c1;
        let inv_c2 = one / c2;
        for ((p, m), v) in params.iter_mut().zip(&mut self.m).zip(&mut self.v) {
            let sparse = p.is_sparse();
            let (value, grad) = p.value_and_grad_mut();
            if sparse {
                let rows = value.rows_mut().into_iter().zip(grad.rows()).zip(m.rows_mut()).zip(v.rows_mut());
                for (((mut x, g), mut m), mut v) in rows.filter(|(((_, g), _), _)| g.iter().any(|&g| g != T::zero())) {
                    Zip::from(&mut x).and(&g).and(&mut m).and(&mut v).for_each(|x, &g, m, v| {
                        *m = b1 * *m + (one - b1) * g;
                        *v = b2 * *v + (one - b2) * g * g;
                        *x = *x - step * *m / ((*v * inv_c2).sqrt() + eps);
                    });
                }
                continue;
            }
            Zip::from(value).and(grad).and(m).and(v).for_each(|x, &g, m, v| {
                *m = b1 * *m + (one - b1) * g;
                *v = b2 * *v + (one - b2) * g * g;
                *x = *x - step * *m / ((*v * inv_c2).sqrt() + eps);
            });
        }
    }
}
