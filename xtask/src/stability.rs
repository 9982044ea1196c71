//! Check 6: stability. Stiff and extreme parameter sets, each either runs
//! (no NaN, energy balance error < 1 %, kinetic energy bounded by the energy
//! put in) or is refused before the run with a message; anything else fails.

use std::fmt::Write as _;

use dem_geometry::ShortBondsSpec;
use dem_run::batch::{Batch, Run};
use dem_run::case::Case;
use dem_solver::config::{
    DampingSpec, MassFactorExcessSpec, ModelSpec, SegmentSpec, SnapBackSpec, SolverModeSpec,
    StiffBondsSpec,
};

use crate::analysis::{finite, sig};
use crate::report::{BALANCE_TOL, Report, Verdict, percent, table};
use crate::runner::shipped;

/// The base of every scenario: the small notched prism in tension.
const BASE: &str = "cases/small/tension_monotonic.json";

/// A run passes when its kinetic energy never exceeds this multiple of the
/// energy put in (external work + initial elastic energy).
const KINETIC_MAX: f64 = 1.0;

/// One scenario: a change to the base case and what it should do.
struct Scenario {
    id: &'static str,
    what: String,
    expect: &'static str,
    case: Case,
}

struct Assessed {
    outcome: String,
    verdict: Verdict,
    kin_max: f64,
    balance: f64,
}

/// A completed run: no NaN, balance and kinetic energy within bounds.
fn assess_completed(r: &Run) -> Assessed {
    let s = r.samples();
    let nan = s.iter().any(|x| !finite(x))
        || r.summary().is_none_or(|m| {
            [m.peak_stress_pa, m.max_balance_error, m.w_damage_j]
                .iter()
                .any(|v| !v.is_finite())
        });
    let e0 = s.first().map_or(0.0, |x| x.e_elastic_j);
    let mut w_in: f64 = 0.0;
    let mut kin_max: f64 = 0.0;
    for x in s {
        w_in = w_in.max(x.w_ext_j + e0);
        if w_in > 0.0 {
            kin_max = kin_max.max(x.e_kinetic_j / w_in);
        }
    }
    let balance = r.stat(|m| m.max_balance_error);
    let ok = !nan && balance < BALANCE_TOL && kin_max <= KINETIC_MAX && !s.is_empty();
    let tol = percent(BALANCE_TOL);
    let mut what = Vec::new();
    if nan {
        what.push("NaN/inf in the outputs".to_string());
    }
    if balance >= BALANCE_TOL {
        what.push(format!("balance error {balance:.2e} >= {tol} %"));
    }
    if kin_max > KINETIC_MAX {
        what.push(format!("kinetic energy {kin_max:.2} x the energy put in"));
    }
    Assessed {
        outcome: if ok {
            format!("ran: no NaN, balance < {tol} %, kinetic bounded")
        } else {
            format!("ran, but {}", what.join(", "))
        },
        verdict: Verdict::of(ok),
        kin_max,
        balance,
    }
}

fn assess(r: &Run) -> Assessed {
    let failed = |outcome: String, balance: f64| Assessed {
        outcome,
        verdict: Verdict::Fail,
        kin_max: f64::NAN,
        balance,
    };
    match r.code() {
        0 => assess_completed(r),
        2 => {
            let msg = r.first_error();
            let clear = msg.contains(':') && msg.len() > 10;
            Assessed {
                outcome: format!("refused before the run: {msg}"),
                verdict: Verdict::of(clear),
                kin_max: f64::NAN,
                balance: f64::NAN,
            }
        }
        3 => failed(
            format!("UNSTABLE (exit 3): {}", r.first_error()),
            r.stat(|m| m.max_balance_error),
        ),
        4 => failed(
            "step limit (exit 4): inconclusive".into(),
            r.stat(|m| m.max_balance_error),
        ),
        c => failed(format!("exit {c}: {}", r.first_error()), f64::NAN),
    }
}

