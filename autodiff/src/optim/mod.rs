//! Optimisers over a [`crate::ParamSet`].

mod adam;

pub use adam::Adam;
