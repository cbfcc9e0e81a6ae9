//! `nsr`: the toolkit's command line. Runs a named config the way the course's `python -m a4.main
//! --config-name=NAME key=value ...` did, dispatching on the config's `type`.

mod config;
mod dataset_job;
mod eval_job;
mod front;
mod images_job;
mod job;
mod points_job;
mod render_job;
mod scene;
mod study;
mod trained;

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Neural surface rendering: sphere tracing of analytic SDFs, neural SDFs fitted to point clouds, and VolSDF, NeuS and
/// NeRF trained from posed images, from YAML configs.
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
        /// Training views (a Fibonacci spiral over the sphere's band above --lowest-z).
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
        /// The lowest z of a camera's direction from the origin: the default is a little below the equator, -1
        /// the whole sphere (so the views see the scene's underside too).
        #[arg(long, default_value_t = dataset_job::LOWEST_Z, allow_negative_numbers = true)]
        lowest_z: f64,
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
        /// Overrides of how the run renders: renderer.{chunk_size, group_size, termination_threshold,
        /// white_background} and sampler.{n_pts_per_ray, min_depth, max_depth, n_importance}.
        overrides: Vec<String>,
    },
    /// A checkpoint measured, printed and saved as JSON: with --points, the Chamfer distance (SPEC section 4) of a
    /// points checkpoint's mesh to a point file; with --transforms, PSNR and SSIM of an image-training
    /// checkpoint's renders against posed images; with --scene, the Chamfer distance of its surface to an analytic
    /// scene's.
    Eval(eval_job::EvalArgs),
    /// A grid of training runs over swept config keys (`--sweep renderer.alpha=1,5,10`), each with the same
    /// budget, measured and reported as DIR/study.json, DIR/report.md and DIR/index.html with plots; a killed
    /// study run again re-runs only the unfinished variants.
    Study(study::StudyArgs),
    /// Run time against error: one stage's settings swept over a grid, each timed and measured against a stated
    /// reference (`trace`: sphere tracing against the closed form; `mesh`: marching cubes against the analytic
    /// surface; `render`: volume rendering against a many-sample render of the model), written as
    /// DIR/front.json, DIR/front.svg and DIR/report.md with the Pareto front and the shipped default marked.
    Front(front::FrontArgs),
}

fn run(cli: &Cli) -> Result<()> {
    match &cli.command {
        Some(Command::Mesh { checkpoint, resolution, out, bounds, ascii }) => {
            return points_job::mesh(checkpoint, *resolution, bounds.as_deref(), out, *ascii);
        }
        Some(Command::Eval(args)) => return eval_job::run(args),
        Some(Command::Study(args)) => return study::run(args),
        Some(Command::Front(args)) => return front::run(args),
        Some(Command::Render { checkpoint, transforms, out, size, overrides }) => {
            trained::require_images(checkpoint, "nsr render")?;
            return images_job::render(checkpoint, transforms, out, size_flag(size)?, overrides);
        }
        Some(Command::Dataset {
            config_name,
            config_dir,
            out,
            views,
            test_views,
            size,
            radius,
            lowest_z,
            overrides,
        }) => {
            let (tree, source) = config::load_render(config_dir, config_name, overrides, "nsr dataset")?;
            let options = dataset_job::DatasetOptions {
                out: out.clone(),
                views: *views,
                test_views: *test_views,
                size: size_flag(size)?,
                radius: *radius,
                lowest_z: *lowest_z,
            };
            return dataset_job::run(config::parse(tree, &source)?, &options);
        }
        None => {}
    }
    let tree = config::load(&cli.config_dir, &cli.config_name, &cli.overrides)?;
    let source = format!("config `{}`", cli.config_name);
    job::Job::from_tree(tree, &source)?.run(&cli.out)
}

/// The `--size W H` flag, checked.
pub fn size_flag(size: &Option<Vec<usize>>) -> Result<Option<[usize; 2]>> {
    match size.as_deref() {
        None => Ok(None),
        Some(&[w, h]) if w > 0 && h > 0 => Ok(Some([w, h])),
        Some(s) => bail!("--size: expected a width and a height > 0, got {s:?}"),
    }
}

/// Exit code of a run stopped by bad input (a config, a file, a value).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a training run that diverged (its last good checkpoint is kept).
const EXIT_DIVERGED: u8 = 3;

/// The error and its causes in one line, each once: library errors that show their source in their own message
/// (`path: No such file or directory`) would otherwise print it twice. Control characters (from a hostile file's
/// keys or an override) are escaped, so the line stays one line.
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
    nsr_train::data::escape_controls(&text)
}

fn main() -> ExitCode {
    // Training steps reuse their big arrays' pages instead of faulting them in again each step.
    nsr_autodiff::heap::keep_freed_memory();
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
