//! Variables: a value on a tape, tracked (a node) or not (a constant).

use crate::Real;
use crate::tape::{Ctx, Node, Tape};
use ndarray::Array2;
use std::rc::Rc;

/// A 2-D value on a tape. Everything is a matrix: points are `N x 3`, a bias is `1 x C`, a
/// per-ray scalar `N x 1`, a loss `1 x 1`; broadcasting follows numpy's rules on two axes.
/// Cloning is cheap (two reference counts).
pub struct Var<T: Real> {
    pub(crate) tape: Tape<T>,
    pub(crate) id: Option<usize>,
    pub(crate) value: Rc<Array2<T>>,
}

impl<T: Real> Clone for Var<T> {
    fn clone(&self) -> Self {
        Var { tape: self.tape.clone(), id: self.id, value: Rc::clone(&self.value) }
    }
}

impl<T: Real> std::fmt::Debug for Var<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Var").field("id", &self.id).field("value", &*self.value).finish()
    }
}

impl<T: Real> Var<T> {
    /// The value.
    pub fn value(&self) -> &Array2<T> {
        &self.value
    }

    /// The value, shared.
    pub fn value_rc(&self) -> Rc<Array2<T>> {
        Rc::clone(&self.value)
    }

    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        self.value.dim()
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.value.len()
    }

    /// Whether it has no elements.
    pub fn is_empty(&self) -> bool {
        self.value.is_empty()
    }

    /// The single element of a 1x1 value.
    ///
    /// # Panics
    /// If the value is not 1x1.
    pub fn item(&self) -> T {
        assert_eq!(self.shape(), (1, 1), "item() needs a 1x1 value");
        self.value[[0, 0]]
    }

    /// Whether gradients flow through this variable.
    pub fn is_tracked(&self) -> bool {
        self.id.is_some()
    }

    /// The tape it lives on.
    pub fn tape(&self) -> &Tape<T> {
        &self.tape
    }

    /// The same value, untracked: gradients stop here.
    pub fn detach(&self) -> Var<T> {
        Var { tape: self.tape.clone(), id: None, value: Rc::clone(&self.value) }
    }

    /// An untracked value on the same tape.
    pub fn constant(&self, value: Array2<T>) -> Var<T> {
        self.tape.constant(value)
    }

    /// Untracked zeros of the given shape on the same tape.
    pub fn zeros(&self, shape: (usize, usize)) -> Var<T> {
        self.tape.constant(Array2::zeros(shape))
    }

    /// Records an op with output `value` computed from `inputs`, if recording is on and any
    /// input is tracked; otherwise returns an untracked variable and costs nothing more.
    pub(crate) fn from_op(
        inputs: &[&Var<T>],
        value: Array2<T>,
        backward: impl Fn(&Ctx<'_, T>) -> Vec<Option<Var<T>>> + 'static,
    ) -> Var<T> {
        let tape = &inputs[0].tape;
        let value = Rc::new(value);
        let tracked = tape.is_recording() && inputs.iter().any(|v| v.id.is_some());
        if !tracked {
            return Var { tape: tape.clone(), id: None, value };
        }
        debug_assert!(inputs.iter().all(|v| v.id.is_none() || v.tape.same(tape)), "variables from different tapes");
        let node = Node {
            inputs: inputs.iter().map(|v| (v.id, Rc::clone(&v.value))).collect(),
            value: Rc::clone(&value),
            backward: Some(Rc::new(backward)),
        };
        let id = tape.push(node);
        Var { tape: tape.clone(), id: Some(id), value }
    }
}
