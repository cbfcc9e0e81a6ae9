//! A `--config-name` config as the job its `type` names, parsed and checked before any work starts: the CLI runs
//! jobs built here, and the hostile-config tests check configs through the same door.

use crate::config;
use crate::render_job::{self, RenderConfig, RenderPlan};
use crate::{images_job, points_job};
use anyhow::{Result, bail};
use nsr_train::images::ImagesConfig;
use nsr_train::points::PointsConfig;
use serde_yaml_ng::Value;
use std::path::Path;

/// A checked job, ready to run.
pub enum Job {
    /// `type: render`, with its scene, cameras and settings built.
    Render(RenderConfig, RenderPlan),
    /// `type: train_points`.
    Points(PointsConfig),
    /// `type: train_images`.
    Images(ImagesConfig),
}

impl Job {
    /// The job of config `tree` (named `source` in errors), or its first bad key. The training configs are
    /// validated here so a bad one fails before its data loads (the trainers check again for library callers).
    pub fn from_tree(tree: Value, source: &str) -> Result<Self> {
        Ok(match config::job_type(&tree, source)?.as_str() {
            "render" => {
                let cfg: RenderConfig = config::parse(tree, source)?;
                let plan = RenderPlan::of(&cfg)?;
                Job::Render(cfg, plan)
            }
            "train_points" => {
                let cfg: PointsConfig = config::parse(tree, source)?;
                cfg.validate()?;
                Job::Points(cfg)
            }
            "train_images" => {
                let cfg: ImagesConfig = config::parse(tree, source)?;
                cfg.validate()?;
                Job::Images(cfg)
            }
            other => {
                bail!("{source}: key `type`: unknown job `{other}`, expected render, train_points or train_images")
            }
        })
    }

    /// Runs the job, writing into `out`.
    pub fn run(self, out: &Path) -> Result<()> {
        match self {
            Job::Render(cfg, plan) => render_job::run(cfg, plan, out),
            Job::Points(cfg) => points_job::run(cfg, out),
            Job::Images(cfg) => images_job::run(cfg, out),
        }
    }
}
