//! The numerical stability stress grid: the toolkit's shipped code at extreme parameters (tiny beta, huge s and
//! alpha, far planes at 1e6), extreme scene scales and offsets, hostile rays and cameras, and degenerate point
//! clouds and images, through sphere tracing, volume rendering, one training step, its gradients and the
//! optimiser's update. Every case either gives finite outputs, gradients and parameters ([`Outcome::Finite`],
//! with what was measured) or is refused with a clear error ([`Outcome::Refused`]); anything else
//! ([`Outcome::Broken`]: a NaN or Inf, a panic, an accepted impossible input) fails `tests/stress.rs`.
//!
//! [`Grid::Quick`] is the CI grid (seconds in a debug build); [`Grid::Full`] is the README's table
//! (`cargo run --release -p nsr-verify --example stress`).

use std::panic::{AssertUnwindSafe, catch_unwind};

use nsr_autodiff::ParamSet;
use nsr_autodiff::optim::Adam;
use nsr_train::model::{Init, RadianceConfig, RadianceNetwork};
use rand::SeedableRng;
use rand_pcg::Pcg64;

/// How much of the grid to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grid {
    /// The corners of every range: CI.
    Quick,
    /// Every decade of every range, and the large cases (1e6-point clouds, an 8192 x 8192 image).
    Full,
}

impl Grid {
    fn pick<T: Clone>(self, quick: &[T], full: &[T]) -> Vec<T> {
        match self {
            Grid::Quick => quick.to_vec(),
            Grid::Full => full.to_vec(),
        }
    }
}

/// What one case gave.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Everything checked was finite (and in range); the text says what was measured.
    Finite(String),
    /// The input was refused with this error, as it should be.
    Refused(String),
    /// A NaN/Inf escaped, a check failed, or the code panicked: a bug.
    Broken(String),
}

/// One case of the grid.
#[derive(Clone, Debug)]
pub struct Row {
    /// Which part of the toolkit and which family of extremes.
    pub area: &'static str,
    /// The parameters of this case.
    pub case: String,
    /// What was checked.
    pub checked: &'static str,
    /// The result.
    pub outcome: Outcome,
}

mod cameras;
mod clouds;
mod densities;
mod images;
mod rays;
mod scale;

/// Runs the grid.
pub fn run(grid: Grid) -> Vec<Row> {
    let mut rows = Vec::new();
    densities::cases(grid, &mut rows);
    scale::cases(grid, &mut rows);
    rays::cases(&mut rows);
    cameras::cases(grid, &mut rows);
    clouds::cases(grid, &mut rows);
    images::cases(&mut rows);
    rows
}

/// Runs `case`, turning a panic into [`Outcome::Broken`].
pub(super) fn guarded(case: impl FnOnce() -> Outcome) -> Outcome {
    match catch_unwind(AssertUnwindSafe(case)) {
        Ok(o) => o,
        Err(p) => {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
            Outcome::Broken(format!("panicked: {}", msg.unwrap_or_default()))
        }
    }
}

pub(super) fn push(
    rows: &mut Vec<Row>,
    area: &'static str,
    case: String,
    checked: &'static str,
    outcome: impl FnOnce() -> Outcome,
) {
    rows.push(Row { area, case, checked, outcome: guarded(outcome) });
}

pub(super) fn finite(values: impl IntoIterator<Item = f32>) -> bool {
    values.into_iter().all(f32::is_finite)
}

/// `Broken(what)` unless `ok`.
pub(super) fn require(ok: bool, what: impl FnOnce() -> String) -> Result<(), Outcome> {
    if ok { Ok(()) } else { Err(Outcome::Broken(what())) }
}

pub(super) fn outcome(r: Result<Outcome, Outcome>) -> Outcome {
    r.unwrap_or_else(|o| o)
}

/// A small VolSDF network (the SPEC's layout, narrower), started on a sphere of radius 0.8.
pub(super) fn radiance_network() -> RadianceNetwork {
    let cfg = RadianceConfig {
        harmonic_freqs: 4,
        trunk_layers: 2,
        trunk_width: 32,
        trunk_skips: vec![],
        feature_width: 8,
        colour_layers: 1,
        colour_width: 16,
        ..RadianceConfig::spec_volsdf()
    };
    RadianceNetwork::new(cfg, Init::Geometric { radius: 0.8 }, &mut Pcg64::seed_from_u64(3)).expect("a valid network")
}

/// Gradients finite, then an Adam step at the SPEC's learning rate leaves every parameter finite.
pub(super) fn check_params(params: &mut ParamSet<f32>) -> Result<(), Outcome> {
    for p in params.iter() {
        require(finite(p.grad().iter().copied()), || format!("gradient of {} not finite", p.name()))?;
    }
    Adam::new(5e-4).step(params);
    for p in params.iter() {
        require(finite(p.value().iter().copied()), || format!("parameter {} not finite after Adam", p.name()))?;
    }
    Ok(())
}

/// The rows as a Markdown table: area, case, what was checked, outcome.
pub fn markdown(rows: &[Row]) -> String {
    let mut out = String::from("| area | case | checked | outcome |\n|---|---|---|---|\n");
    for r in rows {
        let o = match &r.outcome {
            Outcome::Finite(s) => format!("finite: {s}"),
            Outcome::Refused(s) => format!("refused: {s}"),
            Outcome::Broken(s) => format!("**BROKEN**: {s}"),
        };
        out += &format!("| {} | {} | {} | {} |\n", r.area, r.case, r.checked, o.replace('|', "\\|"));
    }
    out
}
