//! Checkpoints round-trip, reject damage, and survive SIGKILL at any moment of a save.
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use nsr_train::RunRng;
use nsr_train::checkpoint::{
    AdamState, Checkpoint, CheckpointError, ClockState, PartialEpoch, SIDECAR, TensorMap, TrainingState,
    load_checkpoint, save_checkpoint,
};
use nsr_train::driver::{Health, Watch};
use rand::SeedableRng;
use serde_json::json;

/// The environment variable that turns `child_writes_checkpoints_forever` into a writer.
const CHILD_DIR: &str = "NSR_TEST_CHECKPOINT_CHILD_DIR";

/// A checkpoint whose every value encodes its epoch, so a mix of two saves is detectable. With
/// `big`, ~4 MiB of tensors, so a save takes long enough for a kill to land inside it.
fn ckpt(epoch: u64, big: bool) -> Checkpoint {
    let n = if big { 512 * 1024 } else { 6 };
    let fill = |k: f32| (0..n).map(|i| epoch as f32 + k + (i % 7) as f32 * 0.125).collect::<Vec<f32>>();
    let mut weights = TensorMap::new();
    weights.insert("distance.layers.0.weight".into(), (vec![n / 2, 2], fill(0.0)));
    weights.insert("distance.layers.0.bias".into(), (vec![n], fill(0.5)));
    let mut moments = TensorMap::new();
    moments.insert("m.distance.layers.0.bias".into(), (vec![n], fill(0.25)));
    let adam = AdamState { steps: epoch as u32 * 10, lr: 1e-4, beta1: 0.9, beta2: 0.999, eps: 1e-8 };
    let rng = RunRng::seed_from_u64(epoch * 0x9e37_79b9);
    Checkpoint {
        task: json!({"seed": 7, "training": {"lr": 1e-4}}),
        weights,
        training: Some(TrainingState {
            epoch,
            steps: epoch * 10,
            pretrained: epoch > 2,
            adam,
            moments,
            rng,
            curve: (0..epoch).map(|e| 1.0 / (e + 1) as f32).collect(),
            health: health(epoch),
            in_epoch: (epoch % 2 == 1).then(|| PartialEpoch {
                steps_left: 2,
                task: json!([[3, 1], [4, 1]]),
                loss_sum: 0.25 * epoch as f64,
                loss_steps: 3,
            }),
            clock: ClockState {
                seconds: 1.5 * epoch as f64,
                timeline: vec![json!({"seconds": 0.75, "steps": 3, "loss": 0.5, "psnr": 20.25, "views": [20.25]})],
                loss_sum: 0.125 * epoch as f64,
                loss_steps: 2,
            },
        }),
    }
}

/// A spike monitor that has seen `epoch` spikes after a full window.
fn health(epoch: u64) -> Health {
    let mut h = Health::default();
    let watch = Watch { window: 4, factor: 100.0 };
    for k in 0..4 + 5 * epoch {
        h.observe(watch, k, "eikonal", if k >= 4 && k % 5 == 4 { 1e3 } else { 0.5 });
    }
    h
}

/// A loaded checkpoint is exactly the one written for its epoch.
fn assert_consistent(c: &Checkpoint) {
    let big = c.weights["distance.layers.0.bias"].1.len() > 6;
    assert_eq!(*c, ckpt(c.epoch(), big), "checkpoint of epoch {} differs from what was saved", c.epoch());
}

#[test]
fn round_trip_and_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &ckpt(1, false)).unwrap();
    assert_eq!(load_checkpoint(dir.path()).unwrap(), ckpt(1, false));
    // Saving the same epoch again, then a later one: the latest wins, old tensor files go.
    save_checkpoint(dir.path(), &ckpt(1, false)).unwrap();
    let side = save_checkpoint(dir.path(), &ckpt(2, false)).unwrap();
    assert_eq!(load_checkpoint(&side).unwrap().epoch(), 2);
    let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(files.len(), 3, "sidecar + weights + optimizer: {files:?}");
}

#[test]
fn bad_tensors_are_refused_on_save() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = ckpt(1, false);
    c.weights.get_mut("distance.layers.0.bias").unwrap().1[2] = f32::NAN;
    assert!(matches!(save_checkpoint(dir.path(), &c), Err(CheckpointError::BadTensor { .. })));
    let mut c = ckpt(1, false);
    c.weights.get_mut("distance.layers.0.bias").unwrap().0 = vec![5];
    assert!(matches!(save_checkpoint(dir.path(), &c), Err(CheckpointError::BadTensor { .. })));
    assert!(!dir.path().join(SIDECAR).exists(), "nothing committed");
}

