//! The image-training job's pictures: the colour turntable (volume-rendered) and, for a surface, the geometry
//! turntable (its zero level set sphere-traced and shaded), by default the SPEC VolSDF cameras (R = 4, f = 2,
//! up z, 20 views), each a GIF with its first frame beside it as PNG.

use super::field::FrozenField;
use crate::Result;
use crate::model::{NeuralSdf, RadianceNetwork};
use nsr_render::accel::GridSettings;
use nsr_render::config::ShadingName;
use nsr_render::output::to_rgb8;
use nsr_render::turntable::{Stills, render_turntable, write_turntable};
use nsr_render::volume::{VolumeSettings, render_image};
use nsr_render::{Camera, TraceSettings};
use nsr_sdf::{Aabb, Vec3};
use std::path::Path;

/// GIF frames per second.
const FPS: u32 = 10;

/// Most sphere-tracing steps per ray of the geometry turntable: a trained network is no exact distance, and the
/// skipping field's bounds take a few steps per empty cell.
const GEOMETRY_MAX_ITERS: u32 = 128;

/// The colour turntable: every camera volume-rendered through `field`.
pub fn render_colour(field: &FrozenField, cameras: &[Camera], settings: &VolumeSettings, gif: &Path) -> Result<()> {
    let frames: Vec<_> =
        cameras.iter().map(|c| to_rgb8(&render_image(field, c, settings).pixels.colour, c.width, c.height)).collect();
    Ok(write_turntable(gif, &frames, FPS, Stills::First)?)
}

/// The geometry turntable: the trunk's zero level set inside `bounds`, sphere-traced through an occupancy grid and
/// lit by a headlight in a constant albedo.
pub fn render_geometry(net: &RadianceNetwork, bounds: Aabb, cameras: &[Camera], gif: &Path) -> Result<()> {
    let field = NeuralSdf::new(&net.distance_network(), bounds);
    let fast = field.skipping(GridSettings::default());
    // Rays end where they leave the bounds (the tracer's own test), so `far` only has to reach past them.
    let far = cameras.iter().map(|c| c.ray(0, 0).origin.norm()).fold(0.0, f32::max) + (bounds.max - bounds.min).norm();
    let settings = TraceSettings { far, max_iters: GEOMETRY_MAX_ITERS, ..TraceSettings::default() };
    let albedo = |_| Vec3::new(0.9, 0.85, 0.75);
    let frames = render_turntable(&fast, cameras, &settings, |c| ShadingName::Headlight.for_camera(c), &albedo);
    Ok(write_turntable(gif, &frames.images, FPS, Stills::First)?)
}
