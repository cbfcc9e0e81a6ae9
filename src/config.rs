//! Configs in the course's Hydra layout: a YAML file per named config, dotted `key=value` overrides from the
//! command line, then typed deserialisation that rejects unknown keys and names the key of any bad value.

use anyhow::{Context, Result, anyhow, bail};
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_yaml_ng::{Mapping, Value};
use std::path::{Path, PathBuf};

/// The configs shipped with the toolkit, so the binary works from any folder (files in `--config-dir` win).
const BUILT_IN: &[(&str, &str)] = &[
    ("sphere", include_str!("../configs/sphere.yaml")),
    ("torus", include_str!("../configs/torus.yaml")),
    ("box", include_str!("../configs/box.yaml")),
    ("composed", include_str!("../configs/composed.yaml")),
    ("composed_large", include_str!("../configs/composed_large.yaml")),
    ("snowman", include_str!("../configs/snowman.yaml")),
    ("points", include_str!("../configs/points.yaml")),
    ("points_fast", include_str!("../configs/points_fast.yaml")),
    ("volsdf", include_str!("../configs/volsdf.yaml")),
    ("volsdf_neus", include_str!("../configs/volsdf_neus.yaml")),
    ("volsdf_fast", include_str!("../configs/volsdf_fast.yaml")),
    ("nerf", include_str!("../configs/nerf.yaml")),
];

/// Reads config `name` (from `dir/name.yaml`, else the built-in copy) as a YAML tree with `overrides` applied.
pub fn load(dir: &Path, name: &str, overrides: &[String]) -> Result<Value> {
    let path = dir.join(format!("{name}.yaml"));
    let (text, source) = if path.is_file() {
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        (text, path.display().to_string())
    } else if let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == name) {
        (text.to_string(), format!("built-in config `{name}`"))
    } else {
        let known: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
        bail!(
            "unknown config `{name}`: no {} and no built-in config of that name (built-in: {})",
            path.display(),
            known.join(", ")
        );
    };
    let mut tree: Value = serde_yaml_ng::from_str(&text)
        .map_err(|e| anyhow!("{source}: malformed YAML: {}", one_line(&e.to_string())))?;
    if !tree.is_mapping() {
        bail!("{source}: expected a mapping of sections at the top level");
    }
    for o in overrides {
        apply_override(&mut tree, o)?;
    }
    Ok(tree)
}

/// Applies `a.b.c=value` (value parsed as YAML, so `[512,512]`, `0.01`, `true` work). As in Hydra, the key must
/// already exist; `+a.b=value` adds a new one.
pub fn apply_override(tree: &mut Value, text: &str) -> Result<()> {
    // Shown escaped, so that a newline or control byte in an override cannot break the one-line error.
    let shown = text.escape_debug().to_string();
    let (key, raw) = text.split_once('=').ok_or_else(|| anyhow!("override `{shown}`: expected key=value"))?;
    let (add, key) = match key.strip_prefix('+') {
        Some(k) => (true, k),
        None => (false, key),
    };
    if key.is_empty()
        || key.split('.').any(str::is_empty)
        || key.contains(|c: char| c.is_whitespace() || c.is_control())
    {
        bail!("override `{shown}`: the key must be dotted names like renderer.max_iters");
    }
    let value: Value = serde_yaml_ng::from_str(raw)
        .map_err(|e| anyhow!("override `{shown}`: the value is not valid YAML: {}", one_line(&e.to_string())))?;
    let parts: Vec<&str> = key.split('.').collect();
    let mut node = tree;
    for (depth, part) in parts.iter().enumerate() {
        let map: &mut Mapping = node
            .as_mapping_mut()
            .ok_or_else(|| anyhow!("override `{shown}`: `{}` is not a section", parts[..depth].join(".")))?;
        let k = Value::String(part.to_string());
        let last = depth + 1 == parts.len();
        if !map.contains_key(&k) {
            if !add {
                bail!("override `{shown}`: unknown key `{}` (use +{key}=... to add a key)", parts[..=depth].join("."));
            }
            map.insert(k.clone(), if last { Value::Null } else { Value::Mapping(Mapping::new()) });
        }
        let child = map.get_mut(&k).expect("inserted above");
        if last {
            *child = value;
            return Ok(());
        }
        node = child;
    }
    unreachable!("the loop returns at the last key part")
}

