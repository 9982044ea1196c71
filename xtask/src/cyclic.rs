//! Check 4: cyclic tension-compression without and with prestress: the
//! paper's Figures 4 and 5, the unilateral effect, inelastic strains.

use std::fmt::Write as _;

use dem_solver::Sample;
use serde_json::{Value, json};

use crate::Plan;
use crate::analysis::linfit;
use crate::figures::{self, Panel, Series, Style};
use crate::fracture::EPS_EI;
use crate::report::{Report, Verdict, table};
use crate::runner::{Run, Runner, get, num, read_bonds, set};
use plotters::prelude::SeriesLabelPosition;

/// The paper's mean internal stress (section 4).
const PRESTRESS_PA: f64 = 64e3;

/// One tension-compression cycle of a run.
pub struct Cycle {
    /// 1-based.
    pub index: usize,
    /// Gauge strain at the end of the tensile segment.
    pub eps_max: f64,
    /// Stress there (Pa).
    pub stress_max: f64,
    /// Mean bond damage there.
    pub damage: f64,
    /// W_damage at the end of the cycle / at the end of the run.
    pub share_cum: f64,
    /// Dissipated in this cycle / at the end of the run.
    pub share_cycle: f64,
    /// Strain where the unloading branch crosses zero stress.
    pub eps0: f64,
    /// Unloading slope in tension / initial slope (1 - macroscopic damage).
    pub unload_ratio: f64,
    /// Slope in compression / initial slope (the unilateral effect).
    pub comp_ratio: f64,
    /// Lowest stress of the compressive segment (Pa).
    pub stress_min: f64,
}

/// Tensile segments followed by a `stress_over_peak` segment are the cycles.
fn cycle_segments(case: &Value) -> Vec<usize> {
    let path = get(case, "loading.path")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let kind = |k: usize| {
        path.get(k)
            .and_then(|p| p.get("kind"))
            .and_then(Value::as_str)
    };
    (0..path.len())
        .filter(|&k| kind(k) == Some("strain") && kind(k + 1) == Some("stress_over_peak"))
        .collect()
}

fn slope(pts: impl Iterator<Item = (f64, f64)>) -> f64 {
    linfit(&pts.collect::<Vec<_>>()).map_or(f64::NAN, |f| f.0)
}

/// The initial slope: segment 0, strain in [0.1, 0.6] eps_eI, intercept free.
pub fn initial_slope(s: &[Sample]) -> f64 {
    slope(
        s.iter()
            .filter(|x| x.segment == 0 && x.strain >= 0.1 * EPS_EI && x.strain <= 0.6 * EPS_EI)
            .map(|x| (x.strain, x.stress_pa)),
    )
}

/// Per-cycle measures of a cyclic run.
pub fn cycles(run: &Run) -> (f64, Vec<Cycle>) {
    let s = &run.series;
    let k0 = initial_slope(s);
    let w_end = s.last().map_or(f64::NAN, |x| x.w_damage_j);
    let mut out = Vec::new();
    let mut peak: f64 = 0.0;
    let mut w_prev = 0.0;
    for (c, seg) in cycle_segments(&run.case).into_iter().enumerate() {
        let t: Vec<&Sample> = s.iter().filter(|x| x.segment == seg).collect();
        let u: Vec<&Sample> = s.iter().filter(|x| x.segment == seg + 1).collect();
        let (Some(tl), Some(ul)) = (t.last(), u.last()) else {
            break;
        };
        peak = peak.max(t.iter().map(|x| x.stress_pa).fold(0.0, f64::max));
        let s0 = u[0].stress_pa;
        let eps0 = u
            .windows(2)
            .find(|w| w[0].stress_pa > 0.0 && w[1].stress_pa <= 0.0)
            .map_or(f64::NAN, |w| {
                let (a, b) = (w[0], w[1]);
                a.strain + (b.strain - a.strain) * a.stress_pa / (a.stress_pa - b.stress_pa)
            });
        let ku = slope(
            u.iter()
                .filter(|x| x.stress_pa >= 0.1 * s0 && x.stress_pa <= 0.7 * s0)
                .map(|x| (x.strain, x.stress_pa)),
        );
        let kc = slope(
            u.iter()
                .filter(|x| x.stress_pa >= -0.8 * peak && x.stress_pa <= -0.2 * peak)
                .map(|x| (x.strain, x.stress_pa)),
        );
        out.push(Cycle {
            index: c + 1,
            eps_max: tl.strain,
            stress_max: tl.stress_pa,
            damage: tl.damage_mean,
            share_cum: ul.w_damage_j / w_end,
            share_cycle: (ul.w_damage_j - w_prev) / w_end,
            eps0,
            unload_ratio: ku / k0,
            comp_ratio: kc / k0,
            stress_min: u.iter().map(|x| x.stress_pa).fold(0.0, f64::min),
        });
        w_prev = ul.w_damage_j;
    }
    (k0, out)
}

