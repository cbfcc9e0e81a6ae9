//! One view's reference fixture: the `.npy` arrays that `verify/refs/make_fixtures.py` wrote and its JSON note.

use anyhow::{Context, Result, bail, ensure};
use nalgebra::Matrix4;
use ndarray::{Array2, Array3};
use ndarray_npy::read_npy;
use nsr_render::Camera;
use nsr_sdf::Vec3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The committed fixtures: `verify/fixtures`.
pub fn default_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// The scene description both sides read: `verify/refs/scenes.json`.
pub fn scenes_json() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("refs").join("scenes.json")
}

/// The camera as the generator resolved it (every parameter explicit).
#[derive(Clone, Debug, Deserialize)]
pub struct CameraNote {
    /// `look_at`, `surround` (a look-at camera on the SPEC turntable) or `nerf`.
    pub kind: String,
    /// Look-at eye.
    pub eye: Option<[f32; 3]>,
    /// Look-at target.
    pub target: Option<[f32; 3]>,
    /// Look-at world up (`look_at` views).
    pub up: Option<serde_json::Value>,
    /// World up as a vector (`surround` views, where `up` names the axis).
    pub up_vector: Option<[f32; 3]>,
    /// Focal length in NDC units.
    pub focal: Option<f32>,
    /// NeRF camera-to-world matrix, row-major.
    pub c2w: Option<[[f32; 4]; 4]>,
    /// NeRF horizontal field of view in radians.
    pub camera_angle_x: Option<f32>,
}

/// The light model of the colour reference.
#[derive(Clone, Debug, Deserialize)]
pub struct LightNote {
    /// Unit direction towards the light.
    pub to_light: [f32; 3],
    /// Linear RGB albedo.
    pub albedo: [f32; 3],
    /// Ambient share (0: Mitsuba's direct integrator has none).
    pub ambient: f32,
}

/// The parts of `note.json` that the comparisons use.
#[derive(Clone, Debug, Deserialize)]
pub struct Note {
    /// View name.
    pub view: String,
    /// Scene name (a key of `scenes.json`).
    pub scene: String,
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// The camera.
    pub camera: CameraNote,
    /// Mitsuba's near-clip distance.
    pub near_clip: f32,
    /// Bound on the distance between the mesh and the analytic surface (the tessellation error).
    pub delta_mesh: f64,
    /// Bound on the angle between Mitsuba's interpolated normal and the analytic normal at the same point.
    pub delta_normal_rad: f64,
    /// Largest principal curvature of any surface in the scene (how fast the normal turns per unit length).
    pub curvature_max: f64,
    /// Mitsuba's float32 intersection error in ulps of `|o| + t`, over `|cos|` (checked by the generator).
    pub mitsuba_ulps: f64,
    /// Mitsuba variant that made the fixture.
    pub mitsuba_variant: String,
    /// Light model of the colour image.
    pub light: LightNote,
    /// What the generator measured (shown in reports, not used by the comparisons).
    pub measured: serde_json::Value,
}

/// All arrays of one view (row-major, row 0 at the top; inf or 0 where a ray missed, as each file says).
#[derive(Clone, Debug)]
pub struct ViewFixture {
    /// Directory it was read from.
    pub dir: PathBuf,
    /// The note.
    pub note: Note,
    /// Closed-form first-hit distance.
    pub t_exact: Array2<f32>,
    /// Closed-form |sdf| at the tangency that decides the first hit.
    pub margin: Array2<f32>,
    /// Closed-form distance from the exact hit to the nearest sharp edge.
    pub crease: Array2<f32>,
    /// trimesh + embree first-hit distance on the mesh.
    pub t_trimesh: Array2<f32>,
    /// Mitsuba `ray_intersect` distance on our rays.
    pub t_mitsuba: Array2<f32>,
    /// Mitsuba shading normals at those hits.
    pub normal_mitsuba: Array3<f32>,
    /// Mitsuba depth AOV (from the near-clip point; 0 = miss).
    pub depth_mitsuba: Array2<f32>,
    /// Mitsuba shading-normal AOV.
    pub sh_normal_mitsuba: Array3<f32>,
    /// Mitsuba position AOV.
    pub position_mitsuba: Array3<f32>,
    /// Mitsuba linear RGB.
    pub colour_mitsuba: Array3<f32>,
    /// 1 where a visible lit point's shadow ray is blocked in Mitsuba (our renderer casts no shadows).
    pub shadow_mitsuba: Array2<f32>,
}

