//! `nsr eval`: one command for every kind of checkpoint, dispatched on the reference given (`--points`,
//! `--transforms` or `--scene`, exactly one) and refusing a checkpoint of the wrong kind for it.

use crate::trained::{Trained, require_images, trained};
use crate::{config, images_job, points_job};
use anyhow::{Result, bail};
use clap::Args;
use std::path::PathBuf;

/// `nsr eval`: exactly one of `--points`, `--transforms`, `--scene`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Checkpoint directory (or its checkpoint.json).
    #[arg(long)]
    checkpoint: PathBuf,
    /// Reference points (.npz, .npy, .ply, .xyz), for a points checkpoint.
    #[arg(long)]
    points: Option<PathBuf>,
    /// Posed images (a NeRF-synthetic transforms_<split>.json), for an image-training checkpoint.
    #[arg(long)]
    transforms: Option<PathBuf>,
    /// An analytic render config (as for nsr dataset), for an image-training checkpoint with a surface.
    #[arg(long)]
    scene: Option<String>,
    /// Folder holding the configs (with --scene).
    #[arg(long, default_value_os_t = config::default_dir())]
    config_dir: PathBuf,
    /// Array name in an .npz (with --points).
    #[arg(long, default_value = "verts")]
    key: String,
    /// First reference point used (1 with --every 2 gives the held-out `verts[1::2]`).
    #[arg(long, default_value_t = 0)]
    start: usize,
    /// Use every this many reference points.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Marching-cubes resolution of the checkpoint's mesh (SPEC W3: 128).
    #[arg(long, default_value_t = 128)]
    resolution: usize,
    /// Marching-cubes resolution of the analytic surface the reference points are drawn from (with --scene).
    #[arg(long, default_value_t = 256)]
    scene_resolution: usize,
    /// Render size `W H` (with --transforms; default: the checkpoint's data.image_size).
    #[arg(long, num_args = 2, value_names = ["W", "H"])]
    size: Option<Vec<usize>>,
    /// Where the JSON goes.
    #[arg(long, default_value = "eval.json")]
    json: PathBuf,
    /// Hydra-style overrides of the --scene config (as given to nsr dataset); with --transforms, of how the
    /// checkpoint renders (the keys nsr render takes).
    overrides: Vec<String>,
}

/// `nsr eval`, dispatched on the reference given and the checkpoint's task.
pub fn run(a: &EvalArgs) -> Result<()> {
    let given: Vec<&str> =
        [(a.points.is_some(), "--points"), (a.transforms.is_some(), "--transforms"), (a.scene.is_some(), "--scene")]
            .into_iter()
            .filter_map(|(on, flag)| on.then_some(flag))
            .collect();
    if given.len() != 1 {
        bail!(
            "nsr eval: expected exactly one of --points (a points checkpoint's Chamfer distance), --transforms (an \
             image checkpoint's PSNR and SSIM) or --scene (its Chamfer distance to an analytic scene), got {}",
            if given.is_empty() { "none".to_string() } else { given.join(" and ") }
        );
    }
    if a.points.is_some() && !a.overrides.is_empty() {
        bail!(
            "nsr eval: overrides ({}) apply to a --scene config or, with --transforms, to the checkpoint's renderer",
            a.overrides.join(" ")
        );
    }
    if a.transforms.is_none() && a.size.is_some() {
        bail!("nsr eval: --size applies to --transforms only");
    }
    if let Some(points) = &a.points {
        if trained(&a.checkpoint)? == Trained::Images {
            bail!(
                "{}: an image-training checkpoint (VolSDF, NeuS or NeRF), but --points measures a points checkpoint: \
                 use --transforms or --scene",
                a.checkpoint.display()
            );
        }
        let options = points_job::EvalOptions {
            key: a.key.clone(),
            start: a.start,
            every: a.every,
            resolution: a.resolution,
            json: a.json.clone(),
        };
        return points_job::eval(&a.checkpoint, points, &options);
    }
    if let Some(transforms) = &a.transforms {
        require_images(&a.checkpoint, "--transforms")?;
        return images_job::eval_views(&a.checkpoint, transforms, crate::size_flag(&a.size)?, &a.overrides, &a.json);
    }
    let name = a.scene.as_deref().expect("one of the three is given");
    require_images(&a.checkpoint, "--scene")?;
    let (tree, source) = config::load_render(&a.config_dir, name, &a.overrides, "--scene")?;
    images_job::eval_scene(
        &a.checkpoint,
        name,
        config::parse(tree, &source)?,
        a.resolution,
        a.scene_resolution,
        &a.json,
    )
}
