//! Check 5: error against run time. For the tension and the cyclic cases: a
//! reference at the finest settings of the sweep, then one setting at a
//! time away from the nominal case (element count, time-step safety factor,
//! loading rate, solver mode), each with its run time and its error against
//! the reference.

use std::fmt::Write as _;

use serde_json::{Value, json};

use crate::analysis::{monotone_l2, path_l2, rel, sig};
use crate::cyclic::truncate_cycles;
use crate::figures::{self, Panel, Series, Style};
use crate::report::{Report, Verdict, table};
use crate::runner::{Run, Runner, num, set};
use plotters::prelude::SeriesLabelPosition;

/// What the sweep runs.
pub struct SweepPlan {
    /// Element counts of the tension sweep (the largest is the reference's).
    pub tension_elements: Vec<usize>,
    /// Element counts of the cyclic sweep.
    pub cyclic_elements: Vec<usize>,
    /// Nominal element count of the tension sweep.
    pub tension_nominal: usize,
    /// Nominal element count of the cyclic sweep.
    pub cyclic_nominal: usize,
    /// Time-step safety factors (the smallest is the reference's).
    pub safety: Vec<f64>,
    /// Loading rates, 1/s (the smallest is the reference's).
    pub rates: Vec<f64>,
    /// Cycles of the cyclic path (`None`: the whole path).
    pub cyclic_cycles: Option<usize>,
    /// Where the base cases are.
    pub cases: &'static str,
    /// A sentence on the size of this sweep, for the report.
    pub note: &'static str,
}

/// A solver mode of the sweep: a label and the case edits that select it.
/// Adding a mode is one entry here; a mode dem-run does not know yet (the
/// case is refused with exit 2 for an unknown field) is reported as skipped.
pub fn modes() -> Vec<(&'static str, Vec<(&'static str, Value)>)> {
    vec![
        ("explicit dynamic (default)", vec![]),
        ("quasi-static", vec![("solver.mode", json!("quasi_static"))]),
    ]
}

#[derive(Clone, Copy)]
struct Settings {
    elements: usize,
    safety: f64,
    rate: f64,
}

fn variant(base: &Value, s: Settings, edits: &[(&str, Value)]) -> Value {
    let mut c = base.clone();
    set(&mut c, "specimen.packing.elements", json!(s.elements));
    set(&mut c, "solver.time_step_safety", json!(s.safety));
    set(&mut c, "loading.strain_rate", json!(s.rate));
    set(&mut c, "output.plot", json!(false));
    for (p, v) in edits {
        set(&mut c, p, v.clone());
    }
    c
}

struct Point {
    axis: &'static str,
    setting: String,
    run: Run,
    l2: f64,
    peak: f64,
    energy: f64,
    note: String,
}

/// Errors of a run against the reference: (L2 of the curve, peak stress,
/// damage dissipation), relative; NaN when the run did not complete.
pub fn errors(kind: &str, run: &Run, reference: &Run) -> (f64, f64, f64) {
    if !run.ok() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let l2 = if kind == "tension" {
        monotone_l2(&run.series, &reference.series)
    } else {
        path_l2(&run.series, &reference.series)
    };
    (
        l2,
        rel(run.s("peak_stress_pa"), reference.s("peak_stress_pa")),
        rel(run.s("w_damage_j"), reference.s("w_damage_j")),
    )
}

