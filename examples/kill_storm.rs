//! A kill storm at scale: a small `points` run SIGKILLed at seeded random moments and resumed each time, every
//! checkpoint left behind loaded and checked, and the run finished and compared bit for bit with an uninterrupted
//! one (the same storm as `tests/points_crash.rs`, with as many kills as asked). Prints a short table; exits 1 on
//! any mismatch.
//!
//! ```text
//! cargo build --release --bin nsr --example kill_storm
//! target/release/examples/kill_storm [KILLS=500] [SEED=16] [MAX_DELAY_MS=150]
//! ```

#[path = "../tests/common/points.rs"]
mod points;
#[path = "../tests/common/runs.rs"]
mod runs;
#[path = "../tests/common/storm.rs"]
mod storm;

use std::process::ExitCode;
use std::time::{Duration, Instant};

fn main() -> ExitCode {
    let mut numbers = [500, 16, 150];
    for (k, (a, n)) in std::env::args().skip(1).zip(&mut numbers).enumerate() {
        match a.parse() {
            Ok(v) => *n = v,
            Err(_) => {
                eprintln!("error: argument {}: expected an integer (KILLS SEED MAX_DELAY_MS), got {a:?}", k + 1);
                return ExitCode::FAILURE;
            }
        }
    }
    let [kills, seed, delay] = numbers;
    let s = storm::Storm { kills: kills as usize, seed, max_delay: Duration::from_millis(delay) };
    // The nsr binary of the same profile: target/<profile>/nsr beside target/<profile>/examples/.
    let exe = std::env::current_exe().expect("the example knows its path");
    let bin = exe.parent().and_then(|d| d.parent()).expect("target/<profile>/examples/").join("nsr");
    if !bin.is_file() {
        eprintln!("error: {} not found (build it first: cargo build --release --bin nsr)", bin.display());
        return ExitCode::FAILURE;
    }
    let dir = points::scratch("kill-storm");
    let t0 = Instant::now();
    let report = storm::storm(&bin, &dir, &s, &[]);
    println!("{}", report.table());
    println!("seed {}, kills at 0..={} ms, {:.1} s", s.seed, s.max_delay.as_millis(), t0.elapsed().as_secs_f64());
    for m in &report.mismatches {
        println!("mismatch: {m}");
    }
    std::fs::remove_dir_all(&dir).ok();
    if report.mismatches.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}
