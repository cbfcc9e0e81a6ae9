//! The sphere-tracing front: one frame of an analytic scene (any primitive, alone or in a scene) traced over
//! `max_iters` x `eps` x BVH on/off, each setting timed (the median frame) and its depth image compared with the
//! closed form's ([`nsr_sdf::ray::ExactHits`]) at every pixel.

use super::record::{FrontRecord, Setting};
use super::{FrontArgs, list, median_seconds, record, short};
use crate::render_job::RenderConfig;
use crate::scene::AnalyticScene;
use crate::{config, size_flag};
use anyhow::{Context, Result, bail};
use nsr_render::config::Turntable;
use nsr_render::{TraceImage, TraceSettings, trace_into};
use nsr_sdf::Sdf;
use rayon::prelude::*;

/// How a traced frame differs from the closed form.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HitErrors {
    /// Mean |depth - closed-form depth| over the pixels where either hits, a miss's depth being `far`: the
    /// front's error.
    pub depth: f64,
    /// Largest |t - t_ref| over the pixels where both hit.
    pub max: f64,
    /// Mean |t - t_ref| over the pixels where both hit.
    pub mean: f64,
    /// Share of all pixels whose hit or miss disagrees with the closed form.
    pub wrong: f64,
}

/// The errors of the hit distances `t` (infinite for a miss) against `reference` (`None` for a miss), pixel by
/// pixel, with misses at depth `far`.
pub fn hit_errors(t: &[f32], reference: &[Option<f64>], far: f64) -> HitErrors {
    assert_eq!(t.len(), reference.len(), "hit_errors: one reference per pixel");
    let (mut both, mut either, mut wrong) = (0usize, 0usize, 0usize);
    let (mut sum_dt, mut max_dt, mut sum_depth) = (0.0, 0.0f64, 0.0);
    for (&ours, &theirs) in t.iter().zip(reference) {
        let ours = ours.is_finite().then_some(ours as f64);
        match (ours, theirs) {
            (None, None) => continue,
            (Some(a), Some(b)) => {
                both += 1;
                sum_dt += (a - b).abs();
                max_dt = max_dt.max((a - b).abs());
            }
            _ => wrong += 1,
        }
        either += 1;
        sum_depth += (ours.unwrap_or(far).min(far) - theirs.unwrap_or(far).min(far)).abs();
    }
    HitErrors {
        depth: sum_depth / either.max(1) as f64,
        max: max_dt,
        mean: sum_dt / both.max(1) as f64,
        wrong: wrong as f64 / t.len().max(1) as f64,
    }
}

/// Runs the sphere-tracing front of `args`.
pub fn run(args: &FrontArgs) -> Result<FrontRecord> {
    let name = args.config_name()?;
    let (tree, source) = config::load_render(&args.config_dir, name, &args.overrides, "nsr front trace")?;
    let cfg: RenderConfig = config::parse(tree, &source)?;
    let shipped = cfg.renderer.settings().with_context(|| source.clone())?;
    let scene = AnalyticScene::new(&cfg.implicit_function).with_context(|| source.clone())?;
    let exact = scene.exact_hits();
    let [w, h] = size_flag(&args.size)?.unwrap_or(cfg.data.image_size);
    let camera = cfg.cameras.turntable(Turntable::ANALYTIC).cameras(w, h).with_context(|| source.clone())?[0];
    let far = shipped.far as f64;
    let reference: Vec<Option<f64>> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            let (o, d) = camera.ray_f64(k % w, k / w);
            exact.first_hit(o, d, far).filter(|t| *t >= shipped.near as f64)
        })
        .collect();

    let (error_name, pick): (&str, fn(&HitErrors) -> f64) = match args.error.as_str() {
        "depth" => ("mean |depth error| where either hits (a miss at far)", |e| e.depth),
        "hit_max" => ("largest |t - t_ref| where both hit", |e| e.max),
        "hit_mean" => ("mean |t - t_ref| where both hit", |e| e.mean),
        "wrong" => ("share of pixels whose hit or miss is wrong", |e| e.wrong),
        other => bail!("--error `{}`: expected depth, hit_max, hit_mean or wrong", other.escape_debug()),
    };
    let iters = list("--iters", &args.iters, |n: u32| (1..=u16::MAX as u32).contains(&n), "integers in 1..=65535")?;
    let eps = list("--eps", &args.eps, |e: f32| e.is_finite() && e > 0.0, "numbers > 0")?;
    let brute = scene.scene().map(|s| s.brute_force());
    let bvh: &[bool] = if brute.is_some() { &[true, false] } else { &[true] };
    let mut grid: Vec<(u32, f32, bool)> = Vec::new();
    for &b in bvh {
        for &n in &iters {
            grid.extend(eps.iter().map(|&e| (n, e, b)));
        }
    }
    let default = (shipped.max_iters, shipped.eps, true);
    if !grid.contains(&default) {
        grid.push(default);
    }

    let mut front = record(
        "trace",
        format!("config `{name}`, camera 0 of its turntable, {w}x{h}"),
        "the closed-form first hit of every pixel's ray (quadrics and slabs; the torus: its quartic), in f64",
        format!("the median over {} rounds of the seconds a frame's trace takes (every core)", args.repeats),
        error_name,
        true,
    );
    let settings: Vec<TraceSettings> =
        grid.iter().map(|&(max_iters, eps, _)| TraceSettings { max_iters, eps, ..shipped }).collect();
    let field = |on: bool| -> &dyn Sdf {
        match (&brute, on) {
            (Some(b), false) => b,
            _ => scene.sdf(),
        }
    };
    let mut images = vec![TraceImage::new(camera); grid.len()];
    let seconds = median_seconds(args.repeats, grid.len(), |k| {
        trace_into(field(grid[k].2), &camera, &settings[k], &mut images[k])
    });
    for (k, &(max_iters, eps, on)) in grid.iter().enumerate() {
        let e = hit_errors(&images[k].t, &reference, far);
        let mut params = vec![("max_iters", max_iters.to_string()), ("eps", short(eps))];
        if brute.is_some() {
            params.push(("bvh", if on { "on" } else { "off" }.to_string()));
        }
        let metrics = [("depth", e.depth), ("hit_max", e.max), ("hit_mean", e.mean), ("wrong", e.wrong)];
        let default = (max_iters, eps, on) == default;
        front.settings.push(Setting::new(&params, seconds[k], pick(&e), &metrics, default));
    }
    Ok(front)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hit_errors_count_depths_hits_and_misses() {
        let inf = f32::INFINITY;
        // Pixels: both hit (off by 0.5 and 0.25), both miss, we miss a hit at 3, we hit at 4 where it misses.
        let t = [1.5f32, 2.25, inf, inf, 4.0];
        let reference = [Some(1.0), Some(2.0), None, Some(3.0), None];
        let e = hit_errors(&t, &reference, 5.0);
        assert_eq!(e.max, 0.5);
        assert_eq!(e.mean, 0.375);
        assert_eq!(e.wrong, 2.0 / 5.0);
        // (0.5 + 0.25 + |5 - 3| + |4 - 5|) over the 4 pixels where either hits.
        assert_eq!(e.depth, 3.75 / 4.0);
    }
}
