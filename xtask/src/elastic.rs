//! Check 1: elastic calibration. Uniaxial tension of a box with sliding
//! platens: `E_M` from the stress-strain slope, `nu_M` from the lateral
//! strains; convergence with the element count; an automatic calibration of
//! `E_mu` and `r_mu` for a target `(E_M, nu_M)`.

use std::fmt::Write as _;

use dem_geometry::DomainSpec;
use dem_run::batch::{Batch, Run};
use dem_run::case::Case;
use dem_solver::config::{ModelSpec, PlatenSpec, SegmentSpec};
use plotters::prelude::SeriesLabelPosition;

use crate::Plan;
use crate::analysis::sig;
use crate::figures::{self, Panel, Series, Style};
use crate::report::{Report, Verdict, percent, table};
use crate::runner::shipped;

/// Paper Table 2.
pub const E_M: f64 = 37.9e9;
/// Paper Table 2.
pub const NU_M: f64 = 0.2;
const E_MU: f64 = 182.29e9;
const R_MU: f64 = 0.6;
/// Strain target of the elastic tests (below any damage; no damage model
/// anyway): the calibration's, whose fit `measure` uses.
const STRAIN: f64 = dem_calibrate::specimens::ELASTIC_STRAIN;

/// Check 1a: E_M is accepted within these factors of the paper's (open
/// interval).
const E_M_BAND: [f64; 2] = [0.90, 1.05];
/// Check 1b: nu_M is accepted within this relative distance of the paper's
/// (open interval).
const NU_M_TOL: f64 = 0.15;
/// Check 1d: the calibration stops when E_M and nu_M are both within this
/// relative distance of the targets.
const CALIBRATION_TOL: f64 = 0.01;

/// Macroscopic elastic constants of one run.
#[derive(Clone, Copy)]
pub struct Elastic {
    /// Young modulus (Pa).
    pub e: f64,
    /// -strain_x / strain.
    pub nu_x: f64,
    /// -strain_z / strain.
    pub nu_z: f64,
    /// Mean of the two.
    pub nu: f64,
    /// Elements of the specimen.
    pub elements: f64,
    /// Run time (s).
    pub runtime: f64,
}

/// The elastic box case: a 50 mm cube, sliding platens, no damage.
pub fn case(plan: &Plan, n: usize, e_mu: f64, r_mu: f64) -> Result<Case, String> {
    let mut c = shipped(&plan.case("elastic_tension"))?;
    c.title = format!("Elastic box, {n} elements");
    c.specimen.domain = DomainSpec::Box {
        size: [0.05, 0.05, 0.05],
        origin: [0.0; 3],
    };
    c.specimen.packing.elements = n;
    c.material.e_mu = e_mu;
    c.material.r_mu = r_mu;
    c.model = ModelSpec::default();
    c.loading.platens = PlatenSpec::Sliding;
    c.loading.strain_rate = plan.elastic_rate;
    c.loading.path = vec![SegmentSpec::Strain { target: STRAIN }];
    c.output.plot = false;
    Ok(c)
}

/// The slopes of `dem_calibrate::specimens::elastic_slopes` (the
/// calibration's own fit of the same ramp).
pub fn measure(run: &Run) -> Option<Elastic> {
    if !run.ok() {
        return None;
    }
    let (e, nx, nz) = dem_calibrate::specimens::elastic_slopes(run.samples())?;
    Some(Elastic {
        e,
        nu_x: nx,
        nu_z: nz,
        nu: 0.5 * (nx + nz),
        elements: run.stat(|s| s.n_elements as f64),
        runtime: run.runtime(),
    })
}

fn elastic_run(
    batch: &mut Batch,
    plan: &Plan,
    name: &str,
    n: usize,
    e_mu: f64,
    r_mu: f64,
) -> Option<Elastic> {
    let c = case(plan, n, e_mu, r_mu).ok()?;
    let r = batch.run(name, &c);
    measure(&r)
}

