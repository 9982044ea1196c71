//! The paper's prestress (docs/model.md section 5) on the small prism, two
//! tension-compression cycles, against the same path without prestress:
//! the equilibrated prestressed lattice starts undamaged and as stiff, and
//! unloads to a permanent strain where the unprestressed one has none.

use crate::common;

use common::{case, run_case, slope, write_case};
use dem_run::output::read_series;

/// The strain where segment `seg` (an unloading) crosses zero stress, over
/// the strain at its start (the reversal).
fn zero_stress_share(rows: &[dem_solver::Sample], seg: usize) -> f64 {
    let u: Vec<_> = rows.iter().filter(|r| r.segment == seg).collect();
    let reversal = u[0].strain;
    let w = (u.windows(2))
        .find(|w| w[0].stress_pa > 0.0 && w[1].stress_pa <= 0.0)
        .expect("the unloading crosses zero stress");
    let (a, b) = (w[0], w[1]);
    let zero = a.strain + (b.strain - a.strain) * a.stress_pa / (a.stress_pa - b.stress_pa);
    zero / reversal
}

#[test]
fn prestress_gives_inelastic_strain_without_damaging_the_virgin_lattice() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = case("small/cyclic_tc_prestress.json");
    c["loading"]["path"] = serde_json::json!([
        {"kind": "strain", "target": 1.2e-4},
        {"kind": "stress_over_peak", "target": -1.0},
        {"kind": "strain", "target": 2.0e-4},
        {"kind": "stress_over_peak", "target": -1.0}
    ]);
    c["output"]["plot"] = false.into();
    let mut plain = c.clone();
    plain["specimen"]["packing"]["interpenetration"] = 0.0.into();
    plain["model"].as_object_mut().unwrap().remove("prestress");
    let mut runs = Vec::new();
    for (name, case) in [("prestress", &c), ("plain", &plain)] {
        let p = write_case(dir.path(), &format!("{name}.json"), case);
        let out = dir.path().join(name);
        let s = run_case(&p, &out, None);
        assert_eq!(s["outcome"], "completed", "{name}: {s}");
        assert_eq!(s["balance_ok"], true, "{name}: {s}");
        runs.push((s, read_series(&out.join("series.csv")).unwrap()));
    }
    let ((s, rows), (_, rows0)) = (&runs[0], &runs[1]);
    // A real prestress (MPa), and not a bond damaged by it.
    assert!(s["mean_prestress_pa"].as_f64().unwrap() > 1e6, "{s}");
    assert_eq!(rows[0].damage_mean, 0.0);
    let warnings = s["warnings"].as_array().unwrap();
    assert!(
        !warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("prestress damaged")),
        "{warnings:?}"
    );
    // As stiff as without prestress (the initial slope, 0.1-0.6 eps_eI).
    let initial = |rows: &[dem_solver::Sample]| {
        let pts: Vec<(f64, f64)> = (rows.iter())
            .filter(|r| r.segment == 0 && r.strain >= 7.2e-6 && r.strain <= 4.3e-5)
            .map(|r| (r.strain, r.stress_pa))
            .collect();
        slope(&pts)
    };
    let (k, k0) = (initial(rows), initial(rows0));
    assert!((k / k0 - 1.0).abs() < 0.03, "initial slope {k:e} vs {k0:e}");
    // The second unloading (from past the peak): a permanent strain with
    // prestress (measured 0.069 of the reversal strain), none without.
    let (share, share0) = (zero_stress_share(rows, 3), zero_stress_share(rows0, 3));
    assert!(
        share > 0.04,
        "with prestress: zero-stress strain / reversal = {share}"
    );
    assert!(share0.abs() < 0.02, "without: {share0}");
}
