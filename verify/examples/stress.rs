//! The full numerical stability stress grid as a Markdown table (the README's robustness table):
//! `cargo run --release -p nsr-verify --example stress`. Exits non-zero if any case is broken.

use nsr_verify::stress::{Grid, Outcome, markdown, run};

fn main() -> std::process::ExitCode {
    let t0 = std::time::Instant::now();
    let rows = run(Grid::Full);
    print!("{}", markdown(&rows));
    let broken = rows.iter().filter(|r| matches!(r.outcome, Outcome::Broken(_))).count();
    let refused = rows.iter().filter(|r| matches!(r.outcome, Outcome::Refused(_))).count();
    eprintln!(
        "{} cases in {:.1} s: {} finite, {refused} refused with a clear error, {broken} broken",
        rows.len(),
        t0.elapsed().as_secs_f64(),
        rows.len() - refused - broken
    );
    if broken == 0 { std::process::ExitCode::SUCCESS } else { std::process::ExitCode::FAILURE }
}
