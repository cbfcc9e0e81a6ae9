//! Determinism: the same seed and thread count (`RAYON_NUM_THREADS`; the CLI sets none, so rayon's default of one
//! thread per core otherwise) give bit-identical checkpoint files, loss curves and summaries, for `points` and for
//! VolSDF image training. Another thread count splits the fused step's rows into other parts, whose gradient
//! partials are added in another order, so its bits differ (the curves agree to rounding); the tape path does not
//! depend on the thread count at all.

mod common;

use common::points::{nsr, scratch, small_args, sphere_cloud};
use common::runs::{RunFiles, differences};
use common::{images, points};

/// Runs `nsr args` on `threads` rayon threads; panics with its stderr unless it succeeds.
fn run_on(threads: usize, args: &[String]) {
    let out = nsr().env("RAYON_NUM_THREADS", threads.to_string()).args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// The summary's `curve` of run `r`.
fn curve(r: &RunFiles) -> Vec<f32> {
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&r.summary).unwrap()).unwrap();
    serde_json::from_value(s["curve"].clone()).unwrap()
}

/// Asserts curves `a` and `b` agree to `rel`, relative to each value.
fn close(a: &[f32], b: &[f32], rel: f32) {
    assert_eq!(a.len(), b.len());
    for (e, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= rel * x.abs().max(y.abs()), "epoch {}: {x} against {y}", e + 1);
    }
}

#[test]
fn points_runs_repeat_bit_for_bit_on_the_same_threads() {
    let dir = scratch("determinism");
    let runs: Vec<(usize, std::path::PathBuf)> =
        [(1, "t1a"), (1, "t1b"), (2, "t2a"), (2, "t2b")].map(|(t, name)| (t, dir.join(name))).into();
    for (threads, out) in &runs {
        std::fs::create_dir_all(out).unwrap();
        sphere_cloud(out);
        // Ten epochs (20 steps), a checkpoint each and a render halfway: the whole driver, not just the steps.
        run_on(*threads, &small_args(out, &["training.num_epochs=10", "training.render_interval=5"]));
    }
    let files: Vec<RunFiles> = runs.iter().map(|(_, d)| points::run_files(d)).collect();
    assert_eq!(differences(&files[0], &files[1]), Vec::<String>::new(), "1 thread, twice");
    assert_eq!(differences(&files[2], &files[3]), Vec::<String>::new(), "2 threads, twice");
    assert_eq!(curve(&files[0]).len(), 10);
    // 1 against 2 threads: the fused step's parts (2 a thread, at least 128 rows each) are 2 against 4 for 400
    // rows, so each weight gradient is a sum of f32 partials in another grouping (a relative change of order
    // 1e-7 a step); over 20 Adam steps of a smooth fit that stays far below 1e-3 of the loss.
    let d = differences(&files[0], &files[2]);
    eprintln!("1 against 2 threads: {}", if d.is_empty() { "bit for bit".into() } else { d.join("; ") });
    close(&curve(&files[0]), &curve(&files[2]), 1e-3);
    // The tape path's GEMMs split the output rows, never a sum, so it is the same on any thread count: the fused
    // step's grouping is the one thing threads change.
    let tape = [(1, "tape1"), (2, "tape2")].map(|(threads, name)| {
        let out = dir.join(name);
        std::fs::create_dir_all(&out).unwrap();
        sphere_cloud(&out);
        let set = ["training.num_epochs=10", "training.render_interval=0", "training.force_tape=true"];
        run_on(threads, &small_args(&out, &set));
        points::run_files(&out)
    });
    assert_eq!(differences(&tape[0], &tape[1]), Vec::<String>::new(), "the tape on 1 and 2 threads");
    std::fs::remove_dir_all(dir).ok();
}

/// A scratch folder and, in it, the tiny torus dataset of the image tests.
fn torus_dataset(name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let root = scratch(name);
    let data = root.join("torus");
    run_on(2, &images::dataset_args(&data));
    (root, data)
}

/// A tiny `volsdf` run on `data` into `out` (a 2 x 16 trunk, geometric initialisation), then `extra`.
fn tiny_volsdf(data: &std::path::Path, out: &std::path::Path, extra: &[&str]) -> Vec<String> {
    images::training_args("volsdf", data, out, &[&images::TINY_VOLSDF[..], extra].concat())
}

#[test]
fn volsdf_runs_repeat_bit_for_bit_on_the_same_threads() {
    let (root, data) = torus_dataset("determinism-images");
    let outs = ["a", "b"].map(|n| root.join(n));
    for out in &outs {
        run_on(2, &tiny_volsdf(&data, out, &["training.num_epochs=3"]));
    }
    let [a, b] = outs.map(|o| images::run_files(&o));
    assert_eq!(differences(&a, &b), Vec::<String>::new());
    assert_eq!(curve(&a).len(), 3);
    std::fs::remove_dir_all(root).ok();
}

