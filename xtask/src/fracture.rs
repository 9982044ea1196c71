//! Checks 2 and 3: monotonic tension (onset, peak, dissipated energy for
//! both eq. 4 area ratios) and monotonic compression (fc, fc/ft).

use std::fmt::Write as _;

use dem_run::batch::{Batch, Run};
use dem_run::case::Case;
use dem_solver::Sample;
use dem_solver::config::{AreaRatioSpec, PlatenSpec, SegmentSpec};

use crate::analysis::sig;
use crate::elastic::E_M;
use crate::figures;
use crate::report::{Report, Verdict, percent, table};
use crate::runner::shipped;
use crate::{Plan, Shared};

/// Paper Table 3.
pub const G_FI: f64 = 101.0;
/// Paper Table 3.
pub const EPS_EI: f64 = 7.18e-5;

/// Strain target of the sliding-platen compression runs.
const SLIDING_TARGET: f64 = -8e-3;

/// The alphas of the compression calibration (check 3d).
const ALPHAS: [f64; 4] = [1.0, 2.0, 4.0, 8.0];

/// Target of the calibration: fc/ft of concrete.
const FC_OVER_FT: f64 = 10.0;

/// Stress fractions of the peak (after it) at which W_damage is tabulated.
const FRACTIONS: [f64; 3] = [0.5, 0.3, 0.15];

/// The macroscopic onset: the secant modulus stays this fraction below the
/// initial slope.
const SECANT_DROP: f64 = 0.02;

/// A compression run reached its peak when it ends this fraction below it.
const PAST_PEAK: f64 = 0.02;

/// Check 2a: the first damaged bond, in eps_eI (closed interval).
const FIRST_DAMAGE_BAND: [f64; 2] = [0.4, 1.0];
/// Check 2b: the macroscopic onset, in eps_eI (closed interval).
const ONSET_BAND: [f64; 2] = [0.8, 1.25];
/// Check 2c: the peak, in the periodic cell's `PEAK_FACTOR E_M eps_eI`.
const PEAK_BAND: [f64; 2] = [0.7, 1.2];
/// docs/model.md section 8: the peak of a periodic cell, in E_M eps_eI.
const PEAK_FACTOR: f64 = 1.9;
/// Check 2d: W_damage per net ligament area, in G_fI, with `--full`.
const ENERGY_BAND_FULL: [f64; 2] = [0.9, 1.6];
/// Check 2d with `--quick`: coarse packings dissipate more (diffuse damage
/// beside the crack); see the tolerance text.
const ENERGY_BAND_QUICK: [f64; 2] = [0.9, 3.0];
/// Check 2e (report-only): the first reading's range with the ratio as printed, in G_fI.
const PRINTED_RATIO_RANGE: [f64; 2] = [0.4, 0.6];

/// What the tension check reads off one run.
pub struct TensionMetrics {
    /// Gauge strain of the first sample with damage.
    pub onset_first: f64,
    /// Gauge strain past which the secant modulus stays 2 % below the initial slope (pre-peak).
    pub onset_macro: f64,
    /// Peak net-section stress (Pa).
    pub peak: f64,
    /// Strain at the peak.
    pub strain_at_peak: f64,
    /// Initial slope (Pa).
    pub e_initial: f64,
    /// Damage dissipation / net section area (J/m^2).
    pub w_per_area: f64,
    /// Plus the elastic energy still stored at the end (upper bound at full separation).
    pub w_upper_per_area: f64,
    /// W_damage / area when the stress first falls below 0.5, 0.3, 0.15 x peak after it.
    pub w_at_fractions: [f64; 3],
}

