//! Scenes of a user's own: boundary conditions, rigid bodies, sensors,
//! drive segments and servos, on the shipped small cases.

use crate::common;

use common::{case, root, run_case, write_case};
use dem_run::output::SeriesTable;

/// The notched beam on two rollers, loaded by a pin under a servo on the
/// crack mouth opening: in the servo segment `cmod_m` never decreases, the
/// load falls below 30 % of its peak, and nothing stops the run early.
#[test]
fn three_point_bending_follows_the_crack_mouth_opening_past_the_peak() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tpb");
    let s = run_case(
        &root().join("cases/small/three_point_bending.json"),
        &out,
        None,
    );
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["balance_ok"], true, "{s}");
    let t = SeriesTable::read(&out.join("series.csv")).unwrap();
    let (load, cmod, segment) = (
        t.column("load_n").unwrap(),
        t.column("cmod_m").unwrap(),
        t.column("segment").unwrap(),
    );
    let peak = s["sensor_peaks"]["load_n"].as_f64().unwrap();
    assert!(peak >= load.iter().cloned().fold(0.0, f64::max), "{peak}");
    let servo: Vec<usize> = (0..segment.len()).filter(|&k| segment[k] == 1.0).collect();
    assert!(
        servo.len() > 20,
        "{} rows in the servo segment",
        servo.len()
    );
    for w in servo.windows(2) {
        assert!(
            cmod[w[1]] >= cmod[w[0]],
            "cmod_m decreases from row {} to {}: {} -> {}",
            w[0],
            w[1],
            cmod[w[0]],
            cmod[w[1]]
        );
    }
    let last = *load.last().unwrap();
    assert!(
        last < 0.3 * peak,
        "the load ends at {last} N, peak {peak} N"
    );
    // The crack grew: the specimen is damaged, the supports carry the load.
    assert!(s["w_damage_j"].as_f64().unwrap() > 0.0);
    let support = s["sensor_peaks"]["support_n"].as_f64().unwrap();
    assert!(
        (support / peak - 0.5).abs() < 0.2,
        "one roller carries {support} N of a {peak} N peak"
    );
    assert!(out.join("load_n_vs_cmod_m.png").exists());
    assert!(out.join("load_n_vs_cmod_m.svg").exists());
    assert!(
        !out.join("stress_strain.png").exists(),
        "no platens, no stress"
    );
}

/// A bar of `size` (m) held at the bottom (every degree of freedom) and
/// driven at the top by `grip` along y, with `gravity`, until `until`.
fn bar(size: [f64; 3], grip: f64, gravity: f64, until: serde_json::Value) -> serde_json::Value {
    let mut c = case("small/elastic_tension.json");
    c["specimen"]["domain"] = serde_json::json!({"kind": "box", "size": size});
    c["loading"] = serde_json::json!({
        "platens": "none",
        "gravity": [0.0, -gravity, 0.0],
        "conditions": [
            {"kind": "fixed", "set": "bottom", "dofs": ["ux", "uy", "uz", "rx", "ry", "rz"]},
            {"kind": "driven", "name": "grip", "set": "top", "dofs": ["uy"]}
        ],
        "path": [{"kind": "drive", "drive": {"grip": [0.0, grip, 0.0]}, "until": until}]
    });
    c["output"] = serde_json::json!({
        "plot": false,
        "sensors": [
            {"kind": "force", "name": "bottom_n", "set": "bottom", "direction": [0.0, 1.0, 0.0]},
            {"kind": "force", "name": "top_n", "set": "top", "direction": [0.0, 1.0, 0.0]},
            {"kind": "displacement", "name": "stretch_m", "from": "gauge_low", "to": "gauge_high", "direction": [0.0, 1.0, 0.0]},
            {"kind": "energy", "name": "work_j", "term": "w_ext"},
            {"kind": "energy", "name": "kinetic_j", "term": "e_kinetic"}
        ]
    });
    c
}

