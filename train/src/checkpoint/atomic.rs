use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use super::{CheckpointError, Result};

/// Prefix of in-progress files; anything starting with it is debris of an interrupted write.
pub(crate) const TMP_PREFIX: &str = ".tmp-";

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io { path: path.to_path_buf(), source }
}

/// Write `bytes` to `dir/name` so that, whenever the process dies, `dir/name` is either absent,
/// its previous content, or all of `bytes`: write a temporary file in the same directory, flush it
/// to disk, rename it over the target (atomic within one file system) and flush the directory.
///
/// A write that fails (a full disk, a file-size limit) names the target, not the temporary, and
/// removes the temporary, so a run that cannot save leaves the folder as it found it.
pub(crate) fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let tmp = dir.join(format!("{TMP_PREFIX}{name}-{}-{}", std::process::id(), SEQ.fetch_add(1, Ordering::Relaxed)));
    let target = dir.join(name);
    let written = OpenOptions::new().write(true).create_new(true).open(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(source) = written.and_then(|()| std::fs::rename(&tmp, &target)) {
        // Best effort: the error that matters is the write's; debris is also swept by the next save.
        std::fs::remove_file(&tmp).ok();
        return Err(io(&target)(source));
    }
    sync_dir(dir)
}

/// Flush a directory's entries (the renames in it) to disk.
pub(crate) fn sync_dir(dir: &Path) -> Result<()> {
    File::open(dir).and_then(|d| d.sync_all()).map_err(io(dir))
}

/// 64-bit FNV-1a: a cheap checksum that catches a torn or swapped tensor file.
pub(crate) fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors: "" and "a".
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
    }

    #[test]
    fn replaces_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        write_atomic(dir.path(), "f", b"one").unwrap();
        write_atomic(dir.path(), "f", b"two").unwrap();
        assert_eq!(std::fs::read(dir.path().join("f")).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_failed_write_names_the_target_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        write_atomic(dir.path(), "f", b"one").unwrap();
        // A directory where the file should go: the rename fails whoever runs the test (root included).
        std::fs::create_dir(dir.path().join("g")).unwrap();
        std::fs::write(dir.path().join("g/inside"), b"x").unwrap();
        let e = write_atomic(dir.path(), "g", b"two").unwrap_err().to_string();
        assert!(e.starts_with(&dir.path().join("g").display().to_string()), "{e}");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 2, "only f and g remain: {names:?}");
        assert_eq!(std::fs::read(dir.path().join("f")).unwrap(), b"one");
    }
}
