//! The `render` job: an analytic SDF from the config, traced from turntable cameras into PNG frames and a GIF.

use crate::scene::{AnalyticScene, ImplicitFunction};
use anyhow::{Result, bail};
use nsr_render::config::{CamerasSection, OutputSection, ShadingName, SphereTracingSection, Turntable};
use nsr_render::turntable::{Stills, render_turntable, write_turntable};
use nsr_render::{Camera, TraceSettings};
use nsr_train::data::posed::MAX_VIEW_PIXELS;
use serde::Deserialize;
use std::path::Path;
use std::time::Instant;

/// A `type: render` config (the course's `sphere` / `torus` layout plus the toolkit's optional sections).
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct RenderConfig {
    #[serde(default)]
    #[allow(dead_code)]
    seed: u64,
    #[serde(rename = "type")]
    #[allow(dead_code)]
    kind: String,
    pub data: Data,
    pub renderer: SphereTracingSection,
    /// The turntable (SPEC section 2); defaults are the course's analytic renders.
    #[serde(default)]
    pub cameras: CamerasSection,
    pub implicit_function: ImplicitFunction,
    #[serde(default)]
    output: OutputSection,
    /// Accepted so the course's configs load; not used by sphere tracing.
    #[serde(default)]
    #[allow(dead_code)]
    sampler: Option<serde_yaml_ng::Value>,
    /// Accepted so the course's configs load; not used by sphere tracing.
    #[serde(default)]
    #[allow(dead_code)]
    training: Option<serde_yaml_ng::Value>,
}

/// The render job's `data` section.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct Data {
    /// `[width, height]` in pixels.
    pub image_size: [usize; 2],
}

/// Everything a render config asks for, built and checked before any pixel is traced.
pub struct RenderPlan {
    settings: TraceSettings,
    scene: AnalyticScene,
    cameras: Vec<Camera>,
    shading: ShadingName,
}

impl RenderPlan {
    /// The plan of `cfg`, or its first bad key.
    pub fn of(cfg: &RenderConfig) -> Result<Self> {
        let [w, h] = cfg.data.image_size;
        if w == 0 || h == 0 {
            bail!("key `data.image_size`: expected two integers > 0, got [{w}, {h}]");
        }
        // The turntable keeps its frames for the GIF: at this limit 20 frames are 4 GB.
        if (w as u64).saturating_mul(h as u64) > MAX_VIEW_PIXELS {
            bail!("key `data.image_size`: expected at most {MAX_VIEW_PIXELS} pixels per frame, got [{w}, {h}]");
        }
        Ok(Self {
            settings: cfg.renderer.settings()?,
            scene: AnalyticScene::new(&cfg.implicit_function)?,
            cameras: cfg.cameras.turntable(Turntable::ANALYTIC).cameras(w, h)?,
            shading: cfg.renderer.shading.unwrap_or(ShadingName::Unlit),
        })
    }
}

/// Renders the turntable of `cfg`, whose plan is `plan`, into `out`.
pub fn run(cfg: RenderConfig, plan: RenderPlan, out: &Path) -> Result<()> {
    let [w, h] = cfg.data.image_size;
    let RenderPlan { settings, scene, cameras, shading } = plan;

    let start = Instant::now();
    let frames = render_turntable(scene.sdf(), &cameras, &settings, |c| shading.for_camera(c), &scene.albedo());
    let elapsed = start.elapsed();

    let out_cfg = &cfg.output;
    let gif = out.join(format!("{}.gif", out_cfg.name));
    let stills = if out_cfg.png_frames { Stills::All } else { Stills::None };
    write_turntable(&gif, &frames.images, out_cfg.fps, stills)?;
    println!(
        "rendered {} frames of {w}x{h} in {:.1} ms ({:.1}% of pixels hit) -> {}",
        frames.images.len(),
        elapsed.as_secs_f64() * 1e3,
        100.0 * frames.hits as f64 / (frames.images.len() * w * h) as f64,
        gif.display()
    );
    Ok(())
}
