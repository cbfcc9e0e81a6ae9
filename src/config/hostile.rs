//! Hostile configs: every built-in config, its YAML damaged by seeded random edits or given overrides with hostile
//! values (NaN, infinities, 1e40, negative and zero counts, wrong types, deep nesting, YAML aliases and tags), is
//! loaded, parsed and checked the way the CLI does before any work starts. Each must be accepted or refused with
//! one line, without a panic and without building anything huge (a scene of 1e12 primitives, a 1e9-pixel image).

use super::*;
use crate::job::Job;
use proptest::prelude::*;
use proptest::sample::Index;

/// Loads config `name` from `dir` with `overrides` and checks it as `nsr --config-name NAME` does before its job
/// starts ([`Job::from_tree`]).
fn check_as_the_cli_does(dir: &Path, name: &str, overrides: &[String]) -> Result<()> {
    Job::from_tree(load(dir, name, overrides)?, &format!("config `{name}`")).map(drop)
}

/// Values an override might carry that a config should never take on trust.
const HOSTILE_VALUES: &[&str] = &[
    "",
    "~",
    "nan",
    ".nan",
    ".inf",
    "-.inf",
    "1e40",
    "-1e40",
    "0",
    "-1",
    "-0.0",
    "4294967297",
    "1099511627776",
    "18446744073709551617",
    "1e-45",
    "true",
    "'text'",
    "[]",
    "[0]",
    "[1, 2, 3]",
    "[.nan, 0, 0]",
    "[[0, 0, 0], [0, 0]]",
    "[[1e30, 1e30, 1e30], [-1e30, -1e30, -1e30]]",
    "{}",
    "{a: 1}",
    "!!binary AAAA",
    "&a [*a]",
    "*nothing",
    "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
    "1000000000000",
    "100000",
    "65536",
];

/// The dotted path of every key in `tree` (sections and leaves), as overrides name them.
fn key_paths(tree: &Value, prefix: &str, out: &mut Vec<String>) {
    if let Value::Mapping(m) = tree {
        for (k, v) in m {
            let Some(k) = k.as_str() else { continue };
            let path = if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
            out.push(path.clone());
            key_paths(v, &path, out);
        }
    }
}

/// The built-in config `name`'s keys.
fn keys_of(name: &str) -> Vec<String> {
    let text = BUILT_IN.iter().find(|(n, _)| *n == name).unwrap().1;
    let mut keys = Vec::new();
    key_paths(&serde_yaml_ng::from_str(text).unwrap(), "", &mut keys);
    keys
}

fn assert_one_line(outcome: Result<()>, what: &str) -> std::result::Result<(), TestCaseError> {
    if let Err(e) = outcome {
        let text = format!("{e:#}");
        prop_assert!(!text.contains('\n'), "{what}: a multi-line error: {text}");
        prop_assert!(!text.is_empty(), "{what}: an empty error");
    }
    Ok(())
}

fn names() -> impl Strategy<Value = &'static str> {
    prop::sample::select(BUILT_IN.iter().map(|(n, _)| *n).collect::<Vec<_>>())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    /// One to three overrides of existing keys (or added ones) with hostile values, on every built-in config.
    #[test]
    fn hostile_overrides_are_accepted_or_refused_in_one_line(
        name in names(),
        picks in prop::collection::vec((any::<Index>(), prop::sample::select(HOSTILE_VALUES), any::<bool>()), 1..4),
    ) {
        let keys = keys_of(name);
        let overrides: Vec<String> = picks
            .iter()
            .map(|(k, v, add)| format!("{}{}={v}", if *add { "+" } else { "" }, keys[k.index(keys.len())]))
            .collect();
        let nowhere = Path::new("/nonexistent-config-dir");
        assert_one_line(check_as_the_cli_does(nowhere, name, &overrides), &format!("{name} {overrides:?}"))?;
    }

    /// A built-in config's YAML with bytes flipped, inserted, deleted or cut, loaded from a config folder.
    #[test]
    fn damaged_yaml_is_accepted_or_refused_in_one_line(
        name in names(),
        edits in prop::collection::vec((any::<Index>(), any::<u8>(), 0u8..3), 1..4),
    ) {
        let mut text = BUILT_IN.iter().find(|(n, _)| *n == name).unwrap().1.as_bytes().to_vec();
        for (at, byte, kind) in &edits {
            let i = at.index(text.len().max(1)).min(text.len());
            match kind {
                0 if i < text.len() => text[i] = *byte,
                1 => text.insert(i, *byte),
                _ => text.truncate(i),
            }
        }
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join(format!("{name}.yaml")), &text).unwrap();
        assert_one_line(check_as_the_cli_does(tmp.path(), name, &[]), name)?;
    }

    /// Override text that is not even `key=value`: empty keys, dots, `+` alone, `=` inside values, control bytes.
    #[test]
    fn malformed_override_text_is_refused_in_one_line(
        text in prop::collection::vec(prop::sample::select(b"ab.=+ [],:\t\n\x00\xff&*!".to_vec()), 0..24),
    ) {
        let text = String::from_utf8_lossy(&text).into_owned();
        let mut tree: Value = serde_yaml_ng::from_str(BUILT_IN[0].1).unwrap();
        let outcome = apply_override(&mut tree, &text);
        assert_one_line(outcome, &format!("{text:?}"))?;
    }
}

/// `PROPTEST_CASES`, else 48 (the CI budget; each case parses a config).
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48)
}

#[test]
fn every_built_in_config_passes_the_checks_unchanged() {
    for (name, _) in BUILT_IN {
        check_as_the_cli_does(Path::new("/nonexistent-config-dir"), name, &[]).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn a_billion_laughs_is_refused_not_expanded() {
    // Nine levels of aliases, each ten copies of the one before: 10^9 leaves if expanded.
    let mut yaml = String::from("type: render\na0: &a0 [x, x, x, x, x, x, x, x, x, x]\n");
    for k in 1..9 {
        let p = format!("*a{}", k - 1);
        yaml += &format!("a{k}: &a{k} [{}]\n", [p.as_str(); 10].join(", "));
    }
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("laughs.yaml"), yaml).unwrap();
    let t0 = std::time::Instant::now();
    let e = check_as_the_cli_does(tmp.path(), "laughs", &[]).unwrap_err().to_string();
    assert!(t0.elapsed().as_secs() < 5, "took {:?}", t0.elapsed());
    assert!(e.contains("laughs.yaml") && !e.contains('\n'), "{e}");
}

#[test]
fn counts_with_too_many_zeros_are_refused_before_anything_is_built() {
    // Each once went on to build (or allocate for) what it asked: a 7.5 GB scene, or 1e12 frame pixels.
    let nowhere = Path::new("/nonexistent-config-dir");
    for (name, o, needle) in [
        ("composed_large", "implicit_function.sdf.count=1000000000000", "more than the 1048576 a scene may hold"),
        ("composed", "implicit_function.sdf.levels=1000000", "more than the 1048576 a scene may hold"),
        ("torus", "data.image_size=[1000000,1000000]", "data.image_size"),
    ] {
        let t0 = std::time::Instant::now();
        let e = format!("{:#}", check_as_the_cli_does(nowhere, name, &[o.to_string()]).unwrap_err());
        assert!(e.contains(needle) && !e.contains('\n'), "{name} {o}: {e}");
        assert!(t0.elapsed().as_secs() < 1, "{name} {o} took {:?}", t0.elapsed());
    }
}
