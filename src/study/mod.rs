//! `nsr study`: a grid of training runs over swept config keys, each variant a normal run of the config (the same
//! [`Job`] as `nsr --config-name`) in its own folder under `DIR/variants/`, one after another, with a common
//! budget; then every variant measured (PSNR and SSIM on the held-out views, Chamfer where the geometry is known)
//! and the report written (`study.json`, `report.md`, `index.html` with its plots).
//!
//! Resuming: a variant's `variant.json` is written only when it has finished, so a killed study run again skips
//! the finished variants and runs the rest with `training.resume=true`, continuing a half-finished one from its
//! last checkpoint (a step budget then ends at the same step; a time budget starts its clock again).

mod budget;
mod grid;
pub(crate) mod plots;
pub(crate) mod record;
pub(crate) mod report;

use crate::config;
use crate::job::Job;
use crate::render_job::RenderConfig;
use crate::{images_job, one_line};
use anyhow::{Context, Result, bail};
use budget::Budget;
use grid::{GridPoint, Sweep, grid};
use record::{Status, StudyRecord, VariantRecord, read_json, write_json};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `nsr study` arguments.
#[derive(clap::Args, Debug)]
pub struct StudyArgs {
    /// The config every variant starts from: `configs/NAME.yaml`, or the built-in config of that name.
    #[arg(long, required_unless_present = "report_only")]
    config_name: Option<String>,
    /// Folder holding the configs.
    #[arg(long, default_value_os_t = config::default_dir())]
    config_dir: PathBuf,
    /// A swept key and its values, `KEY=V1,V2,...` (values as in an override); several sweeps make a grid.
    #[arg(long = "sweep", value_name = "KEY=V1,V2,...")]
    sweeps: Vec<String>,
    /// Training budget of each variant: a time (`20s`, `5m`, `1h`) or a step count (`400steps`); without it,
    /// the config's epochs.
    #[arg(long)]
    budget: Option<String>,
    /// Measurements during each variant's training (for the PSNR or Chamfer against time plot).
    #[arg(long, default_value_t = 4)]
    timeline: usize,
    /// An analytic `type: render` config whose surface image-trained variants are compared with (Chamfer), for a
    /// dataset made of it by `nsr dataset`.
    #[arg(long)]
    scene: Option<String>,
    /// The study folder.
    #[arg(long)]
    out: PathBuf,
    /// Rebuild the report from `DIR/study.json` without training.
    #[arg(long)]
    report_only: bool,
    /// Hydra-style overrides applied to every variant.
    overrides: Vec<String>,
}

/// A variant ready to run: its grid point, its checked job and its config as recorded.
struct Planned {
    point: GridPoint,
    job: Job,
    config: serde_json::Value,
}

/// Runs the study (or, with `--report-only`, rebuilds its report).
pub fn run(args: &StudyArgs) -> Result<()> {
    let index = args.out.join("study.json");
    if args.report_only {
        let study = StudyRecord::read(&index)?;
        return report::write(&args.out, &study);
    }
    let name = args.config_name.as_deref().expect("clap requires it without --report-only");
    let budget = args.budget.as_deref().map(Budget::parse).transpose()?;
    let sweeps = args.sweeps.iter().map(|s| Sweep::parse(s)).collect::<Result<Vec<_>>>()?;
    let scene = args.scene.as_deref().map(|s| Scene::load(&args.config_dir, s)).transpose()?;
    let planned = plan(args, name, budget, &sweeps)?;
    if scene.is_some() && planned.iter().any(|p| !matches!(p.job, Job::Images(_))) {
        bail!("--scene: only image-trained variants are compared with a scene (config `{name}` trains points)");
    }

    std::fs::create_dir_all(args.out.join("variants"))
        .with_context(|| format!("cannot create {}", args.out.join("variants").display()))?;
    let mut study = StudyRecord {
        config_name: name.to_string(),
        sweeps: sweeps.iter().map(|s| s.key.clone()).collect(),
        budget: args.budget.clone(),
        overrides: args.overrides.clone(),
        cpu: record::cpu_name(),
        variants: planned.iter().map(|p| previous(&args.out, p)).collect::<Result<_>>()?,
    };
    write_json(&index, &study)?;
    let total = planned.len();
    for (k, p) in planned.into_iter().enumerate() {
        if study.variants[k].status != Status::Pending {
            println!("study: variant {}/{total} {} already {:?}, kept", k + 1, p.point.name, study.variants[k].status);
            continue;
        }
        println!("study: variant {}/{total} {}", k + 1, p.point.name);
        let dir = variant_dir(&args.out, &p.point.name);
        let mut rec = VariantRecord::pending(&p.point, p.config);
        match run_variant(p.job, &dir, scene.as_ref()) {
            Ok(mut result) => {
                for file in [&mut result.colour, &mut result.geometry] {
                    *file = file.take().map(|f| format!("variants/{}/{f}", p.point.name));
                }
                rec.status = Status::Finished;
                rec.result = Some(result);
            }
            // A diverged variant is a result of the study (too small a beta, say), not the end of it.
            Err(e) if matches!(e.downcast_ref(), Some(nsr_train::Error::Diverged { .. })) => {
                eprintln!("study: variant {} failed: {}", p.point.name, one_line(&e));
                rec.status = Status::Failed;
                rec.error = Some(one_line(&e));
            }
            Err(e) => return Err(e.context(format!("study variant {}", p.point.name))),
        }
        write_json(&dir.join("variant.json"), &rec)?;
        study.variants[k] = rec;
        write_json(&index, &study)?;
    }
    report::write(&args.out, &study)?;
    println!("study of {total} variants -> {}", args.out.join("index.html").display());
    Ok(())
}

