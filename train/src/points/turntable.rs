//! The `points` job's pictures: the input cloud and the learned surface as turntables (SPEC point-cloud cameras:
//! R = 3, f = 2, up y, 20 views).

use crate::Result;
use crate::model::NeuralSdf;
use nsr_render::accel::GridSettings;
use nsr_render::camera::{UpAxis, surround};
use nsr_render::output::{to_rgb8, write_gif, write_png};
use nsr_render::shade::shade_into;
use nsr_render::splat::splat_points;
use nsr_render::{Camera, Shading, TraceImage, TraceSettings, trace_into};
use nsr_sdf::{Aabb, Vec3};
use std::path::Path;

/// Views per turntable.
pub const VIEWS: usize = 20;

/// The SPEC point-cloud turntable cameras.
pub fn cameras(width: usize, height: usize) -> Result<Vec<Camera>> {
    Ok(surround(VIEWS, 3.0, 2.0, UpAxis::Y, width, height)?)
}

/// Writes the turntable as `gif` and its first frame beside it as PNG (a still for documents).
fn write_turntable(gif: &Path, frames: &[image::RgbImage]) -> Result<()> {
    write_gif(gif, frames, 10)?;
    Ok(write_png(&gif.with_extension("png"), &frames[0])?)
}

/// The cloud as discs coloured by position (the course's `part_2_input.gif`).
pub fn render_cloud(points: &[Vec3], width: usize, height: usize, gif: &Path) -> Result<()> {
    let radius = 0.004 * width.min(height) as f32;
    let b = Aabb::from_points(points.iter().copied());
    let span = (b.max - b.min).map(|v| v.max(1e-12));
    let color = |p: Vec3| (p - b.min).component_div(&span).map(|v| 0.15 + 0.85 * v);
    let frames: Vec<_> = cameras(width, height)?
        .iter()
        .map(|c| to_rgb8(&splat_points(c, points, radius, color), width, height))
        .collect();
    write_turntable(gif, &frames)
}

/// The learned surface by sphere tracing, Lambert-shaded in a constant albedo under a headlight (the light comes
/// from each camera, so every visible part is lit; the course's `part_2.gif`). Traced through an occupancy grid
/// built once for all views ([`NeuralSdf::skipping`]).
pub fn render_surface(
    field: &NeuralSdf,
    settings: &TraceSettings,
    width: usize,
    height: usize,
    gif: &Path,
) -> Result<()> {
    let cams = cameras(width, height)?;
    let fast = field.skipping(GridSettings::default());
    let mut frame = TraceImage::new(cams[0]);
    let mut colors = vec![Vec3::zeros(); width * height];
    let albedo = |_| Vec3::new(0.9, 0.85, 0.75);
    let mut frames = Vec::with_capacity(cams.len());
    for cam in &cams {
        let light = Shading::Lambert { to_light: -cam.ray(width / 2, height / 2).dir, ambient: 0.15 };
        trace_into(&fast, cam, settings, &mut frame);
        shade_into(&frame, &light, &albedo, Vec3::zeros(), &mut colors);
        frames.push(to_rgb8(&colors, width, height));
    }
    write_turntable(gif, &frames)
}
