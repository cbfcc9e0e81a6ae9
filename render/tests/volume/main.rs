//! Volume rendering against closed forms, finite differences and its own full renders.
//!
//! Every tolerance is derived in a comment next to it. `f32` machine epsilon is `EPS32 = 1.19e-7`; values below
//! 8 (all depths and coordinates here) round to within `U = 2^-22 = 2.4e-7` (half an ulp of numbers in
//! [4, 8)). Worst errors against their bounds are printed (`cargo test -- --nocapture`).

mod common;
mod gradients;
mod half_space;
mod image;
mod importance;
mod sphere;
mod stability;