/// The largest `G_fI` for which some bond's mode I* or II* law snaps back:
/// `2 G > K delta_e^2` per mode with `G_I = (A_vorono/A_beam) G_fI`,
/// `K_I = E0/L0`, `K_II <= E0/L0` (its largest part, shear/bending),
/// `delta_eII = alpha delta_eI`, `G_II = alpha G_I`; and the shortest and
/// mean bond length.
fn g_limit(batch: &mut Batch, base: &Case) -> Result<(f64, f64, f64), String> {
    let specimen = batch
        .prepare("stability/prepare_base", base)
        .map_err(|e| problems(&e))?;
    let b = &specimen.bonds;
    let e0 = base.material.e_mu;
    let (eps, alpha) = base
        .model
        .damage
        .as_ref()
        .map_or((f64::NAN, f64::NAN), |d| (d.eps_ei, d.alpha));
    let r_mu = base.material.r_mu;
    let g = (0..b.len())
        .map(|k| {
            alpha.max(1.0) * e0 * eps * eps * b.l0[k] * b.a_beam(k, r_mu) / (2.0 * b.a_vorono[k])
        })
        .fold(0.0, f64::max);
    let (min, mean) = length_stats(&b.l0);
    Ok((g, min, mean))
}

/// The shortest and the mean bond length.
fn length_stats(l0: &[f64]) -> (f64, f64) {
    let mean = l0.iter().sum::<f64>() / l0.len().max(1) as f64;
    let min = l0.iter().copied().fold(f64::INFINITY, f64::min);
    (min, mean)
}

