//! Checks 2 and 3: monotonic tension (onset, peak, dissipated energy for
//! both eq. 4 area ratios) and monotonic compression (fc, fc/ft).

use std::fmt::Write as _;

use dem_solver::Sample;
use serde_json::json;

use crate::analysis::sig;
use crate::elastic::E_M;
use crate::figures;
use crate::report::{Report, Verdict, table};
use crate::runner::{Run, Runner, num, set};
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
    let s: &[Sample] = &run.series;
    if s.len() < 3 {
        return None;
    }
    let e0 = run.s("e_initial_pa");
    let onset_first = s
        .iter()
        .find(|x| x.damage_mean > 0.0)
        .map_or(f64::NAN, |x| x.strain);
    let ip = (0..s.len())
        .max_by(|&a, &b| s[a].stress_pa.total_cmp(&s[b].stress_pa))
        .unwrap_or(0);
    let last_linear = (0..ip)
        .rev()
        .find(|&i| s[i].strain > 0.0 && s[i].stress_pa / s[i].strain >= 0.98 * e0);
    let onset_macro = last_linear.map_or(f64::NAN, |i| s[i + 1].strain);
    let area = run.s("net_section_area_m2");
    let last = s[s.len() - 1];
    Some(TensionMetrics {
        onset_first,
        onset_macro,
        peak: run.s("peak_stress_pa"),
        strain_at_peak: run.s("strain_at_peak"),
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

/// Check 2: tension.
pub fn tension(runner: &mut Runner, report: &mut Report, plan: &Plan, shared: &mut Shared) {
    let mut body = String::new();
    let base = match runner.case(&plan.case("tension_monotonic")) {
        Ok(c) => c,
        Err(e) => {
            report.check("2", "tension", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let ratios = [
        ("voronoi_over_beam", "default: G_I = (A_vorono/A_beam) G_fI"),
        (
            "beam_over_voronoi",
            "as printed: G_I = (A_beam/A_vorono) G_fI",
        ),
    ];
    let with_ratio = |ratio: &str| {
        let mut c = base.clone();
        set(&mut c, "model.damage.area_ratio", json!(ratio));
        (format!("tension/{ratio}"), c)
    };
    runner.run_side_by_side(&ratios.map(|(ratio, _)| with_ratio(ratio)));
    let mut runs = Vec::new();
    for (ratio, label) in ratios {
        let (name, c) = with_ratio(ratio);
        let r = runner.run_or_cap(&name, &c);
        runs.push((ratio, label, r));
    }
    let n_el = runs[0].2.s("n_elements");
    let _ = writeln!(
        body,
        "`{}` as shipped (double-notched prism, {} elements, glued platens, rate {} /s, softening until the \
         stress falls below {} x peak), once per eq. 4 area ratio (`model.damage.area_ratio`).\n",
        plan.case("tension_monotonic"),
        sig(n_el, 5),
        num(&base, "loading.strain_rate"),
        num(&base, "loading.path.0.peak_fraction"),
    );
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    let mut metrics = Vec::new();
    for (ratio, label, r) in &runs {
        let m = if r.ok() { tension_metrics(r) } else { None };
        match &m {
            Some(m) => rows.push(vec![
                format!("`{ratio}` ({label})"),
                format!("{:.2}", m.e_initial * 1e-9),
                format!("{:.3}", m.onset_first / EPS_EI),
                format!("{:.3}", m.onset_macro / EPS_EI),
                format!("{:.3}", m.peak * 1e-6),
                format!("{:.2e}", m.strain_at_peak),
                format!("{:.1} ({:.3} G_f)", m.w_per_area, m.w_per_area / G_FI),
                m.w_at_fractions
                    .iter()
                    .map(|w| format!("{:.2}", w / G_FI))
                    .collect::<Vec<_>>()
                    .join(" / "),
                format!(
                    "{:.1} ({:.3} G_f)",
                    m.w_upper_per_area,
                    m.w_upper_per_area / G_FI
                ),
                format!("{:.1}", r.runtime()),
                r.notes.join("; "),
            ]),
            None => rows.push(vec![
                format!("`{ratio}`"),
                r.outcome(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                format!("{:.1}", r.runtime()),
                r.notes.join("; "),
            ]),
        }
        if r.ok() {
            curves.push((
                ratio.to_string(),
                r.series
                    .iter()
                    .map(|s| (s.strain, s.stress_pa))
                    .collect::<Vec<_>>(),
            ));
        }
        metrics.push(m);
    }
    let _ = writeln!(
        body,
        "{}",
        table(
            &[
                "area ratio",
                "initial slope (GPa)",
                "first damage / eps_eI",
                "2 % secant drop / eps_eI",
                "peak (MPa)",
                "strain at peak",
                "W_damage / A_net at the end (J/m^2)",
                "/ G_f at 0.5 / 0.3 / 0.15 x peak",
                "+ E_el left / A_net",
                "run time (s)",
                "note"
            ],
            &rows
        )
    );
    let peak_ref = 1.9 * E_M * EPS_EI;
    // Energy band: coarse packings dissipate more (diffuse damage beside the
    // crack); see the tolerance text.
    let w_hi = if plan.quick { 3.0 } else { 1.6 };
    if let Some(m) = &metrics[0] {
        shared.ft = Some(m.peak);
        report.check(
            "2a",
            "tension: first damaged bond (first sample with damage > 0)",
            format!(
                "strain {:.3e} = {:.2} eps_eI",
                m.onset_first,
                m.onset_first / EPS_EI
            ),
            "eps_eI = 7.18e-5, PASS in [0.4, 1.0] eps_eI".into(),
            Verdict::of(m.onset_first >= 0.4 * EPS_EI && m.onset_first <= 1.0 * EPS_EI),
        );
        report.check(
            "2b",
            "tension: macroscopic damage onset (secant 2 % below the initial slope)",
            format!(
                "strain {:.3e} = {:.2} eps_eI",
                m.onset_macro,
                m.onset_macro / EPS_EI
            ),
            "eps_eI (paper section 4), PASS in [0.8, 1.25] eps_eI".into(),
            Verdict::of(m.onset_macro >= 0.8 * EPS_EI && m.onset_macro <= 1.25 * EPS_EI),
        );
        report.check(
            "2c",
            "tension: peak net-section stress",
            format!(
                "{:.2} MPa at strain {:.2e}",
                m.peak * 1e-6,
                m.strain_at_peak
            ),
            format!(
                "1.9 E_M eps_eI = {:.2} MPa (periodic cell), PASS in [0.7, 1.2] x that",
                peak_ref * 1e-6
            ),
            Verdict::of(m.peak >= 0.7 * peak_ref && m.peak <= 1.2 * peak_ref),
        );
        report.check(
            "2d",
            "tension: W_damage / net ligament area, default eq. 4 ratio",
            format!(
                "{:.1} J/m^2 = {:.2} G_fI",
                m.w_per_area,
                m.w_per_area / G_FI
            ),
            format!("G_fI = 101 J/m^2, PASS in [0.9, {w_hi}] G_fI"),
            Verdict::of(m.w_per_area >= 0.9 * G_FI && m.w_per_area <= w_hi * G_FI),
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
    match &metrics[1] {
        Some(m) => report.check(
            "2e",
            "tension: W_damage / net ligament area, eq. 4 ratio as printed",
            format!(
                "{:.1} J/m^2 = {:.2} G_fI",
                m.w_per_area,
                m.w_per_area / G_FI
            ),
            "MODEL.md expects 0.4-0.6 G_fI (not energy-consistent)".into(),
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
    if let (Some(a), Some(b)) = (&metrics[0], &metrics[1]) {
        let ok = |w: f64| (0.9 * G_FI..=w_hi * G_FI).contains(&w);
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
    let _ = writeln!(
        body,
        "Definitions and tolerances. *First damage*: the first sample with a mean damage > 0. In a \
         heterogeneous lattice the most strained bond reaches its onset before the mean strain does, and \
         the notches concentrate the strain; it must not come after eps_eI, and more than 2.5 x earlier would \
         mean a wrong onset opening. *Macroscopic onset*: the strain past which the secant modulus \
         stays more than 2 % below the initial slope (before the peak); the paper states that the curve \
         leaves the linear branch at eps_eI, accepted within [0.8, 1.25] eps_eI. *Peak*: MODEL.md section 6 \
         expects ~1.9 E_M eps_eI = {:.2} MPa on a periodic cell and a lower net-section peak for a notched \
         specimen; [0.7, 1.2] x that (the estimate is a 300-sphere cell; the peak of the notched prism \
         scattered by about +-10 % between packings of 500 to 5,000 elements while this check was written: \
         5.1 to 5.8 MPa). *Energy*: W_damage at the end of the run over the net ligament area (the notched \
         section); MODEL.md expects 0.9-1.3 G_f for a rough crack with the default ratio (1.4-1.5 on a \
         periodic cell with diffuse damage) and 0.4-0.6 G_f with the printed ratio; `--full` accepts [0.9, \
         1.6] G_f. `--quick` accepts [0.9, 3.0] G_f: a coarse packing spreads the damage over much of the \
         notch region (mean bond damage ~0.2 against ~0.1 at 5,000 elements), and the dissipation per \
         ligament area measured while this check was written fell with refinement, 2.0 (500 elements), 2.3 \
         (1,000), 1.6 (2,000), 1.13 G_f (5,000; printed ratio 0.50), so the quick band catches a wrong \
         factor but cannot tell the two ratios apart. The column `+ E_el left` adds the elastic energy \
         still stored at the end (mostly in the softening bonds of the crack): an upper bound of the energy \
         at full separation. The initial slope is that of the notched specimen over its net section (stiffer \
         than E_M: the gauge also spans the unnotched part).\n",
        peak_ref * 1e-6
    );
    if !curves.is_empty() {
        let (stem, link) = report.figure("tension.png");
        match figures::stress_strain(
            &stem.with_extension(""),
            "Monotonic tension, both eq. 4 ratios",
            &curves,
        ) {
            Ok(()) => {
                let _ = writeln!(
                    body,
                    "![tension stress-strain]({link})\n\n`{}` reproduces it.\n",
                    report.command_for("tension")
                );
            }
            Err(e) => {
                let _ = writeln!(body, "(figure failed: {e})\n");
            }
        }
    }
    report.section("2. Tension", body);
}

/// Check 3: compression.
pub fn compression(runner: &mut Runner, report: &mut Report, plan: &Plan, shared: &Shared) {
    let mut body = String::new();
    let base = match runner.case(&plan.case("compression_monotonic")) {
        Ok(c) => c,
        Err(e) => {
            report.check("3", "compression", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let ft = match shared.ft {
        Some(f) => f,
        None => {
            let t = runner.case(&plan.case("tension_monotonic")).ok();
            t.map(|c| runner.run_or_cap("compression/tension_for_ft", &c))
                .filter(Run::ok)
                .map_or(f64::NAN, |r| r.s("peak_stress_pa"))
        }
    };
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    let mut main = None;
    let mut glued = None;
    let platen_case = |platens: &str| {
        let mut c = base.clone();
        set(&mut c, "loading.platens", json!(platens));
        if platens == "sliding" {
            // Far enough for the uniaxial peak (the shipped -4e-3 ends just before it at 5,000 elements).
            set(
                &mut c,
                "loading.path",
                json!([{"kind": "strain", "target": SLIDING_TARGET}]),
            );
        }
        (format!("compression/{platens}"), c)
    };
    runner.run_side_by_side(&[platen_case("sliding"), platen_case("glued")]);
    for (platens, name) in [
        ("sliding", "sliding (uniaxial: the check)"),
        ("glued", "glued (as shipped, report-only)"),
    ] {
        let (run_name, c) = platen_case(platens);
        let r = runner.run_or_cap(&run_name, &c);
        if !r.ok() {
            rows.push(vec![
                name.into(),
                r.outcome(),
                String::new(),
                String::new(),
                String::new(),
            ]);
            continue;
        }
        let s = &r.series;
        let fc = -r.s("min_stress_pa");
        let end = s.last().map_or(f64::NAN, |x| -x.stress_pa);
        let at = s
            .iter()
            .min_by(|a, b| a.stress_pa.total_cmp(&b.stress_pa))
            .map_or(f64::NAN, |x| x.strain);
        let peaked = end < 0.98 * fc;
        rows.push(vec![
            name.into(),
            format!("{}{:.1}", if peaked { "" } else { ">= " }, fc * 1e-6),
            format!("{at:.2e}"),
            if peaked {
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
            format!("platens {platens}"),
            s.iter()
                .map(|x| (x.strain, x.stress_pa))
                .collect::<Vec<_>>(),
        ));
        if platens == "sliding" {
            main = Some((fc, peaked));
        } else {
            glued = Some((fc, peaked));
        }
    }
    let _ = writeln!(
        body,
        "`{}` (alpha = {}, closure on) to the shipped strain target {}, with sliding platens (`loading.platens: \
         sliding`: no lateral restraint at the platens, so the test is uniaxial and fc is the material's) and \
         as shipped with glued platens (lateral translation and rotation of the platen layers fixed: a \
         confined test, report-only). f_t = {:.2} MPa from the tension check (default ratio).\n\n{}",
        plan.case("compression_monotonic"),
        num(&base, "model.damage.alpha"),
        num(&base, "loading.path.0.target"),
        ft * 1e-6,
        table(
            &["platens", "fc (MPa)", "strain at fc", "", "run time (s)"],
            &rows
        )
    );
    match main {
        Some((fc, peaked)) => {
            report.check(
                "3a",
                "compression strength fc (sliding platens, alpha 8)",
                format!("{}{:.1} MPa", if peaked { "" } else { ">= " }, fc * 1e-6),
                "concrete of E 38 GPa: ~30-60 MPa".into(),
                Verdict::Info,
            );
            let ratio = fc / ft;
            report.check(
                "3b",
                "fc/ft (sliding platens, alpha 8)",
                format!("{}{ratio:.1}", if peaked { "" } else { ">= " }),
                "concrete ~10 (report-only: alpha is the parameter the paper calibrates on compression, see 3d)"
                    .into(),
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
    if let Some((fc, peaked)) = glued {
        report.check(
            "3c",
            "fc/ft with glued platens (the shipped case)",
            format!("{}{:.1}", if peaked { "" } else { ">= " }, fc / ft),
            "confined: above the uniaxial value (report-only)".into(),
            Verdict::Info,
        );
    }
    let _ = writeln!(
        body,
        "For concrete the uniaxial fc/ft is typically 8-15 (about 10). The paper does not fix fc/ft: it \
         calibrates alpha on a fracture test with mode II* mechanisms such as compression (paper section 2, \
         its ref. [12]), so fc/ft at alpha = 8 is report-only and the calibration of alpha for fc/ft = 10 \
         below is the check. A run that ends before the peak gives a lower bound of fc (`>=`). The sliding \
         run goes to strain {SLIDING_TARGET:e} so that it passes the peak.\n"
    );
    alpha_calibration(runner, report, &mut body);
    if !curves.is_empty() {
        let (stem, link) = report.figure("compression.png");
        match figures::stress_strain(&stem.with_extension(""), "Monotonic compression", &curves) {
            Ok(()) => {
                let _ = writeln!(
                    body,
                    "![compression stress-strain]({link})\n\n`{}` reproduces it.\n",
                    report.command_for("compression")
                );
            }
            Err(e) => {
                let _ = writeln!(body, "(figure failed: {e})\n");
            }
        }
    }
    report.section("3. Compression", body);
}

/// Check 3d: fc/ft against alpha (tension and sliding-platen compression at
/// each alpha, on the small specimen of `cases/small` whatever the mode: 8
/// runs of ~10 s), and the alpha that gives fc/ft = 10 (log-log
/// interpolation between the bracketing alphas).
fn alpha_calibration(runner: &mut Runner, report: &mut Report, body: &mut String) {
    let (tension, compression) = match (
        runner.case("cases/small/tension_monotonic.json"),
        runner.case("cases/small/compression_monotonic.json"),
    ) {
        (Ok(t), Ok(c)) => (t, c),
        (Err(e), _) | (_, Err(e)) => {
            report.check("3d", "alpha calibration", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let mut rows = Vec::new();
    let mut points = Vec::new();
    let mut all_peaked = true;
    let cases = |alpha: f64| {
        let mut t = tension.clone();
        set(&mut t, "model.damage.alpha", json!(alpha));
        let mut c = compression.clone();
        set(&mut c, "model.damage.alpha", json!(alpha));
        set(&mut c, "loading.platens", json!("sliding"));
        set(
            &mut c,
            "loading.path",
            json!([{"kind": "strain", "target": SLIDING_TARGET}]),
        );
        [
            (format!("compression/alpha{alpha}/tension"), t),
            (format!("compression/alpha{alpha}/compression"), c),
        ]
    };
    runner.run_side_by_side(&ALPHAS.into_iter().flat_map(cases).collect::<Vec<_>>());
    for alpha in ALPHAS {
        let [(tn, t), (cn, c)] = cases(alpha);
        let rt = runner.run_or_cap(&tn, &t);
        let rc = runner.run_or_cap(&cn, &c);
        if !rt.ok() || !rc.ok() {
            all_peaked = false;
            rows.push(vec![
                format!("{alpha}"),
                rt.outcome(),
                rc.outcome(),
                String::new(),
                String::new(),
                String::new(),
            ]);
            continue;
        }
        let ft = rt.s("peak_stress_pa");
        let fc = -rc.s("min_stress_pa");
        let end = rc.series.last().map_or(f64::NAN, |x| -x.stress_pa);
        let peaked = end < 0.98 * fc;
        all_peaked &= peaked;
        rows.push(vec![
            format!("{alpha}"),
            format!("{:.2}", ft * 1e-6),
            format!("{}{:.1}", if peaked { "" } else { ">= " }, fc * 1e-6),
            format!("{}{:.1}", if peaked { "" } else { ">= " }, fc / ft),
            format!(
                "{:.2e}",
                rc.series
                    .iter()
                    .min_by(|a, b| a.stress_pa.total_cmp(&b.stress_pa))
                    .map_or(f64::NAN, |x| x.strain)
            ),
            format!("{:.1}", rt.runtime() + rc.runtime()),
        ]);
        points.push((alpha, fc / ft));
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
    let measured = match found {
        Some(a) => format!(
            "alpha = {a:.2} (fc/ft: {})",
            points
                .iter()
                .map(|(a, r)| format!("{r:.1} at {a}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        None => format!(
            "not bracketed by alpha in [{}, {}] (fc/ft: {})",
            ALPHAS[0],
            ALPHAS[ALPHAS.len() - 1],
            points
                .iter()
                .map(|(a, r)| format!("{r:.1} at {a}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let _ = writeln!(
        body,
        "Result: {measured}. PASS when every run reaches its compressive peak, fc/ft grows with alpha and \
         fc/ft = {FC_OVER_FT} lies inside the range of alphas.\n"
    );
    report.check(
        "3d",
        "alpha giving fc/ft = 10 (small specimen, sliding platens)",
        measured,
        "found inside [1, 8], fc/ft increasing with alpha".into(),
        Verdict::of(all_peaked && monotone && found.is_some()),
    );
}
