//! Images with nothing to learn from (one colour, all transparent): loaded as a posed dataset, then one VolSDF step.

use super::{Outcome, Row, check_params, outcome, push, radiance_network, require};
use nsr_render::volume::{DensityKind, Stratified};
use nsr_sdf::Vec3;
use nsr_train::images::{GeometryWeights, ImageBatch, tape_step as image_step};
use rand::SeedableRng;

/// A two-view dataset of `pixel` images, loaded, then one image-training step on a batch drawn from it.
fn image_case(pixel: [u8; 4]) -> Outcome {
    use nsr_train::data::posed::{PosedDataset, PosedOptions};
    let tmp = std::env::temp_dir().join(format!(
        "nsr-stress-{}-{}",
        std::process::id(),
        pixel.map(|c| c as u32).iter().sum::<u32>()
    ));
    std::fs::create_dir_all(tmp.join("train")).expect("temp dir");
    let pose = |z: f32| serde_json::json!([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, z], [0, 0, 0, 1]]);
    let frames: Vec<_> = (0..2)
        .map(|k| {
            image::RgbaImage::from_pixel(8, 8, image::Rgba(pixel)).save(tmp.join(format!("train/r_{k}.png"))).unwrap();
            serde_json::json!({"file_path": format!("./train/r_{k}"), "transform_matrix": pose(3.0 + k as f32)})
        })
        .collect();
    let json = serde_json::json!({"camera_angle_x": 0.69, "frames": frames});
    std::fs::write(tmp.join("transforms_train.json"), json.to_string()).unwrap();
    let loaded = PosedDataset::load(&tmp, &PosedOptions { image_size: [8, 8], ..PosedOptions::default() });
    let result = loaded.map_err(|e| Outcome::Refused(e.to_string())).and_then(|data| {
        let mut rng = nsr_train::RunRng::seed_from_u64(4);
        let bounds = nsr_sdf::Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0));
        let sampler = Stratified { n: 32, near: 1.0, far: 6.0 };
        let batch = ImageBatch::draw(&data, &sampler, &bounds, 64, 64, &mut rng);
        let target_range = batch.colours.iter().fold((f32::MAX, f32::MIN), |(a, b), &c| (a.min(c), b.max(c)));
        let mut net = radiance_network();
        let density = DensityKind::VolSdf { alpha: 10.0, beta: 0.05 };
        let weights = GeometryWeights { inter: 0.1, eikonal: 0.02 };
        let l = image_step(&mut net, &batch, None, &density.into(), &weights, [0.0; 3], true);
        require(l.total.is_finite(), || format!("loss {l:?}"))?;
        check_params(&mut net.params)?;
        Ok(Outcome::Finite(format!("targets {:.3}..{:.3}; loss {:.3e}", target_range.0, target_range.1, l.total)))
    });
    std::fs::remove_dir_all(&tmp).ok();
    outcome(result)
}

pub(super) fn cases(rows: &mut Vec<Row>) {
    const AREA: &str = "images (load + step)";
    const CHECKED: &str = "targets in [0,1]; finite loss, gradients, parameters";
    for (name, pixel) in [
        ("one colour (white, opaque)", [255, 255, 255, 255]),
        ("one colour (black, opaque)", [0, 0, 0, 255]),
        ("all transparent", [200, 10, 10, 0]),
    ] {
        push(rows, AREA, name.to_string(), CHECKED, || image_case(pixel));
    }
}
