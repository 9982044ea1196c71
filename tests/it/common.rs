//! Helpers shared by the integration tests (the `it` binary and the case fuzzer).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// The repository root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A case of `cases/` as JSON, to modify.
pub fn case(name: &str) -> Value {
    let p = root().join("cases").join(name);
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

/// Writes a case into `dir` and returns its path.
pub fn write_case(dir: &Path, name: &str, case: &Value) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string_pretty(case).unwrap()).unwrap();
    p
}

/// Runs the `dem-run` binary.
pub fn dem_run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dem-run"))
        .args(args)
        .output()
        .expect("dem-run runs")
}

/// Runs `dem-run prepare case --out out`, asserting exit 0.
pub fn prepare_case(case: &Path, out: &Path) {
    let args = [
        "prepare",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let o = dem_run(&args);
    assert!(
        o.status.success(),
        "dem-run {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs `dem-run run case --out out --quiet [--threads n]`, asserting exit 0.
pub fn run_case(case: &Path, out: &Path, threads: Option<usize>) -> Value {
    let t = threads.map(|t| t.to_string());
    let mut args = vec![];
    if let Some(t) = &t {
        args.extend(["--threads", t.as_str()]);
    }
    args.extend([
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let o = dem_run(&args);
    assert!(
        o.status.success(),
        "dem-run {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    summary(out)
}

/// `summary.json` of a run.
pub fn summary(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// Whether an external tool must be present (CI sets DEM_REQUIRE_EXTERNAL=1).
pub fn external_required() -> bool {
    std::env::var("DEM_REQUIRE_EXTERNAL").is_ok_and(|v| v == "1")
}

/// True when python3 with meshio is available; panics if it is required and missing.
pub fn have_meshio() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            !external_required(),
            "python3 with meshio is required (DEM_REQUIRE_EXTERNAL=1)"
        );
        eprintln!("skipped: python3 with meshio is not available");
    }
    ok
}

/// Least-squares slope of stress against strain over the rows selected.
pub fn slope(rows: &[(f64, f64)]) -> f64 {
    let n = rows.len() as f64;
    let (mx, my) = rows
        .iter()
        .fold((0.0, 0.0), |a, r| (a.0 + r.0 / n, a.1 + r.1 / n));
    let (sxy, sxx) = rows.iter().fold((0.0, 0.0), |a, r| {
        (a.0 + (r.0 - mx) * (r.1 - my), a.1 + (r.0 - mx) * (r.0 - mx))
    });
    sxy / sxx
}
