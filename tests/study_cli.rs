//! `nsr study` end to end through the binary, on a tiny dataset of the torus made here: a two-variant sweep
//! finishes with its records (PSNR, SSIM, surface thickness, and with `--scene torus` the Chamfer distance to the
//! true surface), report and plots, and its page loads in headless Chromium (every image, no console message); a
//! study SIGKILLed after its first variant re-runs only the second, and a variant SIGKILLed part way resumes from
//! its checkpoint and ends at its step budget; bad sweeps, budgets and scenes are one line, exit code 2, before
//! anything runs.

mod common;

use common::images::{TINY_VOLSDF, dataset_args, training_args};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn nsr(args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nsr")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// A scratch folder with a dataset of the torus in it: the folder, the dataset and the study folder to use.
fn scratch() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let root = tempfile::tempdir().unwrap();
    let data = root.path().join("data");
    let out = nsr(&dataset_args(&data));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let dir = root.path().join("study");
    (root, data, dir)
}

/// `nsr study` of a tiny VolSDF (two layers of 16, geometric init so a surface shows at once) on `data` into
/// `out`, with `extra` study flags; the budget ends each variant.
fn study_args(data: &Path, out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args = vec!["study".to_string()];
    args.extend(extra.iter().map(|s| s.to_string()));
    args.extend(training_args("volsdf", data, out, &TINY_VOLSDF));
    // The budget, not the fixture's one epoch, ends each variant.
    args.push("training.num_epochs=100000".into());
    args
}

#[test]
fn a_two_variant_study_finishes_with_its_report_and_its_page_loads_in_a_browser() {
    let (_root, data, dir) = scratch();
    // The dataset is of the torus, so `--scene torus` measures each variant's surface against the true one.
    let args =
        study_args(&data, &dir, &["--sweep", "renderer.beta=0.05,0.2", "--budget", "12steps", "--scene", "torus"]);
    let out = nsr(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let study = json(&dir.join("study.json"));
    let variants = study["variants"].as_array().unwrap();
    assert_eq!(variants.len(), 2);
    for (v, beta) in variants.iter().zip([0.05, 0.2]) {
        assert_eq!(v["status"], "finished", "{v}");
        assert_eq!(v["config"]["renderer"]["beta"], beta);
        let r = &v["result"];
        assert_eq!(r["steps"], 12, "the step budget is exact: {r}");
        for key in ["psnr", "ssim", "thickness", "training_seconds", "wall_seconds"] {
            assert!(r[key].as_f64().is_some_and(f64::is_finite), "{key}: {r}");
        }
        // Both surfaces lie in the scene box (diagonal ~5), so a Chamfer distance is positive and below it.
        assert!(r["chamfer"].as_f64().is_some_and(|c| c > 0.0 && c < 5.0), "chamfer: {r}");
        let scene = json(&dir.join(v["name"].as_str().map(|n| format!("variants/{n}/scene_chamfer.json")).unwrap()));
        assert_eq!(scene["chamfer"]["chamfer"], r["chamfer"], "{scene}");
        assert_eq!(r["timeline"].as_array().unwrap().len(), 4, "{r}"); // --timeline 4 of 12 steps: every 3rd
        for file in [&r["colour"], &r["geometry"]] {
            assert!(dir.join(file.as_str().unwrap()).is_file(), "{file}");
        }
    }
    for file in [
        "index.html",
        "report.md",
        "plots/psnr_vs_renderer.beta.svg",
        "plots/thickness_vs_renderer.beta.svg",
        "plots/chamfer_vs_renderer.beta.svg",
        "plots/psnr_vs_time.svg",
        "plots/loss.svg",
    ] {
        assert!(dir.join(file).is_file(), "{file} missing");
    }
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("| beta=0.2 | ![](variants/01_beta-0.2/part_3.gif)"), "{md}");
    // The report is rebuilt from study.json alone.
    std::fs::remove_file(dir.join("index.html")).unwrap();
    let again = nsr(&["study".into(), "--report-only".into(), "--out".into(), dir.display().to_string()]);
    assert!(again.status.success() && dir.join("index.html").is_file(), "{}", String::from_utf8_lossy(&again.stderr));
    check_page(&dir);
}

/// The headless browser to use: `$NSR_BROWSER`, else the first of chromium, chromium-browser on PATH.
fn browser() -> Option<PathBuf> {
    if let Some(b) = std::env::var_os("NSR_BROWSER") {
        return Some(PathBuf::from(b));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n))).find(|p| p.is_file())
}

/// Headless Chromium flags for a run as root in a container (no sandbox, no GPU), file URLs allowed to read each
/// other (the checking page reads the report's frame).
fn chromium(browser: &Path) -> Command {
    let mut c = Command::new(browser);
    c.args(["--headless", "--no-sandbox", "--disable-gpu", "--allow-file-access-from-files", "--hide-scrollbars"]);
    c.stdin(Stdio::null());
    c
}

