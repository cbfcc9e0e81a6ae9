//! The volume-rendering front: one view of a trained model (the first test pose of its dataset) rendered over
//! samples per ray x importance samples x the early-termination threshold x empty-space skipping on/off, each
//! setting timed (the median render) and compared with a many-sample render of the same model (stratified only,
//! no skipping, no termination) by PSNR.

use super::record::{FrontRecord, Setting};
use super::{FrontArgs, list, median_seconds, record, short};
use crate::{size_flag, trained};
use anyhow::{Context, Result, bail};
use nsr_render::volume::{VolumeSettings, render_image};
use nsr_train::data::posed::load_cameras;
use nsr_train::eval::psnr;
use nsr_train::images::{FrozenField, load_networks};
use std::collections::BTreeMap;

/// Image size of the view without `--size`.
const DEFAULT_SIZE: [usize; 2] = [64, 64];

/// The colours of a render of `field` with `settings`, as `[r, g, b, ...]`.
fn colours(field: &FrozenField, camera: &nsr_render::Camera, settings: &VolumeSettings) -> Vec<f32> {
    render_image(field, camera, settings).pixels.rgb()
}

/// Runs the volume-rendering front of `args`.
pub fn run(args: &FrontArgs) -> Result<FrontRecord> {
    let Some(checkpoint) = &args.checkpoint else { bail!("nsr front render: expected --checkpoint DIR") };
    if args.config_name.is_some() {
        bail!("nsr front render: --config-name is for the trace and mesh fronts (render reads --checkpoint)");
    }
    trained::require_images(checkpoint, "nsr front render")?;
    let (net, saved) = load_networks(checkpoint)?;
    let shipped = saved.settings(&net)?;
    let bounds = saved.bounds();
    let surface = saved.images.has_surface();
    let [w, h] = size_flag(&args.size)?.unwrap_or(DEFAULT_SIZE);
    let dir = saved.images.dataset_dir();
    let json = ["transforms_test.json", "transforms_train.json"].map(|f| dir.join(f)).into_iter().find(|f| f.is_file());
    let Some(json) = json else {
        bail!("{}: no transforms_test.json or transforms_train.json for a pose", dir.display())
    };
    let camera = load_cameras(&json, [w, h])?[0];

    let positive = |n: usize| n > 0;
    let samples = list("--samples", &args.samples, positive, "integers > 0")?;
    let importance = list("--importance", &args.importance, |_: usize| true, "integers >= 0")?;
    let termination = list("--termination", &args.termination, |t: f32| (0.0..1.0).contains(&t), "numbers in [0, 1)")?;
    if args.reference_samples == 0 {
        bail!("--reference-samples: expected an integer > 0, got 0");
    }
    let skip: &[bool] = if surface { &[true, false] } else { &[false] };
    let mut grid: Vec<(usize, usize, f32, bool)> = Vec::new();
    for &s in skip {
        for &n in &samples {
            for &i in &importance {
                grid.extend(termination.iter().map(|&t| (n, i, t, s)));
            }
        }
    }
    let default = (shipped.n_pts_per_ray, shipped.n_importance, shipped.termination, surface);
    if !grid.contains(&default) {
        grid.push(default);
    }

    let plain = FrozenField::new(&net, bounds, None);
    let reference_settings =
        VolumeSettings { n_pts_per_ray: args.reference_samples, n_importance: 0, termination: 0.0, ..shipped };
    let reference = colours(&plain, &camera, &reference_settings);
    let mut front = record(
        "render",
        format!("checkpoint {}, the first pose of {}, {w}x{h}", checkpoint.display(), json.display()),
        &format!(
            "a render of the same model with {} stratified samples per ray, no importance samples, no skipping and \
             no early termination",
            args.reference_samples
        ),
        format!("the median over {} rounds of the seconds a view's render takes (every core)", args.repeats),
        "mean squared error of the colours against the reference (PSNR in the table)",
        true,
    );
    let settings: Vec<VolumeSettings> = grid
        .iter()
        .map(|&(n, i, t, _)| VolumeSettings { n_pts_per_ray: n, n_importance: i, termination: t, ..shipped })
        .collect();
    // The skipping structure is built as a render of the run builds it, untimed, once for each number of samples
    // and threshold (its margin depends on the samples' spacing and on the threshold).
    let mut skipping: BTreeMap<(usize, u32), FrozenField> = BTreeMap::new();
    for (s, &(n, _, t, skip)) in settings.iter().zip(&grid) {
        s.validate().context("nsr front render")?;
        if skip {
            skipping.entry((n, t.to_bits())).or_insert_with(|| FrozenField::for_images(&net, bounds, s, true));
        }
    }
    let field = |k: usize| match grid[k] {
        (n, _, t, true) => &skipping[&(n, t.to_bits())],
        _ => &plain,
    };
    let mut images = vec![Vec::new(); grid.len()];
    let seconds = median_seconds(args.repeats, grid.len(), |k| images[k] = colours(field(k), &camera, &settings[k]));
    for (k, &(n, i, t, s)) in grid.iter().enumerate() {
        let db = psnr(&images[k], &reference)?;
        let params = [
            ("samples", n.to_string()),
            ("importance", i.to_string()),
            ("termination", short(t)),
            ("skipping", if s { "on" } else { "off" }.to_string()),
        ];
        let error = 10f64.powf(-db / 10.0);
        front.settings.push(Setting::new(&params, seconds[k], error, &[("psnr_db", db)], (n, i, t, s) == default));
    }
    Ok(front)
}