/// Fixed and driven conditions without platens: a bar pulled at the top
/// is held at the bottom by the same force (equilibrium), its energy
/// balance closes, and `stress_pa` is empty.
#[test]
fn a_fixed_and_a_driven_set_pull_a_bar_in_equilibrium() {
    let dir = tempfile::tempdir().unwrap();
    let until = serde_json::json!({"sensor": "stretch_m", "above": 2e-6});
    let p = write_case(
        dir.path(),
        "bar.json",
        &bar([0.03, 0.06, 0.03], 0.02, 0.0, until),
    );
    let out = dir.path().join("bar");
    let s = run_case(&p, &out, None);
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["balance_ok"], true, "{s}");
    let t = SeriesTable::read(&out.join("series.csv")).unwrap();
    let (bottom, top) = (t.column("bottom_n").unwrap(), t.column("top_n").unwrap());
    let stress = t.column("stress_pa").unwrap();
    assert!(
        stress.iter().all(|v| v.is_nan()),
        "no platens: stress_pa is empty"
    );
    let k = bottom.len() - 1;
    assert!(top[k] > 100.0, "the grip pulls: {} N", top[k]);
    assert!(
        (-bottom[k] / top[k] - 1.0).abs() < 0.05,
        "bottom {} N, top {} N",
        bottom[k],
        top[k]
    );
    assert_eq!(t.column("work_j").unwrap(), t.column("w_ext_j").unwrap());
}

/// Gravity: a bar clamped at both ends (the grip driven at zero velocity)
/// settles within 20,000 steps (the step limit ends the run), and its two
/// supports carry its weight.
#[test]
fn gravity_loads_the_supports_with_the_weight() {
    let dir = tempfile::tempdir().unwrap();
    let size = [0.03, 0.06, 0.03];
    let until = serde_json::json!({"sensor": "stretch_m", "above": 1.0});
    let mut c = bar(size, 0.0, 1000.0, until);
    c["solver"]["max_steps"] = serde_json::json!(20000);
    let p = write_case(dir.path(), "sag.json", &c);
    let out = dir.path().join("sag");
    let s = run_to_step_limit(&p, &out);
    assert_eq!(s["outcome"], "step_limit", "{s}");
    assert_eq!(s["balance_ok"], true, "{s}");
    let t = SeriesTable::read(&out.join("series.csv")).unwrap();
    let (bottom, top) = (t.column("bottom_n").unwrap(), t.column("top_n").unwrap());
    let k = bottom.len() - 1;
    let weight = 2400.0 * size.iter().product::<f64>() * 1000.0;
    let carried = bottom[k] + top[k];
    assert!(
        (carried / weight - 1.0).abs() < 0.02,
        "the supports carry {carried} N of a {weight} N weight"
    );
    assert!(bottom[k] > 0.0 && top[k] > 0.0, "{} {}", bottom[k], top[k]);
}

