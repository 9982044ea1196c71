//! Check 5: error against run time. For the tension and the cyclic cases: a
//! reference at the finest settings of the sweep, then one setting at a
//! time away from the nominal case (element count, time-step safety factor,
//! loading rate, solver mode), each with its run time and its error against
//! the reference.

use std::fmt::Write as _;

use dem_run::batch::{Batch, Run};
use dem_run::case::Case;
use dem_solver::config::SolverModeSpec;
use plotters::prelude::SeriesLabelPosition;

use crate::analysis::{monotone_l2, path_l2, rel, sig};
use crate::cyclic::truncate_cycles;
use crate::figures::{self, Panel, Series, Style};
use crate::report::{Report, Verdict, table};
use crate::runner::shipped;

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

/// A typed edit of a case.
pub type Edit = fn(&mut Case);

/// A solver mode of the sweep: a label and the case edit that selects it.
/// Adding a mode is one entry here.
pub fn modes() -> Vec<(&'static str, Edit)> {
    vec![
        ("explicit dynamic (default)", |_| {}),
        ("quasi-static", |c| {
            c.solver.mode = SolverModeSpec::QuasiStatic
        }),
    ]
}

#[derive(Clone, Copy)]
struct Settings {
    elements: usize,
    safety: f64,
    rate: f64,
}

fn variant(base: &Case, s: Settings, edit: Edit) -> Case {
    let mut c = base.clone();
    c.specimen.packing.elements = s.elements;
    c.solver.time_step_safety = s.safety;
    c.loading.strain_rate = s.rate;
    c.output.plot = false;
    edit(&mut c);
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
        monotone_l2(run.samples(), reference.samples())
    } else {
        path_l2(run.samples(), reference.samples())
    };
    let rel_of = |f: fn(&dem_run::output::Summary) -> f64| rel(run.stat(f), reference.stat(f));
    (l2, rel_of(|s| s.peak_stress_pa), rel_of(|s| s.w_damage_j))
}

/// Check 5.
pub fn run(batch: &mut Batch, report: &mut Report, plan: &SweepPlan) {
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
        let mut base = match shipped(&format!("{}/{file}.json", plan.cases)) {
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
        let sweep = Sweep {
            kind,
            file,
            elements,
            nominal,
            plan,
            base,
        };
        sweep.run(batch, report, &mut body, &mut fails_to_note);
    }
    for e in fails_to_note {
        let _ = writeln!(body, "Preparation failed: {e}\n");
    }
    report.section("5. Error against run time", body);
}

/// The sweep of one case.
struct Sweep<'a> {
    kind: &'static str,
    file: &'static str,
    elements: &'a [usize],
    nominal: usize,
    plan: &'a SweepPlan,
    base: Case,
}

/// A relative error in per cent ("–" when there is none).
fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{:.2} %", 100.0 * v)
    } else {
        "–".into()
    }
}

