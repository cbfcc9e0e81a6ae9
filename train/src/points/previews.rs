//! The `points` job's pictures: the input cloud and the learned surface as turntables (by default the SPEC
//! point-cloud cameras: R = 3, f = 2, up y, 20 views), each a GIF with its first frame beside it as PNG.

use crate::Result;
use crate::model::NeuralSdf;
use nsr_render::accel::GridSettings;
use nsr_render::config::ShadingName;
use nsr_render::output::to_rgb8;
use nsr_render::splat::splat_points;
use nsr_render::turntable::{Stills, render_turntable, write_turntable};
use nsr_render::{Camera, TraceSettings};
use nsr_sdf::{Aabb, Vec3};
use std::path::Path;

/// GIF frames per second.
const FPS: u32 = 10;

/// The cloud as discs coloured by position (the course's `part_2_input.gif`).
pub fn render_cloud(points: &[Vec3], cameras: &[Camera], gif: &Path) -> Result<()> {
    let (w, h) = (cameras[0].width, cameras[0].height);
    let radius = 0.004 * w.min(h) as f32;
    let b = Aabb::from_points(points.iter().copied());
    let span = (b.max - b.min).map(|v| v.max(1e-12));
    let color = |p: Vec3| (p - b.min).component_div(&span).map(|v| 0.15 + 0.85 * v);
    let frames: Vec<_> = cameras.iter().map(|c| to_rgb8(&splat_points(c, points, radius, color), w, h)).collect();
    Ok(write_turntable(gif, &frames, FPS, Stills::First)?)
}

/// The learned surface by sphere tracing in a constant albedo under `shading` (the course's `part_2.gif` is lit
/// by a headlight, so every visible part is lit). Traced through an occupancy grid built once for all views
/// ([`NeuralSdf::skipping`]).
pub fn render_surface(
    field: &NeuralSdf,
    cameras: &[Camera],
    settings: &TraceSettings,
    shading: ShadingName,
    gif: &Path,
) -> Result<()> {
    let fast = field.skipping(GridSettings::default());
    let albedo = |_| Vec3::new(0.9, 0.85, 0.75);
    let frames = render_turntable(&fast, cameras, settings, |c| shading.for_camera(c), &albedo);
    Ok(write_turntable(gif, &frames.images, FPS, Stills::First)?)
}
