//! Tape-based reverse-mode automatic differentiation on 2-D `ndarray` values, with gradients
//! of gradients.
//!
//! Training a neural SDF needs the eikonal loss: a loss on the network's gradient with respect
//! to its input, differentiated again with respect to the weights. Every backward rule here is
//! written in the tape's own ops, so [`grad`] with `create_graph = true` records the backward
//! pass and its result can be differentiated once more.
//!
//! Central types: [`Tape`] (records ops), [`Var`] (a value on a tape; every op is a method),
//! [`grad`] (reverse mode), [`ParamSet`] (named parameters) and [`optim::Adam`].
//! `f32` is for work, `f64` for gradient checks. Matrix multiplies of `f32` run on the best of
//! three kernels the CPU can run ([`gemm::Kernel`], chosen once per process, `NSR_GEMM`
//! overrides): AVX-512F, AVX2 + FMA (AMD Zen 1-3 and older Intel; the two give the same bits),
//! or matrixmultiply; each folds bias, ReLU and a saved ReLU mask into its epilogue
//! ([`gemm::Epilogue`], used by [`Var::linear`]). [`fused::forward`] runs a stack of dense
//! layers without a tape, chunked so activations stay in cache (inference for rendering);
//! [`fused::step`] is a ReLU MLP's training pass with an input-gradient loss scheduled by hand
//! (7 GEMM passes instead of the tape's 9, each chunk of rows forward and backward while it is in
//! cache, tested against the tape on every kernel). [`relu_mlp`] puts a ReLU MLP on the tape as
//! one op for `f32` ([`fused::values`] forward, [`fused::vjp()`] first-order backward, both
//! chunked over the cores; recorded backward passes take the op-by-op network, so higher
//! derivatives are the generic path's) and op by op for `f64`. Hot loops flush denormals
//! ([`ftz`]).
//!
//! Values are 2-D: points are `N x 3`, biases `1 x C`, losses `1 x 1`; broadcasting follows
//! numpy on both axes. Make a fresh [`Tape`] per step; [`Tape::no_grad`] records nothing.
//!
//! ```
//! use nsr_autodiff::{Tape, grad};
//! use ndarray::array;
//!
//! // f(x) = sum(x^3): df/dx = 3 x^2, and d/dx sum(df/dx) = 6 x.
//! let tape = Tape::<f64>::new();
//! let x = tape.var(array![[1.0, 2.0]]);
//! let f = x.square().mul(&x).sum();
//! let [g] = grad(&[&f], &[&x], true).unwrap().try_into().unwrap();
//! assert_eq!(g.value(), &array![[3.0, 12.0]]);
//! let [h] = grad(&[&g.sum()], &[&x], false).unwrap().try_into().unwrap();
//! assert_eq!(h.value(), &array![[6.0, 12.0]]);
//! ```
#![warn(missing_docs)]

mod backward;
mod error;
pub mod ftz;
pub mod fused;
pub mod gemm;
pub mod heap;
pub mod ops;
pub mod optim;
pub mod par;
mod param;
mod real;
mod tape;
mod var;

pub use backward::{grad, grad_with_seeds};
pub use error::{Error, Result};
pub use ops::{Blend, Interpolator, concat, relu_mlp, where_};
pub use param::{Param, ParamSet};
pub use real::Real;
pub use tape::{RecordingGuard, Tape};
pub use var::Var;

/// The ndarray this crate is built on, re-exported so users match its version.
pub use ndarray;
