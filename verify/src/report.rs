//! The report table: one row per (view, field build, reference, quantity), showing the margins, not just a verdict.

use std::fmt::Write;

/// One comparison's outcome.
#[derive(Clone, Debug)]
pub struct Row {
    /// Fixture view.
    pub view: String,
    /// How the scene's field was built (`ops` or `bvh`).
    pub build: String,
    /// Reference it was compared against.
    pub reference: String,
    /// What was compared (`t`, `mask`, `normal`, `depth`, `position`, `colour`).
    pub quantity: String,
    /// Pixels compared.
    pub compared: usize,
    /// Largest error over compared pixels outside the near-silhouette band.
    pub max_err: f64,
    /// Mean error over the same pixels.
    pub mean_err: f64,
    /// Median per-pixel tolerance (or the fixed bound, for PSNR).
    pub tol: f64,
    /// Largest error / tolerance (<= 1 passes).
    pub worst_ratio: f64,
    /// Disagreements inside the near-silhouette band (allowed).
    pub exempt: usize,
    /// Pixels inside the band (the most disagreements that may be exempted).
    pub band: usize,
    /// Disagreements outside the band (must be 0).
    pub failures: usize,
    /// Whether the comparison passed.
    pub pass: bool,
    /// Free text (PSNR figure, units).
    pub note: String,
}

/// The rows as a fixed-width text table.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<15} {:<4} {:<22} {:<8} {:>6} {:>10} {:>10} {:>10} {:>7} {:>9} {:>5} {:<4} note",
        "view",
        "sdf",
        "reference",
        "quantity",
        "pixels",
        "max err",
        "mean err",
        "tol(med)",
        "max/tol",
        "band",
        "fail",
        "pass",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<15} {:<4} {:<22} {:<8} {:>6} {:>10.3e} {:>10.3e} {:>10.3e} {:>7.3} {:>9} {:>5} {:<4} {}",
            r.view,
            r.build,
            r.reference,
            r.quantity,
            r.compared,
            r.max_err,
            r.mean_err,
            r.tol,
            r.worst_ratio,
            format!("{}/{}", r.exempt, r.band),
            r.failures,
            if r.pass { "ok" } else { "FAIL" },
            r.note
        );
    }
    let failed = rows.iter().filter(|r| !r.pass).count();
    let _ = writeln!(s, "{} passed, {} failed", rows.len() - failed, failed);
    s
}
