use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::atomic::{TMP_PREFIX, fnv1a64, sync_dir, write_atomic};
use super::state::TrainingRecord;
use super::tensors::{TensorMap, check, decode, encode};
use super::{CheckpointError, Result, TrainingState};

/// Name of the sidecar in a checkpoint directory; its presence marks a complete checkpoint.
pub const SIDECAR: &str = "checkpoint.json";

const FORMAT: &str = "nsr-checkpoint";
/// The sidecar layout this build writes; version 1 (untyped optimiser and RNG state) is read and converted
/// ([`super::legacy`]).
pub(super) const VERSION: u32 = 2;

/// A trained model and, for a run that can continue, everything needed to resume it.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The task's description of the run: its config and what a reader needs to use the weights (a task reads it
    /// back into its own typed structure).
    pub task: Value,
    /// Network parameters by stable name.
    pub weights: TensorMap,
    /// Where training stands (absent in a weights-only checkpoint, which can be meshed and rendered but not
    /// resumed).
    pub training: Option<TrainingState>,
}

impl Checkpoint {
    /// The epoch of the training state (0 for a weights-only checkpoint).
    pub fn epoch(&self) -> u64 {
        self.training.as_ref().map_or(0, |t| t.epoch)
    }
}

/// A tensor file as the sidecar records it: name, length and checksum.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileRef {
    pub file: String,
    pub bytes: u64,
    pub fnv1a64: String,
}

/// The sidecar's first two fields, read before the rest so a sidecar of another version is named as such.
#[derive(Deserialize)]
struct Header {
    format: String,
    version: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Sidecar {
    format: String,
    version: u32,
    weights: FileRef,
    training: Option<TrainingRecord>,
    task: Value,
}

/// Write `ckpt` into directory `dir` (created if needed) and return the sidecar's path.
///
/// Crash-safe: the tensor files get fresh names and are written atomically first; the sidecar that names them is
/// replaced atomically last, so a process killed at any instant leaves `checkpoint.json` describing either the
/// previous checkpoint or this one, both complete. Files the new sidecar no longer names (and temporaries of
/// interrupted writes) are removed afterwards.
pub fn save_checkpoint(dir: &Path, ckpt: &Checkpoint) -> Result<PathBuf> {
    check(&ckpt.weights)?;
    if let Some(t) = &ckpt.training {
        check(&t.moments)?;
    }
    std::fs::create_dir_all(dir).map_err(|source| CheckpointError::Io { path: dir.to_path_buf(), source })?;
    // Unique per save, so a rewrite of the same epoch never replaces a file the current sidecar names.
    let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let tag = format!("{:010}-{:x}-{}", ckpt.epoch(), stamp, std::process::id());
    let put = |kind: &str, tensors: &TensorMap| -> Result<FileRef> {
        let bytes = encode(tensors)?;
        let file = format!("{kind}-{tag}.safetensors");
        write_atomic(dir, &file, &bytes)?;
        Ok(FileRef { file, bytes: bytes.len() as u64, fnv1a64: format!("{:016x}", fnv1a64(&bytes)) })
    };
    let weights = put("weights", &ckpt.weights)?;
    let mut keep = vec![weights.file.clone()];
    let training = match &ckpt.training {
        Some(t) => {
            let moments = put("optimizer", &t.moments)?;
            keep.push(moments.file.clone());
            Some(TrainingRecord {
                epoch: t.epoch,
                steps: t.steps,
                pretrained: t.pretrained,
                adam: t.adam,
                moments,
                rng: t.rng.clone(),
                curve: t.curve.clone(),
                health: t.health.clone(),
                in_epoch: t.in_epoch.clone(),
                clock: t.clock.clone(),
            })
        }
        None => None,
    };
    let sidecar = Sidecar { format: FORMAT.into(), version: VERSION, weights, training, task: ckpt.task.clone() };
    let json = serde_json::to_vec_pretty(&sidecar).expect("a sidecar of JSON values serialises");
    write_atomic(dir, SIDECAR, &json)?;
    remove_stale(dir, &keep)?;
    Ok(dir.join(SIDECAR))
}

/// Delete tensor files other than `keep`, and temporaries, after a sidecar commit.
fn remove_stale(dir: &Path, keep: &[String]) -> Result<()> {
    let io = |source| CheckpointError::Io { path: dir.to_path_buf(), source };
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let name = entry.map_err(io)?.file_name().to_string_lossy().into_owned();
        let ours = name.starts_with(TMP_PREFIX)
            || ((name.starts_with("weights-") || name.starts_with("optimizer-")) && name.ends_with(".safetensors"));
        if ours && !keep.contains(&name) {
            // Another process may have removed it first; only a failure that leaves it matters.
            let p = dir.join(&name);
            if let Err(source) = std::fs::remove_file(&p)
                && source.kind() != std::io::ErrorKind::NotFound
            {
                return Err(CheckpointError::Io { path: p, source });
            }
        }
    }
    sync_dir(dir)
}

