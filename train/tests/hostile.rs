//! Hostile files: every reader of the toolkit's data (PLY ASCII and binary, NPY, NPZ, XYZ, the NeRF-synthetic JSON,
//! its PNG views, checkpoint sidecars and safetensors) is fed valid files damaged by seeded random edits
//! (truncation, flipped and inserted bytes, deleted ranges, header numbers replaced by lies such as 2^40 or 1e12),
//! crafted files whose headers lie about their sizes, and the corpus of files that once broke a reader
//! (`tests/data/hostile`). Each must either load or fail with one line naming the file, within seconds, and no
//! single allocation may exceed [`CAP`]: the allocator of this test binary refuses larger requests, so a reader
//! that trusts a header aborts the test instead of passing.
//!
//! `PROPTEST_CASES` sets the number of damaged files per reader (default 64 here, so the suite stays within
//! seconds in CI); `PROPTEST_CASES=20000 cargo test --release -p nsr-train --test hostile` is the long run.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use nsr_sdf::Vec3;
use nsr_train::RunRng;
use nsr_train::checkpoint::{
    AdamState, Checkpoint, PartialEpoch, SIDECAR, TensorMap, TrainingState, load_checkpoint, save_checkpoint,
};
use nsr_train::data::posed::{PosedDataset, PosedOptions, load_cameras};
use nsr_train::data::{LoadOptions, load_point_cloud, npy};
use proptest::prelude::*;
use proptest::sample::Index;
use rand::SeedableRng;

/// The largest single allocation a reader may make here: far above what the small test files need (a few KiB),
/// far below what a lying header would ask for (a PLY claiming 2^40 vertices, an NPY of 1e12 floats, a PNG
/// claiming 8192 x 8192 pixels).
const CAP: usize = 64 << 20;

/// [`System`], refusing any single request over [`CAP`] (Rust then aborts with "memory allocation of N bytes
/// failed", which fails the test with the size in the log).
struct Capped;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > CAP {
            return std::ptr::null_mut();
        }
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > CAP {
            return std::ptr::null_mut();
        }
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > CAP {
            return std::ptr::null_mut();
        }
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Capped = Capped;

/// The longest a reader may take on a file of a few KiB: generous for a loaded debug build, short against a
/// reader that loops over a count its header claims.
const PATIENCE: Duration = Duration::from_secs(5);

/// Runs `read` and checks the outcome: success, or an error of one line that names `names` (the file, or the
/// folder holding the files read), in under [`PATIENCE`].
fn survives(names: &Path, read: impl FnOnce() -> Result<(), String>) -> Result<(), TestCaseError> {
    let t0 = Instant::now();
    let outcome = read();
    let took = t0.elapsed();
    prop_assert!(took < PATIENCE, "reading {} took {took:?}", names.display());
    if let Err(e) = outcome {
        prop_assert!(!e.contains('\n'), "a multi-line error: {e}");
        let name = names.file_name().unwrap().to_string_lossy();
        prop_assert!(e.contains(&*name), "the error does not name {name}: {e}");
    }
    Ok(())
}

/// One edit of a file's bytes; positions are indices into the file as it stands when the edit is applied.
#[derive(Clone, Debug)]
enum Edit {
    /// Keep only the bytes before the position.
    Truncate(Index),
    /// XOR one byte with a nonzero mask.
    Flip(Index, u8),
    /// Insert bytes.
    Insert(Index, Vec<u8>),
    /// Remove up to this many bytes.
    Delete(Index, usize),
    /// Replace the k-th run of ASCII digits (a count, a size, a shape, a coordinate in a text header) by a lie.
    Lie(Index, &'static str),
}

/// What a header might claim instead of the truth: zero, negative, just over 32 bits, 2^40, 1e12 elements, past
/// 64 bits, overflowing floats, NaN.
const LIES: &[&str] =
    &["0", "-1", "4294967297", "1099511627776", "1000000000000", "18446744073709551617", "1e308", "nan", "inf"];

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        any::<Index>().prop_map(Edit::Truncate),
        (any::<Index>(), 1u8..=255).prop_map(|(i, m)| Edit::Flip(i, m)),
        (any::<Index>(), prop::collection::vec(any::<u8>(), 1..16)).prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<Index>(), 1usize..64).prop_map(|(i, n)| Edit::Delete(i, n)),
        (any::<Index>(), prop::sample::select(LIES)).prop_map(|(i, l)| Edit::Lie(i, l)),
    ]
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(edit(), 1..4)
}

