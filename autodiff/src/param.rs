//! Named parameters with accumulated gradients (what an optimiser updates and a checkpoint saves).

use crate::{Error, Real, Result, Tape, Var};
use ndarray::Array2;
use std::collections::HashMap;
use std::rc::Rc;

/// One named parameter.
pub struct Param<T: Real> {
    name: String,
    value: Rc<Array2<T>>,
    grad: Array2<T>,
    sparse: bool,
}

impl<T: Real> Param<T> {
    /// Its name (unique within its set).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Its value.
    pub fn value(&self) -> &Array2<T> {
        &self.value
    }
    /// Its value for in-place update. Copies only if a tape still shares it.
    pub fn value_mut(&mut self) -> &mut Array2<T> {
        Rc::make_mut(&mut self.value)
    }
    /// Its accumulated gradient (zeros after [`ParamSet::zero_grad`]).
    pub fn grad(&self) -> &Array2<T> {
        &self.grad
    }
    /// Its accumulated gradient for writing (paths that compute gradients without a tape).
    pub fn grad_mut(&mut self) -> &mut Array2<T> {
        &mut self.grad
    }
    /// Whether the optimiser updates only the rows whose gradient is not zero (an embedding table, of which a step
    /// touches a few rows): see [`crate::optim::Adam`].
    pub fn is_sparse(&self) -> bool {
        self.sparse
    }
    /// Value and gradient together, for optimisers.
    pub fn value_and_grad_mut(&mut self) -> (&mut Array2<T>, &Array2<T>) {
        (Rc::make_mut(&mut self.value), &self.grad)
    }
}

/// An ordered set of named parameters.
#[derive(Default)]
pub struct ParamSet<T: Real> {
    params: Vec<Param<T>>,
    index: HashMap<String, usize>,
}

impl<T: Real> ParamSet<T> {
    /// An empty set.
    pub fn new() -> Self {
        ParamSet { params: Vec::new(), index: HashMap::new() }
    }

    /// Registers a parameter; returns its position (the order of [`ParamSet::leaves`]).
    pub fn add(&mut self, name: impl Into<String>, value: Array2<T>) -> Result<usize> {
        let name = name.into();
        if self.index.contains_key(&name) {
            return Err(Error::DuplicateParam(name));
        }
        let grad = Array2::zeros(value.dim());
        self.index.insert(name.clone(), self.params.len());
        self.params.push(Param { name, value: Rc::new(value), grad, sparse: false });
        Ok(self.params.len() - 1)
    }

    /// Registers a parameter whose rows are updated only when their gradient is not zero ([`Param::is_sparse`]).
    pub fn add_sparse(&mut self, name: impl Into<String>, value: Array2<T>) -> Result<usize> {
        let at = self.add(name, value)?;
        self.params[at].sparse = true;
        Ok(at)
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.params.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }

    /// Total number of scalars.
    pub fn numel(&self) -> usize {
        self.params.iter().map(|p| p.value.len()).sum()
    }

    /// The parameters in registration order.
    pub fn iter(&self) -> impl Iterator<Item = &Param<T>> {
        self.params.iter()
    }

    /// Mutable access in registration order (for optimisers).
    pub fn iter_mut(&mut self) -> impl Iterator<Item = &mut Param<T>> {
        self.params.iter_mut()
    }

    /// The parameter at a position.
    pub fn at(&self, i: usize) -> &Param<T> {
        &self.params[i]
    }

    /// Looks a parameter up by name.
    pub fn get(&self, name: &str) -> Result<&Param<T>> {
        self.index.get(name).map(|&i| &self.params[i]).ok_or_else(|| Error::UnknownParam(name.to_owned()))
    }

    /// Replaces a parameter's value (loading a checkpoint); the shape must match.
    pub fn set(&mut self, name: &str, value: Array2<T>) -> Result<()> {
        let &i = self.index.get(name).ok_or_else(|| Error::UnknownParam(name.to_owned()))?;
        let p = &mut self.params[i];
        if p.value.dim() != value.dim() {
            return Err(Error::ParamShape { name: name.to_owned(), expected: p.value.dim(), got: value.dim() });
        }
        p.value = Rc::new(value);
        Ok(())
    }

    /// Every parameter as a tracked leaf on `tape`, sharing the value (no copy).
    pub fn leaves(&self, tape: &Tape<T>) -> Vec<Var<T>> {
        self.params.iter().map(|p| tape.var_shared(Rc::clone(&p.value))).collect()
    }

    /// Adds `grads` (one per parameter, in order, as returned by [`crate::grad`]) to the
    /// accumulated gradients.
    ///
    /// # Panics
    /// If the count or a shape differs.
    pub fn accumulate(&mut self, grads: &[Var<T>]) {
        assert_eq!(grads.len(), self.params.len(), "one gradient per parameter");
        for (p, g) in self.params.iter_mut().zip(grads) {
            assert_eq!(p.grad.dim(), g.shape(), "gradient shape of {}", p.name);
            ndarray::Zip::from(&mut p.grad).and(g.value()).for_each(|a, &b| *a = *a + b);
        }
    }

    /// Sets every accumulated gradient to zero (keeping the buffers).
    pub fn zero_grad(&mut self) {
        for p in &mut self.params {
            p.grad.fill(T::zero());
        }
    }
}