/// Every variant's config built and checked (the sweeps' keys, values and the budget), before any trains.
fn plan(args: &StudyArgs, name: &str, budget: Option<Budget>, sweeps: &[Sweep]) -> Result<Vec<Planned>> {
    let mut common = args.overrides.clone();
    common.extend(budget.map(|b| b.overrides(args.timeline)).unwrap_or_default());
    // Each variant keeps its checkpoints in its own folder and continues from them when the study resumes.
    common.extend(["+training.checkpoint_dir=\"\"".to_string(), "+training.resume=true".to_string()]);
    let base = config::load(&args.config_dir, name, &common)?;
    let mut planned = Vec::new();
    for point in grid(sweeps)? {
        let mut tree = base.clone();
        for a in &point.assignments {
            config::apply_override(&mut tree, &a.override_text()).with_context(|| format!("--sweep {}", a.key))?;
        }
        let config = serde_json::to_value(&tree).context("a config tree as JSON")?;
        let source = format!("config `{name}` (variant {})", point.name);
        let job = Job::from_tree(tree, &source)?;
        if let Job::Render(..) = job {
            bail!("{source}: key `type`: a study trains, expected train_points or train_images, got render");
        }
        planned.push(Planned { point, job, config });
    }
    Ok(planned)
}

/// The record of `p` left by an earlier run of the study (finished or failed), else a pending one; a folder
/// holding a variant of the same name run with another config is refused.
fn previous(out: &Path, p: &Planned) -> Result<VariantRecord> {
    let file = variant_dir(out, &p.point.name).join("variant.json");
    if !file.is_file() {
        return Ok(VariantRecord::pending(&p.point, p.config.clone()));
    }
    let rec: VariantRecord = read_json(&file)?;
    if rec.config != p.config {
        bail!(
            "{}: variant {} was run with another config (a different study?): use another --out or remove it",
            file.display(),
            p.point.name
        );
    }
    Ok(rec)
}

/// `DIR/variants/NAME`.
fn variant_dir(out: &Path, name: &str) -> PathBuf {
    out.join("variants").join(name)
}

/// The analytic scene of `--scene NAME`: its name and config tree, checked.
struct Scene {
    name: String,
    tree: serde_yaml_ng::Value,
    source: String,
}

impl Scene {
    fn load(dir: &Path, name: &str) -> Result<Self> {
        let (tree, source) = config::load_render(dir, name, &[], "nsr study --scene")?;
        let scene = Scene { name: name.to_string(), tree, source };
        scene.config()?;
        Ok(scene)
    }

    fn config(&self) -> Result<RenderConfig> {
        config::parse(self.tree.clone(), &self.source)
    }
}

/// Marching-cubes resolution of the `--scene` Chamfer distance, on both surfaces.
const SCENE_RESOLUTION: usize = 128;

/// Trains one variant into `dir` and measures it. The files it names are relative to `dir`.
fn run_variant(job: Job, dir: &Path, scene: Option<&Scene>) -> Result<record::VariantResult> {
    let start = Instant::now();
    let (task, summary, colour, geometry) = match &job {
        Job::Points(_) => ("points", "part_2_summary.json", "part_2.gif", None),
        Job::Images(cfg) => {
            ("images", "part_3_summary.json", "part_3.gif", cfg.has_surface().then_some("part_3_geometry.gif"))
        }
        Job::Render(..) => unreachable!("plan refuses render jobs"),
    };
    job.run(dir)?;
    let summary: serde_json::Value = read_json(&dir.join(summary))?;
    let mut result = record::from_summary(task, &summary, 0.0);
    if task == "images" {
        let checkpoint = dir.join("checkpoints/images");
        if let Some(mean) = images_job::held_out_scores(&checkpoint)? {
            (result.psnr, result.ssim, result.thickness) = (Some(mean.psnr), Some(mean.ssim), mean.thickness);
        }
        if let (Some(scene), Some(_)) = (scene, &geometry) {
            let json = dir.join("scene_chamfer.json");
            let cfg = scene.config()?;
            images_job::eval_scene(&checkpoint, &scene.name, cfg, SCENE_RESOLUTION, SCENE_RESOLUTION, &json)?;
            let c: serde_json::Value = read_json(&json)?;
            result.chamfer = c["chamfer"]["chamfer"].as_f64();
        }
    }
    result.wall_seconds = start.elapsed().as_secs_f64();
    result.colour = Some(colour.to_string());
    result.geometry = geometry.map(str::to_string);
    Ok(result)
}