/// `bytes` with `edits` applied in order.
fn damage(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match e {
            Edit::Truncate(i) => bytes.truncate(i.index(n)),
            Edit::Flip(i, m) if !bytes.is_empty() => bytes[i.index(n)] ^= m,
            Edit::Flip(..) => {}
            Edit::Insert(i, b) => {
                let at = i.index(n + 1).min(bytes.len());
                bytes.splice(at..at, b.iter().copied());
            }
            Edit::Delete(i, len) if !bytes.is_empty() => {
                let at = i.index(n);
                bytes.drain(at..(at + len).min(bytes.len()));
            }
            Edit::Delete(..) => {}
            Edit::Lie(i, lie) => {
                let runs = digit_runs(&bytes);
                if !runs.is_empty() {
                    let (a, b) = runs[i.index(runs.len())];
                    bytes.splice(a..b, lie.bytes());
                }
            }
        }
    }
    bytes
}

/// The (start, end) of every maximal run of ASCII digits.
fn digit_runs(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut start = None;
    for (k, b) in bytes.iter().chain(std::iter::once(&b' ')).enumerate() {
        match (b.is_ascii_digit(), start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                runs.push((s, k));
                start = None;
            }
            _ => {}
        }
    }
    runs
}

fn cloud() -> Vec<Vec3> {
    (0..24).map(|i| Vec3::new((i as f32 * 0.7).sin(), (i as f32 * 1.3).cos(), i as f32 * 0.01 - 0.1)).collect()
}

/// A PLY of the test cloud with normals and one face (a list property, as mesh files have).
fn ply(format: &str) -> Vec<u8> {
    let pts = cloud();
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment hostile-test\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n",
        pts.len()
    )
    .into_bytes();
    for p in &pts {
        let row = [p.x, p.y, p.z, 0.0, 0.0, 1.0];
        if format == "ascii" {
            writeln!(out, "{} {} {} {} {} {}", row[0], row[1], row[2], row[3], row[4], row[5]).unwrap();
        } else if format == "binary_big_endian" {
            row.iter().for_each(|v| out.extend(v.to_be_bytes()));
        } else {
            row.iter().for_each(|v| out.extend(v.to_le_bytes()));
        }
    }
    if format == "ascii" {
        out.extend(b"3 0 1 2\n");
    } else {
        out.push(3);
        let big = format == "binary_big_endian";
        [0i32, 1, 2].iter().for_each(|v| out.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() }));
    }
    out
}

fn xyz() -> Vec<u8> {
    cloud().iter().map(|p| format!("{} {} {}\n", p.x, p.y, p.z)).collect::<String>().into_bytes()
}

/// An NPZ holding the cloud under `verts`, deflated or stored.
fn npz(deflated: bool) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let method = if deflated { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
    let options = zip::write::SimpleFileOptions::default().compression_method(method);
    zip.start_file("verts.npy", options).unwrap();
    zip.write_all(&npy::encode_points(&cloud())).unwrap();
    zip.finish().unwrap().into_inner()
}

/// Writes `bytes` as `name` in a fresh folder and reads it as a point cloud.
fn read_cloud(name: &str, bytes: &[u8]) -> Result<(), TestCaseError> {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    survives(&path, || load_point_cloud(&path, &LoadOptions::default()).map(drop).map_err(|e| e.to_string()))
}

const ANGLE: f64 = 0.6911112070083618;

/// A NeRF-synthetic folder of two 6x4 RGBA views; returns its transforms JSON text and the first PNG's bytes.
fn posed_files() -> (Vec<u8>, Vec<u8>) {
    let pose = |z: f64| serde_json::json!([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, z], [0, 0, 0, 1]]);
    let json = serde_json::json!({
        "camera_angle_x": ANGLE,
        "frames": [
            {"file_path": "./train/r_0", "rotation": 0.0126, "transform_matrix": pose(4.0)},
            {"file_path": "./train/r_1", "rotation": 0.0126, "transform_matrix": pose(4.5)},
        ]
    });
    let img = image::RgbaImage::from_fn(6, 4, |x, y| image::Rgba([x as u8 * 40, y as u8 * 60, 128, 200]));
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    (serde_json::to_vec_pretty(&json).unwrap(), png)
}

