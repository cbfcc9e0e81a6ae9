//! Two finished training runs compared bit for bit, for any task: the resume and determinism tests' one verdict.
#![allow(dead_code)]

use nsr_train::checkpoint::{SIDECAR, TensorMap, load_checkpoint};
use std::path::{Path, PathBuf};

/// Where a finished run left its checkpoint and summary.
pub struct RunFiles {
    /// The checkpoint folder.
    pub checkpoints: PathBuf,
    /// The summary JSON.
    pub summary: PathBuf,
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every way the finished runs `a` and `b` differ: the checkpoint's tensor files (bytes) and what they hold
/// (bits), Adam's scalars, the generator, epoch and step counts, the spike monitor, and the summary's step count,
/// last losses, loss curve and warnings. Empty when they are the same run.
pub fn differences(a: &RunFiles, b: &RunFiles) -> Vec<String> {
    let load = |r: &RunFiles| load_checkpoint(&r.checkpoints).unwrap_or_else(|e| panic!("{e}"));
    let (ca, cb) = (load(a), load(b));
    let mut out = Vec::new();
    let short = |s: String| s.chars().take(300).collect::<String>();
    // The tensor files' bytes, by the checksums the sidecars recorded (their names hold a time stamp).
    let (sa, sb) = (json(&a.checkpoints.join(SIDECAR)), json(&b.checkpoints.join(SIDECAR)));
    for file in [&["weights"][..], &["training", "moments"]] {
        let sum = |s: &serde_json::Value| file.iter().fold(s, |v, k| &v[k])["fnv1a64"].clone();
        if sum(&sa) != sum(&sb) {
            out.push(format!("checkpoint file {}: checksum {} against {}", file.join("."), sum(&sa), sum(&sb)));
        }
    }
    tensor_differences("weights", &ca.weights, &cb.weights, &mut out);
    match (&ca.training, &cb.training) {
        (Some(ta), Some(tb)) => {
            tensor_differences("moments", &ta.moments, &tb.moments, &mut out);
            let bits = |c: &[f32]| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            for (what, same) in [
                ("epoch", ta.epoch == tb.epoch),
                ("steps", ta.steps == tb.steps),
                ("adam", ta.adam == tb.adam),
                ("rng", ta.rng == tb.rng),
                ("curve", bits(&ta.curve) == bits(&tb.curve)),
                ("health", ta.health == tb.health),
            ] {
                if !same {
                    out.push(short(format!("checkpoint {what}: {ta:?} against {tb:?}")));
                }
            }
        }
        _ => out.push("a checkpoint without training state".into()),
    }
    let (sa, sb) = (json(&a.summary), json(&b.summary));
    for key in ["epochs", "steps", "losses", "curve", "warnings"] {
        // serde_json writes an f32 as the shortest decimal that reads back to it: equal numbers are equal bits.
        if sa[key] != sb[key] {
            out.push(short(format!("summary `{key}`: {} against {}", sa[key], sb[key])));
        }
    }
    out
}

/// Tensors of `a` and `b` whose names, shapes or bits differ, pushed to `out` as `what` `name`.
fn tensor_differences(what: &str, a: &TensorMap, b: &TensorMap, out: &mut Vec<String>) {
    if a.keys().ne(b.keys()) {
        out.push(format!("{what}: names {:?} against {:?}", a.keys(), b.keys()));
        return;
    }
    for (name, (shape, data)) in a {
        let (shape_b, data_b) = &b[name];
        let n = data.iter().zip(data_b).filter(|(x, y)| x.to_bits() != y.to_bits()).count();
        if shape != shape_b || n > 0 {
            out.push(format!("{what} `{name}`: {n} of {} values differ", data.len()));
        }
    }
}
