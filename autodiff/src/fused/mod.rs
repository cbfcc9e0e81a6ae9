//! Hand-scheduled paths for the toolkit's MLPs, without a tape: which products run in which
//! order, chunked to stay in cache. The products themselves are [`crate::gemm`]'s, on the
//! kernel the caller picks (the process's by default); nothing here names an instruction set.
//!
//! [`forward()`] (or [`DenseStack`], packed once for many calls) runs a stack of dense layers
//! for inference (rendering), chunked so activations stay in cache. [`step`] is one training
//! step of a ReLU MLP under a loss on its values and input gradients: values, their gradients with
//! respect to the features, and the weight gradients of any row-wise loss on both
//! ([`RowCotangents`]), reverse-over-reverse as the tape would compute it but in 7 GEMM passes
//! per pair of a value row and a gradient row (the tape records dozens of ops), with bias, ReLU
//! and masks in the kernels' epilogues; [`gradients`] is its first half. Both are tested against
//! the generic tape on every kernel (`tests/fused.rs`, `tests/fused_train.rs`,
//! `tests/fused_train_portable.rs`).

mod elementwise;
mod forward;
mod layers;
mod net;
mod parts;
mod train;
mod vjp;

pub use forward::{CHUNK_ROWS, Dense, DenseStack, forward};
pub use net::ReluMlp;
pub use parts::TRAIN_CHUNK_ROWS;
pub use train::{RowCotangents, StepOutput, gradients, gradients_with, step, step_with};
pub use vjp::{Cotangents, values, vjp};