/// Runs check 1.
pub fn run(batch: &mut Batch, report: &mut Report, plan: &Plan) {
    let mut body = String::new();
    let _ = writeln!(
        body,
        "Uniaxial tension of a 50 mm cube (`specimen.domain` box) with sliding platens (`loading.platens: \
         sliding`: only y imposed at the platen layers, so the test is uniaxial), to a gauge strain of {STRAIN:e} \
         at a rate of {} /s, no damage model. E_M is the least-squares slope of stress against gauge strain over \
         the last 70 % of the ramp (intercept free: the first samples carry the start-up transient); nu_M is \
         the mean of -strain_x/strain and -strain_z/strain fitted the same way (lateral strains between the \
         layers along the x and z faces). At this rate the result is quasi-static: a rate 5 x lower changes \
         E_M by < 0.1 % at 500 and 5,000 elements (measured while writing this check).\n",
        plan.elastic_rate
    );
    let conv = convergence(batch, plan, &mut body);
    paper_checks(report, plan, &conv);
    let _ = writeln!(
        body,
        "Tolerances: the first reading (docs/model.md section 8) gives E_M 37.1-37.9 GPa and nu_M 0.204-0.207 for these formulas on a \
         periodic packing (no free faces), i.e. the paper's Table 2 to ~2 %. A finite specimen with free faces \
         reads a little softer, and a coarse packing scatters by a few %: E_M is accepted in [{}, {}] of \
         37.9 GPa and nu_M in 0.2 +- {} % (r_mu +- 0.05 moves nu_M by about +- 0.017, the first reading of docs/model.md); a larger miss \
         points to a bug. The change between the two finest counts is report-only: each count is another \
         packing, so part of it is scatter, not discretisation error.\n",
        signed_percent(E_M_BAND[0]),
        signed_percent(E_M_BAND[1]),
        percent(NU_M_TOL)
    );
    if !conv.is_empty() {
        convergence_figure(report, &conv, &mut body);
    }
    calibration(batch, report, plan, &mut body);
    report.section("1. Elastic calibration", body);
}

/// `factor - 1` as a signed percentage: 0.9 -> "-10 %".
fn signed_percent(factor: f64) -> String {
    let p = percent(factor - 1.0);
    if p.starts_with('-') {
        format!("{p} %")
    } else {
        format!("+{p} %")
    }
}

/// The convergence table with the element count, paper lattice values:
/// its rows into `body`, the measured counts returned.
fn convergence(batch: &mut Batch, plan: &Plan, body: &mut String) -> Vec<(usize, Elastic)> {
    let mut rows = Vec::new();
    let mut conv: Vec<(usize, Elastic)> = Vec::new();
    for &n in &plan.elastic_counts {
        match elastic_run(batch, plan, &format!("elastic/n{n}"), n, E_MU, R_MU) {
            Some(m) => {
                rows.push(vec![
                    n.to_string(),
                    sig(m.elements, 6),
                    format!("{:.2}", m.e * 1e-9),
                    format!("{:.3}", m.nu_x),
                    format!("{:.3}", m.nu_z),
                    format!("{:.3}", m.nu),
                    format!("{:.1}", m.runtime),
                ]);
                conv.push((n, m));
            }
            None => {
                let mut row = vec![n.to_string(), "run failed".into()];
                row.resize(7, String::new());
                rows.push(row);
            }
        }
    }
    let _ = writeln!(
        body,
        "### Paper lattice values (E_mu 182.29 GPa, nu_mu 0.3, r_mu 0.6) and convergence with element count\n\n{}",
        table(
            &[
                "spheres",
                "elements",
                "E_M (GPa)",
                "nu_x",
                "nu_z",
                "nu_M",
                "run time (s)"
            ],
            &rows
        )
    );
    conv
}