/// A dataset folder `dataset` in a fresh temp dir with `json`, `png` as the first view and `second` as the second.
fn dataset_dir(json: &[u8], png: &[u8], second: &[u8]) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("dataset");
    std::fs::create_dir_all(dir.join("train")).unwrap();
    std::fs::write(dir.join("transforms_train.json"), json).unwrap();
    std::fs::write(dir.join("train/r_0.png"), png).unwrap();
    std::fs::write(dir.join("train/r_1.png"), second).unwrap();
    (tmp, dir)
}

fn load_views(dir: &Path) -> Result<usize, String> {
    let options = PosedOptions { image_size: [6, 4], ..PosedOptions::default() };
    PosedDataset::load(dir, &options).map(|d| d.frame_count()).map_err(|e| e.to_string())
}

/// Loads a dataset whose first view is `png`, fast: its number of frames, or the error.
fn read_dataset_outcome(json: &[u8], png: &[u8], second: &[u8], name: &str) -> Result<usize, String> {
    let (_tmp, dir) = dataset_dir(json, png, second);
    let t0 = Instant::now();
    let outcome = load_views(&dir);
    assert!(t0.elapsed() < PATIENCE, "{name} took {:?}: {outcome:?}", t0.elapsed());
    outcome
}

/// Writes a dataset folder with `json` and `png` as the first view (the second view intact) and loads it at 6x4,
/// then reads its poses alone.
fn read_dataset(json: &[u8], png: &[u8]) -> Result<(), TestCaseError> {
    let (_, good_png) = posed_files();
    let (_tmp, dir) = dataset_dir(json, png, &good_png);
    survives(&dir, || load_views(&dir).map(drop))?;
    let json_path = dir.join("transforms_train.json");
    survives(&json_path, || load_cameras(&json_path, [6, 4]).map(drop).map_err(|e| e.to_string()))
}

/// A small resumable checkpoint (weights, moments, Adam and generator state).
fn checkpoint() -> Checkpoint {
    let mut weights = TensorMap::new();
    weights.insert("distance.layers.0.weight".into(), (vec![4, 3], (0..12).map(|i| i as f32 * 0.25).collect()));
    weights.insert("distance.layers.0.bias".into(), (vec![4], vec![0.5; 4]));
    let mut moments = TensorMap::new();
    moments.insert("m.distance.layers.0.bias".into(), (vec![4], vec![1e-3; 4]));
    let adam = AdamState { steps: 30, lr: 1e-4, beta1: 0.9, beta2: 0.999, eps: 1e-8 };
    let rng = RunRng::seed_from_u64(7);
    let training = TrainingState {
        epoch: 3,
        steps: 30,
        pretrained: true,
        adam,
        moments,
        rng,
        curve: vec![0.5, 0.25, 0.125],
        health: Default::default(),
        in_epoch: Some(PartialEpoch { steps_left: 2, task: serde_json::json!([[3, 1]]), loss_sum: 0.5, loss_steps: 3 }),
        clock: Default::default(),
    };
    Checkpoint { task: serde_json::json!({"seed": 7}), weights, training: Some(training) }
}

/// Which file of a checkpoint a damaged case replaces.
#[derive(Clone, Copy, Debug)]
enum CheckpointPart {
    /// `checkpoint.json`.
    Sidecar,
    /// The weights' safetensors, with the sidecar's length and checksum updated to match, so the damage reaches
    /// the tensor decoder instead of stopping at the checksum.
    Weights,
}

/// Saves a good checkpoint in a fresh folder, damages one part with `edits`, and loads it.
fn read_checkpoint(part: CheckpointPart, edits: &[Edit]) -> Result<(), TestCaseError> {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ckpt");
    save_checkpoint(&dir, &checkpoint()).unwrap();
    let sidecar_path = dir.join(SIDECAR);
    let mut sidecar: serde_json::Value = serde_json::from_slice(&std::fs::read(&sidecar_path).unwrap()).unwrap();
    match part {
        CheckpointPart::Sidecar => {
            let bytes = damage(std::fs::read(&sidecar_path).unwrap(), edits);
            std::fs::write(&sidecar_path, bytes).unwrap();
        }
        CheckpointPart::Weights => {
            let file = dir.join(sidecar["weights"]["file"].as_str().unwrap());
            let bytes = damage(std::fs::read(&file).unwrap(), edits);
            std::fs::write(&file, &bytes).unwrap();
            sidecar["weights"]["bytes"] = bytes.len().into();
            sidecar["weights"]["fnv1a64"] = format!("{:016x}", fnv1a64(&bytes)).into();
            std::fs::write(&sidecar_path, serde_json::to_vec(&sidecar).unwrap()).unwrap();
        }
    }
    survives(&dir, || load_checkpoint(&dir).map(drop).map_err(|e| e.to_string()))
}