fn cycle_table(cs: &[Cycle]) -> String {
    let rows: Vec<Vec<String>> = cs
        .iter()
        .map(|c| {
            vec![
                c.index.to_string(),
                format!("{:.3e}", c.eps_max),
                format!("{:.3}", c.stress_max * 1e-6),
                format!("{:.3}", c.stress_min * 1e-6),
                format!("{:.3}", c.damage),
                format!("{:.3}", 1.0 - c.unload_ratio),
                format!("{:.3}", c.share_cycle),
                format!("{:.3}", c.share_cum),
                format!("{:.2e}", c.eps0),
                format!("{:.3}", c.unload_ratio),
                format!("{:.3}", c.comp_ratio),
            ]
        })
        .collect();
    table(
        &[
            "cycle",
            "strain at reversal",
            "stress there (MPa)",
            "min stress (MPa)",
            "mean bond damage",
            "macro damage 1 - k_unload/k0",
            "W_d share in cycle",
            "W_d share cumulative",
            "strain at zero stress",
            "k_unload/k0",
            "k_compression/k0",
        ],
        &rows,
    )
}

/// The first `n` cycles of a cyclic path (no final softening).
pub fn truncate_cycles(case: &mut Value, n: usize) {
    if let Some(Value::Array(p)) = case.get_mut("loading").and_then(|l| l.get_mut("path")) {
        p.truncate(2 * n);
    }
}

fn write_curve_csv(path: &std::path::Path, s: &[Sample]) -> std::io::Result<()> {
    let step = (s.len() / 3000).max(1);
    let mut t = String::from("strain,stress_pa,damage_mean,w_damage_j,segment\n");
    for (k, x) in s.iter().enumerate() {
        if k % step == 0 || k + 1 == s.len() {
            let _ = writeln!(
                t,
                "{:e},{:e},{:e},{:e},{}",
                x.strain, x.stress_pa, x.damage_mean, x.w_damage_j, x.segment
            );
        }
    }
    std::fs::write(path, t)
}

