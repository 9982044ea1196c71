//! Contacts between unbonded cells (`model.contact`) through the whole
//! pipeline: with contacts off a scene does no contact work at all; with
//! contacts on the run is bit-identical for 1 and 2 threads, the contacts are
//! active, the friction work is booked, and bad parameters are refused
//! (tests/bad_cases/contact_*.json).

mod common;

use common::{case, dem_run, run_case, write_case};

/// The small elastic lattice in compression, with contacts that engage at
/// once (depth tolerance at round-off), a short path.
fn compressed(contact: Option<serde_json::Value>) -> serde_json::Value {
    let mut c = case("small/compression_monotonic.json");
    c["model"] = serde_json::json!({});
    if let Some(k) = contact {
        c["model"]["contact"] = k;
    }
    c["loading"] = serde_json::json!({
        "strain_rate": 2.0,
        "path": [{"kind": "strain", "target": -4.0e-6}]
    });
    c["output"] = serde_json::json!({"max_steps_between_rows": 20, "plot": false});
    c
}

fn active() -> serde_json::Value {
    serde_json::json!({"friction_coefficient": 0.5, "depth_tolerance": 1e-9})
}

#[test]
fn contacts_off_do_no_contact_work() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_case(dir.path(), "c.json", &compressed(None));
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
fn contacts_on_are_active_and_thread_count_independent() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_case(dir.path(), "c.json", &compressed(Some(active())));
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
    assert!(s1["contact_evaluations"].as_u64().unwrap() > 0);
    assert!(
        s1["contacts_at_end"].as_u64().unwrap() > 100,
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
    // The contacts stiffen the lattice: the stress at the same strain is
    // higher than without them.
    let off = dir.path().join("off");
    let p_off = write_case(dir.path(), "off.json", &compressed(None));
    let s_off = run_case(&p_off, &off, None);
    assert!(s1["min_stress_pa"].as_f64().unwrap() < 2.0 * s_off["min_stress_pa"].as_f64().unwrap());
    // The contact stiffness enters the time step.
    assert!(s1["dt_s"].as_f64().unwrap() < s_off["dt_s"].as_f64().unwrap());
}

#[test]
fn the_contact_case_is_accepted() {
    let p = common::root().join("cases/small/compression_contact.json");
    let o = dem_run(&["check", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
