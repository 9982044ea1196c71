//! `cargo xtask bench --scenes`: the cost per bond-step of a scene with
//! rigid bodies, a servo and sensors (the three-point bending case) against
//! the platen scene (the tension case), both at 50,000 elements, run in
//! turns (interleaved) in one invocation; the ratio of their medians.

use std::path::Path;

use dem_run::batch::Batch;

use crate::report::{Verdict, table};
use crate::runner::Env;

/// Elements of both scenes.
const ELEMENTS: usize = 50_000;
/// Steps of each run (the runs end on the step limit).
const STEPS: u64 = 600;
/// Runs of each scene, taken in turns.
const REPS: usize = 3;
/// The goal on the ratio (issue 31).
pub const RATIO_GOAL: f64 = 1.3;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs both scenes in turns; the report section's body, the ratio and
/// its verdict.
pub fn scenes(target: &Path) -> Result<(String, f64, Verdict), String> {
    let env = Env::locate();
    let mut batch = Batch::new(target.join("bench").join("scenes"))?;
    let mut scenes = Vec::new();
    for (label, rel) in [
        (
            "three-point bending (rollers, pin, servo, sensors)",
            "cases/three_point_bending.json",
        ),
        ("platen tension", "cases/tension_monotonic.json"),
    ] {
        let mut c = env.case(rel)?;
        c.specimen.packing.elements = ELEMENTS;
        c.solver.max_steps = STEPS;
        c.output.plot = false;
        c.output.plots.clear();
        c.output.vtk = None;
        scenes.push((label, c));
    }
    let mut ns: Vec<Vec<f64>> = vec![Vec::new(); scenes.len()];
    let mut bonds = vec![0usize; scenes.len()];
    for rep in 0..REPS {
        for (k, (label, case)) in scenes.iter().enumerate() {
            let r = batch.run(&format!("scene{k}-rep{rep}"), case);
            let s = r
                .summary()
                .ok_or_else(|| format!("{label}: {}", r.first_error()))?;
            bonds[k] = s.n_bonds;
            ns[k].push(s.step_loop_s * 1e9 / (s.steps as f64 * s.n_bonds as f64));
        }
    }
    let med: Vec<f64> = ns.iter().map(|v| median(v.clone())).collect();
    let ratio = med[0] / med[1];
    let verdict = if ratio <= RATIO_GOAL {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    let rows: Vec<Vec<String>> = (scenes.iter().enumerate())
        .map(|(k, (label, _))| {
            vec![
                label.to_string(),
                bonds[k].to_string(),
                ns[k]
                    .iter()
                    .map(|v| format!("{v:.1}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                format!("{:.1}", med[k]),
            ]
        })
        .collect();
    let body = format!(
        "{} elements each, {STEPS} steps per run, {REPS} runs of each taken in turns, all threads; \
         ns per bond-step = step-loop wall time / (steps x bonds).\n\n{}\n\
         Ratio of the medians, three-point bending over platen: **{ratio:.2}** (goal <= {RATIO_GOAL}: {}).\n",
        ELEMENTS,
        table(
            &["scene", "bonds", "ns per bond-step (runs)", "median"],
            &rows
        ),
        verdict.label()
    );
    Ok((body, ratio, verdict))
}
