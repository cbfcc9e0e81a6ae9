//! Crash safety of `points` training: 50 SIGKILLs at seeded random moments, each followed by a resume, lose no
//! checkpoint and no step, and the stormed run ends bit for bit where an uninterrupted one does; so do runs that
//! `training.max_seconds` stops part way through an epoch; a checkpoint that cannot be written (a full disk, a
//! folder that cannot exist) is a one-line error that leaves the last checkpoint as it was.

mod common;

use common::points::{checkpoints, nsr, run_files, scratch, small_args, sphere_cloud, summary};
use common::runs::differences;
use common::storm::{Storm, storm};
use std::path::Path;
use std::time::{Duration, Instant};

#[test]
fn fifty_kills_at_random_moments_lose_no_checkpoint_and_no_step() {
    let dir = scratch("storm");
    let t0 = Instant::now();
    // Kill moments up to 150 ms: about 50 ms to start and resume, about 35 ms an epoch with its checkpoint (four
    // fsyncs) on this machine's ext4, so kills land in the start, in steps and in checkpoint writes alike.
    let s = Storm { kills: 50, seed: 16, max_delay: Duration::from_millis(150) };
    let report = storm(Path::new(env!("CARGO_BIN_EXE_nsr")), &dir, &s, &[]);
    eprintln!("{}\n({:.1} s)", report.table(), t0.elapsed().as_secs_f64());
    assert!(report.mismatches.is_empty(), "{:#?}", report.mismatches);
    assert_eq!(report.kills, 50);
    // Not vacuous: the storm got somewhere, and resumed many times on the way.
    assert!(report.epoch >= 5 && report.resumes >= 10, "{report:?}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn runs_stopped_by_time_mid_epoch_resume_bit_for_bit() {
    let dir = scratch("time");
    let (stopped, whole) = (dir.join("stopped"), dir.join("whole"));
    // A measurement every 2 steps, so the timeline has points from every run of the stopped one.
    let args = |d: &Path, extra: &[&str]| {
        small_args(d, &[&["training.render_interval=0", "training.eval_every_steps=2"][..], extra].concat())
    };
    for d in [&stopped, &whole] {
        std::fs::create_dir_all(d).unwrap();
        sphere_cloud(d);
    }
    let run = |d: &Path, extra: &[&str]| {
        let out = nsr().args(args(d, extra)).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        summary(d)
    };
    // The clock goes on from a resumed run's last step, so a limit a nanosecond past the seconds trained so far
    // stops each run after one step: five runs stop after steps 1 to 5, three of them part way through an epoch
    // of 2 steps (the first run also pretrains, outside the limit's clock).
    let mut trained = 0.0f64;
    for k in 1..=5u64 {
        let limit = if k == 1 { 1e-6 } else { trained + 1e-9 };
        let s = run(&stopped, &[&format!("training.max_seconds={limit}"), "training.resume=true"]);
        assert_eq!((s["steps"].as_u64(), s["stopped_by_time"].as_bool()), (Some(k), Some(true)), "{s}");
        assert_eq!(s["epochs"].as_u64(), Some(k / 2), "only whole epochs count: {s}");
        let seconds = s["seconds"].as_f64().unwrap();
        assert!(seconds >= limit && seconds > trained, "{seconds} s after {trained} s, limit {limit}");
        trained = seconds;
        if k == 3 {
            // A run resumed with its time spent takes no step and keeps its clock.
            let again = run(&stopped, &[&format!("training.max_seconds={trained}"), "training.resume=true"]);
            assert_eq!((again["steps"].as_u64(), again["seconds"].as_f64()), (Some(3), Some(trained)), "{again}");
        }
    }
    let resumed = run(&stopped, &["training.num_epochs=6", "training.resume=true"]);
    let uninterrupted = run(&whole, &["training.num_epochs=6"]);
    assert_eq!(differences(&run_files(&stopped), &run_files(&whole)), Vec::<String>::new());
    assert_eq!(uninterrupted["steps"], 12);
    // The whole timeline, each point's steps, loss and measurement as the uninterrupted run's (the seconds differ).
    let timeline = |s: &serde_json::Value| -> Vec<serde_json::Value> {
        let points = s["timeline"].as_array().unwrap().iter().cloned();
        points.map(|mut p| p.as_object_mut().unwrap().remove("seconds").map(|_| p).unwrap()).collect()
    };
    assert_eq!(timeline(&resumed).len(), 6, "{resumed}");
    assert_eq!(timeline(&resumed), timeline(&uninterrupted));
    assert!(resumed["seconds"].as_f64().unwrap() > trained, "{resumed}");
    std::fs::remove_dir_all(dir).ok();
}

/// Every file of folder `dir` with its bytes, by name.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

/// Asserts that a run's stderr `err` ends in exactly one error line holding every needle, without a panic.
fn one_error_line(err: &str, needles: &[&str]) {
    let errors: Vec<_> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert_eq!(err.trim_end().lines().last(), Some(errors[0]), "the error ends the output: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(errors[0].contains(n), "`{n}` missing from {err}");
    }
}

#[test]
fn a_full_disk_is_one_line_and_keeps_the_last_checkpoint_byte_for_byte() {
    let dir = scratch("full");
    sphere_cloud(&dir);
    // 8 x 8 previews and a 2 x 64 network: every file the resumed run writes before its first checkpoint (the
    // cloud's GIF and PNG) is far smaller than the checkpoint's weight file (~24 KB), so a file-size limit between
    // them fails exactly the checkpoint's write.
    let args = |extra: &[&str]| {
        let net =
            ["data.image_size=[8,8]", "implicit_function.n_hidden_neurons_distance=64", "training.render_interval=0"];
        small_args(&dir, &[&net[..], extra].concat())
    };
    let out = nsr().args(args(&["training.num_epochs=2"])).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let ckpt = checkpoints(&dir);
    let before = snapshot(&ckpt);
    let size =
        |pred: &dyn Fn(&str) -> bool| before.iter().filter(|(n, _)| pred(n)).map(|(_, b)| b.len()).max().unwrap();
    let weights = size(&|n| n.starts_with("weights-"));
    let small =
        ["part_2_input.gif", "part_2_input.png"].map(|f| std::fs::metadata(dir.join(f)).unwrap().len() as usize);
    let small = small.into_iter().max().unwrap();
    assert!(2 * small < weights, "the fixture keeps the previews ({small} B) well below the weights ({weights} B)");
    // RLIMIT_FSIZE stands in for a full disk: a write past it fails with EFBIG, for root too (permissions would not
    // stop root), and with SIGXFSZ ignored it is an error return, not a signal. POSIX `ulimit -f` counts 512 bytes.
    let blocks = (small + weights) / 2 / 512;
    let limited = format!("trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\"");
    let out = std::process::Command::new("sh")
        .args(["-c", &limited, env!("CARGO_BIN_EXE_nsr")])
        .args(args(&["training.num_epochs=4", "training.resume=true"]))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let ckpt_name = ckpt.display().to_string();
    one_error_line(&err, &["checkpoint not saved", &ckpt_name, "File too large", "is kept"]);
    assert!(snapshot(&ckpt) == before, "the last checkpoint is byte for byte as it was, and no debris is left");
    // With room again the run resumes from it.
    let out = nsr().args(args(&["training.num_epochs=4", "training.resume=true"])).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.contains("at epoch 2\n"), "{err}");
    assert_eq!(summary(&dir)["epochs"], 4);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_checkpoint_folder_that_cannot_exist_is_one_line() {
    let dir = scratch("notdir");
    sphere_cloud(&dir);
    // A folder under a regular file cannot be made, whoever asks (root included).
    std::fs::write(dir.join("file"), b"not a folder").unwrap();
    let target = dir.join("file/checkpoints");
    let set = format!("training.checkpoint_dir={}", target.display());
    let args = small_args(&dir, &[&set, "training.render_interval=0"]);
    let out = nsr().args(&args).output().unwrap();
    let needles = ["checkpoint not saved", &target.display().to_string(), "no checkpoint was written"];
    common::assert_one_line_error(&out, &args, &needles);
    std::fs::remove_dir_all(dir).ok();
}
