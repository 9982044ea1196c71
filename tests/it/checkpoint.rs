//! Checkpoint and resume: a run killed in the middle and resumed writes the
//! same series.csv, bit for bit, as an uninterrupted run; corrupt or
//! mismatched checkpoints are refused with a message.

use crate::common;

use std::process::Command;
use std::time::Duration;

use common::{case, dem_run, run_case, summary, write_case};

fn resumable_case() -> serde_json::Value {
    let mut c = case("small/cyclic_tc.json");
    c["loading"]["path"] = serde_json::json!([
        {"kind": "strain", "target": 3.0e-4},
        {"kind": "stress_over_peak", "target": -1.0},
        {"kind": "strain", "target": 4.0e-4}
    ]);
    c["output"] = serde_json::json!({"max_steps_between_rows": 200});
    c
}

#[test]
fn a_killed_run_resumes_to_the_same_series_bit_for_bit() {
    kill_and_resume(
        &resumable_case(),
        6000,
        &[
            "steps",
            "peak_stress_pa",
            "rows",
            "w_damage_j",
            "law_evaluations",
            "past_onset_bond_steps",
            "max_past_onset_bonds",
        ],
    );
}

/// A prestressed run (`damage_from: equilibrium`): the damage reference
/// comes back from the checkpoint's reference positions, bit for bit.
#[test]
fn a_killed_prestressed_run_resumes_to_the_same_series_bit_for_bit() {
    let mut c = case("small/cyclic_tc_prestress.json");
    c["loading"]["path"] = serde_json::json!([
        {"kind": "strain", "target": 2.0e-4},
        {"kind": "stress_over_peak", "target": -1.0},
        {"kind": "strain", "target": 4.5e-4},
        {"kind": "stress_over_peak", "target": -1.0}
    ]);
    c["output"] = serde_json::json!({"max_steps_between_rows": 200, "plot": false});
    let (a, _) = kill_and_resume(
        &c,
        6000,
        &["steps", "rows", "w_damage_j", "mean_prestress_pa"],
    );
    assert!(a["w_damage_j"].as_f64().unwrap() > 0.0);
}

/// With contacts on (spheres, friction: the friction history is in the
/// checkpoint): the elastic lattice compressed until its unbonded
/// neighbours press on each other.
#[test]
fn a_killed_run_with_contacts_resumes_to_the_same_series_bit_for_bit() {
    let mut c = case("small/compression_monotonic.json");
    c["model"] = serde_json::json!({
        "contact": {"friction_coefficient": 0.5, "depth_tolerance": 1e-9}
    });
    c["loading"] = serde_json::json!({
        "strain_rate": 2.0,
        "path": [{"kind": "strain", "target": -3.0e-3}]
    });
    c["output"] = serde_json::json!({"max_steps_between_rows": 100, "plot": false});
    let (a, _) = kill_and_resume(
        &c,
        6000,
        &[
            "steps",
            "min_stress_pa",
            "rows",
            "contact_evaluations",
            "contacts_at_end",
        ],
    );
    assert!(a["contacts_at_end"].as_u64().unwrap() > 0);
}

/// A scene with rigid bodies (their motion, contact lists and slips), a
/// servo (its target) and sensor peaks: all in the checkpoint. The small
/// three-point bending case up to just past its peak.
#[test]
fn a_killed_three_point_bending_run_resumes_to_the_same_series_bit_for_bit() {
    let mut c = case("small/three_point_bending.json");
    c["loading"]["path"][1]["until"] = serde_json::json!({"sensor": "cmod_m", "above": 3e-5});
    c["output"]["plots"] = serde_json::json!([]);
    let (a, _) = kill_and_resume(&c, 5000, &["steps", "rows", "sensor_peaks", "w_damage_j"]);
    assert!(a["sensor_peaks"]["load_n"].as_f64().unwrap() > 0.0);
}

/// Runs `case` uninterrupted (at least `min_steps` steps), then again with
/// checkpoints every tenth of the run, kills it (`kill -9`) after the third
/// checkpoint, resumes it and asserts that the series is the same bit for
/// bit and the summaries agree on `keys`. Returns both summaries.
fn kill_and_resume(
    case: &serde_json::Value,
    min_steps: u64,
    keys: &[&str],
) -> (serde_json::Value, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let p = write_case(dir.path(), "c.json", case);
    // The uninterrupted reference.
    let reference = dir.path().join("reference");
    run_case(&p, &reference, None);
    let steps = summary(&reference)["steps"].as_u64().unwrap();
    assert!(
        steps > min_steps,
        "{steps} steps: too short to kill in the middle"
    );

    // Checkpoints every ~1/10 of the run; kill -9 after the third.
    let out = dir.path().join("killed");
    let every = (steps / 10).to_string();
    let mut child = Command::new(env!("CARGO_BIN_EXE_dem-run"))
        .args([
            "run",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .args(["--checkpoint-every", &every])
        .spawn()
        .unwrap();
    let ck = out.join("checkpoint.bin");
    let mut seen = 0;
    let mut last = None;
    for _ in 0..2000 {
        if let Ok(m) = std::fs::metadata(&ck) {
            let t = m.modified().unwrap();
            if last != Some(t) {
                last = Some(t);
                seen += 1;
            }
            if seen >= 3 {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(seen >= 1, "no checkpoint was written");
    assert!(
        !out.join("summary.json").exists(),
        "the run ended before it was killed: the test proves nothing"
    );
    let o = dem_run(&["resume", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(out.join("series.csv")).unwrap(),
        std::fs::read(reference.join("series.csv")).unwrap(),
        "the resumed series differs from the uninterrupted one"
    );
    let (a, b) = (summary(&out), summary(&reference));
    for k in keys {
        assert_eq!(a[*k], b[*k], "{k}");
    }
    (a, b)
}

#[test]
fn corrupt_and_mismatched_checkpoints_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = resumable_case();
    c["loading"]["path"] = serde_json::json!([{"kind": "strain", "target": 1.0e-4}]);
    let p = write_case(dir.path(), "c.json", &c);
    let out = dir.path().join("out");
    let o = dem_run(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--checkpoint-every",
        "100",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ck = out.join("checkpoint.bin");
    let good = std::fs::read(&ck).unwrap();
    let refuse = |bytes: &[u8], why: &str| {
        std::fs::write(&ck, bytes).unwrap();
        let o = dem_run(&["resume", out.to_str().unwrap(), "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{why}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(why), "expected {why:?} in {err}");
    };
    let mut flipped = good.clone();
    let k = good.len() / 2;
    flipped[k] ^= 0x40;
    refuse(&flipped, "checksum mismatch");
    refuse(&good[..good.len() - 7], "truncated");
    let mut version = good.clone();
    version[8] = 99;
    refuse(&version, "version 99");
    // Version 2: before the contact history kept each contact's pair of
    // faces (the payload would not decode).
    version[8] = 2;
    refuse(&version, "version 2, written by an older dem-run");
    // Version 3: the bond histories in the specimen's order, not the
    // scene's (the payload would decode, into the wrong bonds).
    version[8] = 3;
    refuse(&version, "version 3, written by an older dem-run");
    refuse(b"{\"not\": \"a checkpoint\"}", "not a dem-run checkpoint");
    // A series.csv shorter than the checkpoint says: mismatched directory.
    std::fs::write(&ck, &good).unwrap();
    std::fs::write(out.join("series.csv"), "step\n").unwrap();
    let o = dem_run(&["resume", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fewer than"));
    // No checkpoint at all.
    let o = dem_run(&["resume", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}