/// The keys a checkpoint's renders may change: how many samples a ray takes and where, and how the march is cut
/// and chunked. The density and everything else is what the networks were trained with.
const RENDER_KEYS: &[&str] = &[
    "renderer.chunk_size",
    "renderer.group_size",
    "renderer.termination_threshold",
    "renderer.white_background",
    "sampler.n_pts_per_ray",
    "sampler.min_depth",
    "sampler.max_depth",
    "sampler.n_importance",
];

/// A checkpoint's saved config `saved` with `overrides` applied, each to one of [`RENDER_KEYS`], checked as a
/// config is.
pub fn override_rendering<T: Serialize + DeserializeOwned>(saved: &T, overrides: &[String], source: &str) -> Result<T> {
    let mut tree = serde_yaml_ng::to_value(saved).context("the checkpoint's config as a tree")?;
    for o in overrides {
        let key = o.split_once('=').map_or(o.as_str(), |(k, _)| k);
        if !RENDER_KEYS.contains(&key) {
            bail!(
                "override `{}`: a checkpoint's renders take {} only (the rest is how its networks were trained)",
                o.escape_debug(),
                RENDER_KEYS.join(", ")
            );
        }
        apply_override(&mut tree, o)?;
    }
    parse(tree, source)
}

/// Deserialises a config tree, naming the dotted path of the first bad key or value.
pub fn parse<T: DeserializeOwned>(tree: Value, source: &str) -> Result<T> {
    serde_path_to_error::deserialize(tree).map_err(|e| {
        let path = e.path().to_string();
        let inner = one_line(&e.into_inner().to_string());
        if path == "." { anyhow!("{source}: {inner}") } else { anyhow!("{source}: key `{path}`: {inner}") }
    })
}

/// Loads config `name` with `overrides` for `command`, which needs a `type: render` scene: its tree and how
/// errors name it.
pub fn load_render(dir: &Path, name: &str, overrides: &[String], command: &str) -> Result<(Value, String)> {
    let tree = load(dir, name, overrides)?;
    let source = format!("config `{name}`");
    match job_type(&tree, &source)?.as_str() {
        "render" => Ok((tree, source)),
        other => bail!("{source}: key `type`: {command} needs an analytic scene (type: render), got {other}"),
    }
}

/// The config's `type`.
pub fn job_type(tree: &Value, source: &str) -> Result<String> {
    match tree.get("type") {
        Some(Value::String(s)) => Ok(s.clone()),
        Some(_) => bail!("{source}: key `type`: expected a string such as render"),
        None => bail!("{source}: missing key `type` (expected render, train_points or train_images)"),
    }
}

/// Where configs are looked up when `--config-dir` is not given.
pub fn default_dir() -> PathBuf {
    PathBuf::from("configs")
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod hostile;

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> Value {
        serde_yaml_ng::from_str("renderer:\n  max_iters: 64\ndata:\n  image_size: [256, 256]\n").unwrap()
    }

    #[test]
    fn overrides_replace_existing_keys_with_yaml_values() {
        let mut t = tree();
        apply_override(&mut t, "renderer.max_iters=32").unwrap();
        apply_override(&mut t, "data.image_size=[512,512]").unwrap();
        assert_eq!(t["renderer"]["max_iters"], Value::from(32));
        assert_eq!(t["data"]["image_size"][1], Value::from(512));
    }

    #[test]
    fn unknown_keys_are_refused_unless_added() {
        let mut t = tree();
        let e = apply_override(&mut t, "renderer.max_iter=3").unwrap_err().to_string();
        assert!(e.contains("unknown key `renderer.max_iter`"), "{e}");
        apply_override(&mut t, "+renderer.eps=0.001").unwrap();
        assert_eq!(t["renderer"]["eps"], Value::from(0.001));
        assert!(apply_override(&mut t, "renderer.max_iters.x=1").is_err());
        assert!(apply_override(&mut t, "novalue").is_err());
    }

    #[test]
    fn every_built_in_config_is_valid_yaml() {
        for (name, text) in BUILT_IN {
            let v: Value = serde_yaml_ng::from_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(v.is_mapping(), "{name}");
        }
    }
}
