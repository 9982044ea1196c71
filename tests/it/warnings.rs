//! What a run cannot vouch for is said, never passed silently: bonds whose
//! strength the snap-back guard capped (refused above
//! `model.damage.max_capped_fraction`, counted otherwise) and an energy
//! balance off by more than `solver.balance_tolerance`.

use std::path::Path;

use crate::common;

use common::{case, dem_run, write_case};
use dem_run::output::Summary;

/// The small compression case with a fracture energy so small that the
/// snap-back guard caps every bond's law.
fn every_bond_capped() -> serde_json::Value {
    let mut c = case("small/compression_contact.json");
    c["model"]["damage"]["g_fi"] = 1e-12.into();
    assert_eq!(c["model"]["damage"]["snap_back"], "cap_strength");
    c
}

fn args<'a>(cmd: &'a str, case: &'a Path, out: &'a Path) -> Vec<&'a str> {
    let mut a = vec!["--threads", "1", cmd, case.to_str().unwrap()];
    if cmd != "check" {
        a.extend(["--out", out.to_str().unwrap()]);
    }
    if cmd == "run" {
        a.push("--quiet");
    }
    a
}

/// More capped bonds than the case allows: `check` cannot tell (it says
/// so and passes), `prepare` and `run` refuse with the field's path and
/// write nothing.
#[test]
fn more_capped_bonds_than_allowed_are_refused_before_stepping() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_case(dir.path(), "capped.json", &every_bond_capped());
    let check = dem_run(&args("check", &p, dir.path()));
    assert!(check.status.success());
    let note = String::from_utf8_lossy(&check.stdout).to_string()
        + &String::from_utf8_lossy(&check.stderr);
    assert!(
        note.contains("note:") && note.contains("max_capped_fraction"),
        "check says that it cannot tell: {note}"
    );
    for cmd in ["prepare", "run"] {
        let out = dir.path().join(cmd);
        let o = dem_run(&args(cmd, &p, &out));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        assert!(
            err.contains("model.damage.max_capped_fraction"),
            "{cmd}: {err}"
        );
        assert!(!out.exists(), "{cmd} wrote {}", out.display());
    }
}

/// Allowed, the capped bonds are counted on stderr and in the summary.
#[test]
fn allowed_capped_bonds_are_counted_on_stderr_and_in_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = every_bond_capped();
    c["model"]["damage"]["max_capped_fraction"] = 1.0.into();
    c["solver"]["max_steps"] = 200.into();
    let p = write_case(dir.path(), "capped.json", &c);
    let out = dir.path().join("out");
    let o = dem_run(&args("run", &p, &out));
    let err = String::from_utf8_lossy(&o.stderr);
    // The step limit ends it (exit 4); the summary is written.
    assert_eq!(o.status.code(), Some(4), "{err}");
    let s = Summary::read(&out.join("summary.json")).unwrap();
    assert_eq!(s.outcome, "step_limit");
    assert!(s.n_bonds > 1000);
    assert_eq!(s.capped_bonds, s.n_bonds, "every bond is capped");
    let line = format!("{} of {} bonds", s.n_bonds, s.n_bonds);
    assert!(
        err.contains("warning:") && err.contains(&line),
        "stderr counts them: {err}"
    );
    assert!(
        s.warnings.iter().any(|w| w.contains(&line)),
        "{:?}",
        s.warnings
    );
}

/// A balance tolerance below what a run achieves: stderr and the summary
/// say where and how large, the exit code stays 0; with the default
/// tolerance the same run passes the check.
#[test]
fn an_energy_balance_off_is_said_on_stderr_and_in_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = case("small/tension_monotonic.json");
    c["loading"]["path"] = serde_json::json!([{"kind": "strain", "target": 1e-4}]);
    let p = write_case(dir.path(), "default.json", &c);
    let out = dir.path().join("default");
    let o = dem_run(&args("run", &p, &out));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = Summary::read(&out.join("summary.json")).unwrap();
    assert!(s.balance_ok, "{:?}", s.balance);
    assert_eq!(s.balance.rows_over, 0);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let worst = s.balance.worst.expect("rows were checked").error;
    assert!(worst > 0.0 && worst <= 0.01);

    c["solver"]["balance_tolerance"] = (worst / 2.0).into();
    let p = write_case(dir.path(), "tight.json", &c);
    let out = dir.path().join("tight");
    let o = dem_run(&args("run", &p, &out));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let t = Summary::read(&out.join("summary.json")).unwrap();
    assert!(!t.balance_ok);
    assert!(t.balance.rows_over >= 1);
    assert_eq!(t.balance.worst, s.balance.worst, "the same rows");
    assert!(
        err.contains("warning:") && err.contains("solver.balance_tolerance"),
        "{err}"
    );
    assert_eq!(t.warnings.len(), 1);
    assert!(t.warnings[0].contains("solver.balance_tolerance"));
    // Always present in the file, with its fields.
    let raw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(raw["balance_ok"], false);
    assert!(raw["balance"]["first_over"]["row"].is_u64());
}