/// Refusals, one per line, as a run prints them.
fn problems(errors: &[dem_geometry::InputError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Short bonds: a wider radius spread. Some spreads give a bond without a
/// shared facet (refused by dem-geometry); the first that prepares, with
/// its shortest bond over the mean, and the spreads refused before it.
fn short_bond_case(batch: &mut Batch, base: &Case) -> ((f64, Case, f64), Vec<String>) {
    let mut tried = Vec::new();
    for spread in [0.6, 0.5, 0.7, 0.45, 0.4] {
        let mut c = base.clone();
        c.specimen.packing.radius_spread = spread;
        match batch.prepare(&format!("stability/prepare_spread{spread}"), &c) {
            Ok(s) => {
                let (min, mean) = length_stats(&s.bonds.l0);
                return ((spread, c, min / mean), tried);
            }
            Err(e) => tried.push(format!("radius_spread {spread}: {}", problems(&e))),
        }
    }
    let mut c = base.clone();
    c.specimen.packing.radius_spread = 0.6;
    ((0.6, c, f64::NAN), tried)
}

/// `model.damage.snap_back: refuse`.
fn refuse(c: &mut Case) {
    if let Some(d) = c.model.damage.as_mut() {
        d.snap_back = SnapBackSpec::Refuse;
    }
}

/// `model.damage.max_capped_fraction: 1` (capping on purpose: every bond the law needs).
fn cap_all(c: &mut Case) {
    if let Some(d) = c.model.damage.as_mut() {
        d.max_capped_fraction = 1.0;
    }
}

/// Elastic (no damage model) to a strain target.
fn elastic_to(c: &mut Case, target: f64) {
    c.model = ModelSpec::default();
    to_strain(c, target);
}

/// The loading path: one strain target.
fn to_strain(c: &mut Case, target: f64) {
    c.loading.path = vec![SegmentSpec::Strain { target }];
}

/// 1 % of the bonds 1e3 x stiffer (seed 1).
fn stiff_bonds(c: &mut Case) {
    c.material.stiff_bonds = Some(StiffBondsSpec {
        fraction: 0.01,
        factor: 1000.0,
        seed: 1,
    });
}

/// Five bonds shortened to `length_factor` x L0 (seed 1).
fn short_bonds(c: &mut Case, length_factor: f64) {
    c.specimen.edits.short_bonds = Some(ShortBondsSpec {
        count: 5,
        length_factor,
        seed: 1,
    });
}

fn damage(c: &mut Case) -> Option<&mut dem_solver::config::DamageSpec> {
    c.model.damage.as_mut()
}

/// What the scenarios are built from: the base case, the elastic-energy
/// limit of its worst bond (`g_limit`), the short-bond specimen.
struct Inputs {
    base: Case,
    g_lim: f64,
    l_min: f64,
    l_mean: f64,
    short: (f64, Case, f64),
}

impl Inputs {
    /// The base case with an edit.
    fn edit(&self, f: impl FnOnce(&mut Case)) -> Case {
        let mut c = self.base.clone();
        f(&mut c);
        c
    }
}

/// The stiff scenarios (6a-6e3).
fn stiff_scenarios(x: &Inputs) -> Vec<Scenario> {
    let e_mu = x.base.material.e_mu;
    let rate = x.base.loading.strain_rate;
    let sq = 1000f64.sqrt();
    vec![
        Scenario {
            id: "6a",
            what: "baseline (the small tension case)".into(),
            expect: "runs",
            case: x.base.clone(),
        },
        Scenario {
            id: "6b",
            what: "stiff: E_mu x 1e3, elastic (no damage model), to strain 5e-5".into(),
            expect: "runs (time step 31.6 x smaller)",
            case: x.edit(|c| {
                c.material.e_mu = e_mu * 1e3;
                elastic_to(c, 5e-5);
            }),
        },
        Scenario {
            id: "6c",
            what: "stiff: E_mu x 1e3 with damage, G_f and eps_e unchanged, `snap_back: refuse`".into(),
            expect: "refused (every bond snaps back)",
            case: x.edit(|c| {
                c.material.e_mu = e_mu * 1e3;
                refuse(c);
            }),
        },
        Scenario {
            id: "6d",
            what: format!(
                "stiff: E_mu x 1e3 and G_f x 1e3 (the same problem in other units), rate x {sq:.1} (same steps per strain)"
            ),
            expect: "runs, stress 1e3 x the baseline's",
            case: x.edit(|c| {
                c.material.e_mu = e_mu * 1e3;
                if let Some(d) = damage(c) {
                    d.g_fi *= 1e3;
                }
                c.loading.strain_rate = rate * sq;
            }),
        },
        Scenario {
            id: "6e",
            what: "stiff: 1 % of the bonds x 1e3 (`material.stiff_bonds`), elastic (no damage model), to strain 5e-5".into(),
            expect: "runs (smaller time step)",
            case: x.edit(|c| {
                stiff_bonds(c);
                elastic_to(c, 5e-5);
            }),
        },
        Scenario {
            id: "6e2",
            what: "stiff: 1 % of the bonds x 1e3 with damage, G_f and eps_e unchanged (they snap back), the case's \
                   `snap_back: cap_strength`, to strain 6e-4 (past the peak; the whole softening path needs more \
                   than 600,000 steps at this time step)"
                .into(),
            expect: "runs with the stiff bonds capped",
            case: x.edit(|c| {
                stiff_bonds(c);
                cap_all(c);
                to_strain(c, 6e-4);
            }),
        },
        Scenario {
            id: "6e3",
            what: "stiff: the same with `snap_back: refuse`".into(),
            expect: "refused, naming a stiff bond",
            case: x.edit(|c| {
                stiff_bonds(c);
                refuse(c);
            }),
        },
    ]
}

/// The extreme parameters (6f-6j).
fn extreme_scenarios(x: &Inputs) -> Vec<Scenario> {
    let g_lim = x.g_lim;
    vec![
        Scenario {
            id: "6f",
            what: "extreme: alpha = 1".into(),
            expect: "runs",
            case: x.edit(|c| {
                if let Some(d) = damage(c) {
                    d.alpha = 1.0;
                }
            }),
        },
        Scenario {
            id: "6g",
            what: "extreme: alpha = 100 (the case's `snap_back: cap_strength`)".into(),
            expect: "runs with capped bonds, or refused",
            case: x.edit(|c| {
                if let Some(d) = damage(c) {
                    d.alpha = 100.0;
                }
                cap_all(c);
            }),
        },
        Scenario {
            id: "6h",
            what: "extreme: eps_eI / 100, to strain 2e-3 (its softening to 0.15 x peak would need ~100 x the strain)".into(),
            expect: "runs",
            case: x.edit(|c| {
                if let Some(d) = damage(c) {
                    d.eps_ei /= 100.0;
                }
                to_strain(c, 2e-3);
            }),
        },
        Scenario {
            id: "6i",
            what: format!(
                "extreme: G_f = 1.02 x the elastic-energy limit of the specimen's worst bond ({g_lim:.2} J/m^2), `snap_back: refuse`"
            ),
            expect: "runs (or refused if a mixed mode is stricter)",
            case: x.edit(|c| {
                if let Some(d) = damage(c) {
                    d.g_fi = 1.02 * g_lim;
                }
                refuse(c);
            }),
        },
        Scenario {
            id: "6j",
            what: "extreme: G_f = 0.98 x that limit, `snap_back: refuse`".into(),
            expect: "refused, naming the bond",
            case: x.edit(|c| {
                if let Some(d) = damage(c) {
                    d.g_fi = 0.98 * g_lim;
                }
                refuse(c);
            }),
        },
    ]
}

/// Short bonds (6k-6l3).
fn short_scenarios(x: &Inputs) -> Vec<Scenario> {
    let (spread, short_case, short_ratio) = x.short.clone();
    vec![
        Scenario {
            id: "6k",
            what: format!(
                "short bonds: `radius_spread` {spread} (shortest bond {} of the mean, against {} at the default 0.25)",
                sig(short_ratio, 3),
                sig(x.l_min / x.l_mean, 3)
            ),
            expect: "runs (smaller time step)",
            case: short_case,
        },
        Scenario {
            id: "6l",
            what: "very short bonds: 5 bonds with L0 x 1e-3 (`specimen.edits.short_bonds`: one element moved \
                   towards its partner, nothing prestrained), to strain 5e-7: about 120,000 steps, some 5,000 \
                   periods of the short bonds' axial mode (the whole path would need ~2.5e8 steps at this \
                   time step; 6l2 runs it quasi-static)"
                .into(),
            expect: "runs (time step ~1e4 x smaller)",
            case: x.edit(|c| {
                short_bonds(c, 1e-3);
                to_strain(c, 5e-7);
            }),
        },
        Scenario {
            id: "6l2",
            what: "very short bonds: the same in `solver.mode: quasi_static` (mass scaling, default \
                   `max_mass_factor` 100), the whole path"
                .into(),
            expect: "refused (the short bonds' elements would need ~4e7 x their mass and lag the loading)",
            case: x.edit(|c| {
                short_bonds(c, 1e-3);
                c.solver.mode = SolverModeSpec::QuasiStatic;
            }),
        },
        Scenario {
            id: "6l3",
            what: "very short bonds, L0 x 1e-2, quasi-static with `mass_factor_excess: cap` (factors ~4e4 \
                   capped at 100), to strain 3e-4 (past the peak; about 20,000 steps, the whole path ~190,000)"
                .into(),
            expect: "runs (time step ~7 x smaller than 6a's explicit one), peak as the baseline's",
            case: x.edit(|c| {
                short_bonds(c, 1e-2);
                c.solver.mode = SolverModeSpec::QuasiStatic;
                c.solver.quasi_static.mass_factor_excess = MassFactorExcessSpec::Cap;
                to_strain(c, 3e-4);
            }),
        },
    ]
}

/// The loading scenarios (6m-6o).
fn loading_scenarios(x: &Inputs) -> Vec<Scenario> {
    let rate = x.base.loading.strain_rate;
    vec![
        Scenario {
            id: "6m",
            what: format!("loading 100 x faster (rate {} /s)", rate * 100.0),
            expect: "runs (dynamic)",
            case: x.edit(|c| c.loading.strain_rate = rate * 100.0),
        },
        Scenario {
            id: "6n",
            what: format!(
                "D -> 1 in many bonds at once: tension to strain 1e-2 (~40 x the peak strain) at rate {} /s",
                rate * 10.0
            ),
            expect: "runs, many broken bonds",
            case: x.edit(|c| {
                c.loading.strain_rate = rate * 10.0;
                to_strain(c, 1e-2);
            }),
        },
        Scenario {
            id: "6o",
            what: "no damping (`solver.damping: none`)".into(),
            expect: "runs (dynamic; the balance holds without damping work)",
            case: x.edit(|c| c.solver.damping = DampingSpec::None),
        },
    ]
}

/// The base case: the small tension prism, no plot, and a step limit that
/// bounds the cost of a scenario that would crawl (exit 4: inconclusive, a
/// failure).
fn base_case() -> Result<Case, String> {
    let mut c = shipped(BASE)?;
    c.output.plot = false;
    c.solver.max_steps = MAX_STEPS;
    Ok(c)
}

/// `solver.max_steps` of every scenario.
const MAX_STEPS: u64 = 600_000;

/// Check 6.
pub fn run(batch: &mut Batch, report: &mut Report) {
    let mut body = String::new();
    let base = match base_case() {
        Ok(c) => c,
        Err(e) => {
            report.check("6", "stability", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let (g_lim, l_min, l_mean) = match g_limit(batch, &base) {
        Ok(x) => x,
        Err(e) => {
            let _ = writeln!(body, "Bond statistics unavailable: {e}\n");
            (f64::NAN, f64::NAN, f64::NAN)
        }
    };
    let (short, tried) = short_bond_case(batch, &base);
    if !tried.is_empty() {
        let _ = writeln!(
            body,
            "Short-bond specimens refused by the preparation (as by `dem-run prepare`) before one prepared:\n\n{}\n",
            tried
                .iter()
                .map(|t| format!("* {t}"))
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
    let inputs = Inputs {
        base,
        g_lim,
        l_min,
        l_mean,
        short,
    };
    let mut scenarios = stiff_scenarios(&inputs);
    scenarios.extend(extreme_scenarios(&inputs));
    scenarios.extend(short_scenarios(&inputs));
    scenarios.extend(loading_scenarios(&inputs));
    let reference_elastic = inputs.edit(|c| elastic_to(c, 5e-6));
    // Independent runs: side by side, then read back in order below.
    let mut jobs = vec![(run_name("reference_elastic"), reference_elastic.clone())];
    jobs.extend(scenarios.iter().map(|s| (run_name(s.id), s.case.clone())));
    batch.run_side_by_side(&jobs);
    // The time step of the base specimen without closure (whose axial bound
    // uses A_beam, not the larger A_vorono): the reference of the scenarios
    // without closure. A short elastic run; not a check.
    let elastic_dt = batch
        .run(&run_name("reference_elastic"), &reference_elastic)
        .stat(|s| s.dt_s);
    let rows = run_scenarios(batch, report, scenarios, elastic_dt);
    text(&mut body, &rows);
    report.section("6. Stability", body);
}

fn run_name(id: &str) -> String {
    format!("stability/{id}")
}

/// What the baseline (6a) ran at, for the notes of the others.
#[derive(Clone, Copy)]
struct Baseline {
    peak: f64,
    dt: f64,
    elastic_dt: f64,
}

/// Runs the scenarios in order, each a check; the rows of the table.
fn run_scenarios(
    batch: &mut Batch,
    report: &mut Report,
    scenarios: Vec<Scenario>,
    elastic_dt: f64,
) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    let mut baseline = Baseline {
        peak: f64::NAN,
        dt: f64::NAN,
        elastic_dt,
    };
    for Scenario {
        id,
        what,
        expect,
        case,
    } in scenarios
    {
        let with_closure = case.model.closure.is_some();
        let r = batch.run(&run_name(id), &case);
        let a = assess(&r);
        if id == "6a" && r.ok() {
            baseline.peak = r.stat(|s| s.peak_stress_pa);
            baseline.dt = r.stat(|s| s.dt_s);
        }
        let mut extra = r.notes.clone();
        if r.ok() {
            extra.extend(notes(id, &r, with_closure, baseline));
        }
        rows.push(vec![
            id.into(),
            what.clone(),
            expect.into(),
            a.outcome.clone(),
            if r.ok() {
                format!("{:.3}", r.stat(|s| s.peak_stress_pa) * 1e-6)
            } else {
                String::new()
            },
            if a.balance.is_finite() {
                format!("{:.1e}", a.balance)
            } else {
                String::new()
            },
            if a.kin_max.is_finite() {
                format!("{:.2e}", a.kin_max)
            } else {
                String::new()
            },
            format!("{:.1}", r.runtime()),
            extra.join("; "),
        ]);
        report.check(
            id,
            &format!("stability: {what}"),
            a.outcome,
            "runs cleanly or refused with a message".into(),
            a.verdict,
        );
    }
    rows
}

/// The notes of a completed scenario: its time step against its
/// reference's, mass scaling, capped masses and bonds, broken bonds, peaks.
fn notes(id: &str, r: &Run, with_closure: bool, b: Baseline) -> Vec<String> {
    let mut extra = Vec::new();
    let Some(s) = r.summary() else {
        return extra;
    };
    let dt = s.dt_s;
    let (reference, name) = if with_closure {
        (b.dt, "6a's")
    } else {
        (b.elastic_dt, "6a's without closure")
    };
    if id == "6a" {
        extra.push(format!(
            "dt {dt:.3e} s ({:.3e} s without closure)",
            b.elastic_dt
        ));
    } else if (dt / reference - 1.0).abs() > 0.01 {
        extra.push(format!(
            "dt {dt:.3e} s = {name} / {}",
            sig(reference / dt, 3)
        ));
    }
    if s.mass_scaling > 1.0 {
        extra.push(format!(
            "mass scaling {} (largest element factor {})",
            sig(s.mass_scaling, 3),
            sig(s.max_mass_factor, 3)
        ));
    }
    if s.mass_capped_elements > 0 {
        extra.push(format!("{} element masses capped", s.mass_capped_elements));
    }
    if s.capped_bonds > 0 {
        extra.push(format!("{} bonds capped", s.capped_bonds));
    }
    let broken = r.samples().last().map_or(0, |x| x.broken_bonds);
    if broken > 0 {
        extra.push(format!("{broken} of {} bonds broken", s.n_bonds));
    }
    if id == "6d" && b.peak.is_finite() {
        extra.push(format!(
            "peak / 1e3 = {:.4} x the baseline's",
            s.peak_stress_pa / 1e3 / b.peak
        ));
    }
    if id == "6l3" && b.peak.is_finite() {
        extra.push(format!(
            "peak {:.3} x the baseline's (explicit)",
            s.peak_stress_pa / b.peak
        ));
    }
    extra
}

/// The section's text around the table.
fn text(body: &mut String, rows: &[Vec<String>]) {
    let _ = writeln!(
        body,
        "Base: `{BASE}` (notched prism, ~500 elements, softening to 0.15 x peak), one change at a time; \
         `solver.max_steps` {} bounds each run (reaching it fails as inconclusive). Each scenario \
         passes when it either runs with no NaN or infinity in series.csv and summary.json, a largest energy \
         balance error (summary `max_balance_error`) below {} % and a kinetic energy that never exceeds the \
         energy put in (W_ext + initial elastic energy; the column gives the largest ratio), or is refused \
         before the run (exit 2) with a message naming the problem. An unstable run (exit 3), a step limit \
         (exit 4) or a run that breaks a condition fails.\n\n{}",
        thousands(MAX_STEPS),
        percent(BALANCE_TOL),
        table(
            &[
                "#",
                "scenario",
                "expected",
                "what happened",
                "peak (MPa)",
                "max balance error",
                "max E_kin / energy in",
                "run time (s)",
                "note"
            ],
            rows
        )
    );
    let _ = writeln!(
        body,
        "The elastic-energy limit of 6i/6j is max over bonds of alpha E_mu eps_eI^2 L0 A_beam / (2 A_vorono) \
         (mode II*, whose stiffness is at most E_mu/L0 with the default factors; the bonds of the prepared \
         specimen, those of bonds.csv of `dem-run prepare`).\n\n\
         6e-6e3: `material.stiff_bonds` {{fraction 0.01, factor 1000, seed 1}} multiplies E (and G through \
         nu_mu) of 1 % of the bonds, chosen from the seed; their damage law has K = E0/L0 x 1000 with G_f \
         and eps_e unchanged, so they snap back and `snap_back` decides. 6l, 6l2: \
         `specimen.edits.short_bonds` {{count 5, length_factor 1e-3, seed 1}} moves one element of each of 5 \
         bonds towards its partner and resets the rest lengths of the moved elements' bonds to the new \
         centroid distances; a short bond's shear stiffness 12 E I / L0^3 sets the explicit time step. The \
         quasi-static mode would scale the masses of the short bonds' elements up to the median frequency \
         (x ~4e7 at L0 x 1e-3): so heavy, the pairs lag the loading (uncapped, the peak came out 0.82 x the \
         baseline's at L0 x 1e-3 and 14 % low at L0 x 1e-2). A factor above `max_mass_factor` (100) is \
         refused (6l2) or, with `mass_factor_excess: cap`, capped (6l3): the capped elements keep a higher \
         frequency and set a smaller time step, and the peak is right.\n"
    );
}

/// An integer with thousands separators: 600000 -> "600,000".
fn thousands(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (k, c) in s.chars().enumerate() {
        if k > 0 && (s.len() - k).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}
