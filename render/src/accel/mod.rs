//! Acceleration structures for any distance field: an [`OccupancyGrid`] that marks the cells which cannot hold
//! the surface, with conservative distance bounds there, and a [`SkippingSdf`] that puts such a grid in front of
//! a costly field (a trained network) so that a sphere tracer's queries in empty space never reach the field.

mod occupancy;
mod skipping;

pub use occupancy::{GridSettings, MAX_SCALE, OVERSTEP, OccupancyGrid};
pub use skipping::SkippingSdf;