/// Checks 1a-1c: the paper-values run against the paper's Table 2, and the
/// change between the two finest counts.
fn paper_checks(report: &mut Report, plan: &Plan, conv: &[(usize, Elastic)]) {
    let paper = conv.iter().find(|(n, _)| *n == plan.elastic_n).map(|x| x.1);
    let [e_lo, e_hi] = E_M_BAND;
    let (nu_lo, nu_hi) = (NU_M * (1.0 - NU_M_TOL), NU_M * (1.0 + NU_M_TOL));
    match paper {
        Some(m) => {
            report.check(
                "1a",
                &format!("E_M, paper lattice values, {} elements", sig(m.elements, 5)),
                format!("{:.2} GPa", m.e * 1e-9),
                format!(
                    "{} GPa (paper), PASS in [{:.1}, {:.1}] ({}/{})",
                    E_M / 1e9,
                    e_lo * E_M / 1e9,
                    e_hi * E_M / 1e9,
                    signed_percent(e_lo),
                    signed_percent(e_hi)
                ),
                Verdict::of(m.e > e_lo * E_M && m.e < e_hi * E_M),
            );
            report.check(
                "1b",
                &format!(
                    "nu_M, paper lattice values, {} elements",
                    sig(m.elements, 5)
                ),
                format!("{:.3}", m.nu),
                format!(
                    "{NU_M} (paper), PASS in [{nu_lo:.2}, {nu_hi:.2}] (+-{} %)",
                    percent(NU_M_TOL)
                ),
                Verdict::of(m.nu > nu_lo && m.nu < nu_hi),
            );
        }
        None => report.check(
            "1a",
            "E_M and nu_M, paper lattice values",
            "run failed".into(),
            format!("{} GPa, {NU_M}", E_M / 1e9),
            Verdict::Fail,
        ),
    }
    if conv.len() >= 2 {
        let (n1, a) = conv[conv.len() - 2];
        let (n2, b) = conv[conv.len() - 1];
        report.check(
            "1c",
            &format!("E_M, nu_M change from {n1} to {n2} spheres"),
            format!(
                "{:+.1} %, {:+.1} %",
                100.0 * (b.e / a.e - 1.0),
                100.0 * (b.nu / a.nu - 1.0)
            ),
            "convergence (different packings: a few % of scatter)".into(),
            Verdict::Info,
        );
    }
}

/// The figure of E_M and nu_M against the element count.
fn convergence_figure(report: &Report, conv: &[(usize, Elastic)], body: &mut String) {
    let (path, link) = report.figure("elastic_convergence.png");
    let pts = |f: fn(&Elastic) -> f64| -> Vec<(f64, f64)> {
        conv.iter().map(|(_, m)| (m.elements, f(m))).collect()
    };
    let n_range = (conv[0].1.elements, conv[conv.len() - 1].1.elements);
    let line = |label: String, v: f64| Series {
        label,
        points: vec![(n_range.0, v), (n_range.1, v)],
        style: Style::Line,
    };
    let panel = |title: &str, y_desc: &str, series: Vec<Series>| Panel {
        title: title.into(),
        x_desc: "elements".into(),
        y_desc: y_desc.into(),
        log_x: true,
        log_y: false,
        series,
        legend: SeriesLabelPosition::UpperRight,
    };
    let series = |label: &str, points, style| Series {
        label: label.into(),
        points,
        style,
    };
    let res = figures::plot(
        &path,
        &[
            panel(
                "E_M, paper lattice values",
                "E_M (GPa)",
                vec![
                    series(
                        "DBM box, sliding platens",
                        pts(|m| m.e * 1e-9),
                        Style::LinePoints,
                    ),
                    line(format!("paper {} GPa", E_M / 1e9), E_M / 1e9),
                ],
            ),
            panel(
                "nu_M, paper lattice values",
                "nu_M",
                vec![
                    series("mean", pts(|m| m.nu), Style::LinePoints),
                    series("x faces", pts(|m| m.nu_x), Style::Points),
                    series("z faces", pts(|m| m.nu_z), Style::Points),
                    line(format!("paper {NU_M}"), NU_M),
                ],
            ),
        ],
        600,
        450,
    );
    match res {
        Ok(()) => {
            let _ = writeln!(
                body,
                "![E_M and nu_M against element count]({link})\n\n`{}` reproduces it.\n",
                report.command_for("elastic")
            );
        }
        Err(e) => {
            let _ = writeln!(body, "(figure failed: {e})\n");
        }
    }
}

