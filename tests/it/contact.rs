//! Contacts between unbonded cells (`model.contact`) through the whole
//! pipeline: with contacts off a scene does no contact work at all; with
//! contacts on (sphere geometry, the default) the run is bit-identical for 1
//! and 2 threads, the contacts are active, the friction work is booked, the
//! energy balance closes (the sphere contacts are conservative), the small
//! compression case with damage, closure and contacts runs to its end, and
//! bad parameters are refused (tests/bad_cases/contact_*.json). The
//! checkpoint variant is in tests/it/checkpoint.rs.

use crate::common;

use common::{case, dem_run, run_case, write_case};

/// The small elastic lattice in compression to `target` at strain rate
/// `rate`, with or without contacts.
fn compressed(contact: Option<serde_json::Value>, target: f64, rate: f64) -> serde_json::Value {
    let mut c = case("small/compression_monotonic.json");
    c["model"] = serde_json::json!({});
    if let Some(k) = contact {
        c["model"]["contact"] = k;
    }
    c["loading"] = serde_json::json!({
        "strain_rate": rate,
        "path": [{"kind": "strain", "target": target}]
    });
    c["output"] = serde_json::json!({"max_steps_between_rows": 50, "plot": false});
    c
}

/// Contacts that engage as soon as two spheres touch, with friction.
fn active() -> serde_json::Value {
    serde_json::json!({"friction_coefficient": 0.5, "depth_tolerance": 1e-9})
}

/// `(strain, stress, balance_error, w_friction)` of every row of series.csv.
fn series(out: &std::path::Path) -> Vec<[f64; 4]> {
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (s, t, b, w) = (
        col("strain"),
        col("stress_pa"),
        col("balance_error"),
        col("w_friction_j"),
    );
    lines
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect();
            [v[s], v[t], v[b], v[w]]
        })
        .collect()
}

/// The stress at gauge strain `e` (linear between rows; the strain decreases).
fn stress_at(rows: &[[f64; 4]], e: f64) -> f64 {
    let k = rows.iter().position(|r| r[0] <= e).expect("strain reached");
    let (a, b) = (rows[k - 1], rows[k]);
    a[1] + (e - a[0]) / (b[0] - a[0]) * (b[1] - a[1])
}

#[test]
fn contacts_off_do_no_contact_work() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_case(dir.path(), "c.json", &compressed(None, -4e-6, 2.0));
    let s = run_case(&p, &dir.path().join("out"), None);
    assert_eq!(s["contact_evaluations"], 0);
    assert_eq!(s["contacts_at_end"], 0);
    assert!(
        !s["components"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c == "contact")
    );
}

#[test]
fn contacts_on_are_active_conservative_and_thread_count_independent() {
    let dir = tempfile::tempdir().unwrap();
    let (target, rate) = (-3e-3, 10.0);
    let p = write_case(
        dir.path(),
        "c.json",
        &compressed(Some(active()), target, rate),
    );
    let (a, b) = (dir.path().join("t1"), dir.path().join("t2"));
    let s1 = run_case(&p, &a, Some(1));
    let s2 = run_case(&p, &b, Some(2));
    assert!(
        s1["components"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c == "contact")
    );
    assert_eq!(s1["outcome"], "completed");
    assert!(s1["contact_evaluations"].as_u64().unwrap() > 0);
    assert!(
        s1["contacts_at_end"].as_u64().unwrap() >= 10,
        "the compressed lattice's unbonded neighbours press on each other: {}",
        s1["contacts_at_end"]
    );
    assert_eq!(
        std::fs::read(a.join("series.csv")).unwrap(),
        std::fs::read(b.join("series.csv")).unwrap(),
        "1 and 2 threads differ"
    );
    for k in ["steps", "contact_evaluations", "contacts_at_end", "dt_s"] {
        assert_eq!(s1[k], s2[k], "{k}");
    }
    let on = series(&a);
    assert!(
        on.last().unwrap()[3] > 0.0,
        "the contacts slipped: friction work booked"
    );
    // Conservative contacts: the balance closes as well as without them.
    let off_dir = dir.path().join("off");
    let p_off = write_case(dir.path(), "off.json", &compressed(None, target, rate));
    let s_off = run_case(&p_off, &off_dir, None);
    let off = series(&off_dir);
    let worst = |rows: &[[f64; 4]]| {
        rows.iter()
            .filter(|r| r[0] < -2e-4)
            .map(|r| r[2].abs())
            .fold(0.0, f64::max)
    };
    assert!(
        worst(&on) < 1e-3 && worst(&on) < 10.0 * worst(&off).max(1e-5),
        "balance error with contacts {} (without {})",
        worst(&on),
        worst(&off)
    );
    assert!(s1["max_balance_error"].as_f64().unwrap() < 1e-2);
    // The sphere contacts engage late (unbonded neighbours' spheres have a
    // gap) and stiffen the lattice a little.
    let ratio = stress_at(&on, 0.9 * target) / stress_at(&off, 0.9 * target);
    assert!(ratio > 1.0 && ratio < 1.1, "stress ratio {ratio}");
    // The contact stiffness enters the time step.
    assert!(s1["dt_s"].as_f64().unwrap() < s_off["dt_s"].as_f64().unwrap());
}

/// cases/small/compression_contact.json (damage, closure and contacts with
/// their defaults: spheres, broken bonds left to the closure) runs to its
/// end with the energy balance closed at every sample.
#[test]
fn the_compression_case_with_damage_closure_and_contacts_runs_to_its_end() {
    let dir = tempfile::tempdir().unwrap();
    let p = common::root().join("cases/small/compression_contact.json");
    let out = dir.path().join("out");
    let s = run_case(&p, &out, None);
    assert_eq!(s["outcome"], "completed");
    assert!(s["contact_evaluations"].as_u64().unwrap() > 0);
    assert!(s["w_damage_j"].as_f64().unwrap() > 0.0);
    let rows = series(&out);
    assert!(
        rows.last().unwrap()[0] <= -0.004 * 0.999,
        "to the target strain"
    );
    for r in &rows {
        assert!(
            r[2].abs() < 1e-2,
            "balance error {} at strain {}",
            r[2],
            r[0]
        );
    }
}

#[test]
fn the_contact_case_is_accepted() {
    let p = common::root().join("cases/small/compression_contact.json");
    let o = dem_run(&["check", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