fn tensor_files(dir: &Path, kind: &str) -> Vec<std::path::PathBuf> {
    std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.to_string_lossy().contains(kind)).collect()
}

#[test]
fn damage_is_reported_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &ckpt(4, false)).unwrap();
    let w = tensor_files(dir.path(), "weights-").pop().unwrap();
    let good = std::fs::read(&w).unwrap();

    std::fs::write(&w, &good[..good.len() - 3]).unwrap();
    let e = load_checkpoint(dir.path()).unwrap_err();
    assert!(matches!(e, CheckpointError::Tensors { ref path, .. } if *path == w), "{e}");

    let mut flipped = good.clone();
    *flipped.last_mut().unwrap() ^= 1;
    std::fs::write(&w, &flipped).unwrap();
    let e = load_checkpoint(dir.path()).unwrap_err();
    assert!(e.to_string().contains("checksum"), "{e}");

    std::fs::remove_file(&w).unwrap();
    assert!(matches!(load_checkpoint(dir.path()), Err(CheckpointError::Io { .. })));

    std::fs::write(dir.path().join(SIDECAR), b"{\"format\": \"nsr-checkpoint\", \"version\": 2").unwrap();
    let e = load_checkpoint(dir.path()).unwrap_err();
    assert!(matches!(e, CheckpointError::Sidecar { .. }) && !e.to_string().contains('\n'), "{e}");
    assert!(matches!(load_checkpoint(&dir.path().join("absent")), Err(CheckpointError::Io { .. })));
}

#[test]
fn debris_of_an_interrupted_save_is_ignored() {
    // The states a kill can leave: a half-written temporary, and a complete tensor file of the
    // next epoch that no sidecar names yet. The committed checkpoint still loads as it was.
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &ckpt(5, false)).unwrap();
    let w = tensor_files(dir.path(), "weights-").pop().unwrap();
    std::fs::copy(&w, dir.path().join("weights-0000000006-ff-1.safetensors")).unwrap();
    std::fs::write(dir.path().join(".tmp-checkpoint.json-1-0"), b"{\"format\": \"nsr-chec").unwrap();
    assert_eq!(load_checkpoint(dir.path()).unwrap(), ckpt(5, false));
    save_checkpoint(dir.path(), &ckpt(6, false)).unwrap();
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3, "debris removed by the next save");
}

/// Not a test on its own: with `NSR_TEST_CHECKPOINT_CHILD_DIR` set (by the SIGKILL test, which
/// runs this binary again) it saves ever later checkpoints until it is killed.
#[test]
fn child_writes_checkpoints_forever() {
    let Some(dir) = std::env::var_os(CHILD_DIR) else { return };
    for epoch in 0.. {
        save_checkpoint(Path::new(&dir), &ckpt(epoch, true)).unwrap();
    }
}

#[test]
fn sigkill_at_any_moment_leaves_the_last_complete_checkpoint() {
    let exe = std::env::current_exe().unwrap();
    let (mut torn, rounds) = (0, 12);
    for round in 0..rounds {
        let dir = tempfile::tempdir().unwrap();
        let mut child = Command::new(&exe)
            .args(["child_writes_checkpoints_forever", "--exact", "--test-threads=1"])
            .env(CHILD_DIR, dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while !dir.path().join(SIDECAR).exists() {
            assert!(start.elapsed() < Duration::from_secs(60), "child never committed a checkpoint");
            assert!(child.try_wait().unwrap().is_none(), "child exited early");
            std::thread::sleep(Duration::from_millis(1));
        }
        // Kill at a different offset each round, spread over a few saves.
        std::thread::sleep(Duration::from_micros(2_000 + 3_700 * round));
        child.kill().unwrap(); // SIGKILL on Unix
        child.wait().unwrap();
        let leftovers = std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().starts_with(".tmp-"))
            .count();
        torn += (leftovers > 0) as usize;
        let c = load_checkpoint(dir.path()).unwrap_or_else(|e| panic!("round {round}: {e}"));
        assert_consistent(&c);
        // And a new save over the debris works and cleans it up.
        save_checkpoint(dir.path(), &ckpt(c.epoch() + 1, false)).unwrap();
        assert_eq!(load_checkpoint(dir.path()).unwrap().epoch(), c.epoch() + 1);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    }
    eprintln!("{torn} of {rounds} kills interrupted a tensor or sidecar write");
}

