//! `nsr`: the toolkit's command line. Runs a named config the way the course's `python -m a4.main
//! --config-name=NAME key=value ...` did, dispatching on the config's `type`.

mod config;
mod dataset_job;
mod images_job;
mod points_job;
mod render_job;
mod scene;

use anyhow::{Result, bail};
use clap::{Args, Parser, Subcommand};
use serde_yaml_ng::Value;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Neural surface rendering: sphere tracing of analytic SDFs and neural SDFs fitted to point clouds, from YAML configs.
#[derive(Parser, Debug)]
#[command(version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Config to run: `configs/NAME.yaml`, or the built-in config of that name.
    #[arg(long, default_value = "torus")]
    config_name: String,
    /// Folder holding the configs.
    #[arg(long, default_value_os_t = config::default_dir())]
    config_dir: PathBuf,
    /// Folder the results are written to.
    #[arg(long, default_value = "images")]
    out: PathBuf,
    /// Hydra-style overrides: `renderer.max_iters=32 data.image_size=[512,512]`.
    overrides: Vec<String>,
}

/// Commands on a trained network's checkpoint (without one, `nsr` runs the config).
#[derive(Subcommand, Debug)]
enum Command {
    /// Marching cubes of a checkpoint's network, written as PLY with normals.
    Mesh {
        /// Checkpoint directory (or its checkpoint.json).
        #[arg(long)]
        checkpoint: PathBuf,
        /// Samples per axis of the grid over the surface box.
        #[arg(long, default_value_t = 256)]
        resolution: usize,
        /// The PLY file to write.
        #[arg(long)]
        out: PathBuf,
        /// Grid box `x0 y0 z0 x1 y1 z1` in the cloud file's coordinates (default: the checkpoint's surface box,
        /// the training cloud's bounds padded by 10%).
        #[arg(long, num_args = 6, value_names = ["X0", "Y0", "Z0", "X1", "Y1", "Z1"], allow_negative_numbers = true)]
        bounds: Option<Vec<f32>>,
        /// Write ASCII PLY instead of binary.
        #[arg(long)]
        ascii: bool,
    },
    /// A NeRF-synthetic dataset (RGBA views, transforms_train.json, transforms_test.json) of an analytic
    /// `type: render` config, lit by a fixed key light, for training on images of a known surface.
    Dataset {
        /// The scene config: `configs/NAME.yaml`, or the built-in config of that name.
        #[arg(long)]
        config_name: String,
        /// Folder holding the configs.
        #[arg(long, default_value_os_t = config::default_dir())]
        config_dir: PathBuf,
        /// The dataset folder to write.
        #[arg(long)]
        out: PathBuf,
        /// Training views (a Fibonacci spiral over the upper hemisphere and a little below).
        #[arg(long, default_value_t = 100)]
        views: usize,
        /// Test views (the same spiral, turned).
        #[arg(long, default_value_t = 20)]
        test_views: usize,
        /// Image size `W H` (default: the config's data.image_size).
        #[arg(long, num_args = 2, value_names = ["W", "H"])]
        size: Option<Vec<usize>>,
        /// Distance of the cameras from the origin.
        #[arg(long, default_value_t = 4.0, allow_negative_numbers = true)]
        radius: f32,
        /// Hydra-style overrides of the scene config.
        overrides: Vec<String>,
    },
    /// Every pose of a transforms JSON rendered with an image-training checkpoint: colour, depth, opacity and
    /// (for a surface) normal PNGs per view.
    Render {
        /// Checkpoint directory (or its checkpoint.json) of a VolSDF, NeuS or NeRF run.
        #[arg(long)]
        checkpoint: PathBuf,
        /// The poses: a NeRF-synthetic transforms JSON (`camera_angle_x`, `frames[].transform_matrix`).
        #[arg(long)]
        transforms: PathBuf,
        /// The folder the PNGs go to (`<k>_colour.png`, `_depth.png`, `_opacity.png`, `_normal.png`).
        #[arg(long)]
        out: PathBuf,
        /// Image size `W H` (default: the checkpoint's data.image_size).
        #[arg(long, num_args = 2, value_names = ["W", "H"])]
        size: Option<Vec<usize>>,
    },
    /// A checkpoint measured, printed and saved as JSON: with --points, the Chamfer distance (SPEC section 4) of a
    /// points checkpoint's mesh to a point file; with --transforms, PSNR and SSIM of an image-training
    /// checkpoint's renders against posed images; with --scene, the Chamfer distance of its surface to an analytic
    /// scene's.
    Eval(EvalArgs),
}

/// `nsr eval`: exactly one of `--points`, `--transforms`, `--scene`.
#[derive(Args, Debug)]
struct EvalArgs {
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
    /// Hydra-style overrides of the --scene config (as given to nsr dataset).
    overrides: Vec<String>,
}