/// FNV-1a, 64 bits: the checksum the sidecar records for each tensor file (SPEC's checkpoint format).
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn damaged_ascii_ply(edits in edits()) {
        read_cloud("cloud.ply", &damage(ply("ascii"), &edits))?;
    }

    #[test]
    fn damaged_binary_ply(edits in edits(), big in any::<bool>()) {
        let format = if big { "binary_big_endian" } else { "binary_little_endian" };
        read_cloud("cloud.ply", &damage(ply(format), &edits))?;
    }

    #[test]
    fn damaged_npy(edits in edits()) {
        read_cloud("cloud.npy", &damage(npy::encode_points(&cloud()), &edits))?;
    }

    #[test]
    fn damaged_npz(edits in edits(), deflated in any::<bool>()) {
        read_cloud("cloud.npz", &damage(npz(deflated), &edits))?;
    }

    #[test]
    fn damaged_xyz(edits in edits()) {
        read_cloud("cloud.xyz", &damage(xyz(), &edits))?;
    }

    #[test]
    fn damaged_transforms_json(edits in edits()) {
        let (json, png) = posed_files();
        read_dataset(&damage(json, &edits), &png)?;
    }

    #[test]
    fn damaged_png_view(edits in edits()) {
        let (json, png) = posed_files();
        read_dataset(&json, &damage(png, &edits))?;
    }

    #[test]
    fn damaged_checkpoint_sidecar(edits in edits()) {
        read_checkpoint(CheckpointPart::Sidecar, &edits)?;
    }

    #[test]
    fn damaged_safetensors(edits in edits()) {
        read_checkpoint(CheckpointPart::Weights, &edits)?;
    }
}

/// `PROPTEST_CASES`, else 64.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(64)
}

/// The undamaged files load: the damage, not the fixture, is what the cases above test.
#[test]
fn the_undamaged_files_load() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, bytes) in [
        ("a.ply", ply("ascii")),
        ("l.ply", ply("binary_little_endian")),
        ("b.ply", ply("binary_big_endian")),
        ("c.npy", npy::encode_points(&cloud())),
        ("s.npz", npz(false)),
        ("d.npz", npz(true)),
        ("e.xyz", xyz()),
    ] {
        let path = tmp.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let c = load_point_cloud(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.len(), cloud().len(), "{name}");
    }
    let (json, png) = posed_files();
    assert_eq!(read_dataset_outcome(&json, &png, &png, "the good dataset"), Ok(2));
    let ckpt = tmp.path().join("ckpt");
    save_checkpoint(&ckpt, &checkpoint()).unwrap();
    assert_eq!(load_checkpoint(&ckpt).unwrap(), checkpoint());
}

/// The files of `tests/data/hostile`, listed with what reading each must give in its `EXPECTED`.
fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hostile")
}

/// Every file that once broke a reader, read again: each gives what `EXPECTED` says, fast.
#[test]
fn the_corpus_of_files_that_once_failed_reads_as_expected() {
    let expected = std::fs::read_to_string(corpus().join("EXPECTED")).unwrap();
    let mut checked = 0;
    for line in expected.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')) {
        let (file, outcome) = line.split_once(" => ").unwrap_or_else(|| panic!("EXPECTED line `{line}`"));
        let bytes = std::fs::read(corpus().join(file)).unwrap_or_else(|e| panic!("{file} is listed: {e}"));
        // A view is named by its place in the dataset folder.
        let shown = if file.ends_with(".png") { "r_0.png" } else { file };
        let got = if file.ends_with(".png") {
            let (json, good) = posed_files();
            read_dataset_outcome(&json, &bytes, &good, file).map(|views| format!("views {views}"))
        } else {
            read_fast(file, &bytes).map(|n| format!("points {n}"))
        };
        match (outcome.split_once(' '), &got) {
            (Some(("error", needle)), Err(e)) => {
                assert!(e.contains(shown) && e.contains(needle) && !e.contains('\n'), "{file}: {e}")
            }
            (Some(("points" | "views", _)), Ok(g)) => assert_eq!(g, outcome, "{file}"),
            _ => panic!("{file}: expected {outcome}, got {got:?}"),
        }
        checked += 1;
    }
    assert!(checked >= 3, "the corpus lists {checked} files");
}