/// The sidecar of the checkpoint in `dir` rewritten by `edit`.
fn edit_sidecar(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = dir.join(SIDECAR);
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(&path, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
}

/// A version-1 sidecar (as the points trainer wrote before the state was typed) over the tensor files of a
/// version-2 save of `ckpt(epoch)`.
fn as_version_1(dir: &Path, optimizer_state: serde_json::Value) {
    edit_sidecar(dir, |v| {
        let t = v["training"].take();
        let mut config = v["task"].take();
        config["pretrained"] = t["pretrained"].clone();
        *v = json!({
            "format": "nsr-checkpoint", "version": 1, "epoch": t["epoch"], "weights": v["weights"],
            "optimizer": t["moments"], "optimizer_state": optimizer_state, "rng": t["rng"], "config": config,
        });
    });
}

#[test]
fn version_1_sidecars_are_converted() {
    let dir = tempfile::tempdir().unwrap();
    let mut original = ckpt(4, false);
    // Version 1 kept no loss curve and no spike monitor.
    let t = original.training.as_mut().unwrap();
    (t.curve, t.health, t.in_epoch, t.clock) = (Vec::new(), Health::default(), None, ClockState::default());
    save_checkpoint(dir.path(), &original).unwrap();
    as_version_1(dir.path(), json!({"adam_steps": 40, "lr": 1e-4, "steps_total": 40}));
    // Version 1 stored no betas or eps: its Adam always ran with the defaults, which the conversion fills in.
    assert_eq!(load_checkpoint(dir.path()).unwrap(), original);

    // The committed test network is a version-1 weights-only export: it loads, without a training state.
    let export = load_checkpoint(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bunny_points")).unwrap();
    assert!(export.training.is_none() && export.weights.contains_key("layers.6.bias"));
    assert!(export.task.get("pretrained").is_none(), "the flag moved out of the task's description");
}

#[test]
fn version_2_sidecars_from_before_the_curve_the_monitor_and_the_clock_load_with_empty_ones() {
    let dir = tempfile::tempdir().unwrap();
    let mut original = ckpt(3, false);
    assert_eq!(original.training.as_ref().unwrap().health.warnings.len(), 3, "the fixture has spikes");
    save_checkpoint(dir.path(), &original).unwrap();
    edit_sidecar(dir.path(), |v| {
        for key in ["curve", "health", "clock"] {
            v["training"].as_object_mut().unwrap().remove(key).expect("the sidecar keeps it");
        }
    });
    let t = original.training.as_mut().unwrap();
    (t.curve, t.health, t.clock) = (Vec::new(), Health::default(), ClockState::default());
    assert_eq!(load_checkpoint(dir.path()).unwrap(), original);
}

#[test]
fn mismatched_state_is_named_not_defaulted() {
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &ckpt(4, false)).unwrap();
    as_version_1(dir.path(), json!({"adam_steps": 40, "lr": 1e-4}));
    let e = load_checkpoint(dir.path()).unwrap_err().to_string();
    assert!(e.contains("optimizer_state") && e.contains("steps_total") && !e.contains('\n'), "{e}");

    save_checkpoint(dir.path(), &ckpt(5, false)).unwrap();
    edit_sidecar(dir.path(), |v| v["training"]["adam"]["momentum"] = json!(0.5));
    let e = load_checkpoint(dir.path()).unwrap_err().to_string();
    assert!(e.contains("unknown field `momentum`"), "{e}");

    save_checkpoint(dir.path(), &ckpt(6, false)).unwrap();
    edit_sidecar(dir.path(), |v| v["version"] = json!(3));
    let e = load_checkpoint(dir.path()).unwrap_err().to_string();
    assert!(e.contains("version 3") && e.contains("reads 'nsr-checkpoint' 1 to 2"), "{e}");
}

#[test]
fn weights_only_checkpoints_have_no_optimiser_file() {
    let dir = tempfile::tempdir().unwrap();
    let c = Checkpoint { training: None, ..ckpt(1, false) };
    save_checkpoint(dir.path(), &c).unwrap();
    assert_eq!(load_checkpoint(dir.path()).unwrap(), c);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "sidecar + weights");
}