/// Load the checkpoint in directory `path` (or named by its sidecar file), checking that the sidecar parses and
/// that every tensor file has the recorded length and checksum and decodes as finite F32 safetensors.
pub fn load_checkpoint(path: &Path) -> Result<Checkpoint> {
    let sidecar_path = if path.is_dir() { path.join(SIDECAR) } else { path.to_path_buf() };
    let dir = sidecar_path.parent().unwrap_or(Path::new("."));
    let text =
        std::fs::read(&sidecar_path).map_err(|source| CheckpointError::Io { path: sidecar_path.clone(), source })?;
    let bad = |problem: String| CheckpointError::Sidecar { path: sidecar_path.clone(), problem };
    let header: Header = serde_json::from_slice(&text).map_err(|e| bad(e.to_string()))?;
    if header.format != FORMAT || !(1..=VERSION).contains(&header.version) {
        return Err(bad(format!(
            "format '{}' version {} (this build reads '{FORMAT}' 1 to {VERSION})",
            header.format, header.version
        )));
    }
    let read = |r: &FileRef| read_tensors(dir, r, &bad);
    if header.version == 1 {
        return super::legacy::load_v1(&text, read, &bad);
    }
    let s: Sidecar = serde_json::from_slice(&text).map_err(|e| bad(e.to_string()))?;
    let training = match s.training {
        Some(t) => Some(TrainingState {
            epoch: t.epoch,
            steps: t.steps,
            pretrained: t.pretrained,
            adam: t.adam,
            moments: read(&t.moments)?,
            rng: t.rng,
            curve: t.curve,
            health: t.health,
            in_epoch: t.in_epoch,
            clock: t.clock,
        }),
        None => None,
    };
    Ok(Checkpoint { task: s.task, weights: read(&s.weights)?, training })
}

/// The tensors of file `r` in `dir`, checked against the sidecar's record of it.
pub(super) fn read_tensors(dir: &Path, r: &FileRef, bad: &dyn Fn(String) -> CheckpointError) -> Result<TensorMap> {
    if r.file.contains(['/', '\\']) || r.file.starts_with('.') {
        return Err(bad(format!("tensor file name '{}' leaves the checkpoint directory", r.file)));
    }
    let p = dir.join(&r.file);
    let bytes = std::fs::read(&p).map_err(|source| CheckpointError::Io { path: p.clone(), source })?;
    let tensors_bad = |problem: String| CheckpointError::Tensors { path: p.clone(), problem };
    if bytes.len() as u64 != r.bytes {
        return Err(tensors_bad(format!("{} bytes, the sidecar recorded {}", bytes.len(), r.bytes)));
    }
    let sum = format!("{:016x}", fnv1a64(&bytes));
    if sum != r.fnv1a64 {
        return Err(tensors_bad(format!("checksum {sum}, the sidecar recorded {}", r.fnv1a64)));
    }
    decode(&bytes, &p)
}

/// True when `dir` holds a checkpoint sidecar (whether it loads is for [`load_checkpoint`] to say).
pub fn has_checkpoint(dir: &Path) -> bool {
    dir.join(SIDECAR).is_file()
}
