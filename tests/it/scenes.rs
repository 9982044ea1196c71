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
    let mut c = case("small/three_point_bending.json");
    c["output"]["sensors"].as_array_mut().unwrap().push(serde_json::json!(
        {"kind": "body_moment", "name": "pin_moment_nm", "body": "pin", "direction": [0.0, 0.0, 1.0]}
    ));
    c["output"]["sensors"].as_array_mut().unwrap().push(serde_json::json!(
        {"kind": "stress", "name": "shear_pa", "point": [0.05, 0.0, 0.0], "normal": [1.0, 0.0, 0.0], "direction": [0.0, 1.0, 0.0]}
    ));
    let p = write_case(dir.path(), "tpb.json", &c);
    let s = run_case(&p, &out, None);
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
    // Frictionless contacts push along the normals of the pin's surface,
    // through its axis: no moment about it.
    let moment = t.column("pin_moment_nm").unwrap();
    let worst = moment.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(worst <= 1e-9 * peak * 0.006, "pin moment {worst} N m");
    // Between a roller and the pin the section carries the roller's
    // reaction as shear (less the bodies' contacts on the far side).
    let at_peak = (0..load.len())
        .max_by(|a, b| load[*a].total_cmp(&load[*b]))
        .unwrap();
    let shear = t.column("shear_pa").unwrap()[at_peak] * 0.04 * 0.02;
    let reaction = t.column("support_n").unwrap()[at_peak];
    assert!(
        (shear + reaction).abs() < 0.05 * reaction,
        "section shear force {shear} N, roller reaction {reaction} N"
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
            {"kind": "energy", "name": "kinetic_j", "term": "e_kinetic"},
            {"kind": "stress", "name": "mid_sigma_pa", "point": [0.0, 0.5 * size[1], 0.0], "normal": [0.0, 1.0, 0.0]},
            {"kind": "stress", "name": "mid_tau_pa", "point": [0.0, 0.5 * size[1], 0.0], "normal": [0.0, 2.0, 0.0], "direction": [1.0, 0.0, 0.0]}
        ]
    });
    c
}

/// Fixed and driven conditions without platens: a bar pulled at the top
/// is held at the bottom by the same force (equilibrium), its energy
/// balance closes, and `stress_pa` is empty. The mid-height section
/// carries the grip's force over the bar's cross-section, in tension and
/// without shear.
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
    let (sigma, tau) = (
        t.column("mid_sigma_pa").unwrap()[k],
        t.column("mid_tau_pa").unwrap()[k],
    );
    let nominal = top[k] / (0.03 * 0.03);
    assert!(
        (sigma / nominal - 1.0).abs() < 0.02,
        "mid-height stress {sigma} Pa, grip force over the section {nominal} Pa"
    );
    assert!(
        tau.abs() < 0.02 * sigma,
        "shear {tau} Pa, normal {sigma} Pa"
    );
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

/// The bar of `small/tension_monotonic.json` held at its bottom set and
/// pulled at its top set by conditions (no platens) until it softens, the
/// specimen and every vector of the scene rotated by `angle` degrees about
/// `axis`: the series of its pull force.
fn rotated_pull(axis: [f64; 3], angle: f64) -> Vec<f64> {
    let q = glam::DQuat::from_axis_angle(
        glam::DVec3::from_array(axis).normalize(),
        angle.to_radians(),
    );
    let along = |v: [f64; 3]| (q * glam::DVec3::from_array(v)).to_array();
    let mut c = case("small/tension_monotonic.json");
    c["specimen"]["rotation"] = serde_json::json!({"axis": axis, "angle": angle});
    // Viscous damping: local (Cundall) damping acts per world component,
    // so it does depend on the orientation.
    c["solver"]["damping"] = serde_json::json!({"kind": "viscous", "ratio": 0.1});

    c["loading"] = serde_json::json!({
        "platens": "none",
        "conditions": [
            {"kind": "fixed", "set": "bottom", "dofs": ["ux", "uy", "uz", "rx", "ry", "rz"]},
            {"kind": "driven", "name": "grip", "set": "top"}
        ],
        "path": [{"kind": "drive", "drive": {"grip": along([0.0, 0.025, 0.0])},
                  "until": {"sensor": "pull_n", "softening": 0.3}}]
    });
    c["output"] = serde_json::json!({
        "plot": false,
        "strain_increment": 1.0,
        "max_steps_between_rows": 200,
        "sensors": [
            {"kind": "force", "name": "pull_n", "set": "top", "direction": along([0.0, 1.0, 0.0])}
        ]
    });
    let dir = tempfile::tempdir().unwrap();
    let p = write_case(dir.path(), "pull.json", &c);
    let out = dir.path().join("pull");
    let s = run_case(&p, &out, None);
    assert_eq!(s["outcome"], "completed", "{s}");
    SeriesTable::read(&out.join("series.csv"))
        .unwrap()
        .column("pull_n")
        .unwrap()
}

/// No fixed axis: the same pull rotated by 90 degrees about x and by an
/// arbitrary rotation. Before the peak the force agrees within 1e-9 of the
/// peak (measured: 7.6e-12 and 5.2e-11); over the whole path within 2 %
/// (relative L2; measured 1.3e-11 and 2.4e-10, but the softening branch
/// may amplify round-off). Not bit for bit, even for the 90-degree turn:
/// the rotated coordinates are a permutation, but the sums of the
/// kinematics then add them in another order. The beams' reference `y0`
/// comes from the elements' own axes: taken from the world's, the twist
/// made the arbitrary rotation differ by 1.1e-7. With viscous damping: the
/// default local damping is per world component. (The built-in `strain`
/// columns measure along the world axes: a rotated specimen is measured by
/// its sensors.)
#[test]
fn a_rotated_scene_gives_the_same_curve() {
    let base = rotated_pull([1.0, 0.0, 0.0], 0.0);
    let peak_row = (0..base.len())
        .max_by(|a, b| base[*a].total_cmp(&base[*b]))
        .unwrap();
    let peak = base[peak_row];
    assert!(
        peak > 0.0 && peak_row > 5 && peak_row + 2 < base.len(),
        "peak {peak} at row {peak_row} of {}",
        base.len()
    );
    for (axis, angle) in [([1.0, 0.0, 0.0], 90.0), ([0.3, -0.5, 0.8], 37.0)] {
        let turned = rotated_pull(axis, angle);
        let pre = (0..peak_row)
            .map(|k| (turned[k] - base[k]).abs() / peak)
            .fold(0.0, f64::max);
        assert!(
            pre <= 1e-9,
            "rotated {angle} about {axis:?}: pre-peak off by {pre:e} of the peak"
        );
        let n = base.len().min(turned.len());
        let diff: f64 = (0..n).map(|k| (turned[k] - base[k]).powi(2)).sum();
        let norm: f64 = (0..n).map(|k| base[k].powi(2)).sum();
        let l2 = (diff / norm).sqrt();
        println!(
            "rotated {angle} about {axis:?}: pre-peak {pre:.2e} of the peak, path L2 {l2:.2e}, rows {} vs {}",
            turned.len(),
            base.len()
        );
        assert!(
            l2 <= 0.02,
            "rotated {angle} about {axis:?}: path off by {l2} (relative L2)"
        );
    }
}