fn load2(dir: &Path, name: &str, h: usize, w: usize) -> Result<Array2<f32>> {
    let path = dir.join(format!("{name}.npy"));
    let a: Array2<f32> = read_npy(&path).with_context(|| format!("reading {}", path.display()))?;
    ensure!(a.dim() == (h, w), "{}: shape {:?}, expected ({h}, {w})", path.display(), a.dim());
    ensure!(a.iter().all(|v| !v.is_nan()), "{}: holds NaN", path.display());
    Ok(a)
}

fn load3(dir: &Path, name: &str, h: usize, w: usize) -> Result<Array3<f32>> {
    let path = dir.join(format!("{name}.npy"));
    let a: Array3<f32> = read_npy(&path).with_context(|| format!("reading {}", path.display()))?;
    ensure!(a.dim() == (h, w, 3), "{}: shape {:?}, expected ({h}, {w}, 3)", path.display(), a.dim());
    ensure!(a.iter().all(|v| v.is_finite()), "{}: holds NaN or inf", path.display());
    Ok(a)
}

impl ViewFixture {
    /// Reads `dir/note.json` and every array beside it, checking shapes.
    pub fn load(dir: &Path) -> Result<Self> {
        let note_path = dir.join("note.json");
        let text = std::fs::read_to_string(&note_path).with_context(|| format!("reading {}", note_path.display()))?;
        let note: Note = serde_json::from_str(&text).with_context(|| format!("parsing {}", note_path.display()))?;
        let (h, w) = (note.height, note.width);
        Ok(Self {
            dir: dir.to_path_buf(),
            t_exact: load2(dir, "t_exact", h, w)?,
            margin: load2(dir, "margin", h, w)?,
            crease: load2(dir, "crease", h, w)?,
            t_trimesh: load2(dir, "t_trimesh", h, w)?,
            t_mitsuba: load2(dir, "t_mitsuba", h, w)?,
            normal_mitsuba: load3(dir, "normal_mitsuba", h, w)?,
            depth_mitsuba: load2(dir, "depth_mitsuba", h, w)?,
            sh_normal_mitsuba: load3(dir, "sh_normal_mitsuba", h, w)?,
            position_mitsuba: load3(dir, "position_mitsuba", h, w)?,
            colour_mitsuba: load3(dir, "colour_mitsuba", h, w)?,
            shadow_mitsuba: load2(dir, "shadow_mitsuba", h, w)?,
            note,
        })
    }

    /// Our camera for this view, from the resolved parameters in the note.
    pub fn camera(&self) -> Result<Camera> {
        let c = &self.note.camera;
        let (w, h) = (self.note.width, self.note.height);
        let cam = match c.kind.as_str() {
            "nerf" => {
                let m = c.c2w.context("nerf camera without c2w")?;
                let angle = c.camera_angle_x.context("nerf camera without camera_angle_x")?;
                Camera::from_nerf(&Matrix4::from_fn(|r, k| m[r][k]), angle, w, h)?
            }
            "look_at" | "surround" => {
                let up = match (c.up_vector, &c.up) {
                    (Some(u), _) => u,
                    (None, Some(v)) => serde_json::from_value(v.clone()).context("look_at up is not a vector")?,
                    (None, None) => bail!("look_at camera without up"),
                };
                Camera::look_at(
                    Vec3::from(c.eye.context("camera without eye")?),
                    Vec3::from(c.target.context("camera without target")?),
                    Vec3::from(up),
                    c.focal.context("camera without focal")?,
                    w,
                    h,
                )?
            }
            other => bail!("unknown camera kind {other:?}"),
        };
        Ok(cam)
    }

    /// The camera's unit optical axis (Mitsuba's depth AOV is measured from the near-clip plane across it).
    pub fn forward(&self) -> Result<Vec3> {
        let c = &self.note.camera;
        Ok(match c.kind.as_str() {
            "nerf" => {
                let m = c.c2w.context("nerf camera without c2w")?;
                -Vec3::new(m[0][2], m[1][2], m[2][2])
            }
            _ => (Vec3::from(c.target.context("no target")?) - Vec3::from(c.eye.context("no eye")?)).normalize(),
        })
    }
}

/// Every view directory under `root` (those holding a `note.json`), sorted by name.
pub fn view_dirs(root: &Path) -> Result<Vec<PathBuf>> {
    let mut dirs = Vec::new();
    for entry in std::fs::read_dir(root).with_context(|| format!("listing {}", root.display()))? {
        let path = entry?.path();
        if path.join("note.json").is_file() {
            dirs.push(path);
        }
    }
    dirs.sort();
    ensure!(!dirs.is_empty(), "no fixtures under {}", root.display());
    Ok(dirs)
}
