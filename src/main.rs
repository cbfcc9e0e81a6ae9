//! `nsr`: the toolkit's command line. Runs a named config the way the course's `python -m a4.main
//! --config-name=NAME key=value ...` did, dispatching on the config's `type`.

mod config;
mod render_job;

use anyhow::{Result, bail};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Neural surface rendering: sphere tracing, neural SDFs and VolSDF from YAML configs.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Cli {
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

fn run(cli: &Cli) -> Result<()> {
    let tree = config::load(&cli.config_dir, &cli.config_name, &cli.overrides)?;
    let source = format!("config `{}`", cli.config_name);
    let kind = match tree.get("type") {
        Some(serde_yaml_ng::Value::String(s)) => s.clone(),
        Some(_) => bail!("{source}: key `type`: expected a string such as render"),
        None => bail!("{source}: missing key `type` (expected render)"),
    };
    match kind.as_str() {
        "render" => render_job::run(config::parse(tree, &source)?, &cli.out),
        other => bail!("{source}: key `type`: unknown job `{other}`, expected render"),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