/// Runs `case` into `out`, which must end on `solver.max_steps` (exit
/// 4): its summary.
fn run_to_step_limit(case: &std::path::Path, out: &std::path::Path) -> serde_json::Value {
    let (case, out) = (case.to_str().unwrap(), out.to_str().unwrap());
    let o = common::dem_run(&["run", case, "--out", out, "--quiet"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(4), "{stderr}");
    common::summary(std::path::Path::new(out))
}

/// A shipped small case, run: its summary and series.
fn shipped(name: &str) -> (serde_json::Value, SeriesTable, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let s = run_case(&root().join("cases/small").join(name), &out, None);
    assert_eq!(s["outcome"], "completed", "{name}: {s}");
    assert_eq!(s["balance_ok"], true, "{name}: {s}");
    let t = SeriesTable::read(&out.join("series.csv")).unwrap();
    (s, t, dir)
}

/// The disc between two flat platens splits: the load peaks, the disc
/// opens across the loaded diameter.
#[test]
fn the_brazilian_disc_peaks_and_opens_across_its_loaded_diameter() {
    let (s, t, _dir) = shipped("brazilian.json");
    let peak = s["sensor_peaks"]["load_n"].as_f64().unwrap();
    // Splitting stress 2 P / (pi D t) of the 50 mm x 20 mm disc.
    let splitting = 2.0 * peak / (std::f64::consts::PI * 0.05 * 0.02);
    assert!(
        splitting > 1e6 && splitting < 1e8,
        "splitting stress {splitting} Pa"
    );
    let opening = t.column("opening_m").unwrap();
    let load = t.column("load_n").unwrap();
    let k_peak = (0..load.len())
        .max_by(|a, b| load[*a].total_cmp(&load[*b]))
        .unwrap();
    assert!(k_peak + 1 < load.len(), "the run ends at its peak");
    assert!(
        *opening.last().unwrap() > 2.0 * opening[k_peak],
        "the disc opens past the peak: {} at the peak, {} at the end",
        opening[k_peak],
        opening.last().unwrap()
    );
}

/// The cylinder between frictional platens is shortened to the strain the
/// segment asks, the load growing with it.
#[test]
fn the_cylinder_is_compressed_between_frictional_platens() {
    let (s, t, _dir) = shipped("compression_cylinder.json");
    let strain = t.column("axial_strain").unwrap();
    let load = t.column("load_n").unwrap();
    assert!(*strain.last().unwrap() <= -0.003, "{:?}", strain.last());
    let k = load.len() / 2;
    assert!(
        load[k] > 0.0 && *load.last().unwrap() > load[k],
        "{} {:?}",
        load[k],
        load.last()
    );
    assert!(s["sensor_peaks"]["load_n"].as_f64().unwrap() > 0.0);
    // The platen followed its drive: its displacement over the specimen's
    // height exceeds the gauge strain's magnitude (the ends deform more).
    let platen = t.column("platen_m").unwrap();
    assert!(*platen.last().unwrap() / 0.1 >= 0.9 * -strain.last().unwrap());
}

/// A part read from the repository's own STL (a dog-bone) pulled by the
/// platens breaks in tension.
#[test]
fn the_dog_bone_from_an_stl_breaks_in_tension() {
    let (s, _t, _dir) = shipped("mesh_part.json");
    assert!(s["peak_stress_pa"].as_f64().unwrap() > 1e6, "{s}");
    assert!(s["w_damage_j"].as_f64().unwrap() > 0.0);
}

/// A pressure on the top face of a bar held at the bottom: the support
/// carries pressure x area once the bar has settled (the step limit ends
/// the run).
#[test]
fn a_pressure_on_a_face_is_carried_by_the_support() {
    let dir = tempfile::tempdir().unwrap();
    let until = serde_json::json!({"sensor": "stretch_m", "above": 1.0});
    let mut c = bar([0.03, 0.06, 0.03], 0.0, 0.0, until);
    c["specimen"]["sets"] = serde_json::json!({"named": {
        "top_face": {"kind": "surface", "direction": [0.0, 1.0, 0.0], "angle": 10.0}
    }});
    // The grip is not needed: the pressure loads the top.
    c["loading"]["conditions"][1] = serde_json::json!(
        {"kind": "pressure", "set": "top_face", "pressure": 1.0e6}
    );
    c["loading"]["path"][0]["drive"] = serde_json::json!({"grip": [0.0, 0.0, 0.0]});
    c["loading"]["conditions"].as_array_mut().unwrap().push(
        serde_json::json!({"kind": "driven", "name": "grip", "set": "gauge_high", "dofs": ["ux"]}),
    );
    c["solver"]["max_steps"] = serde_json::json!(20000);
    let p = write_case(dir.path(), "pressed.json", &c);
    let out = dir.path().join("pressed");
    let s = run_to_step_limit(&p, &out);
    assert_eq!(s["balance_ok"], true, "{s}");
    let t = SeriesTable::read(&out.join("series.csv")).unwrap();
    let bottom = *t.column("bottom_n").unwrap().last().unwrap();
    let expected = 1.0e6 * 0.03 * 0.03;
    assert!(
        (bottom / expected - 1.0).abs() < 0.02,
        "the support carries {bottom} N of {expected} N"
    );
}
