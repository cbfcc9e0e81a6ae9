//! The tape: an append-only list of recorded operations, in creation (hence topological) order.

use crate::{Real, Var};
use ndarray::Array2;
use std::cell::{Cell, RefCell};
use std::rc::Rc;

/// A backward rule: given the context of one recorded op (its inputs, output and the gradient
/// flowing into the output), return the gradient of each input, built from tape ops so that it
/// is itself differentiable. Entries for inputs that `ctx.needs(i)` says are unneeded may be `None`.
pub(crate) type Backward<T> = Rc<dyn Fn(&Ctx<'_, T>) -> Vec<Option<Var<T>>>>;

/// One input of a recorded op: its node (if it is tracked) and its value.
pub(crate) type Input<T> = (Option<usize>, Rc<Array2<T>>);

/// One recorded operation. It holds values, never `Var`s, so the tape has no reference cycles.
pub(crate) struct Node<T: Real> {
    pub(crate) inputs: Vec<Input<T>>,
    pub(crate) value: Rc<Array2<T>>,
    pub(crate) backward: Option<Backward<T>>,
}

pub(crate) struct TapeInner<T: Real> {
    pub(crate) nodes: RefCell<Vec<Node<T>>>,
    pub(crate) recording: Cell<bool>,
}

/// A tape records the ops applied to its tracked variables so that [`crate::grad`] can run them
/// backwards. Cloning a tape is cheap (it is shared). Make a fresh tape per training step.
pub struct Tape<T: Real> {
    pub(crate) inner: Rc<TapeInner<T>>,
}

impl<T: Real> Clone for Tape<T> {
    fn clone(&self) -> Self {
        Tape { inner: Rc::clone(&self.inner) }
    }
}

impl<T: Real> Default for Tape<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> Tape<T> {
    /// An empty tape, recording.
    pub fn new() -> Self {
        Tape { inner: Rc::new(TapeInner { nodes: RefCell::new(Vec::new()), recording: Cell::new(true) }) }
    }

    /// A tracked leaf: gradients can be taken with respect to it.
    pub fn var(&self, value: Array2<T>) -> Var<T> {
        self.var_shared(Rc::new(value))
    }

    /// A tracked leaf that shares its value with the caller (no copy; used by parameters).
    pub fn var_shared(&self, value: Rc<Array2<T>>) -> Var<T> {
        let id = self.push(Node { inputs: Vec::new(), value: Rc::clone(&value), backward: None });
        Var { tape: self.clone(), id: Some(id), value }
    }

    /// An untracked value (data, masks): ops on it alone record nothing.
    pub fn constant(&self, value: Array2<T>) -> Var<T> {
        Var { tape: self.clone(), id: None, value: Rc::new(value) }
    }

    /// An untracked 1x1 scalar.
    pub fn scalar(&self, v: T) -> Var<T> {
        self.constant(Array2::from_elem((1, 1), v))
    }

    /// Number of recorded nodes (leaves included).
    pub fn len(&self) -> usize {
        self.inner.nodes.borrow().len()
    }

    /// Whether nothing has been recorded yet.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether ops on tracked variables are currently recorded.
    pub fn is_recording(&self) -> bool {
        self.inner.recording.get()
    }

    /// Runs `f` with recording off: ops compute values only and return untracked variables.
    pub fn no_grad<R>(&self, f: impl FnOnce() -> R) -> R {
        let _guard = self.set_recording(false);
        f()
    }

    /// Switches recording on or off until the returned guard is dropped.
    pub fn set_recording(&self, on: bool) -> RecordingGuard<T> {
        let previous = self.inner.recording.replace(on);
        RecordingGuard { tape: self.clone(), previous }
    }

    pub(crate) fn push(&self, node: Node<T>) -> usize {
        let mut nodes = self.inner.nodes.borrow_mut();
        nodes.push(node);
        nodes.len() - 1
    }

    pub(crate) fn same(&self, other: &Tape<T>) -> bool {
        Rc::ptr_eq(&self.inner, &other.inner)
    }
}

/// Restores the previous recording state when dropped.
pub struct RecordingGuard<T: Real> {
    tape: Tape<T>,
    previous: bool,
}

impl<T: Real> Drop for RecordingGuard<T> {
    fn drop(&mut self) {
        self.tape.inner.recording.set(self.previous);
    }
}

/// What a backward rule sees of its op.
pub(crate) struct Ctx<'a, T: Real> {
    pub(crate) tape: &'a Tape<T>,
    pub(crate) inputs: &'a [Input<T>],
    pub(crate) value: &'a Rc<Array2<T>>,
    pub(crate) id: usize,
    /// Gradient of the differentiated outputs with respect to this op's output.
    pub(crate) grad: &'a Var<T>,
    pub(crate) needs: &'a [bool],
}

impl<T: Real> Ctx<'_, T> {
    /// Input `i` as a variable (tracked if it was).
    pub(crate) fn input(&self, i: usize) -> Var<T> {
        let (id, value) = &self.inputs[i];
        Var { tape: self.tape.clone(), id: *id, value: Rc::clone(value) }
    }

    /// The op's output as a (tracked) variable.
    pub(crate) fn output(&self) -> Var<T> {
        Var { tape: self.tape.clone(), id: Some(self.id), value: Rc::clone(self.value) }
    }

    /// Whether the gradient of input `i` is wanted.
    pub(crate) fn needs(&self, i: usize) -> bool {
        self.inputs[i].0.is_some_and(|id| self.needs[id])
    }

    /// The upstream gradient.
    pub(crate) fn grad(&self) -> Var<T> {
        self.grad.clone()
    }
}