/// Check 1d: the calibration's iterations and its verdict.
fn calibration(batch: &mut Batch, report: &mut Report, plan: &Plan, body: &mut String) {
    let (hist, found) = calibrate(batch, plan);
    let mut rows = Vec::new();
    for (k, (r, e_mu, m)) in hist.iter().enumerate() {
        rows.push(vec![
            k.to_string(),
            format!("{r:.4}"),
            format!("{:.2}", e_mu * 1e-9),
            m.map_or("failed".into(), |m| format!("{:.3}", m.e * 1e-9)),
            m.map_or(String::new(), |m| format!("{:.4}", m.nu)),
        ]);
    }
    let tol = percent(CALIBRATION_TOL);
    let target = format!("({} GPa, {NU_M})", E_M / 1e9);
    let _ = writeln!(
        body,
        "### Automatic calibration for (E_M, nu_M) = {target}, {} spheres\n\n\
         nu_M depends on r_mu alone (monotone, decreasing) and E_M is proportional to E_mu (linear elasticity): \
         each iteration moves r_mu by a secant step on nu_M(r_mu) (first step: the slope of the shipped map of \
         docs/model.md section 9) and sets E_mu = {} GPa / k(r_mu), with k = E_M/E_mu measured at the last run and \
         carried to the new r_mu by the map's ratio, until E_M is within {tol} % and nu_M within {tol} % of 0.2: \
         the elastic step of `dem-run calibrate` (`dem_calibrate::search::elastic_search`), one implementation. \
         nu_mu stays 0.3 (it barely matters).\n\n{}",
        plan.elastic_n,
        E_M / 1e9,
        table(
            &["iteration", "r_mu", "E_mu (GPa)", "E_M (GPa)", "nu_M"],
            &rows
        )
    );
    let what = format!("calibration to {target}, {} spheres", plan.elastic_n);
    let goal = format!("both within {tol} %");
    match found {
        Some((r, e_mu, m)) => report.check(
            "1d",
            &what,
            format!(
                "E_mu {:.2} GPa, r_mu {r:.4}: E_M {:.2} GPa, nu_M {:.4} ({} runs)",
                e_mu * 1e-9,
                m.e * 1e-9,
                m.nu,
                hist.len()
            ),
            goal,
            Verdict::Pass,
        ),
        None => report.check(
            "1d",
            &what,
            format!("not within {tol} % after the iteration limit"),
            goal,
            Verdict::Fail,
        ),
    }
}

type Iter = (f64, f64, Option<Elastic>);

/// The calibration of `dem-run calibrate`'s elastic step
/// (`dem_calibrate::search::elastic_search`) on this check's box: E_M and
/// nu_M both within CALIBRATION_TOL of the paper's, from the paper's lattice
/// values; the first run is the convergence table's paper-values run.
fn calibrate(batch: &mut Batch, plan: &Plan) -> (Vec<Iter>, Option<(f64, f64, Elastic)>) {
    let n = plan.elastic_n;
    let mut hist: Vec<Iter> = Vec::new();
    let search = dem_calibrate::search::elastic_search(
        (E_M, NU_M),
        (CALIBRATION_TOL, CALIBRATION_TOL * NU_M),
        (R_MU, E_MU),
        10,
        |r, e_mu| {
            let name = match hist.len() {
                0 => format!("elastic/n{n}"),
                k => format!("elastic/calib{k}"),
            };
            let m = elastic_run(batch, plan, &name, n, e_mu, r);
            hist.push((r, e_mu, m));
            m.map(|m| (m.e, m.nu))
        },
    );
    let found = search.found.and_then(|k| {
        let (r, e_mu, m) = hist[k];
        m.map(|m| (r, e_mu, m))
    });
    (hist, found)
}
