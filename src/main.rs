//! `nsr`: the toolkit's command line. Runs a named config the way the course's `python -m a4.main
//! --config-name=NAME key=value ...` did, dispatching on the config's `type`.

mod config;
mod dataset_job;
mod images_job;
mod points_job;
mod render_job;
mod scene;

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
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
    /// Chamfer distance (SPEC section 4) between a checkpoint's mesh and a point file, printed and saved as JSON.
    Eval {
        /// Checkpoint directory (or its checkpoint.json).
        #[arg(long)]
        checkpoint: PathBuf,
        /// Reference points (.npz, .npy, .ply, .xyz).
        #[arg(long)]
        points: PathBuf,
        /// Array name in an .npz.
        #[arg(long, default_value = "verts")]
        key: String,
        /// First reference point used (1 with --every 2 gives the held-out `verts[1::2]`).
        #[arg(long, default_value_t = 0)]
        start: usize,
        /// Use every this many reference points.
        #[arg(long, default_value_t = 1)]
        every: usize,
        /// Marching-cubes resolution (SPEC W3: 128).
        #[arg(long, default_value_t = 128)]
        resolution: usize,
        /// Where the JSON goes.
        #[arg(long, default_value = "eval.json")]
        json: PathBuf,
    },
}

fn run(cli: &Cli) -> Result<()> {
    match &cli.command {
        Some(Command::Mesh { checkpoint, resolution, out, bounds, ascii }) => {
            return points_job::mesh(checkpoint, *resolution, bounds.as_deref(), out, *ascii);
        }
        Some(Command::Eval { checkpoint, points, key, start, every, resolution, json }) => {
            let options = points_job::EvalOptions {
                key: key.clone(),
                start: *start,
                every: *every,
                resolution: *resolution,
                json: json.clone(),
            };
            return points_job::eval(checkpoint, points, &options);
        }
        Some(Command::Dataset { config_name, config_dir, out, views, test_views, size, radius, overrides }) => {
            let (tree, source) = render_config(config_dir, config_name, overrides, "nsr dataset")?;
            let options = dataset_job::DatasetOptions {
                out: out.clone(),
                views: *views,
                test_views: *test_views,
                size: size.as_deref().map(|s| [s[0], s[1]]),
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            let diverged = matches!(e.downcast_ref(), Some(nsr_train::Error::Diverged { .. }));
            ExitCode::from(if diverged { EXIT_DIVERGED } else { EXIT_BAD_INPUT })
        }
    }
}