impl Sweep<'_> {
    fn name(&self, s: Settings, extra: &str) -> String {
        format!(
            "sweep/{}/n{}_s{}_r{}{extra}",
            self.kind, s.elements, s.safety, s.rate
        )
    }

    fn run(
        &self,
        batch: &mut Batch,
        report: &mut Report,
        body: &mut String,
        fails_to_note: &mut Vec<String>,
    ) {
        let kind = self.kind;
        let nom = Settings {
            elements: self.nominal,
            safety: self.base.solver.time_step_safety,
            rate: self.base.loading.strain_rate,
        };
        let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let refs = Settings {
            elements: (self.elements.iter().copied())
                .max()
                .unwrap_or(self.nominal)
                .max(self.nominal),
            safety: min(&self.plan.safety).min(nom.safety),
            rate: min(&self.plan.rates).min(nom.rate),
        };
        // Prepare every specimen first: run times then exclude the preparation.
        for &n in self.elements.iter().chain([&self.nominal]) {
            let c = variant(&self.base, Settings { elements: n, ..nom }, |_| {});
            if let Err(e) = batch.prepare(&format!("sweep/{kind}/prepare_n{n}"), &c) {
                let e: Vec<String> = e.iter().map(ToString::to_string).collect();
                fails_to_note.push(format!("sweep/{kind}/prepare_n{n}: {}", e.join("; ")));
            }
        }
        let reference = batch.run_or_cap(&self.name(refs, ""), &variant(&self.base, refs, |_| {}));
        let points = self.points(batch, nom, &reference);
        self.table(body, refs, &reference, &points);
        self.checks(report, &reference, &points);
        self.figure(report, body, &points);
    }

    /// The nominal case and one setting at a time away from it.
    fn points(&self, batch: &mut Batch, nom: Settings, reference: &Run) -> Vec<Point> {
        let mut points: Vec<Point> = Vec::new();
        let mut push =
            |axis: &'static str, setting: String, s: Settings, edit: Edit, extra: &str| {
                let r = batch.run_or_cap(&self.name(s, extra), &variant(&self.base, s, edit));
                let (l2, peak, energy) = errors(self.kind, &r, reference);
                let note = if r.ok() {
                    r.notes.join("; ")
                } else {
                    r.outcome()
                };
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
        let same: Edit = |_| {};
        push(
            "nominal",
            format!(
                "{} el., safety {}, rate {}",
                nom.elements, nom.safety, nom.rate
            ),
            nom,
            same,
            "",
        );
        for &n in self.elements.iter().filter(|&&n| n != nom.elements) {
            let s = Settings { elements: n, ..nom };
            push("elements", format!("{n} elements"), s, same, "");
        }
        for &x in self.plan.safety.iter().filter(|&&x| x != nom.safety) {
            let s = Settings { safety: x, ..nom };
            push("time-step safety", format!("safety {x}"), s, same, "");
        }
        for &r in self.plan.rates.iter().filter(|&&r| r != nom.rate) {
            let s = Settings { rate: r, ..nom };
            push("loading rate", format!("rate {r} /s"), s, same, "");
        }
        for (label, edit) in modes().into_iter().skip(1) {
            let tag = format!("_{}", label.replace([' ', '(', ')'], ""));
            push("solver mode", label.to_string(), nom, edit, &tag);
        }
        points
    }

    /// The table of the sweep into `body`.
    fn table(&self, body: &mut String, refs: Settings, reference: &Run, points: &[Point]) {
        let row = |axis: String, setting: String, r: &Run, errors: [String; 3], note: String| {
            let mut row = vec![
                axis,
                setting,
                sig(r.stat(|s| s.n_elements as f64), 5),
                format!("{:.2e}", r.stat(|s| s.dt_s)),
                sig(r.stat(|s| s.steps as f64), 6),
                format!("{:.1}", r.runtime()),
            ];
            row.extend(errors);
            row.push(note);
            row
        };
        let mut rows = vec![row(
            "**reference**".into(),
            format!(
                "{} el., safety {}, rate {}",
                refs.elements, refs.safety, refs.rate
            ),
            reference,
            ["0".into(), "0".into(), "0".into()],
            if reference.ok() {
                reference.notes.join("; ")
            } else {
                reference.outcome()
            },
        )];
        for p in points {
            rows.push(row(
                p.axis.into(),
                p.setting.clone(),
                &p.run,
                [pct(p.l2), pct(p.peak), pct(p.energy)],
                p.note.clone(),
            ));
        }
        let _ = writeln!(
            body,
            "### {} (`{}/{}.json`{})\n\n{}",
            self.kind,
            self.plan.cases,
            self.file,
            if self.kind == "cyclic" {
                (self.plan.cyclic_cycles)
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
    }

    /// Checks 5a/5b: the nominal case against the reference (report-only),
    /// and a failed reference.
    fn checks(&self, report: &mut Report, reference: &Run, points: &[Point]) {
        let kind = self.kind;
        let id = format!("5{}", if kind == "tension" { "a" } else { "b" });
        if let Some(p) = points.iter().find(|p| p.axis == "nominal") {
            report.check(
                &id,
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
                &id,
                &format!("{kind}: reference run"),
                reference.outcome(),
                "completed".into(),
                Verdict::Fail,
            );
        }
    }

    /// Figure: error against run time, log-log, one series per axis.
    fn figure(&self, report: &Report, body: &mut String, points: &[Point]) {
        let kind = self.kind;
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
}