/// Reads `bytes` as `name`, which must be over fast: the number of points, or the error.
fn read_fast(name: &str, bytes: &[u8]) -> Result<usize, String> {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    let t0 = Instant::now();
    let outcome = load_point_cloud(&path, &LoadOptions::default()).map(|c| c.len()).map_err(|e| e.to_string());
    assert!(t0.elapsed() < PATIENCE, "{name} took {:?}: {outcome:?}", t0.elapsed());
    outcome
}

/// Reads `bytes` as `name` and returns the error, which must come fast.
fn cloud_error(name: &str, bytes: &[u8]) -> String {
    read_fast(name, bytes).unwrap_err()
}

#[test]
fn headers_that_lie_about_sizes_allocate_nothing() {
    // A binary PLY claiming 2^40 vertices, holding one.
    let mut claim = b"ply\nformat binary_little_endian 1.0\nelement vertex 1099511627776\nproperty float x\n\
        property float y\nproperty float z\nend_header\n"
        .to_vec();
    [1.0f32, 2.0, 3.0].iter().for_each(|v| claim.extend(v.to_le_bytes()));
    let e = cloud_error("huge.ply", &claim);
    assert!(e.contains("truncated"), "{e}");
    // The same in ASCII.
    let e = cloud_error(
        "huge_ascii.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1099511627776\nproperty float x\nproperty float y\n\
          property float z\nend_header\n1 2 3\n",
    );
    assert!(e.contains("truncated"), "{e}");
    // An element of 2^40 rows of nothing before the vertices: a valid file (nothing to read per row), which once
    // made the reader count to 2^40.
    let rows_of_nothing = read_fast(
        "empty_rows.ply",
        b"ply\nformat binary_little_endian 1.0\nelement junk 1099511627776\nelement vertex 1\nproperty float x\n\
          property float y\nproperty float z\nend_header\n\0\0\0\0\0\0\0\0\0\0\0\0",
    );
    assert_eq!(rows_of_nothing, Ok(1));

    // A list claiming 2^32 - 1 entries.
    let mut list = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty list uint float x\n\
        property float y\nproperty float z\nend_header\n"
        .to_vec();
    list.extend(u32::MAX.to_le_bytes());
    let e = cloud_error("long_list.ply", &list);
    assert!(e.contains("truncated") || e.contains("lacks x"), "{e}");

    // An NPY of 1e12 x 3 floats, holding none.
    let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000, 3), }\n";
    let mut npy_bytes = b"\x93NUMPY\x01\x00".to_vec();
    npy_bytes.extend((header.len() as u16).to_le_bytes());
    npy_bytes.extend(header.as_bytes());
    let e = cloud_error("huge.npy", &npy_bytes);
    assert!(e.contains("truncated"), "{e}");

    // An NPZ whose zip directory claims the array unpacks to 4 GiB: the bytes are read as they come, so the lie
    // costs nothing (it once reserved 1 GiB) and the intact array loads.
    let mut zip = npz(false);
    let real = npy::encode_points(&cloud()).len() as u32;
    lie_about_uncompressed_size(&mut zip, real, 0xFFFF_FFF0);
    assert_eq!(read_fast("huge.npz", &zip), Ok(cloud().len()));

    // A PNG view claiming 8192 x 8192 pixels (within the per-view limit), holding 6 x 4.
    let (json, good) = posed_files();
    let mut png = good.clone();
    common::claim_size(&mut png, 8192, 8192);
    let e = read_dataset_outcome(&json, &png, &good, "a PNG claiming 8192x8192").unwrap_err();
    assert!(e.contains("r_0.png") && e.contains("8192x8192"), "{e}");
    assert!(LARGEST.load(Ordering::Relaxed) <= CAP);
}

/// Rewrites the uncompressed size `real` of every zip record (local header and central directory) as `claim`;
/// sizes are outside the CRC, so only the size check can notice.
fn lie_about_uncompressed_size(zip: &mut [u8], real: u32, claim: u32) {
    let mut patched = 0;
    for (sig, offset) in [(b"PK\x03\x04", 22), (b"PK\x01\x02", 24)] {
        let at = zip.windows(4).position(|w| w == sig).unwrap() + offset;
        assert_eq!(u32::from_le_bytes(zip[at..at + 4].try_into().unwrap()), real);
        zip[at..at + 4].copy_from_slice(&claim.to_le_bytes());
        patched += 1;
    }
    assert_eq!(patched, 2);
}