/// Onsets, peak and energies of a tension run.
pub fn tension_metrics(run: &Run) -> Option<TensionMetrics> {
    let s: &[Sample] = run.samples();
    let sum = run.summary()?;
    if s.len() < 3 {
        return None;
    }
    let e0 = sum.e_initial_pa.unwrap_or(f64::NAN);
    let onset_first = s
        .iter()
        .find(|x| x.damage_mean > 0.0)
        .map_or(f64::NAN, |x| x.strain);
    let ip = (0..s.len())
        .max_by(|&a, &b| s[a].stress_pa.total_cmp(&s[b].stress_pa))
        .unwrap_or(0);
    let last_linear = (0..ip)
        .rev()
        .find(|&i| s[i].strain > 0.0 && s[i].stress_pa / s[i].strain >= (1.0 - SECANT_DROP) * e0);
    let onset_macro = last_linear.map_or(f64::NAN, |i| s[i + 1].strain);
    let area = sum.net_section_area_m2;
    let last = s[s.len() - 1];
    Some(TensionMetrics {
        onset_first,
        onset_macro,
        peak: sum.peak_stress_pa,
        strain_at_peak: sum.strain_at_peak,
        e_initial: e0,
        w_per_area: last.w_damage_j / area,
        w_upper_per_area: (last.w_damage_j + last.e_elastic_j - s[0].e_elastic_j) / area,
        w_at_fractions: FRACTIONS.map(|f| {
            let p = s[ip].stress_pa;
            s[ip..]
                .iter()
                .find(|x| x.stress_pa <= f * p)
                .map_or(f64::NAN, |x| x.w_damage_j / area)
        }),
    })
}

/// The target of the first segment of the path (NaN for a softening one).
fn first_target(c: &Case) -> f64 {
    match c.loading.path.first() {
        Some(
            SegmentSpec::Strain { target }
            | SegmentSpec::Stress { target }
            | SegmentSpec::StressOverPeak { target },
        ) => *target,
        _ => f64::NAN,
    }
}

/// A stress-strain figure of `check` into `body`.
fn stress_strain_figure(
    report: &Report,
    body: &mut String,
    (file, title, alt): (&str, &str, &str),
    check: &str,
    curves: &[(String, Vec<(f64, f64)>)],
) {
    if curves.is_empty() {
        return;
    }
    let (stem, link) = report.figure(file);
    match figures::stress_strain(&stem.with_extension(""), title, curves) {
        Ok(()) => {
            let _ = writeln!(
                body,
                "![{alt}]({link})\n\n`{}` reproduces it.\n",
                report.command_for(check)
            );
        }
        Err(e) => {
            let _ = writeln!(body, "(figure failed: {e})\n");
        }
    }
}

/// The eq. 4 area ratios of the tension check: the setting, its name in
/// the case and what it means.
const RATIOS: [(AreaRatioSpec, &str, &str); 2] = [
    (
        AreaRatioSpec::VoronoiOverBeam,
        "voronoi_over_beam",
        "default: G_I = (A_vorono/A_beam) G_fI",
    ),
    (
        AreaRatioSpec::BeamOverVoronoi,
        "beam_over_voronoi",
        "as printed: G_I = (A_beam/A_vorono) G_fI",
    ),
];

/// One tension run of the check: the ratio's name, what it means, the run.
type TensionRun = (&'static str, &'static str, Run);