#[test]
fn a_resumed_volsdf_run_with_skipping_repeats_the_uninterrupted_one() {
    // Skipping empty space keeps an occupancy grid between steps; it is rebuilt after every checkpoint, as a
    // resumed run must rebuild it, so 1 + 2 epochs through a checkpoint are the 3 epochs of one run, bit for bit.
    // An epoch is 24 steps (6 views of 16x16 in batches of 64) and the grid is rebuilt every 5, so the checkpoint
    // falls between two rebuilds.
    let (root, data) = torus_dataset("resume-images");
    let skipping = ["training.checkpoint_interval=1", "sampler.skip_empty=true", "sampler.occupancy_interval=5"];
    resumed_repeats_whole(&root, |out, extra| tiny_volsdf(&data, out, &[&skipping[..], extra].concat()));
}

/// Runs 3 epochs of `with(out, extra)` at once and as 1 + 2 through a checkpoint, expects the same bits, and
/// removes `root`.
fn resumed_repeats_whole(root: &std::path::Path, with: impl Fn(&std::path::Path, &[&str]) -> Vec<String>) {
    let (whole, parts) = (root.join("whole"), root.join("parts"));
    run_on(2, &with(&whole, &["training.num_epochs=3"]));
    run_on(2, &with(&parts, &["training.num_epochs=1"]));
    run_on(2, &with(&parts, &["training.num_epochs=3", "training.resume=true"]));
    let (a, b) = (images::run_files(&whole), images::run_files(&parts));
    assert_eq!(differences(&a, &b), Vec::<String>::new());
    assert_eq!(curve(&a).len(), 3);
    std::fs::remove_dir_all(root).ok();
}

#[test]
fn a_volsdf_run_killed_part_way_through_an_epoch_resumes_from_its_step_checkpoint() {
    // `training.checkpoint_every_steps=4` writes checkpoints inside the 6-step epochs (one step a training view),
    // each recording the rest of its epoch (the batches left and the loss so far). A run stopped at step 16 (a step
    // checkpoint, 4 steps into epoch 3) and resumed is the uninterrupted 6-epoch run with the same checkpoints, bit
    // for bit; the stopped run's checkpoint is the one a kill after step 16 would leave.
    let (root, data) = torus_dataset("resume-steps");
    let steps = ["training.checkpoint_interval=0", "training.checkpoint_every_steps=4", "sampler.skip_empty=true"];
    let with = |out: &std::path::Path, extra: &[&str]| tiny_volsdf(&data, out, &[&steps[..], extra].concat());
    let (whole, parts) = (root.join("whole"), root.join("parts"));
    run_on(2, &with(&whole, &["training.num_epochs=6"]));
    run_on(2, &with(&parts, &["training.num_epochs=6", "+training.max_steps=16"]));
    let stopped: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(images::run_files(&parts).summary).unwrap()).unwrap();
    assert_eq!((stopped["steps"].as_u64(), stopped["epochs"].as_u64()), (Some(16), Some(2)), "stopped mid-epoch");
    run_on(2, &with(&parts, &["training.num_epochs=6", "training.resume=true"]));
    let (a, b) = (images::run_files(&whole), images::run_files(&parts));
    assert_eq!(differences(&a, &b), Vec::<String>::new());
    assert_eq!(curve(&a).len(), 6);
    std::fs::remove_dir_all(root).ok();
}

#[test]
fn a_resumed_volsdf_fast_run_repeats_the_uninterrupted_one() {
    // The fast recipe keeps more between steps than `volsdf`: a sparse Adam over the hash table, levels that start
    // coarse to fine by the step count, a warm-up, and batches sized by the samples the step before kept (reset at
    // every checkpoint, as a resumed run starts). 1 + 2 epochs through a checkpoint are 3 epochs of one run.
    let (root, data) = torus_dataset("resume-fast");
    let fast = [
        "training.checkpoint_interval=1",
        "training.mesh_resolution=16",
        "training.lr_warmup_steps=10",
        "sampler.occupancy_interval=5",
        "sampler.samples_per_step=400",
        "implicit_function.hash_grid.n_levels=4",
        "implicit_function.hash_grid.log2_hashmap_size=9",
        "implicit_function.hash_grid.base_resolution=4",
        "implicit_function.hash_grid.per_level_scale=2",
        "implicit_function.hash_grid.start_levels=2",
        "implicit_function.hash_grid.level_every_steps=20",
    ];
    resumed_repeats_whole(&root, |out, extra| {
        images::training_args("volsdf_fast", &data, out, &[&fast[..], extra].concat())
    });
}
