//! Check 6: stability. Stiff and extreme parameter sets, each either runs
//! (no NaN, energy balance error < 1 %, kinetic energy bounded by the energy
//! put in) or is refused before the run with a message; anything else fails.

use std::fmt::Write as _;

use serde_json::{Value, json};

use crate::analysis::{finite, sig};
use crate::report::{Report, Verdict, table};
use crate::runner::{Run, Runner, num, read_bonds, set};

/// The base of every scenario: the small notched prism in tension.
const BASE: &str = "cases/small/tension_monotonic.json";

/// One scenario: a change to the base case and what it should do.
struct Scenario {
    id: &'static str,
    what: String,
    expect: &'static str,
    case: Value,
}

struct Assessed {
    outcome: String,
    verdict: Verdict,
    kin_max: f64,
    balance: f64,
}

fn assess(r: &Run) -> Assessed {
    match r.code {
        0 => {
            let s = &r.series;
            let nan = s.iter().any(|x| !finite(x))
                || ["peak_stress_pa", "max_balance_error", "w_damage_j"]
                    .iter()
                    .any(|k| !r.s(k).is_finite());
            let e0 = s.first().map_or(0.0, |x| x.e_elastic_j);
            let mut w_in: f64 = 0.0;
            let mut kin_max: f64 = 0.0;
            for x in s {
                w_in = w_in.max(x.w_ext_j + e0);
                if w_in > 0.0 {
                    kin_max = kin_max.max(x.e_kinetic_j / w_in);
                }
            }
            let balance = r.s("max_balance_error");
            let ok = !nan && balance < 0.01 && kin_max <= 1.0 && !s.is_empty();
            let mut what = Vec::new();
            if nan {
                what.push("NaN/inf in the outputs".to_string());
            }
            if balance >= 0.01 {
                what.push(format!("balance error {balance:.2e} >= 1 %"));
            }
            if kin_max > 1.0 {
                what.push(format!("kinetic energy {kin_max:.2} x the energy put in"));
            }
            Assessed {
                outcome: if ok {
                    "ran: no NaN, balance < 1 %, kinetic bounded".into()
                } else {
                    format!("ran, but {}", what.join(", "))
                },
                verdict: Verdict::of(ok),
                kin_max,
                balance,
            }
        }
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
        3 => Assessed {
            outcome: format!("UNSTABLE (exit 3): {}", r.first_error()),
            verdict: Verdict::Fail,
            kin_max: f64::NAN,
            balance: r.s("max_balance_error"),
        },
        4 => Assessed {
            outcome: "step limit (exit 4): inconclusive".into(),
            verdict: Verdict::Fail,
            kin_max: f64::NAN,
            balance: r.s("max_balance_error"),
        },
        c => Assessed {
            outcome: format!("exit {c}: {}", r.first_error()),
            verdict: Verdict::Fail,
            kin_max: f64::NAN,
            balance: f64::NAN,
        },
    }
}

/// The largest `G_fI` for which some bond's mode I* or II* law snaps back:
/// `2 G > K delta_e^2` per mode with `G_I = (A_vorono/A_beam) G_fI`,
/// `K_I = E0/L0`, `K_II <= E0/L0` (its largest part, shear/bending),
/// `delta_eII = alpha delta_eI`, `G_II = alpha G_I`.
fn g_limit(runner: &mut Runner, base: &Value) -> Result<(f64, f64, f64), String> {
    let dir = runner.prepare("stability/prepare_base", base)?;
    let bonds = read_bonds(&dir)?;
    let e0 = num(base, "material.e_mu");
    let eps = num(base, "model.damage.eps_ei");
    let alpha = num(base, "model.damage.alpha");
    let g = bonds
        .iter()
        .map(|b| alpha.max(1.0) * e0 * eps * eps * b.l0 * b.a_beam / (2.0 * b.a_vorono))
        .fold(0.0, f64::max);
    let mean = bonds.iter().map(|b| b.l0).sum::<f64>() / bonds.len().max(1) as f64;
    let min = bonds.iter().map(|b| b.l0).fold(f64::INFINITY, f64::min);
    Ok((g, min, mean))
}