/// Check 5.
pub fn run(runner: &mut Runner, report: &mut Report, plan: &SweepPlan) {
    let mut body = String::new();
    let _ = writeln!(
        body,
        "For each case: a reference at the finest settings of the sweep (most elements, smallest time-step \
         safety factor, slowest loading), then the nominal case and one setting at a time away from it. \
         Errors against the reference: **L2**, the relative L2 norm of the stress difference (tension: on \
         400 strains from 0 to the smaller of the two final strains, each curve made a function of strain by \
         its running maximum; cyclic: segment by segment, each segment's stress taken as a function of the \
         strain travelled in it normalised to [0, 1], 101 points, segments weighted by the reference's \
         strain travel, a segment not reached counting as zero stress, so that the reversal points do not \
         shift the comparison); **peak**, the relative error of the peak tensile stress; **energy**, that of \
         the damage dissipation at the end of the path. Run time = `runtime_s` of summary.json (the \
         specimens are prepared beforehand, so it is loading of the specimen + the step loop). A different \
         element count is a different packing: its error includes the scatter between packings, which does \
         not vanish with refinement.\n"
    );
    if !plan.note.is_empty() {
        let _ = writeln!(body, "{}\n", plan.note);
    }
    let mut fails_to_note = Vec::new();
    for (kind, file, elements, nominal) in [
        (
            "tension",
            "tension_monotonic",
            &plan.tension_elements,
            plan.tension_nominal,
        ),
        (
            "cyclic",
            "cyclic_tc",
            &plan.cyclic_elements,
            plan.cyclic_nominal,
        ),
    ] {
        let mut base = match runner.case(&format!("{}/{file}.json", plan.cases)) {
            Ok(c) => c,
            Err(e) => {
                report.check("5", kind, e, String::new(), Verdict::Fail);
                continue;
            }
        };
        if kind == "cyclic"
            && let Some(n) = plan.cyclic_cycles
        {
            truncate_cycles(&mut base, n);
        }
        let nom = Settings {
            elements: nominal,
            safety: num(&base, "solver.time_step_safety"),
            rate: num(&base, "loading.strain_rate"),
        };
        let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let refs = Settings {
            elements: elements
                .iter()
                .copied()
                .max()
                .unwrap_or(nominal)
                .max(nominal),
            safety: min(&plan.safety).min(nom.safety),
            rate: min(&plan.rates).min(nom.rate),
        };
        // Prepare every specimen first: run times then exclude the preparation.
        for &n in elements.iter().chain([&nominal]) {
            let c = variant(&base, Settings { elements: n, ..nom }, &[]);
            if let Err(e) = runner.prepare(&format!("sweep/{kind}/prepare_n{n}"), &c) {
                fails_to_note.push(e);
            }
        }
        let name = |s: Settings, extra: &str| {
            format!(
                "sweep/{kind}/n{}_s{}_r{}{extra}",
                s.elements, s.safety, s.rate
            )
        };
        let reference = runner.run_or_cap(&name(refs, ""), &variant(&base, refs, &[]));
        let mut points: Vec<Point> = Vec::new();
        let mut push = |runner: &mut Runner,
                        axis: &'static str,
                        setting: String,
                        s: Settings,
                        edits: &[(&str, Value)],
                        extra: &str| {
            let r = runner.run_or_cap(&name(s, extra), &variant(&base, s, edits));
            let (l2, peak, energy) = errors(kind, &r, &reference);
            let mut note = r.notes.join("; ");
            if !r.ok() {
                note = r.outcome();
            }
            points.push(Point {
                axis,
                setting,
                run: r,
                l2,
                peak,
                energy,
                note,
            });
        };
        push(
            runner,
            "nominal",
            format!(
                "{} el., safety {}, rate {}",
                nom.elements, nom.safety, nom.rate
            ),
            nom,
            &[],
            "",
        );
        for &n in elements.iter().filter(|&&n| n != nom.elements) {
            push(
                runner,
                "elements",
                format!("{n} elements"),
                Settings { elements: n, ..nom },
                &[],
                "",
            );
        }
        for &s in plan.safety.iter().filter(|&&s| s != nom.safety) {
            push(
                runner,
                "time-step safety",
                format!("safety {s}"),
                Settings { safety: s, ..nom },
                &[],
                "",
            );
        }
        for &r in plan.rates.iter().filter(|&&r| r != nom.rate) {
            push(
                runner,
                "loading rate",
                format!("rate {r} /s"),
                Settings { rate: r, ..nom },
                &[],
                "",
            );
        }
        let mut skipped = Vec::new();
        for (label, edits) in modes().into_iter().skip(1) {
            let tag = format!("_{}", label.replace([' ', '(', ')'], ""));
            let c = variant(&base, nom, &edits);
            let r = runner.run(&name(nom, &tag), &c);
            if r.code == 2 && r.stderr.contains("unknown field") {
                skipped.push(format!(
                    "solver mode **{label}** skipped: not implemented yet (dem-run refuses the case: {})",
                    r.first_error()
                ));
                continue;
            }
            push(runner, "solver mode", label.to_string(), nom, &edits, &tag);
        }

        // Table.
        let mut rows = vec![vec![
            "**reference**".into(),
            format!(
                "{} el., safety {}, rate {}",
                refs.elements, refs.safety, refs.rate
            ),
            sig(reference.s("n_elements"), 5),
            format!("{:.2e}", reference.s("dt_s")),
            sig(reference.s("steps"), 6),
            format!("{:.1}", reference.runtime()),
            "0".into(),
            "0".into(),
            "0".into(),
            if reference.ok() {
                reference.notes.join("; ")
            } else {
                reference.outcome()
            },
        ]];
        let pct = |v: f64| {
            if v.is_finite() {
                format!("{:.2} %", 100.0 * v)
            } else {
                "–".into()
            }
        };
        for p in &points {
            rows.push(vec![
                p.axis.into(),
                p.setting.clone(),
                sig(p.run.s("n_elements"), 5),
                format!("{:.2e}", p.run.s("dt_s")),
                sig(p.run.s("steps"), 6),
                format!("{:.1}", p.run.runtime()),
                pct(p.l2),
                pct(p.peak),
                pct(p.energy),
                p.note.clone(),
            ]);
        }
        let _ = writeln!(
            body,
            "### {kind} (`{}/{file}.json`{})\n\n{}",
            plan.cases,
            if kind == "cyclic" {
                plan.cyclic_cycles
                    .map(|n| format!(", first {n} cycles"))
                    .unwrap_or_default()
            } else {
                String::new()
            },
            table(
                &[
                    "axis",
                    "setting",
                    "elements",
                    "dt (s)",
                    "steps",
                    "run time (s)",
                    "L2",
                    "peak",
                    "energy",
                    "note"
                ],
                &rows
            )
        );
        for s in &skipped {
            let _ = writeln!(body, "{s}.\n");
        }
        if let Some(p) = points.iter().find(|p| p.axis == "nominal") {
            report.check(
                &format!("5{}", if kind == "tension" { "a" } else { "b" }),
                &format!(
                    "{kind}: error of the nominal case against the reference (L2, peak, energy)"
                ),
                format!(
                    "{}, {}, {} in {:.1} s (reference {:.1} s)",
                    pct(p.l2),
                    pct(p.peak),
                    pct(p.energy),
                    p.run.runtime(),
                    reference.runtime()
                ),
                "report-only".into(),
                Verdict::Info,
            );
        }
        if !reference.ok() {
            report.check(
                &format!("5{}", if kind == "tension" { "a" } else { "b" }),
                &format!("{kind}: reference run"),
                reference.outcome(),
                "completed".into(),
                Verdict::Fail,
            );
        }

        // Figure: error against run time, log-log, one series per axis.
        let axes = [
            "nominal",
            "elements",
            "time-step safety",
            "loading rate",
            "solver mode",
        ];
        let panel = |metric: &str, f: &dyn Fn(&Point) -> f64| Panel {
            title: format!("{kind}: {metric} error"),
            x_desc: "run time (s)".into(),
            y_desc: format!("{metric} error (relative)"),
            log_x: true,
            log_y: true,
            series: axes
                .iter()
                .filter_map(|a| {
                    let pts: Vec<(f64, f64)> = points
                        .iter()
                        .filter(|p| p.axis == *a && p.run.ok())
                        .map(|p| (p.run.runtime(), f(p).max(1e-6)))
                        .collect();
                    (!pts.is_empty()).then(|| Series {
                        label: a.to_string(),
                        points: pts,
                        style: Style::Points,
                    })
                })
                .collect(),
            legend: SeriesLabelPosition::LowerLeft,
        };
        let (path, link) = report.figure(&format!("error_vs_runtime_{kind}.png"));
        let res = figures::plot(
            &path,
            &[
                panel("L2", &|p| p.l2),
                panel("peak", &|p| p.peak),
                panel("energy", &|p| p.energy),
            ],
            520,
            420,
        );
        match res {
            Ok(()) => {
                let _ = writeln!(
                    body,
                    "![{kind}: error against run time]({link})\n\nErrors below 1e-6 are drawn at 1e-6. \
                     `{}` reproduces it.\n",
                    report.command_for("sweep")
                );
            }
            Err(e) => {
                let _ = writeln!(body, "(figure failed: {e})\n");
            }
        }
    }
    for e in fails_to_note {
        let _ = writeln!(body, "Preparation failed: {e}\n");
    }
    report.section("5. Error against run time", body);
}