/// Check 4.
pub fn run(runner: &mut Runner, report: &mut Report, plan: &Plan) {
    let mut body = String::new();
    let (plain, pre) = match (
        runner.case(&plan.case("cyclic_tc")),
        runner.case(&plan.case("cyclic_tc_prestress")),
    ) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            report.check("4", "cyclic", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let mut pre = pre;
    let mut pre_notes = Vec::new();
    if let Some(n) = plan.prestress_equilibration {
        set(&mut pre, "model.prestress.equilibration_steps", json!(n));
        pre_notes.push(format!("equilibration capped at {n} steps"));
    }
    if let Some(n) = plan.prestress_cycles {
        truncate_cycles(&mut pre, n);
        pre_notes.push(format!("first {n} cycles only"));
    }
    // Control: the intact lattice is as stiff in compression as in tension.
    let mut control = plain.clone();
    set(&mut control, "model", json!({}));
    set(
        &mut control,
        "loading.path",
        json!([{"kind": "strain", "target": 6e-5}, {"kind": "strain", "target": -6e-5}]),
    );
    set(&mut control, "output.plot", json!(false));
    runner.run_side_by_side(&[
        ("cyclic/no_prestress".into(), plain.clone()),
        ("cyclic/prestress".into(), pre.clone()),
        ("cyclic/elastic_control".into(), control.clone()),
    ]);
    let rc = runner.run("cyclic/elastic_control", &control);
    let r0 = runner.run_or_cap("cyclic/no_prestress", &plain);
    let r1 = runner.run_or_cap("cyclic/prestress", &pre);
    // The unilateral effect's bound: a fully closed crack carries
    // D E0 A_vorono/L0 on top of (1 - D) E0 A_beam/L0 (eq. 10), so the
    // compressive slope can exceed k0, at most by the mean A_vorono/A_beam.
    let area_ratio = runner
        .prepare("cyclic/specimen", &plain)
        .and_then(|d| read_bonds(&d))
        .map_or(f64::NAN, |b| {
            b.iter().map(|b| b.a_vorono / b.a_beam).sum::<f64>() / b.len() as f64
        });
    // The alternative of eq. 9 read alone (`model.closure.area: beam`): the
    // closed bond is the intact beam, on the small specimen, first cycles.
    let beam_area = runner.case("cases/small/cyclic_tc.json").map(|mut c| {
        set(&mut c, "model.closure.area", json!("beam"));
        truncate_cycles(&mut c, 4);
        runner.run_or_cap("cyclic/closure_area_beam", &c)
    });
    let _ = writeln!(
        body,
        "`{}` and `{}` ({} elements; rate {} /s): tensile strain targets alternating with compression down to \
         -1 x the running tensile peak (`stress_over_peak` -1), then softening. Prestressed run: {}.\n\n\
         Per cycle (a tensile segment and the compressive one after it): the strain and stress at the \
         reversal; the mean bond damage there (`damage_mean`); the macroscopic damage 1 - k_unload/k0, with \
         k_unload the slope of the unloading branch in tension (stress between 0.7 and 0.1 of its value at \
         the reversal) and k0 the initial slope (segment 0, strain 0.1-0.6 eps_eI, intercept free); the share \
         of the run's final W_damage dissipated in the cycle and up to its end; the strain where the \
         unloading branch crosses zero stress (the inelastic strain); the unilateral effect k_compression/k0, \
         with k_compression the slope of the compressive part (stress between -0.2 and -0.8 x the running \
         tensile peak).\n",
        plan.case("cyclic_tc"),
        plan.case("cyclic_tc_prestress"),
        r0.s("n_elements"),
        num(&plain, "loading.strain_rate"),
        if pre_notes.is_empty() {
            "as shipped".to_string()
        } else {
            format!("{} (`--quick`)", pre_notes.join(", "))
        }
    );

    // Control run.
    if rc.ok() {
        let kt = initial_slope(&rc.series);
        let kc = slope(
            rc.series
                .iter()
                .filter(|x| {
                    x.segment == 1 && x.strain <= -0.1 * EPS_EI && x.strain >= -0.6 * EPS_EI
                })
                .map(|x| (x.strain, x.stress_pa)),
        );
        report.check(
            "4a",
            "intact lattice (no damage model): compressive / tensile slope",
            format!("{:.3}", kc / kt),
            "1 (linear elasticity), PASS within 2 %".into(),
            Verdict::of((kc / kt - 1.0).abs() <= 0.02),
        );
    }

    let mut curves = Vec::new();
    let mut cyc_sets = Vec::new();
    for (label, r) in [("no prestress", &r0), ("prestress", &r1)] {
        if !r.ok() {
            let _ = writeln!(
                body,
                "**{label}**: {} after {:.0} s.\n",
                r.outcome(),
                r.runtime()
            );
            continue;
        }
        let (k0, cs) = cycles(r);
        let _ = writeln!(
            body,
            "**{label}** ({:.0} s; {} steps{}; mean internal stress at the start of loading {:.1} kPa; initial \
             slope k0 {:.2} GPa; final mean damage {:.3}, W_damage {:.4} J; max balance error {:.2e}{}):\n\n{}",
            r.runtime(),
            r.s("steps"),
            if r.s("equilibration_steps") > 0.0 {
                format!(" + {} of equilibration", r.s("equilibration_steps"))
            } else {
                String::new()
            },
            r.s("mean_prestress_pa") * 1e-3,
            k0 * 1e-9,
            r.series.last().map_or(f64::NAN, |x| x.damage_mean),
            r.s("w_damage_j"),
            r.s("max_balance_error"),
            if r.notes.is_empty() {
                String::new()
            } else {
                format!("; {}", r.notes.join("; "))
            },
            cycle_table(&cs)
        );
        curves.push((
            label.to_string(),
            r.series
                .iter()
                .map(|x| (x.strain, x.stress_pa))
                .collect::<Vec<_>>(),
        ));
        let (csv, _) = report.figure(&format!("fig4_{}.csv", label.replace(' ', "_")));
        let _ = write_curve_csv(&csv, &r.series);
        cyc_sets.push((label, k0, cs));
    }

    // Checks.
    report.check(
        "4b",
        "cyclic run without prestress",
        format!(
            "{}, max balance error {:.2e}",
            r0.outcome(),
            r0.s("max_balance_error")
        ),
        "completed, balance error < 1 %".into(),
        Verdict::of(r0.ok() && r0.s("max_balance_error") < 0.01),
    );
    if let Some((_, _, cs)) = cyc_sets.iter().find(|c| c.0 == "no prestress")
        && !cs.is_empty()
    {
        let ratios: Vec<f64> = cs.iter().map(|c| c.comp_ratio).collect();
        let (lo, hi) = ratios
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| {
                (a.min(r), b.max(r))
            });
        report.check(
            "4c",
            "unilateral effect: slope in compression after damage / initial slope, every cycle",
            format!(
                "{lo:.3} to {hi:.3} (last cycle {:.3})",
                ratios[ratios.len() - 1]
            ),
            format!(
                "initial stiffness recovered, at most the eq. 10 bound mean A_vorono/A_beam = {area_ratio:.2}: \
                 PASS in [0.95, {area_ratio:.2}]"
            ),
            Verdict::of(lo >= 0.95 && hi <= area_ratio),
        );
        match &beam_area {
            Ok(rb) if rb.ok() => {
                let (_, cb) = cycles(rb);
                let rs: Vec<f64> = cb.iter().map(|c| c.comp_ratio).collect();
                let (lo, hi) = rs
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| {
                        (a.min(r), b.max(r))
                    });
                report.check(
                    "4i",
                    "unilateral effect with `model.closure.area: beam` (eq. 9 alone), small specimen, 4 cycles",
                    format!(
                        "{lo:.3} to {hi:.3} over {} cycles",
                        rs.len()
                    ),
                    "1 (the closed bond is the intact beam), PASS in [0.95, 1.05]".into(),
                    Verdict::of(!rs.is_empty() && lo >= 0.95 && hi <= 1.05),
                );
            }
            Ok(rb) => report.check(
                "4i",
                "cyclic run with `model.closure.area: beam`",
                rb.outcome(),
                "completed".into(),
                Verdict::Fail,
            ),
            Err(e) => report.check(
                "4i",
                "cyclic run with `model.closure.area: beam`",
                e.clone(),
                String::new(),
                Verdict::Fail,
            ),
        }
        let worst = cs
            .iter()
            .map(|c| (c.eps0 / c.eps_max).abs())
            .fold(0.0, f64::max);
        let missing = cs.iter().filter(|c| !c.eps0.is_finite()).count();
        report.check(
            "4d",
            "no prestress: inelastic strain at zero stress / strain at reversal, worst cycle",
            if missing > 0 {
                format!("{missing} cycle(s) without a zero crossing")
            } else {
                format!("{worst:.3}")
            },
            "0 (paper: none without internal stress), PASS below 0.05".into(),
            Verdict::of(missing == 0 && worst < 0.05),
        );
        let unload: Vec<String> = cs
            .iter()
            .map(|c| format!("{:.2}", 1.0 - c.unload_ratio))
            .collect();
        report.check(
            "4e",
            "no prestress: macroscopic damage 1 - k_unload/k0 per cycle",
            unload.join(", "),
            "grows with the cycles (Figure 5)".into(),
            Verdict::Info,
        );
    }
    if r1.ok() {
        let mp = r1.s("mean_prestress_pa");
        report.check(
            "4f",
            "prestress: mean internal stress at the start of loading",
            format!("{:.1} kPa", mp * 1e-3),
            format!(
                "paper ~{:.0} kPa (report-only: the prestress construction is being reworked)",
                PRESTRESS_PA * 1e-3
            ),
            Verdict::Info,
        );
        if let (Some((_, k1, cs1)), Some((_, k0, _))) = (
            cyc_sets.iter().find(|c| c.0 == "prestress"),
            cyc_sets.iter().find(|c| c.0 == "no prestress"),
        ) {
            let e0: Vec<String> = cs1.iter().map(|c| format!("{:.2e}", c.eps0)).collect();
            report.check(
                "4g",
                "prestress: inelastic strain at zero stress per cycle",
                e0.join(", "),
                "paper: > 0, growing with damage (report-only)".into(),
                Verdict::Info,
            );
            report.check(
                "4h",
                "prestress: initial slope / initial slope without prestress",
                format!(
                    "{:.3} (mean damage {:.3} at the start of loading)",
                    k1 / k0,
                    r1.series.first().map_or(f64::NAN, |x| x.damage_mean)
                ),
                "~1: equilibration should not damage the lattice (report-only)".into(),
                Verdict::Info,
            );
        }
    } else {
        report.check(
            "4f",
            "prestressed cyclic run",
            r1.outcome(),
            "paper ~64 kPa (report-only)".into(),
            Verdict::Info,
        );
    }
    let _ = writeln!(
        body,
        "Tolerances: the intact lattice is linear, so its compressive and tensile slopes agree to the \
         fitting noise (2 %). The paper reports that the compressive slope after tensile damage is the \
         initial one, but eq. 10 makes a closed bond stiffer than the intact beam along its axis (it carries \
         D E0 A_vorono/L0 on top of (1 - D) E0 A_beam/L0, and A_vorono/A_beam is about 1.57 on average): the \
         compressive slope must recover at least the initial one (0.95, the fit) and can exceed it, at most \
         by the specimen's mean A_vorono/A_beam (a gauge section made only of closed, fully damaged bonds); \
         a coarse specimen, whose damage band is a larger share of the gauge, reads higher. Check 4i runs the \
         alternative `model.closure.area: beam` (eq. 9 alone: the closed bond is the intact beam), which \
         must give the initial slope. Without prestress the model has no source \
         of permanent strain: the zero-stress strain must be below 5 % of the strain at the reversal \
         (dynamic lag of the gauge behind the platens). The prestress lines are report-only (see the note \
         on the prestress construction).\n"
    );

    // Figure 4.
    if !curves.is_empty() {
        let (stem, link) = report.figure("fig4_cyclic.png");
        match figures::stress_strain(
            &stem.with_extension(""),
            "Cyclic tension-compression (paper Figure 4)",
            &curves,
        ) {
            Ok(()) => {
                let _ = writeln!(
                    body,
                    "![Figure 4]({link})\n\nThe curves as tables: `{}/fig4_no_prestress.csv`, `{}/fig4_prestress.csv` \
                     (every row or a decimation to ~3,000). `{}` reproduces it.\n",
                    report.figures_link,
                    report.figures_link,
                    report.command_for("cyclic")
                );
            }
            Err(e) => {
                let _ = writeln!(body, "(figure failed: {e})\n");
            }
        }
    }
    // Figure 5.
    if !cyc_sets.is_empty() {
        let mut left = Vec::new();
        let mut right = Vec::new();
        for (label, _, cs) in &cyc_sets {
            left.push(Series {
                label: format!("{label}: macro damage vs share in cycle"),
                points: cs
                    .iter()
                    .map(|c| (c.share_cycle, 1.0 - c.unload_ratio))
                    .collect(),
                style: Style::LinePoints,
            });
            left.push(Series {
                label: format!("{label}: mean bond damage vs cumulative share"),
                points: cs.iter().map(|c| (c.share_cum, c.damage)).collect(),
                style: Style::LinePoints,
            });
            right.push(Series {
                label: format!("{label}: vs macro damage"),
                points: cs
                    .iter()
                    .map(|c| (1.0 - c.unload_ratio, c.eps0 * 1e3))
                    .collect(),
                style: Style::LinePoints,
            });
            right.push(Series {
                label: format!("{label}: vs mean bond damage"),
                points: cs.iter().map(|c| (c.damage, c.eps0 * 1e3)).collect(),
                style: Style::Points,
            });
        }
        let (path, link) = report.figure("fig5_damage_energy_inelastic.png");
        let res = figures::plot(
            &path,
            &[
                Panel {
                    title: "Damage against the share of dissipated energy".into(),
                    x_desc: "W_damage share (cycle i, or up to cycle i) of the final".into(),
                    y_desc: "damage".into(),
                    log_x: false,
                    log_y: false,
                    series: left,
                    legend: SeriesLabelPosition::LowerRight,
                },
                Panel {
                    title: "Inelastic strain against damage".into(),
                    x_desc: "damage".into(),
                    y_desc: "strain at zero stress (x 1e-3)".into(),
                    log_x: false,
                    log_y: false,
                    series: right,
                    legend: SeriesLabelPosition::UpperLeft,
                },
            ],
            700,
            500,
        );
        match res {
            Ok(()) => {
                let _ = writeln!(
                    body,
                    "![Figure 5]({link})\n\nPaper Figure 5: left, damage against the ratio of the energy \
                     dissipated in cycle i to the total (both the per-cycle share against the macroscopic \
                     damage, and the cumulative share against the mean bond damage are drawn); right, \
                     inelastic strain against damage. The tables above hold the same numbers. `{}` \
                     reproduces it.\n",
                    report.command_for("cyclic")
                );
            }
            Err(e) => {
                let _ = writeln!(body, "(figure failed: {e})\n");
            }
        }
    }
    report.section("4. Cyclic tension-compression (Figures 4 and 5)", body);
}