/// Check 6.
pub fn run(runner: &mut Runner, report: &mut Report) {
    let mut body = String::new();
    let base = match runner.case(BASE) {
        Ok(mut c) => {
            set(&mut c, "output.plot", json!(false));
            // Bound the cost of a scenario that would crawl (exit 4: inconclusive, a failure).
            set(&mut c, "solver.max_steps", json!(600_000));
            c
        }
        Err(e) => {
            report.check("6", "stability", e, String::new(), Verdict::Fail);
            return;
        }
    };
    let e_mu = num(&base, "material.e_mu");
    let g_fi = num(&base, "model.damage.g_fi");
    let eps = num(&base, "model.damage.eps_ei");
    let rate = num(&base, "loading.strain_rate");
    let edit = |edits: &[(&str, Value)]| {
        let mut c = base.clone();
        for (p, v) in edits {
            set(&mut c, p, v.clone());
        }
        c
    };
    let (g_lim, l_min, l_mean) = match g_limit(runner, &base) {
        Ok(x) => x,
        Err(e) => {
            let _ = writeln!(body, "Bond statistics unavailable: {e}\n");
            (f64::NAN, f64::NAN, f64::NAN)
        }
    };
    // Short bonds: a wider radius spread. Some spreads give a bond without a
    // shared facet (refused by dem-geometry); take the first that prepares.
    let mut tried = Vec::new();
    let mut short = None;
    for spread in [0.6, 0.5, 0.7, 0.45, 0.4] {
        let mut c = base.clone();
        set(&mut c, "specimen.packing.radius_spread", json!(spread));
        match runner
            .prepare(&format!("stability/prepare_spread{spread}"), &c)
            .and_then(|d| read_bonds(&d))
        {
            Ok(b) => {
                let mean = b.iter().map(|x| x.l0).sum::<f64>() / b.len().max(1) as f64;
                let min = b.iter().map(|x| x.l0).fold(f64::INFINITY, f64::min);
                short = Some((spread, c, min / mean));
                break;
            }
            Err(e) => tried.push(format!("radius_spread {spread}: {e}")),
        }
    }
    if !tried.is_empty() {
        let _ = writeln!(
            body,
            "Short-bond specimens refused by `dem-run prepare` before one prepared:\n\n{}\n",
            tried
                .iter()
                .map(|t| format!("* {t}"))
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
    let (spread, short_case, short_ratio) = short.unwrap_or_else(|| {
        let mut c = base.clone();
        set(&mut c, "specimen.packing.radius_spread", json!(0.6));
        (0.6, c, f64::NAN)
    });
    let sq = 1000f64.sqrt();
    let refuse = ("model.damage.snap_back", json!("refuse"));
    let stiff = json!({"fraction": 0.01, "factor": 1000.0, "seed": 1});
    let short = json!({"count": 5, "length_factor": 1e-3, "seed": 1});
    let scenarios = vec![
        Scenario {
            id: "6a",
            what: "baseline (the small tension case)".into(),
            expect: "runs",
            case: base.clone(),
        },
        Scenario {
            id: "6b",
            what: "stiff: E_mu x 1e3, elastic (no damage model), to strain 5e-5".into(),
            expect: "runs (time step 31.6 x smaller)",
            case: edit(&[
                ("material.e_mu", json!(e_mu * 1e3)),
                ("model", json!({})),
                ("loading.path", json!([{"kind": "strain", "target": 5e-5}])),
            ]),
        },
        Scenario {
            id: "6c",
            what: "stiff: E_mu x 1e3 with damage, G_f and eps_e unchanged, `snap_back: refuse`".into(),
            expect: "refused (every bond snaps back)",
            case: edit(&[("material.e_mu", json!(e_mu * 1e3)), refuse.clone()]),
        },
        Scenario {
            id: "6d",
            what: format!(
                "stiff: E_mu x 1e3 and G_f x 1e3 (the same problem in other units), rate x {sq:.1} (same steps per strain)"
            ),
            expect: "runs, stress 1e3 x the baseline's",
            case: edit(&[
                ("material.e_mu", json!(e_mu * 1e3)),
                ("model.damage.g_fi", json!(g_fi * 1e3)),
                ("loading.strain_rate", json!(rate * sq)),
            ]),
        },
        Scenario {
            id: "6e",
            what: "stiff: 1 % of the bonds x 1e3 (`material.stiff_bonds`), elastic (no damage model), to strain 5e-5".into(),
            expect: "runs (smaller time step)",
            case: edit(&[
                ("material.stiff_bonds", stiff.clone()),
                ("model", json!({})),
                ("loading.path", json!([{"kind": "strain", "target": 5e-5}])),
            ]),
        },
        Scenario {
            id: "6e2",
            what: "stiff: 1 % of the bonds x 1e3 with damage, G_f and eps_e unchanged (they snap back), the case's \
                   `snap_back: cap_strength`, to strain 6e-4 (past the peak; the whole softening path needs more \
                   than 600,000 steps at this time step)"
                .into(),
            expect: "runs with the stiff bonds capped",
            case: edit(&[
                ("material.stiff_bonds", stiff.clone()),
                // Capping on purpose: every bond the law needs.
                ("model.damage.max_capped_fraction", json!(1.0)),
                ("loading.path", json!([{"kind": "strain", "target": 6e-4}])),
            ]),
        },
        Scenario {
            id: "6e3",
            what: "stiff: the same with `snap_back: refuse`".into(),
            expect: "refused, naming a stiff bond",
            case: edit(&[("material.stiff_bonds", stiff), refuse.clone()]),
        },
        Scenario {
            id: "6f",
            what: "extreme: alpha = 1".into(),
            expect: "runs",
            case: edit(&[("model.damage.alpha", json!(1.0))]),
        },
        Scenario {
            id: "6g",
            what: "extreme: alpha = 100 (the case's `snap_back: cap_strength`)".into(),
            expect: "runs with capped bonds, or refused",
            case: edit(&[
                ("model.damage.alpha", json!(100.0)),
                ("model.damage.max_capped_fraction", json!(1.0)),
            ]),
        },
        Scenario {
            id: "6h",
            what: "extreme: eps_eI / 100, to strain 2e-3 (its softening to 0.15 x peak would need ~100 x the strain)".into(),
            expect: "runs",
            case: edit(&[
                ("model.damage.eps_ei", json!(eps / 100.0)),
                ("loading.path", json!([{"kind": "strain", "target": 2e-3}])),
            ]),
        },
        Scenario {
            id: "6i",
            what: format!(
                "extreme: G_f = 1.02 x the elastic-energy limit of the specimen's worst bond ({g_lim:.2} J/m^2), `snap_back: refuse`"
            ),
            expect: "runs (or refused if a mixed mode is stricter)",
            case: edit(&[("model.damage.g_fi", json!(1.02 * g_lim)), refuse.clone()]),
        },
        Scenario {
            id: "6j",
            what: "extreme: G_f = 0.98 x that limit, `snap_back: refuse`".into(),
            expect: "refused, naming the bond",
            case: edit(&[("model.damage.g_fi", json!(0.98 * g_lim)), refuse]),
        },
        Scenario {
            id: "6k",
            what: format!(
                "short bonds: `radius_spread` {spread} (shortest bond {} of the mean, against {} at the default 0.25)",
                sig(short_ratio, 3),
                sig(l_min / l_mean, 3)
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
            case: edit(&[
                ("specimen.edits.short_bonds", short.clone()),
                ("loading.path", json!([{"kind": "strain", "target": 5e-7}])),
            ]),
        },
        Scenario {
            id: "6l2",
            what: "very short bonds: the same in `solver.mode: quasi_static` (mass scaling, default \
                   `max_mass_factor` 100), the whole path"
                .into(),
            expect: "refused (the short bonds' elements would need ~4e7 x their mass and lag the loading)",
            case: edit(&[
                ("specimen.edits.short_bonds", short),
                ("solver.mode", json!("quasi_static")),
            ]),
        },
        Scenario {
            id: "6l3",
            what: "very short bonds, L0 x 1e-2, quasi-static with `mass_factor_excess: cap` (factors ~4e4 \
                   capped at 100), to strain 3e-4 (past the peak; about 20,000 steps, the whole path ~190,000)"
                .into(),
            expect: "runs (time step ~7 x smaller than 6a's explicit one), peak as the baseline's",
            case: edit(&[
                (
                    "specimen.edits.short_bonds",
                    json!({"count": 5, "length_factor": 1e-2, "seed": 1}),
                ),
                ("solver.mode", json!("quasi_static")),
                ("solver.quasi_static.mass_factor_excess", json!("cap")),
                ("loading.path", json!([{"kind": "strain", "target": 3e-4}])),
            ]),
        },
        Scenario {
            id: "6m",
            what: format!("loading 100 x faster (rate {} /s)", rate * 100.0),
            expect: "runs (dynamic)",
            case: edit(&[("loading.strain_rate", json!(rate * 100.0))]),
        },
        Scenario {
            id: "6n",
            what: format!(
                "D -> 1 in many bonds at once: tension to strain 1e-2 (~40 x the peak strain) at rate {} /s",
                rate * 10.0
            ),
            expect: "runs, many broken bonds",
            case: edit(&[
                ("loading.strain_rate", json!(rate * 10.0)),
                ("loading.path", json!([{"kind": "strain", "target": 1e-2}])),
            ]),
        },
        Scenario {
            id: "6o",
            what: "no damping (`solver.damping: none`)".into(),
            expect: "runs (dynamic; the balance holds without damping work)",
            case: edit(&[("solver.damping", json!({"kind": "none"}))]),
        },
    ];
    let reference_elastic = edit(&[
        ("model", json!({})),
        ("loading.path", json!([{"kind": "strain", "target": 5e-6}])),
    ]);
    let run_name = |id: &str| format!("stability/{id}");
    // Independent runs: side by side, then read back in order below.
    let mut jobs = vec![(run_name("reference_elastic"), reference_elastic.clone())];
    jobs.extend(scenarios.iter().map(|s| (run_name(s.id), s.case.clone())));
    runner.run_side_by_side(&jobs);
    let mut rows = Vec::new();
    let mut base_peak = f64::NAN;
    let mut base_dt = f64::NAN;
    // The time step of the base specimen without closure (whose axial bound
    // uses A_beam, not the larger A_vorono): the reference of the scenarios
    // without closure. A short elastic run; not a check.
    let elastic_dt = runner
        .run(&run_name("reference_elastic"), &reference_elastic)
        .s("dt_s");
    for Scenario {
        id,
        what,
        expect,
        case,
    } in scenarios
    {
        let with_closure = case.pointer("/model/closure").is_some();
        let r = runner.run(&run_name(id), &case);
        let a = assess(&r);
        if id == "6a" && r.ok() {
            base_peak = r.s("peak_stress_pa");
            base_dt = r.s("dt_s");
        }
        let mut extra = r.notes.clone();
        if r.ok() {
            let dt = r.s("dt_s");
            let (reference, name) = if with_closure {
                (base_dt, "6a's")
            } else {
                (elastic_dt, "6a's without closure")
            };
            if id == "6a" {
                extra.push(format!(
                    "dt {dt:.3e} s ({elastic_dt:.3e} s without closure)"
                ));
            } else if (dt / reference - 1.0).abs() > 0.01 {
                extra.push(format!(
                    "dt {dt:.3e} s = {name} / {}",
                    sig(reference / dt, 3)
                ));
            }
            let scaling = r.s("mass_scaling");
            if scaling > 1.0 {
                extra.push(format!(
                    "mass scaling {} (largest element factor {})",
                    sig(scaling, 3),
                    sig(r.s("max_mass_factor"), 3)
                ));
            }
            let mass_capped = r.s("mass_capped_elements");
            if mass_capped > 0.0 {
                extra.push(format!("{mass_capped} element masses capped"));
            }
            let capped = r.s("capped_bonds");
            if capped > 0.0 {
                extra.push(format!("{capped} bonds capped"));
            }
            let broken = r.series.last().map_or(0, |x| x.broken_bonds);
            if broken > 0 {
                extra.push(format!("{broken} of {} bonds broken", r.s("n_bonds")));
            }
            if id == "6d" && base_peak.is_finite() {
                extra.push(format!(
                    "peak / 1e3 = {:.4} x the baseline's",
                    r.s("peak_stress_pa") / 1e3 / base_peak
                ));
            }
            if id == "6l3" && base_peak.is_finite() {
                extra.push(format!(
                    "peak {:.3} x the baseline's (explicit)",
                    r.s("peak_stress_pa") / base_peak
                ));
            }
        }
        rows.push(vec![
            id.into(),
            what.clone(),
            expect.into(),
            a.outcome.clone(),
            if r.ok() {
                format!("{:.3}", r.s("peak_stress_pa") * 1e-6)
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
    let _ = writeln!(
        body,
        "Base: `{BASE}` (notched prism, ~500 elements, softening to 0.15 x peak), one change at a time; \
         `solver.max_steps` 600,000 bounds each run (reaching it fails as inconclusive). Each scenario \
         passes when it either runs with no NaN or infinity in series.csv and summary.json, a largest energy \
         balance error (summary `max_balance_error`) below 1 % and a kinetic energy that never exceeds the \
         energy put in (W_ext + initial elastic energy; the column gives the largest ratio), or is refused \
         before the run (exit 2) with a message naming the problem. An unstable run (exit 3), a step limit \
         (exit 4) or a run that breaks a condition fails.\n\n{}",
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
            &rows
        )
    );
    let _ = writeln!(
        body,
        "The elastic-energy limit of 6i/6j is max over bonds of alpha E_mu eps_eI^2 L0 A_beam / (2 A_vorono) \
         (mode II*, whose stiffness is at most E_mu/L0 with the default factors; bonds.csv of `dem-run \
         prepare`).\n\n\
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
    report.section("6. Stability", body);
}
