//! Calibration as a feature of the tool: `dem-run calibrate` (refusals
//! before any long run, a small calibration end to end, the cache), and the
//! cases that use a calibration (`material.calibrated`: its numbers, one
//! source of truth, the element size, the model options, a stale file).

use crate::common;

use common::{dem_run, root, write_case};
use dem_calibrate::Calibration;
use dem_run::case::Case;
use serde_json::{Value, json};

const SHIPPED_CASE: &str = "cases/small/tension_calibrated.json";
const SHIPPED_CALIBRATION: &str = "cases/calibrations/normal_concrete_h4.json";

fn shipped_case() -> Value {
    serde_json::from_str(&std::fs::read_to_string(root().join(SHIPPED_CASE)).unwrap()).unwrap()
}

fn shipped_calibration() -> Calibration {
    Calibration::parse(&std::fs::read_to_string(root().join(SHIPPED_CALIBRATION)).unwrap()).unwrap()
}

/// The shipped case, edited, written beside a copy of its calibration.
fn edited_case(dir: &std::path::Path, edit: impl FnOnce(&mut Value)) -> std::path::PathBuf {
    std::fs::create_dir_all(dir.join("cal")).unwrap();
    std::fs::copy(root().join(SHIPPED_CALIBRATION), dir.join("cal/c.json")).unwrap();
    let mut c = shipped_case();
    c["material"]["calibrated"] = "cal/c.json".into();
    edit(&mut c);
    write_case(dir, "case.json", &c)
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_calibrated_case_takes_the_calibrations_numbers_and_runs() {
    let cal = shipped_calibration();
    let case = Case::load(&root().join(SHIPPED_CASE)).unwrap();
    let p = cal.parameters;
    assert_eq!(
        (case.material.e_mu, case.material.nu_mu, case.material.r_mu),
        (p.e_mu, p.nu_mu, p.r_mu)
    );
    let d = case.model.damage.as_ref().unwrap();
    assert_eq!((d.g_fi, d.eps_ei, d.alpha), (p.g_fi, p.eps_ei, p.alpha));
    assert_eq!(case.calibration.as_ref().unwrap().parameters, p);
    // The run's own case.json carries the resolved case, which re-parses
    // without the calibration file (here: from another directory).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let s = common::run_case(&root().join(SHIPPED_CASE), &out, None);
    let peak = s["peak_stress_pa"].as_f64().unwrap();
    let ft = cal.targets.tensile_strength;
    // A smaller cube than the calibration's, another packing: the strength
    // of the material within 10 %.
    assert!(
        (peak / ft - 1.0).abs() < 0.10,
        "peak {peak} against f_t {ft}"
    );
    let text = std::fs::read_to_string(out.join("case.json")).unwrap();
    assert_eq!(Case::parse_in(&text, dir.path()).unwrap(), case);
    // dem-run plot redraws the figures from the run's directory alone.
    std::fs::remove_file(out.join("stress_strain.png")).unwrap();
    let o = dem_run(&["plot", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("stress_strain.png").is_file());
    let o = dem_run(&["plot", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("not the output directory of a run"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn what_the_calibration_gives_is_refused_when_given_again() {
    let dir = tempfile::tempdir().unwrap();
    let p = edited_case(dir.path(), |c| {
        c["material"]["e_mu"] = 1e11.into();
        c["model"]["damage"] = json!({"g_fi": 50.0, "area_ratio": "voronoi_over_beam"});
    });
    let o = dem_run(&["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    for path in ["material.e_mu:", "model.damage.g_fi:"] {
        assert!(e.contains(path), "{path} in {e}");
    }
    assert!(e.contains("give it in one place only"), "{e}");
}

#[test]
fn a_case_at_another_element_size_is_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    // 1,000 spheres in the 32 mm cube: 3.2 mm elements against 4 mm.
    let p = edited_case(dir.path(), |c| {
        c["specimen"]["packing"]["elements"] = 1000.into()
    });
    let o = dem_run(&[
        "prepare",
        p.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("specimen.packing.elements"), "{e}");
    assert!(
        e.contains("3.2000e-3 m") && e.contains("4.0000e-3 m"),
        "{e}"
    );
    assert!(!dir.path().join("o").exists());
}

#[test]
fn model_options_and_packing_statistics_must_be_the_calibrations() {
    let dir = tempfile::tempdir().unwrap();
    let p = edited_case(dir.path(), |c| {
        c["model"].as_object_mut().unwrap().remove("closure");
        c["specimen"]["packing"]["coordination"] = 6.0.into();
    });
    let o = dem_run(&["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("model.closure:"), "{e}");
    assert!(
        e.contains("specimen.packing.coordination: 6, but the calibration"),
        "{e}"
    );
}

#[test]
fn a_calibration_of_another_model_version_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = edited_case(dir.path(), |_| {});
    let f = dir.path().join("cal/c.json");
    let mut c: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
    c["model_version"] = "dbm-0".into();
    std::fs::write(&f, c.to_string()).unwrap();
    let o = dem_run(&["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("material.calibrated:") && e.contains("model version dbm-0"),
        "{e}"
    );
}

/// `dem-run calibrate material --out out`.
fn calibrate(material: &std::path::Path, out: &std::path::Path) -> std::process::Output {
    dem_run(&[
        "calibrate",
        material.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn material(dir: &std::path::Path, m: Value) -> std::path::PathBuf {
    let p = dir.join("material.json");
    std::fs::write(&p, m.to_string()).unwrap();
    p
}

#[test]
fn calibrate_refuses_unreachable_targets_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let m = material(
        dir.path(),
        json!({"youngs_modulus": 30e9, "poisson_ratio": 0.45, "tensile_strength": 3e6,
               "fracture_energy": 100.0, "compressive_strength": 300e6,
               "packing": {"element_size": 0.004}}),
    );
    let t = std::time::Instant::now();
    let o = calibrate(&m, &dir.path().join("c.json"));
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("poisson_ratio: 0.45 is outside what the lattice reaches: 0.075 to 0.304"),
        "{e}"
    );
    assert!(e.contains("compressive_strength: f_c/f_t = 100.00"), "{e}");
    assert!(t.elapsed().as_secs_f64() < 5.0, "refused before any run");
    assert!(!dir.path().join("c.json").exists());
}

#[test]
fn calibrate_refuses_a_fracture_energy_that_snaps_back() {
    let dir = tempfile::tempdir().unwrap();
    let m = material(
        dir.path(),
        json!({"youngs_modulus": 30e9, "poisson_ratio": 0.2, "tensile_strength": 3e6,
               "fracture_energy": 0.05, "packing": {"element_size": 0.004, "cube_elements": 1000}}),
    );
    let o = calibrate(&m, &dir.path().join("c.json"));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("fracture_energy: 0.05 J/m^2 is too small"),
        "{e}"
    );
    let smallest: f64 = e
        .split("the smallest that works here is about ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{e}"));
    assert!(smallest > 0.05 && smallest < 100.0, "{smallest}");
}

#[test]
fn calibrate_end_to_end_then_reuse_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let m = material(
        dir.path(),
        json!({"youngs_modulus": 30e9, "poisson_ratio": 0.2, "tensile_strength": 3e6,
               "fracture_energy": 100.0,
               "packing": {"element_size": 0.004, "cube_elements": 1000, "fracture_seeds": 1}}),
    );
    let out = dir.path().join("c.json");
    let o = calibrate(&m, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let c = Calibration::parse(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(
        c.achieved_error.beyond(1.0).is_empty(),
        "{:?}",
        c.achieved_error
    );
    assert!(c.verified.youngs_modulus.is_finite() && c.verified_seed == 2);
    assert!(c.runs.len() >= 6, "{} runs", c.runs.len());
    let cached = std::fs::read_dir(dir.path().join(".dem-cache"))
        .unwrap()
        .count();
    assert_eq!(cached, 1);
    // Again: the cache answers, nothing runs, the same file comes out.
    std::fs::remove_file(&out).unwrap();
    let t = std::time::Instant::now();
    let o = calibrate(&m, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("reusing the cached calibration"),
        "{}",
        stderr(&o)
    );
    assert!(t.elapsed().as_secs_f64() < 5.0);
    assert_eq!(
        Calibration::parse(&std::fs::read_to_string(&out).unwrap()).unwrap(),
        c
    );
}

#[test]
fn a_resolved_case_edited_since_is_refused_at_the_edited_numbers() {
    let case = Case::load(&root().join(SHIPPED_CASE)).unwrap();
    let mut v = serde_json::to_value(&case).unwrap();
    v["material"]["e_mu"] = 1e11.into();
    v["model"]["damage"]["alpha"] = 5.0.into();
    let edited = Case::parse(&v.to_string()).unwrap();
    let paths: Vec<String> = edited.validate().into_iter().map(|e| e.path).collect();
    assert_eq!(paths, ["material.e_mu", "model.damage.alpha"]);
}
