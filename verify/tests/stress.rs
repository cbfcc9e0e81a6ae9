//! The stress grid's corners ([`Grid::Quick`]): no case of sphere tracing, volume rendering, a training step, its
//! gradients or the optimiser's update at extreme parameters, scales, rays, cameras, clouds or images lets a NaN
//! or Inf out, panics, or accepts an impossible input; the cases that must be refused are. The whole grid is the
//! `stress` example (`cargo run --release -p nsr-verify --example stress`), whose table is in the README.

use nsr_verify::stress::{Grid, Outcome, Row, markdown, run};

fn find<'a>(rows: &'a [Row], case: &str) -> &'a Outcome {
    &rows.iter().find(|r| r.case == case).unwrap_or_else(|| panic!("no case `{case}`")).outcome
}

#[test]
fn the_quick_grid_has_no_broken_case() {
    let rows = run(Grid::Quick);
    println!("{}", markdown(&rows));
    let broken: Vec<&Row> = rows.iter().filter(|r| matches!(r.outcome, Outcome::Broken(_))).collect();
    assert!(broken.is_empty(), "broken cases:\n{}", markdown(&broken.into_iter().cloned().collect::<Vec<_>>()));
    // The grid covers every area, and what must be refused is (not silently accepted).
    for area in ["densities", "scene scale", "rays", "cameras", "point clouds", "images"] {
        assert!(rows.iter().any(|r| r.area.starts_with(area)), "no rows for {area}");
    }
    for case in ["eye equal to target", "focal 0", "NeRF pose singular", "empty", "a NaN point"] {
        assert!(matches!(find(&rows, case), Outcome::Refused(_)), "{case}: {:?}", find(&rows, case));
    }
    for case in ["one pixel", "1000 equal points", "one point", "all transparent", "tangent", "NaN direction"] {
        assert!(matches!(find(&rows, case), Outcome::Finite(_) | Outcome::Refused(_)), "{case}");
    }
}
