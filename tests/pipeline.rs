//! The whole pipeline on the small (~500-element) specimens: case ->
//! specimen -> scene -> run -> outputs, and what the results must show.

mod common;

use common::{case, run_case, slope, write_case};
use dem_run::output::read_series;

/// Elastic tension on the small prism: the slope of the response does not
/// depend on the thread count (bit-identical series), the time-step safety
/// factor or the loading rate, within the error the runs themselves show
/// (the spread between those variants is what the validation report states).
#[test]
fn elastic_slope_is_independent_of_threads_time_step_and_rate() {
    let dir = tempfile::tempdir().unwrap();
    let base = case("small/elastic_tension.json");
    let p = write_case(dir.path(), "base.json", &base);
    let s2 = run_case(&p, &dir.path().join("t2"), Some(2));
    let s1 = run_case(&p, &dir.path().join("t1"), Some(1));
    assert_eq!(
        std::fs::read(dir.path().join("t1/series.csv")).unwrap(),
        std::fs::read(dir.path().join("t2/series.csv")).unwrap(),
        "series.csv differs between 1 and 2 threads"
    );
    assert_eq!(s1["e_initial_pa"], s2["e_initial_pa"]);
    assert_eq!(
        s2["law_evaluations"], 0,
        "an elastic scene evaluates no damage law"
    );
    assert_eq!(s2["components"], serde_json::json!(["elastic"]));

    let mut dt = base.clone();
    dt["solver"]["time_step_safety"] = 0.15.into();
    let s_dt = run_case(
        &write_case(dir.path(), "dt.json", &dt),
        &dir.path().join("dt"),
        None,
    );
    let mut rate = base.clone();
    rate["loading"]["strain_rate"] =
        (base["loading"]["strain_rate"].as_f64().unwrap() / 2.0).into();
    let s_rate = run_case(
        &write_case(dir.path(), "rate.json", &rate),
        &dir.path().join("rate"),
        None,
    );

    let e = s2["e_initial_pa"].as_f64().unwrap();
    // Linear: the slope over the first half and over the whole path agree.
    let rows = read_series(&dir.path().join("t2/series.csv")).unwrap();
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.strain > 0.0)
        .map(|r| (r.strain, r.stress_pa))
        .collect();
    let (first, all) = (slope(&pts[..pts.len() / 2]), slope(&pts));
    assert!(
        ((first - all) / all).abs() < 0.02,
        "not linear: {first:e} vs {all:e}"
    );
    for (name, s) in [("half time step", &s_dt), ("half rate", &s_rate)] {
        let v = s["e_initial_pa"].as_f64().unwrap();
        assert!(((v - e) / e).abs() < 0.01, "{name}: slope {v:e} vs {e:e}");
    }
    // A notched prism of this lattice reads tens of GPa (paper: E_M 37.9 GPa).
    assert!((2e10..8e10).contains(&e), "initial slope {e:e} Pa");
    for s in [&s1, &s2, &s_dt, &s_rate] {
        assert!(s["max_balance_error"].as_f64().unwrap() < 0.01);
    }
}

/// A short cyclic path on the small prism: tension past the peak, then
/// compression to -f_t, then back to zero strain. The compressive slope after
/// tensile damage is close to the initial one (unilateral effect, eq. 9-10),
/// while the tensile reloading is much softer (damage).
#[test]
fn cyclic_shows_the_unilateral_effect() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = case("small/cyclic_tc.json");
    c["loading"]["path"] = serde_json::json!([
        {"kind": "strain", "target": 3.5e-4},
        {"kind": "stress_over_peak", "target": -1.0},
        {"kind": "strain", "target": 0.0}
    ]);
    let p = write_case(dir.path(), "cyclic.json", &c);
    let s = run_case(&p, &dir.path().join("out"), None);
    let rows = read_series(&dir.path().join("out/series.csv")).unwrap();
    let peak = s["peak_stress_pa"].as_f64().unwrap();
    let e0 = s["e_initial_pa"].as_f64().unwrap();
    assert!(s["law_evaluations"].as_u64().unwrap() > 0);
    assert!(s["max_balance_error"].as_f64().unwrap() < 0.01, "{s}");
    let damage = rows.last().unwrap().damage_mean;
    assert!(damage > 0.01, "mean damage {damage}");
    // Compressive slope: the unloading branch (segment 1) between -0.2 and -0.8 f_t.
    let comp: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.segment == 1 && r.stress_pa < -0.2 * peak && r.stress_pa > -0.8 * peak)
        .map(|r| (r.strain, r.stress_pa))
        .collect();
    // Tensile unloading slope: segment 1 between 0.8 and 0.2 of the stress
    // at the start of unloading.
    let s_start = rows.iter().find(|r| r.segment == 1).unwrap().stress_pa;
    let tens: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.segment == 1 && r.stress_pa < 0.8 * s_start && r.stress_pa > 0.2 * s_start)
        .map(|r| (r.strain, r.stress_pa))
        .collect();
    assert!(
        comp.len() > 5 && tens.len() > 5,
        "{} and {} rows",
        comp.len(),
        tens.len()
    );
    let (k_comp, k_tens) = (slope(&comp), slope(&tens));
    let unilateral = k_comp / e0;
    assert!(
        (0.85..1.4).contains(&unilateral),
        "compressive slope / initial = {unilateral}"
    );
    assert!(
        k_tens / e0 < 0.8,
        "tensile unloading slope / initial = {}",
        k_tens / e0
    );
    // No prestress: no inelastic strain at zero stress (the return to zero
    // strain ends near zero stress).
    let last = rows.last().unwrap();
    assert!(
        last.stress_pa.abs() < 0.1 * peak,
        "stress at zero strain {}",
        last.stress_pa
    );
}
