//! The sweeps of a study (`--sweep KEY=V1,V2,...`) and their grid: every combination of one value per sweep is a
//! variant, named after its values so that its folder is found again when a killed study resumes.

use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};

/// One `--sweep`: a dotted config key and the values it takes (YAML, as in an override).
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The key, e.g. `renderer.alpha`.
    pub key: String,
    /// The values as typed, e.g. `1`, `[64,64]`.
    pub values: Vec<String>,
}

impl Sweep {
    /// Parses `KEY=V1,V2,...`; commas inside brackets belong to a value (`data.image_size=[64,64],[128,128]`).
    pub fn parse(text: &str) -> Result<Self> {
        let shown = text.escape_debug();
        let Some((key, list)) = text.split_once('=') else { bail!("--sweep `{shown}`: expected KEY=V1,V2,...") };
        if key.is_empty() || key.starts_with('+') {
            bail!("--sweep `{shown}`: expected a dotted config key like renderer.alpha before `=`");
        }
        let values = split_top_level(list);
        if values.iter().any(|v| v.trim().is_empty()) {
            bail!("--sweep `{shown}`: expected a non-empty comma-separated list of values after `{key}=`");
        }
        Ok(Sweep { key: key.to_string(), values: values.into_iter().map(|v| v.trim().to_string()).collect() })
    }
}

/// `list` split at the commas outside brackets and braces.
fn split_top_level(list: &str) -> Vec<&str> {
    let (mut depth, mut start, mut out) = (0i32, 0, Vec::new());
    for (i, c) in list.char_indices() {
        match c {
            '[' | '{' => depth += 1,
            ']' | '}' => depth -= 1,
            ',' if depth == 0 => {
                out.push(&list[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&list[start..]);
    out
}

/// One value of a variant: `key=value`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Assignment {
    /// The swept key.
    pub key: String,
    /// Its value as typed.
    pub value: String,
}

impl Assignment {
    /// The override that sets it.
    pub fn override_text(&self) -> String {
        format!("{}={}", self.key, self.value)
    }
}

/// A point of the grid: its folder name and its values, one per sweep in the order the sweeps were given.
#[derive(Clone, Debug, PartialEq)]
pub struct GridPoint {
    /// `NN_key-value_...`, safe as a file name and a relative URL.
    pub name: String,
    /// The values.
    pub assignments: Vec<Assignment>,
}

/// Every combination of the sweeps' values, the last sweep varying fastest; one point (`00_base`) without sweeps.
/// The same key swept twice is refused.
pub fn grid(sweeps: &[Sweep]) -> Result<Vec<GridPoint>> {
    for (i, s) in sweeps.iter().enumerate() {
        if sweeps[..i].iter().any(|t| t.key == s.key) {
            bail!("--sweep {}: the key is swept twice (give all its values in one --sweep)", s.key);
        }
    }
    let mut points: Vec<Vec<Assignment>> = vec![Vec::new()];
    for s in sweeps {
        points = points
            .into_iter()
            .flat_map(|p| {
                s.values.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push(Assignment { key: s.key.clone(), value: v.clone() });
                    q
                })
            })
            .collect();
    }
    Ok(points
        .into_iter()
        .enumerate()
        .map(|(k, assignments)| {
            let label = if assignments.is_empty() {
                "base".to_string()
            } else {
                assignments.iter().map(|a| format!("{}-{}", last_part(&a.key), a.value)).collect::<Vec<_>>().join("_")
            };
            GridPoint { name: format!("{k:02}_{}", safe(&label)), assignments }
        })
        .collect())
}

/// The last part of a dotted key (`renderer.alpha` -> `alpha`).
pub fn last_part(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or(key)
}

/// `text` with everything but letters, digits, `.`, `-` and `_` replaced by `_`, at most 80 characters.
pub fn safe(text: &str) -> String {
    text.chars().map(|c| if c.is_ascii_alphanumeric() || ".-_".contains(c) { c } else { '_' }).take(80).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_split_at_top_level_commas() {
        let s = Sweep::parse("data.image_size=[64,64],[128,128]").unwrap();
        assert_eq!(s.values, ["[64,64]", "[128,128]"]);
        assert_eq!(Sweep::parse("renderer.alpha=1, 5,10").unwrap().values, ["1", "5", "10"]);
        for bad in ["renderer.alpha=", "renderer.alpha=1,,2", "renderer.alpha", "=1,2", "+a.b=1"] {
            let e = Sweep::parse(bad).unwrap_err().to_string();
            assert!(e.starts_with("--sweep") && !e.contains('\n'), "{bad}: {e}");
        }
    }

    #[test]
    fn the_grid_is_every_combination_named_by_its_values() {
        let a = Sweep::parse("renderer.alpha=1,5").unwrap();
        let b = Sweep::parse("renderer.beta=0.1,[1]").unwrap();
        let g = grid(&[a.clone(), b]).unwrap();
        let names: Vec<_> = g.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["00_alpha-1_beta-0.1", "01_alpha-1_beta-_1_", "02_alpha-5_beta-0.1", "03_alpha-5_beta-_1_"]);
        assert_eq!(g[3].assignments[0].override_text(), "renderer.alpha=5");
        assert_eq!(grid(&[]).unwrap()[0].name, "00_base");
        assert!(grid(&[a.clone(), a]).unwrap_err().to_string().contains("swept twice"));
    }
}