/// Opens `dir/index.html` in headless Chromium: every image and plot must load (checked by a page that frames it
/// and reads each image's `complete` and `naturalWidth`), the console must stay silent (the report has no script,
/// so any console line is the browser complaining), and a screenshot is saved for a person to look at.
fn check_page(dir: &Path) {
    let Some(browser) = browser() else {
        println!("SKIPPED the browser check: no chromium on PATH (apt-get install chromium, or set NSR_BROWSER)");
        return;
    };
    let index = dir.join("index.html").canonicalize().unwrap();
    let url = format!("file://{}", index.display());
    let check = dir.join("check.html");
    std::fs::write(
        &check,
        format!(
            "<!DOCTYPE html><html><body><iframe id=\"f\" src=\"{url}\"></iframe><script>\n\
             document.getElementById('f').addEventListener('load', () => {{\n\
               const imgs = [...document.getElementById('f').contentDocument.images];\n\
               const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.getAttribute('src'));\n\
               const p = document.createElement('pre');\n\
               p.textContent = 'VERDICT images=' + imgs.length + ' broken=' + JSON.stringify(bad);\n\
               document.body.appendChild(p);\n\
             }});\n</script></body></html>\n"
        ),
    )
    .unwrap();
    let out = chromium(&browser)
        .args(["--virtual-time-budget=10000", "--dump-dom"])
        .arg(format!("file://{}", check.canonicalize().unwrap().display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let verdict = dom.lines().find(|l| l.contains("VERDICT images=") && !l.contains("textContent"));
    let verdict = verdict
        .unwrap_or_else(|| panic!("no verdict from the browser: {dom} {}", String::from_utf8_lossy(&out.stderr)));
    // Two turntables a variant, and the plots.
    let count: usize = verdict.split("images=").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(count >= 2 * 2 + 3, "{verdict}");
    assert!(verdict.contains("broken=[]"), "images that did not load: {verdict}");

    let shot = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("study_page.png");
    let out = chromium(&browser)
        .args(["--enable-logging=stderr", "--v=0", "--window-size=1400,1600"])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "the page wrote to the console: {console:?}");
    assert!(shot.is_file(), "no screenshot: {log}");
    println!("browser check passed: {verdict}; screenshot {}", shot.display());
}

/// Runs `nsr args` and SIGKILLs it as soon as `file` appears (polled every 10 ms).
fn kill_when(args: &[String], file: &Path) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_nsr"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !file.is_file() {
        assert!(child.try_wait().unwrap().is_none(), "the study ended before {} appeared", file.display());
        assert!(start.elapsed() < Duration::from_secs(300), "no {} in 5 minutes", file.display());
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
}

#[test]
fn a_killed_study_resumes_without_re_running_its_finished_variant() {
    let (_root, data, dir) = scratch();
    let args = study_args(&data, &dir, &["--sweep", "renderer.alpha=5,10", "--budget", "1s"]);
    let first = dir.join("variants/00_alpha-5/variant.json");
    kill_when(&args, &first);
    let second = dir.join("variants/01_alpha-10/variant.json");
    assert!(!second.exists(), "the second variant finished before the kill: the test would prove nothing");
    let before = std::fs::read(&first).unwrap();

    let out = nsr(&args);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("variant 1/2 00_alpha-5 already Finished, kept"), "{stdout}");
    assert_eq!(std::fs::read(&first).unwrap(), before, "the finished variant's record changed");
    let study = json(&dir.join("study.json"));
    assert!(study["variants"].as_array().unwrap().iter().all(|v| v["status"] == "finished"), "{study}");
}

#[test]
fn a_variant_killed_part_way_resumes_from_its_checkpoint_and_ends_at_its_step_budget() {
    let (_root, data, dir) = scratch();
    let extra = ["--budget", "300steps", "--timeline", "1"];
    let mut args = study_args(&data, &dir, &extra);
    args.push("training.checkpoint_interval=1".into());
    kill_when(&args, &dir.join("variants/00_base/checkpoints/images/checkpoint.json"));
    assert!(!dir.join("variants/00_base/variant.json").exists(), "the variant finished before the kill");

    let out = nsr(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("resuming from"), "the variant started again instead of resuming: {stderr}");
    let study = json(&dir.join("study.json"));
    assert_eq!(study["variants"][0]["result"]["steps"], 300, "{study}");
}

#[test]
fn bad_sweeps_and_budgets_are_one_line_before_anything_runs() {
    let root = tempfile::tempdir().unwrap();
    let data = root.path().join("data");
    let dir = root.path().join("study");
    for (extra, needles) in [
        (&["--sweep", "renderer.alfa=1,5"][..], &["--sweep renderer.alfa", "unknown key `renderer.alfa`"][..]),
        (&["--sweep", "renderer.alpha="], &["--sweep", "non-empty comma-separated list"]),
        (&["--sweep", "renderer.alpha=1,,5"], &["--sweep", "non-empty"]),
        (&["--sweep", "renderer.alpha=1,oops"], &["variant 01_alpha-oops", "renderer.alpha"]),
        (&["--sweep", "renderer.alpha=1", "--sweep", "renderer.alpha=2"], &["swept twice"]),
        (&["--budget", "5 minutes"], &["--budget `5 minutes`", "400steps"]),
        (&["--budget", "0s"], &["--budget `0s`"]),
        (&["--scene", "no_such_scene"], &["no_such_scene"]),
    ] {
        let args = study_args(&data, &dir, extra);
        common::assert_one_line_error(&nsr(&args), &args, needles);
        assert!(!dir.exists(), "{extra:?}: the study started before its configs were checked");
    }
    let args: Vec<String> = ["study", "--report-only", "--out", root.path().to_str().unwrap()].map(String::from).into();
    common::assert_one_line_error(&nsr(&args), &args, &["study.json"]);
}