/// Check 2: tension.
pub fn tension(batch: &mut Batch, report: &mut Report, plan: &Plan, shared: &mut Shared) {
    let mut body = String::new();
    let base = match shipped(&plan.case("tension_monotonic")) {
        Ok(c) => c,
        Err(e) => {
            report.check("2", "tension", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let with_ratio = |ratio: AreaRatioSpec, name: &str| {
        let mut c = base.clone();
        if let Some(d) = c.model.damage.as_mut() {
            d.area_ratio = ratio;
        }
        (format!("tension/{name}"), c)
    };
    batch.run_side_by_side(&RATIOS.map(|(ratio, name, _)| with_ratio(ratio, name)));
    let runs: Vec<TensionRun> = RATIOS
        .iter()
        .map(|&(ratio, name, label)| {
            let (run_name, c) = with_ratio(ratio, name);
            (name, label, batch.run_or_cap(&run_name, &c))
        })
        .collect();
    let _ = writeln!(
        body,
        "`{}` as shipped (double-notched prism, {} elements, glued platens, rate {} /s, softening until the \
         stress falls below {} x peak), once per eq. 4 area ratio (`model.damage.area_ratio`).\n",
        plan.case("tension_monotonic"),
        sig(runs[0].2.stat(|s| s.n_elements as f64), 5),
        base.loading.strain_rate,
        match base.loading.path.first() {
            Some(SegmentSpec::Softening { peak_fraction }) => *peak_fraction,
            _ => f64::NAN,
        },
    );
    let (curves, metrics) = tension_table(&runs, &mut body);
    let energy_band = if plan.quick {
        ENERGY_BAND_QUICK
    } else {
        ENERGY_BAND_FULL
    };
    tension_checks(report, &runs, &metrics, energy_band, shared);
    if let (Some(a), Some(b)) = (&metrics[0], &metrics[1]) {
        let ok = |w: f64| (energy_band[0] * G_FI..=energy_band[1] * G_FI).contains(&w);
        let verdict = match (ok(a.w_per_area), ok(b.w_per_area)) {
            (true, false) => {
                "the default (A_vorono/A_beam) is energy-consistent, the printed ratio is not"
            }
            (true, true) => "both within the band",
            (false, true) => "the printed ratio is, the default is not",
            (false, false) => "neither",
        };
        let _ = writeln!(
            body,
            "**Which eq. 4 ratio is energy-consistent:** {verdict} (default {:.2} G_fI, printed {:.2} G_fI){}.\n",
            a.w_per_area / G_FI,
            b.w_per_area / G_FI,
            if plan.quick {
                "; with the wide quick band this is indicative only, `--full` decides"
            } else {
                ""
            }
        );
    }
    tension_text(&mut body);
    stress_strain_figure(
        report,
        &mut body,
        (
            "tension.png",
            "Monotonic tension, both eq. 4 ratios",
            "tension stress-strain",
        ),
        "tension",
        &curves,
    );
    report.section("2. Tension", body);
}

/// The table of the tension runs into `body`; their curves and metrics.
#[allow(clippy::type_complexity)]
fn tension_table(
    runs: &[TensionRun],
    body: &mut String,
) -> (Vec<(String, Vec<(f64, f64)>)>, Vec<Option<TensionMetrics>>) {
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    let mut metrics = Vec::new();
    for (ratio, label, r) in runs {
        let m = if r.ok() { tension_metrics(r) } else { None };
        let g = |w: f64| format!("{w:.1} ({:.3} G_f)", w / G_FI);
        let mut row = match &m {
            Some(m) => vec![
                format!("`{ratio}` ({label})"),
                format!("{:.2}", m.e_initial * 1e-9),
                format!("{:.3}", m.onset_first / EPS_EI),
                format!("{:.3}", m.onset_macro / EPS_EI),
                format!("{:.3}", m.peak * 1e-6),
                format!("{:.2e}", m.strain_at_peak),
                g(m.w_per_area),
                m.w_at_fractions
                    .iter()
                    .map(|w| format!("{:.2}", w / G_FI))
                    .collect::<Vec<_>>()
                    .join(" / "),
                g(m.w_upper_per_area),
            ],
            None => {
                let mut row = vec![format!("`{ratio}`"), r.outcome()];
                row.resize(9, String::new());
                row
            }
        };
        row.extend([format!("{:.1}", r.runtime()), r.notes.join("; ")]);
        rows.push(row);
        if r.ok() {
            curves.push((
                ratio.to_string(),
                r.samples()
                    .iter()
                    .map(|s| (s.strain, s.stress_pa))
                    .collect::<Vec<_>>(),
            ));
        }
        metrics.push(m);
    }
    let secant = format!("{} % secant drop / eps_eI", percent(SECANT_DROP));
    let fractions = format!(
        "/ G_f at {} x peak",
        FRACTIONS.map(|f| f.to_string()).join(" / ")
    );
    let _ = writeln!(
        body,
        "{}",
        table(
            &[
                "area ratio",
                "initial slope (GPa)",
                "first damage / eps_eI",
                &secant,
                "peak (MPa)",
                "strain at peak",
                "W_damage / A_net at the end (J/m^2)",
                &fractions,
                "+ E_el left / A_net",
                "run time (s)",
                "note"
            ],
            &rows
        )
    );
    (curves, metrics)
}

/// Checks 2a-2e.
fn tension_checks(
    report: &mut Report,
    runs: &[TensionRun],
    metrics: &[Option<TensionMetrics>],
    energy_band: [f64; 2],
    shared: &mut Shared,
) {
    let peak_ref = PEAK_FACTOR * E_M * EPS_EI;
    let within = |v: f64, [lo, hi]: [f64; 2], unit: f64| v >= lo * unit && v <= hi * unit;
    if let Some(m) = &metrics[0] {
        shared.ft = Some(m.peak);
        let [lo, hi] = FIRST_DAMAGE_BAND;
        report.check(
            "2a",
            "tension: first damaged bond (first sample with damage > 0)",
            format!(
                "strain {:.3e} = {:.2} eps_eI",
                m.onset_first,
                m.onset_first / EPS_EI
            ),
            format!("eps_eI = {EPS_EI:e}, PASS in [{lo:.1}, {hi:.1}] eps_eI"),
            Verdict::of(within(m.onset_first, FIRST_DAMAGE_BAND, EPS_EI)),
        );
        let [lo, hi] = ONSET_BAND;
        report.check(
            "2b",
            &format!(
                "tension: macroscopic damage onset (secant {} % below the initial slope)",
                percent(SECANT_DROP)
            ),
            format!(
                "strain {:.3e} = {:.2} eps_eI",
                m.onset_macro,
                m.onset_macro / EPS_EI
            ),
            format!("eps_eI (paper section 4), PASS in [{lo}, {hi}] eps_eI"),
            Verdict::of(within(m.onset_macro, ONSET_BAND, EPS_EI)),
        );
        let [lo, hi] = PEAK_BAND;
        report.check(
            "2c",
            "tension: peak net-section stress",
            format!(
                "{:.2} MPa at strain {:.2e}",
                m.peak * 1e-6,
                m.strain_at_peak
            ),
            format!(
                "{PEAK_FACTOR} E_M eps_eI = {:.2} MPa (periodic cell), PASS in [{lo}, {hi}] x that",
                peak_ref * 1e-6
            ),
            Verdict::of(within(m.peak, PEAK_BAND, peak_ref)),
        );
        let [lo, hi] = energy_band;
        report.check(
            "2d",
            "tension: W_damage / net ligament area, default eq. 4 ratio",
            format!(
                "{:.1} J/m^2 = {:.2} G_fI",
                m.w_per_area,
                m.w_per_area / G_FI
            ),
            format!("G_fI = {G_FI} J/m^2, PASS in [{lo}, {hi}] G_fI"),
            Verdict::of(within(m.w_per_area, energy_band, G_FI)),
        );
    } else {
        report.check(
            "2a",
            "tension run (default ratio)",
            runs[0].2.outcome(),
            "completed".into(),
            Verdict::Fail,
        );
    }
    let [lo, hi] = PRINTED_RATIO_RANGE;
    match &metrics[1] {
        Some(m) => report.check(
            "2e",
            "tension: W_damage / net ligament area, eq. 4 ratio as printed",
            format!(
                "{:.1} J/m^2 = {:.2} G_fI",
                m.w_per_area,
                m.w_per_area / G_FI
            ),
            format!("the first reading expects {lo}-{hi} G_fI (not energy-consistent)"),
            Verdict::Info,
        ),
        None => report.check(
            "2e",
            "tension, eq. 4 ratio as printed",
            runs[1].2.outcome(),
            "completed".into(),
            Verdict::Info,
        ),
    }
}

/// The definitions and tolerances of check 2.
fn tension_text(body: &mut String) {
    let band = |[lo, hi]: [f64; 2]| format!("[{lo:.1}, {hi:.1}]");
    let _ = writeln!(
        body,
        "Definitions and tolerances. *First damage*: the first sample with a mean damage > 0. In a \
         heterogeneous lattice the most strained bond reaches its onset before the mean strain does, and \
         the notches concentrate the strain; it must not come after eps_eI, and more than {} x earlier would \
         mean a wrong onset opening. *Macroscopic onset*: the strain past which the secant modulus \
         stays more than {} % below the initial slope (before the peak); the paper states that the curve \
         leaves the linear branch at eps_eI, accepted within [{}, {}] eps_eI. *Peak*: docs/model.md section 8 \
         expects ~{PEAK_FACTOR} E_M eps_eI = {:.2} MPa on a periodic cell and a lower net-section peak for a notched \
         specimen; [{}, {}] x that (the estimate is a 300-sphere cell; the peak of the notched prism \
         scattered by about +-10 % between packings of 500 to 5,000 elements while this check was written: \
         5.1 to 5.8 MPa). *Energy*: W_damage at the end of the run over the net ligament area (the notched \
         section); the first reading expects 0.9-1.3 G_f for a rough crack with the default ratio (1.4-1.5 on a \
         periodic cell with diffuse damage) and {}-{} G_f with the printed ratio; `--full` accepts {} G_f. \
         `--quick` accepts {} G_f: a coarse packing spreads the damage over much of the \
         notch region (mean bond damage ~0.2 against ~0.1 at 5,000 elements), and the dissipation per \
         ligament area measured while this check was written fell with refinement, 2.0 (500 elements), 2.3 \
         (1,000), 1.6 (2,000), 1.13 G_f (5,000; printed ratio 0.50), so the quick band catches a wrong \
         factor but cannot tell the two ratios apart. The column `+ E_el left` adds the elastic energy \
         still stored at the end (mostly in the softening bonds of the crack): an upper bound of the energy \
         at full separation. The initial slope is that of the notched specimen over its net section (stiffer \
         than E_M: the gauge also spans the unnotched part).\n",
        1.0 / FIRST_DAMAGE_BAND[0],
        percent(SECANT_DROP),
        ONSET_BAND[0],
        ONSET_BAND[1],
        PEAK_FACTOR * E_M * EPS_EI * 1e-6,
        PEAK_BAND[0],
        PEAK_BAND[1],
        PRINTED_RATIO_RANGE[0],
        PRINTED_RATIO_RANGE[1],
        band(ENERGY_BAND_FULL),
        band(ENERGY_BAND_QUICK),
    );
}

/// One compression run: its strength and whether it passed its peak.
#[derive(Clone, Copy)]
struct Strength {
    fc: f64,
    peaked: bool,
}

impl Strength {
    /// `fc` (from `min_stress_pa`) of a completed run, and whether its
    /// last stress lies past the peak.
    fn of(r: &Run) -> Strength {
        let fc = -r.stat(|s| s.min_stress_pa);
        let end = r.samples().last().map_or(f64::NAN, |x| -x.stress_pa);
        Strength {
            fc,
            peaked: end < (1.0 - PAST_PEAK) * fc,
        }
    }

    /// `">= "` when the run ended before its peak (a lower bound).
    fn bound(self) -> &'static str {
        if self.peaked { "" } else { ">= " }
    }
}

/// The strain at the lowest stress of a run.
fn strain_at_min(s: &[Sample]) -> f64 {
    s.iter()
        .min_by(|a, b| a.stress_pa.total_cmp(&b.stress_pa))
        .map_or(f64::NAN, |x| x.strain)
}

/// The compression case with sliding platens (to [`SLIDING_TARGET`]: far
/// enough for the uniaxial peak; the shipped -4e-3 ends just before it at
/// 5,000 elements) or glued ones.
fn sliding(base: &Case, platens: PlatenSpec) -> Case {
    let mut c = base.clone();
    c.loading.platens = platens;
    if platens == PlatenSpec::Sliding {
        c.loading.path = vec![SegmentSpec::Strain {
            target: SLIDING_TARGET,
        }];
    }
    c
}

/// Check 3: compression.
pub fn compression(batch: &mut Batch, report: &mut Report, plan: &Plan, shared: &Shared) {
    let mut body = String::new();
    let base = match shipped(&plan.case("compression_monotonic")) {
        Ok(c) => c,
        Err(e) => {
            report.check("3", "compression", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let ft = match shared.ft {
        Some(f) => f,
        None => shipped(&plan.case("tension_monotonic"))
            .ok()
            .map(|c| batch.run_or_cap("compression/tension_for_ft", &c))
            .filter(Run::ok)
            .map_or(f64::NAN, |r| r.stat(|s| s.peak_stress_pa)),
    };
    let platens = [
        (
            PlatenSpec::Sliding,
            "sliding",
            "sliding (uniaxial: the check)",
        ),
        (
            PlatenSpec::Glued,
            "glued",
            "glued (as shipped, report-only)",
        ),
    ];
    let platen_case =
        |p: PlatenSpec, name: &str| (format!("compression/{name}"), sliding(&base, p));
    batch.run_side_by_side(&platens.map(|(p, name, _)| platen_case(p, name)));
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    let mut strengths = Vec::new();
    for (p, name, what) in platens {
        let (run_name, c) = platen_case(p, name);
        let r = batch.run_or_cap(&run_name, &c);
        if !r.ok() {
            let mut row = vec![what.to_string(), r.outcome()];
            row.resize(5, String::new());
            rows.push(row);
            strengths.push(None);
            continue;
        }
        let s = r.samples();
        let st = Strength::of(&r);
        rows.push(vec![
            what.into(),
            format!("{}{:.1}", st.bound(), st.fc * 1e-6),
            format!("{:.2e}", strain_at_min(s)),
            if st.peaked {
                "peak reached".into()
            } else {
                format!(
                    "no peak by strain {:.1e} (end of the path)",
                    s.last().map_or(0.0, |x| x.strain)
                )
            },
            format!("{:.1}", r.runtime()),
        ]);
        curves.push((
            format!("platens {name}"),
            s.iter()
                .map(|x| (x.strain, x.stress_pa))
                .collect::<Vec<_>>(),
        ));
        strengths.push(Some(st));
    }
    let _ = writeln!(
        body,
        "`{}` (alpha = {}, closure on) to the shipped strain target {}, with sliding platens (`loading.platens: \
         sliding`: no lateral restraint at the platens, so the test is uniaxial and fc is the material's) and \
         as shipped with glued platens (lateral translation and rotation of the platen layers fixed: a \
         confined test, report-only). f_t = {:.2} MPa from the tension check (default ratio).\n\n{}",
        plan.case("compression_monotonic"),
        base.model.damage.as_ref().map_or(f64::NAN, |d| d.alpha),
        first_target(&base),
        ft * 1e-6,
        table(
            &["platens", "fc (MPa)", "strain at fc", "", "run time (s)"],
            &rows
        )
    );
    compression_checks(report, strengths[0], strengths[1], ft);
    let _ = writeln!(
        body,
        "For concrete the uniaxial fc/ft is typically 8-15 (about {FC_OVER_FT}). The paper does not fix fc/ft: it \
         calibrates alpha on a fracture test with mode II* mechanisms such as compression (paper section 2, \
         its ref. [12]), so fc/ft at alpha = 8 is report-only and the calibration of alpha for fc/ft = {FC_OVER_FT} \
         below is the check. A run that ends before the peak gives a lower bound of fc (`>=`). The sliding \
         run goes to strain {SLIDING_TARGET:e} so that it passes the peak.\n"
    );
    alpha_calibration(batch, report, &mut body);
    stress_strain_figure(
        report,
        &mut body,
        (
            "compression.png",
            "Monotonic compression",
            "compression stress-strain",
        ),
        "compression",
        &curves,
    );
    report.section("3. Compression", body);
}

/// Checks 3a-3c (report-only, or a failure when the sliding run failed).
fn compression_checks(
    report: &mut Report,
    main: Option<Strength>,
    glued: Option<Strength>,
    ft: f64,
) {
    match main {
        Some(st) => {
            report.check(
                "3a",
                "compression strength fc (sliding platens, alpha 8)",
                format!("{}{:.1} MPa", st.bound(), st.fc * 1e-6),
                "concrete of E 38 GPa: ~30-60 MPa".into(),
                Verdict::Info,
            );
            report.check(
                "3b",
                "fc/ft (sliding platens, alpha 8)",
                format!("{}{:.1}", st.bound(), st.fc / ft),
                format!(
                    "concrete ~{FC_OVER_FT} (report-only: alpha is the parameter the paper calibrates on \
                     compression, see 3d)"
                ),
                Verdict::Info,
            );
        }
        None => report.check(
            "3a",
            "compression run (sliding platens)",
            "failed".into(),
            "completed".into(),
            Verdict::Fail,
        ),
    }
    if let Some(st) = glued {
        report.check(
            "3c",
            "fc/ft with glued platens (the shipped case)",
            format!("{}{:.1}", st.bound(), st.fc / ft),
            "confined: above the uniaxial value (report-only)".into(),
            Verdict::Info,
        );
    }
}

/// Check 3d: fc/ft against alpha (tension and sliding-platen compression at
/// each alpha, on the small specimen of `cases/small` whatever the mode: 8
/// runs of ~10 s), and the alpha that gives fc/ft = 10 (log-log
/// interpolation between the bracketing alphas).
fn alpha_calibration(batch: &mut Batch, report: &mut Report, body: &mut String) {
    let (tension, compression) = match (
        shipped("cases/small/tension_monotonic.json"),
        shipped("cases/small/compression_monotonic.json"),
    ) {
        (Ok(t), Ok(c)) => (t, c),
        (Err(e), _) | (_, Err(e)) => {
            report.check("3d", "alpha calibration", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let cases = |alpha: f64| {
        let mut t = tension.clone();
        let mut c = sliding(&compression, PlatenSpec::Sliding);
        for d in [&mut t, &mut c]
            .into_iter()
            .filter_map(|c| c.model.damage.as_mut())
        {
            d.alpha = alpha;
        }
        [
            (format!("compression/alpha{alpha}/tension"), t),
            (format!("compression/alpha{alpha}/compression"), c),
        ]
    };
    batch.run_side_by_side(&ALPHAS.into_iter().flat_map(cases).collect::<Vec<_>>());
    let mut rows = Vec::new();
    let mut points = Vec::new();
    let mut all_peaked = true;
    for alpha in ALPHAS {
        let [(tn, t), (cn, c)] = cases(alpha);
        let rt = batch.run_or_cap(&tn, &t);
        let rc = batch.run_or_cap(&cn, &c);
        if !rt.ok() || !rc.ok() {
            all_peaked = false;
            let mut row = vec![format!("{alpha}"), rt.outcome(), rc.outcome()];
            row.resize(6, String::new());
            rows.push(row);
            continue;
        }
        let ft = rt.stat(|s| s.peak_stress_pa);
        let st = Strength::of(&rc);
        all_peaked &= st.peaked;
        rows.push(vec![
            format!("{alpha}"),
            format!("{:.2}", ft * 1e-6),
            format!("{}{:.1}", st.bound(), st.fc * 1e-6),
            format!("{}{:.1}", st.bound(), st.fc / ft),
            format!("{:.2e}", strain_at_min(rc.samples())),
            format!("{:.1}", rt.runtime() + rc.runtime()),
        ]);
        points.push((alpha, st.fc / ft));
    }
    let monotone = points.windows(2).all(|w| w[1].1 > w[0].1);
    let found = points.windows(2).find_map(|w| {
        let ((a0, r0), (a1, r1)) = (w[0], w[1]);
        ((r0 - FC_OVER_FT) * (r1 - FC_OVER_FT) <= 0.0).then(|| {
            let t = (FC_OVER_FT.ln() - r0.ln()) / (r1.ln() - r0.ln());
            (a0.ln() + t * (a1.ln() - a0.ln())).exp()
        })
    });
    let _ = writeln!(
        body,
        "### Calibration of alpha for fc/ft = {FC_OVER_FT}\n\nTension (`cases/small/tension_monotonic.json`, f_t = its \
         peak) and sliding-platen compression to strain {SLIDING_TARGET:e} (`cases/small/compression_monotonic.json`) \
         at each alpha, on the ~500-element specimen in both modes (8 runs).\n\n{}",
        table(
            &[
                "alpha",
                "f_t (MPa)",
                "fc (MPa)",
                "fc/ft",
                "strain at fc",
                "run time (s)"
            ],
            &rows
        )
    );
    let ratios = points
        .iter()
        .map(|(a, r)| format!("{r:.1} at {a}"))
        .collect::<Vec<_>>()
        .join(", ");
    let (first, last) = (ALPHAS[0], ALPHAS[ALPHAS.len() - 1]);
    let measured = match found {
        Some(a) => format!("alpha = {a:.2} (fc/ft: {ratios})"),
        None => format!("not bracketed by alpha in [{first}, {last}] (fc/ft: {ratios})"),
    };
    let _ = writeln!(
        body,
        "Result: {measured}. PASS when every run reaches its compressive peak, fc/ft grows with alpha and \
         fc/ft = {FC_OVER_FT} lies inside the range of alphas.\n"
    );
    report.check(
        "3d",
        &format!("alpha giving fc/ft = {FC_OVER_FT} (small specimen, sliding platens)"),
        measured,
        format!("found inside [{first}, {last}], fc/ft increasing with alpha"),
        Verdict::of(all_peaked && monotone && found.is_some()),
    );
}