fn run(cli: &Cli) -> Result<()> {
    match &cli.command {
        Some(Command::Mesh { checkpoint, resolution, out, bounds, ascii }) => {
            return points_job::mesh(checkpoint, *resolution, bounds.as_deref(), out, *ascii);
        }
        Some(Command::Eval(args)) => return eval(args),
        Some(Command::Render { checkpoint, transforms, out, size }) => {
            checked_images(checkpoint, "nsr render")?;
            return images_job::render(checkpoint, transforms, out, size_flag(size)?);
        }
        Some(Command::Dataset { config_name, config_dir, out, views, test_views, size, radius, overrides }) => {
            let (tree, source) = render_config(config_dir, config_name, overrides, "nsr dataset")?;
            let options = dataset_job::DatasetOptions {
                out: out.clone(),
                views: *views,
                test_views: *test_views,
                size: size_flag(size)?,
                radius: *radius,
            };
            return dataset_job::run(config::parse(tree, &source)?, &options);
        }
        None => {}
    }
    let tree = config::load(&cli.config_dir, &cli.config_name, &cli.overrides)?;
    let source = format!("config `{}`", cli.config_name);
    match job_type(&tree, &source)?.as_str() {
        "render" => render_job::run(config::parse(tree, &source)?, &cli.out),
        "train_points" => points_job::run(config::parse(tree, &source)?, &cli.out),
        "train_images" => images_job::run(config::parse(tree, &source)?, &cli.out),
        other => bail!("{source}: key `type`: unknown job `{other}`, expected render, train_points or train_images"),
    }
}

/// `nsr eval`, dispatched on the reference given and the checkpoint's task.
fn eval(a: &EvalArgs) -> Result<()> {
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
    if a.scene.is_none() && !a.overrides.is_empty() {
        bail!("nsr eval: overrides ({}) apply to a --scene config only", a.overrides.join(" "));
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
        checked_images(&a.checkpoint, "--transforms")?;
        return images_job::eval_views(&a.checkpoint, transforms, size_flag(&a.size)?, &a.json);
    }
    let name = a.scene.as_deref().expect("one of the three is given");
    checked_images(&a.checkpoint, "--scene")?;
    let (tree, source) = render_config(&a.config_dir, name, &a.overrides, "--scene")?;
    images_job::eval_scene(
        &a.checkpoint,
        (name, config::parse(tree, &source)?),
        a.resolution,
        a.scene_resolution,
        &a.json,
    )
}

/// What a checkpoint was trained on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Trained {
    /// A network fitted to a point cloud (`type: train_points`).
    Points,
    /// Networks trained on posed images (`type: train_images`).
    Images,
}

/// The task of the checkpoint at `path`, from the description its run saved.
fn trained(path: &Path) -> Result<Trained> {
    let task = nsr_train::checkpoint::load_checkpoint(path)?.task;
    if task.get("images").is_some() {
        Ok(Trained::Images)
    } else if task.get("points").is_some() {
        Ok(Trained::Points)
    } else {
        bail!("{}: neither a points nor an image-training checkpoint", path.display())
    }
}

/// Refuses a checkpoint that is not an image-training one, for `what` (a command or flag) that needs one.
fn checked_images(path: &Path, what: &str) -> Result<()> {
    match trained(path)? {
        Trained::Images => Ok(()),
        Trained::Points => bail!(
            "{}: a points checkpoint (a network fitted to a point cloud), but {what} needs an image-training \
             checkpoint (VolSDF, NeuS or NeRF){}",
            path.display(),
            if what == "nsr render" { "" } else { ": use --points" }
        ),
    }
}

/// The `--size W H` flag, checked.
fn size_flag(size: &Option<Vec<usize>>) -> Result<Option<[usize; 2]>> {
    match size.as_deref() {
        None => Ok(None),
        Some(&[w, h]) if w > 0 && h > 0 => Ok(Some([w, h])),
        Some(s) => bail!("--size: expected a width and a height > 0, got {s:?}"),
    }
}

/// Loads config `name` with `overrides` for `command`, which needs a `type: render` scene: its tree and how
/// errors name it.
fn render_config(dir: &Path, name: &str, overrides: &[String], command: &str) -> Result<(Value, String)> {
    let tree = config::load(dir, name, overrides)?;
    let source = format!("config `{name}`");
    match job_type(&tree, &source)?.as_str() {
        "render" => Ok((tree, source)),
        other => bail!("{source}: key `type`: {command} needs an analytic scene (type: render), got {other}"),
    }
}

/// The config's `type`.
fn job_type(tree: &Value, source: &str) -> Result<String> {
    match tree.get("type") {
        Some(Value::String(s)) => Ok(s.clone()),
        Some(_) => bail!("{source}: key `type`: expected a string such as render"),
        None => bail!("{source}: missing key `type` (expected render, train_points or train_images)"),
    }
}

/// Exit code of a run stopped by bad input (a config, a file, a value).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a training run that diverged (its last good checkpoint is kept).
const EXIT_DIVERGED: u8 = 3;

/// The error and its causes in one line, each once: library errors that show their source in their own message
/// (`path: No such file or directory`) would otherwise print it twice.
fn one_line(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain().map(|c| c.to_string()) {
        if text.contains(&cause) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&cause);
    }
    text
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            let diverged = matches!(e.downcast_ref(), Some(nsr_train::Error::Diverged { .. }));
            ExitCode::from(if diverged { EXIT_DIVERGED } else { EXIT_BAD_INPUT })
        }
    }
}
