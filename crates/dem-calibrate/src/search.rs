//! The search for the parameters (docs/model.md section 9), in three
//! steps, each over runs that a [`Probe`] makes:
//!
//! 1. **Elastic**: `nu_M` depends on `r_mu` alone (monotone, falling) and
//!    `E_M` is proportional to `E_mu` (linear elasticity): a secant step on
//!    `nu_M(r_mu)` (first slope from [`maps::POISSON_MAP`]) and
//!    `E_mu = E / k(r_mu)`, `k = E_M / E_mu` carried from the last run by
//!    the map's ratio ([`elastic_search`]).
//! 2. **Fracture energy at the element size**: the smallest `g_fi` whose
//!    bonds do not snap back (`2 G <= K delta_e^2`, more than the law's
//!    options allow) on the notched specimen, at the first `eps_ei`; a
//!    target below the `G_f` it gives is refused before the long runs.
//! 3. **Strength and energy**: `(ln eps_ei, ln g_fi, ln alpha)` by Broyden's
//!    method on `(ln f_t, ln G_f, ln f_c)`, the three runs of an iteration
//!    side by side; first Jacobian: `f_t` and `f_c` proportional to
//!    `eps_ei`, `G_f` to `g_fi`, `f_c/f_t` following the map of `alpha`.
//!
//! Each step stops when its properties are within half the goals
//! ([`GOALS`]), so that `achieved` meets them with room left for the
//! verification on another seed.

use dem_geometry::InputError;
use serde::{Deserialize, Serialize};

use crate::Parameters;
use crate::maps;
use crate::specimens::{Measure, Response, Setup, Test};
use crate::targets::{DEFAULT_ALPHA, GOALS, MaterialTargets, Properties};

/// What runs the calibration tests.
pub trait Probe {
    /// Runs independent setups (side by side where it can): a result per
    /// setup, in order, or why the run failed.
    fn run(&mut self, setups: &[Setup]) -> Vec<Result<Response, String>>;
    /// Why the law of `setup` would be refused on its specimen (its bonds
    /// snap back), without running it; `None` when accepted.
    fn law_refusal(&mut self, setup: &Setup) -> Result<Option<String>, String>;
}

/// One run of a calibration, as the calibration file lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRecord {
    /// Test, step and seed.
    pub name: String,
    /// The test.
    pub test: Test,
    /// The packing's seed.
    pub seed: u64,
    /// The parameters run.
    pub parameters: Parameters,
    /// What it measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measure: Option<Measure>,
    /// Why it measured nothing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Elements of the specimen.
    pub elements: usize,
    /// Wall seconds of the run.
    pub runtime_s: f64,
}

/// A calibration that found its parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    /// The parameters.
    pub parameters: Parameters,
    /// The properties measured at them on the calibration seed.
    pub achieved: Properties,
    /// The same on the verification seed.
    pub verified: Properties,
    /// The verification seed.
    pub verified_seed: u64,
    /// Every run made.
    pub runs: Vec<RunRecord>,
}

/// Why a calibration found nothing.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// Targets refused before any long run, each with its JSON path.
    Invalid(Vec<InputError>),
    /// The search stopped without meeting the goals.
    NotConverged(Box<NotConverged>),
}

/// A search that stopped without meeting the goals.
#[derive(Clone, Debug, PartialEq)]
pub struct NotConverged {
    /// Why it stopped.
    pub reason: String,
    /// The best parameters found.
    pub best: Parameters,
    /// What they gave (a failed run: absent).
    pub best_properties: Option<Properties>,
    /// Every run made.
    pub runs: Vec<RunRecord>,
}

/// Elastic runs before the elastic step gives up.
const ELASTIC_RUNS: usize = 8;
/// Iterations of the strength and energy step.
const STRENGTH_ITERATIONS: usize = 8;
/// Each step stops within this fraction of the goals.
const STOP_FRACTION: f64 = 0.5;
/// The verification packings' seeds: the calibration's plus this (the
/// calibration uses seeds `seed + 2k`, the verification `seed + 1 + 2k`).
pub const VERIFICATION_SEED_OFFSET: u64 = 1;
/// The largest change of a logarithm of a parameter in one iteration.
const MAX_LOG_STEP: f64 = std::f64::consts::LN_2;

/// Finds the parameters of `t` with runs of `probe`, telling `log` each step.
pub fn calibrate(
    t: &MaterialTargets,
    probe: &mut dyn Probe,
    log: &mut dyn FnMut(&str),
) -> Result<Found, Failure> {
    let errors = t.validate();
    if !errors.is_empty() {
        return Err(Failure::Invalid(errors));
    }
    let mut s = Search {
        t,
        probe,
        log,
        runs: Vec::new(),
    };
    let (p, elastic) = s.elastic()?;
    let p = s.first_strength(&p);
    s.fracture_energy_reachable(&p)?;
    let (p, achieved) = s.strength(p, elastic)?;
    let seed = t.packing.seed + VERIFICATION_SEED_OFFSET;
    let verified = s.properties(&p, seed, "verify", None);
    Ok(Found {
        parameters: p,
        achieved,
        verified,
        verified_seed: seed,
        runs: s.runs,
    })
}

struct Search<'a> {
    t: &'a MaterialTargets,
    probe: &'a mut dyn Probe,
    log: &'a mut dyn FnMut(&str),
    runs: Vec<RunRecord>,
}

impl Search<'_> {
    /// Runs `jobs` side by side, records and logs them: each one's measure.
    fn run(&mut self, jobs: &[(Test, Parameters, u64, String)]) -> Vec<Result<Measure, String>> {
        let setups: Vec<Setup> = (jobs.iter())
            .map(|(test, p, seed, name)| test.setup(self.t, p, *seed, name.clone()))
            .collect();
        let responses = self.probe.run(&setups);
        let mut out = Vec::new();
        for ((test, p, seed, name), r) in jobs.iter().zip(responses) {
            let m = r
                .as_ref()
                .map_err(String::clone)
                .and_then(|r| test.measure(r));
            let (elements, runtime_s) = r.as_ref().map_or((0, 0.0), |r| (r.elements, r.runtime_s));
            (self.log)(&match &m {
                Ok(m) => format!("{name}: {} ({runtime_s:.1} s)", describe(m)),
                Err(e) => format!("{name}: failed: {e}"),
            });
            self.runs.push(RunRecord {
                name: name.clone(),
                test: *test,
                seed: *seed,
                parameters: *p,
                measure: m.as_ref().ok().copied(),
                error: m.as_ref().err().cloned(),
                elements,
                runtime_s,
            });
            out.push(m);
        }
        out
    }

    /// Step 1: `r_mu` and `E_mu`, and the `(E, nu)` they gave.
    fn elastic(&mut self) -> Result<(Parameters, (f64, f64)), Failure> {
        let t = self.t;
        let (r0, k0) = maps::r_mu_for(t.poisson_ratio);
        let mut p = self.first_guess(r0, t.youngs_modulus / k0);
        let seed = t.packing.seed;
        let mut k = 0;
        let search = elastic_search(
            (t.youngs_modulus, t.poisson_ratio),
            (
                STOP_FRACTION * GOALS.youngs_modulus,
                STOP_FRACTION * GOALS.poisson_ratio,
            ),
            (r0, t.youngs_modulus / k0),
            ELASTIC_RUNS,
            |r_mu, e_mu| {
                k += 1;
                p.r_mu = r_mu;
                p.e_mu = e_mu;
                let m = self.run(&[(Test::Elastic, p, seed, format!("elastic {k}"))]);
                match m.into_iter().next() {
                    Some(Ok(Measure::Elastic {
                        youngs_modulus,
                        poisson_ratio,
                    })) => Some((youngs_modulus, poisson_ratio)),
                    _ => None,
                }
            },
        );
        match search.found.map(|i| search.steps[i]) {
            Some(ElasticStep {
                r_mu,
                e_mu,
                measured: Some(measured),
            }) => Ok((Parameters { r_mu, e_mu, ..p }, measured)),
            _ => {
                let best = search.steps.last().map_or(p, |s| Parameters {
                    r_mu: s.r_mu,
                    e_mu: s.e_mu,
                    ..p
                });
                Err(self.not_converged(
                    format!(
                        "the elastic step did not bring E within {} % and nu within {} in {} runs",
                        100.0 * STOP_FRACTION * GOALS.youngs_modulus,
                        STOP_FRACTION * GOALS.poisson_ratio,
                        search.steps.len()
                    ),
                    best,
                    None,
                ))
            }
        }
    }

    /// The starting point: the maps' `r_mu`, `E_mu`, and `eps_ei`, `g_fi`,
    /// `alpha` from the paper-value factors of [`maps`].
    fn first_guess(&self, r_mu: f64, e_mu: f64) -> Parameters {
        let t = self.t;
        let alpha = t
            .compressive_strength
            .map_or(DEFAULT_ALPHA, |fc| maps::alpha_for(fc / t.tensile_strength));
        Parameters {
            e_mu,
            nu_mu: maps::NU_MU,
            r_mu,
            eps_ei: t.tensile_strength / (maps::STRENGTH_FACTOR * t.youngs_modulus),
            g_fi: t.fracture_energy / maps::ENERGY_FACTOR,
            alpha,
        }
    }

    fn not_converged(
        &mut self,
        reason: String,
        best: Parameters,
        best_properties: Option<Properties>,
    ) -> Failure {
        Failure::NotConverged(Box::new(NotConverged {
            reason,
            best,
            best_properties,
            runs: std::mem::take(&mut self.runs),
        }))
    }

    /// Step 2: refuses a fracture energy whose bonds would snap back at
    /// this element size, naming the smallest that works.
    fn fracture_energy_reachable(&mut self, start: &Parameters) -> Result<(), Failure> {
        let t = self.t;
        let p = *start;
        let refusal = |s: &mut Self, g_fi: f64| s.law_refusal(&Parameters { g_fi, ..p });
        let first = refusal(self, p.g_fi).map_err(|e| self.not_converged(e, p, None))?;
        let Some(reason) = first else { return Ok(()) };
        // The smallest accepted g_fi: doubling, then bisection to 1 %.
        let (mut lo, mut hi) = (p.g_fi, 2.0 * p.g_fi);
        for _ in 0..40 {
            match refusal(self, hi).map_err(|e| self.not_converged(e, p, None))? {
                Some(_) => (lo, hi) = (hi, 2.0 * hi),
                None => break,
            }
        }
        while hi / lo > 1.01 {
            let mid = (lo * hi).sqrt();
            match refusal(self, mid).map_err(|e| self.not_converged(e, p, None))? {
                Some(_) => lo = mid,
                None => hi = mid,
            }
        }
        let smallest = hi * maps::ENERGY_FACTOR;
        Err(Failure::Invalid(vec![InputError::new(
            "fracture_energy",
            format!(
                "{} J/m^2 is too small for bonds of this element size ({} m) without snap-back: \
                 the smallest that works here is about {smallest:.3} J/m^2 (g_fi >= {hi:.4} J/m^2 at \
                 eps_ei {:.4e}; it falls in proportion to the element size). The law said: {reason}",
                t.fracture_energy, t.packing.element_size, p.eps_ei
            ),
        )]))
    }

    /// Why the law at `p` would be refused on any specimen the calibration
    /// runs (the cube and every fracture prism, calibration's and
    /// verification's packings), or `None`.
    fn law_refusal(&mut self, p: &Parameters) -> Result<Option<String>, String> {
        let t = self.t;
        let s0 = t.packing.seed;
        let mut specimens = vec![
            (Test::Tension, s0),
            (Test::Tension, s0 + VERIFICATION_SEED_OFFSET),
        ];
        for k in 0..t.packing.fracture_seeds as u64 {
            specimens.push((Test::Fracture, s0 + 2 * k));
            specimens.push((Test::Fracture, s0 + VERIFICATION_SEED_OFFSET + 2 * k));
        }
        for (test, seed) in specimens {
            let setup = test.setup(t, p, seed, "law".into());
            if let Some(r) = self.probe.law_refusal(&setup)? {
                return Ok(Some(r));
            }
        }
        Ok(None)
    }

    /// The first `eps_ei`, from one tension run at the first guess (the
    /// strength is proportional to `eps_ei`), so that the law check of step
    /// 2 sees about the `eps_ei` the search will use; the first guess if
    /// that run fails (a law the check then refuses, with its message).
    fn first_strength(&mut self, elastic: &Parameters) -> Parameters {
        let t = self.t;
        let mut p = self.first_guess(elastic.r_mu, elastic.e_mu);
        let m = self.run(&[(
            Test::Tension,
            p,
            t.packing.seed,
            "tension, first guess".into(),
        )]);
        if let Some(Ok(Measure::Tension { tensile_strength })) = m.first() {
            p.eps_ei *= t.tensile_strength / tensile_strength;
        }
        p
    }

    /// Step 3: `eps_ei`, `g_fi` and `alpha` from `start`; the parameters
    /// and what they gave on the calibration seed (E and nu: `elastic`,
    /// step 1's).
    fn strength(
        &mut self,
        start: Parameters,
        elastic: (f64, f64),
    ) -> Result<(Parameters, Properties), Failure> {
        let t = self.t;
        let mut p = start;
        let target = t.properties();
        let with_fc = t.compressive_strength.is_some();
        let n = if with_fc { 3 } else { 2 };
        let mut jac = initial_jacobian(p.alpha);
        let mut prev: Option<([f64; 3], [f64; 3])> = None;
        let mut best: Option<(f64, Parameters, Properties)> = None;
        for it in 1..=STRENGTH_ITERATIONS {
            let props = self.properties(
                &p,
                t.packing.seed,
                &format!("iteration {it}"),
                Some(elastic),
            );
            let err = props.errors(&target);
            if !strength_score(&err).is_finite() {
                let why = (self.runs.iter().rev())
                    .find_map(|r| r.error.clone())
                    .unwrap_or_else(|| "a property is not finite".into());
                // A law refused mid-search: the snap-back floor grows with
                // eps_ei (squared) and alpha (mode II*), which the targets push up.
                let why = if why.contains("invalid law") {
                    format!(
                        "{why}. At eps_ei {:.4e}, g_fi {:.4}, alpha {:.3} bonds of this element size snap back: \
                         a smaller element size lowers the floor in proportion, or `model.snap_back: cap_strength` \
                         in the material file caps the few longest bonds",
                        p.eps_ei, p.g_fi, p.alpha
                    )
                } else {
                    why
                };
                return Err(self.not_converged(
                    format!("a run of iteration {it} failed: {why}"),
                    best.map_or(p, |b| b.1),
                    best.map(|b| b.2),
                ));
            }
            let score = strength_score(&err);
            if best.is_none_or(|b| score < b.0) {
                best = Some((score, p, props));
            }
            if score <= STOP_FRACTION {
                return Ok((p, props));
            }
            let f = [
                (props.tensile_strength / target.tensile_strength).ln(),
                (props.fracture_energy / target.fracture_energy).ln(),
                match (props.compressive_strength, target.compressive_strength) {
                    (Some(a), Some(b)) => (a / b).ln(),
                    _ => 0.0,
                },
            ];
            let x = [p.eps_ei.ln(), p.g_fi.ln(), p.alpha.ln()];
            if let Some((x0, f0)) = prev {
                broyden_update(&mut jac, &x0, &f0, &x, &f, n);
            }
            prev = Some((x, f));
            let dx = newton_step(&jac, &f, n);
            p.eps_ei = (x[0] + dx[0]).exp();
            p.g_fi = (x[1] + dx[1]).exp();
            if with_fc {
                p.alpha = (x[2] + dx[2])
                    .exp()
                    .clamp(maps::ALPHA_RANGE[0], maps::ALPHA_RANGE[1]);
            }
        }
        let (_, bp, bprops) = best.expect("at least one iteration ran");
        Err(self.not_converged(
            format!(
                "f_t, G_f{} not within {} x their goals after {STRENGTH_ITERATIONS} iterations",
                if with_fc { ", f_c" } else { "" },
                STOP_FRACTION
            ),
            bp,
            Some(bprops),
        ))
    }

    /// The properties at `p` on the packings of `seed`: the tests side by
    /// side, the fracture test on [`crate::targets::PackingTargets::fracture_seeds`]
    /// packings (seeds `seed + 2k`) and its `G_f` their mean; the elastic
    /// test too unless `elastic` gives E and nu. A failed run leaves its
    /// properties NaN.
    fn properties(
        &mut self,
        p: &Parameters,
        seed: u64,
        step: &str,
        elastic: Option<(f64, f64)>,
    ) -> Properties {
        let mut jobs = Vec::new();
        if elastic.is_none() {
            jobs.push((Test::Elastic, *p, seed, format!("elastic, {step}")));
        }
        jobs.push((Test::Tension, *p, seed, format!("tension, {step}")));
        for k in 0..self.t.packing.fracture_seeds as u64 {
            let s = seed + 2 * k;
            jobs.push((Test::Fracture, *p, s, format!("fracture, {step}, seed {s}")));
        }
        if self.t.compressive_strength.is_some() {
            jobs.push((Test::Compression, *p, seed, format!("compression, {step}")));
        }
        let (e, nu) = elastic.unwrap_or((f64::NAN, f64::NAN));
        let mut props = Properties {
            youngs_modulus: e,
            poisson_ratio: nu,
            tensile_strength: f64::NAN,
            fracture_energy: f64::NAN,
            compressive_strength: self.t.compressive_strength.map(|_| f64::NAN),
        };
        let mut energies = Vec::new();
        let results = self.run(&jobs);
        for (job, m) in jobs.iter().zip(results) {
            match m {
                Ok(Measure::Elastic {
                    youngs_modulus,
                    poisson_ratio,
                }) => {
                    props.youngs_modulus = youngs_modulus;
                    props.poisson_ratio = poisson_ratio;
                }
                Ok(Measure::Tension { tensile_strength }) => {
                    props.tensile_strength = tensile_strength
                }
                Ok(Measure::Fracture { fracture_energy }) => energies.push(fracture_energy),
                Ok(Measure::Compression {
                    compressive_strength,
                }) => props.compressive_strength = Some(compressive_strength),
                Err(_) if job.0 == Test::Fracture => energies.push(f64::NAN),
                Err(_) => {}
            }
        }
        props.fracture_energy = energies.iter().sum::<f64>() / energies.len() as f64;
        if energies.len() > 1 {
            let (lo, hi) = (energies.iter()).fold((f64::INFINITY, f64::NEG_INFINITY), |a, e| {
                (a.0.min(*e), a.1.max(*e))
            });
            (self.log)(&format!(
                "G_f, {step}: mean {:.2} J/m^2 of {} packings ({lo:.2} to {hi:.2})",
                props.fracture_energy,
                energies.len()
            ));
        }
        props
    }
}

/// A measure in words.
fn describe(m: &Measure) -> String {
    match m {
        Measure::Elastic {
            youngs_modulus,
            poisson_ratio,
        } => format!("E {:.4} GPa, nu {poisson_ratio:.4}", youngs_modulus * 1e-9),
        Measure::Tension { tensile_strength } => {
            format!("f_t {:.4} MPa", tensile_strength * 1e-6)
        }
        Measure::Fracture { fracture_energy } => format!("G_f {fracture_energy:.2} J/m^2"),
        Measure::Compression {
            compressive_strength,
        } => format!("f_c {:.3} MPa", compressive_strength * 1e-6),
    }
}

/// The largest of the strength properties' errors, each over its goal.
fn strength_score(e: &crate::PropertyErrors) -> f64 {
    let mut parts = vec![
        e.tensile_strength / GOALS.tensile_strength,
        e.fracture_energy / GOALS.fracture_energy,
    ];
    if let (Some(a), Some(b)) = (e.compressive_strength, GOALS.compressive_strength) {
        parts.push(a / b);
    }
    // A NaN (a failed run) is no score: f64::max would drop it.
    if parts.iter().any(|x| x.is_nan()) {
        return f64::INFINITY;
    }
    parts.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The first Jacobian of `(ln f_t, ln G_f, ln f_c)` on `(ln eps_ei, ln
/// g_fi, ln alpha)`: strengths proportional to `eps_ei`, the energy to
/// `g_fi`, and `f_c/f_t` after the map of `alpha`.
fn initial_jacobian(alpha: f64) -> [[f64; 3]; 3] {
    [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, maps::fc_over_ft_slope(alpha).max(0.05)],
    ]
}

/// Broyden's ("good") update of the first `n` rows and columns.
fn broyden_update(
    j: &mut [[f64; 3]; 3],
    x0: &[f64; 3],
    f0: &[f64; 3],
    x: &[f64; 3],
    f: &[f64; 3],
    n: usize,
) {
    let dx: Vec<f64> = (0..n).map(|i| x[i] - x0[i]).collect();
    let dd: f64 = dx.iter().map(|d| d * d).sum();
    if dd < 1e-24 {
        return;
    }
    for r in 0..n {
        let jdx: f64 = (0..n).map(|c| j[r][c] * dx[c]).sum();
        let resid = (f[r] - f0[r]) - jdx;
        for c in 0..n {
            j[r][c] += resid * dx[c] / dd;
            // A small step over a property that scatters between packings
            // (G_f: docs/model.md section 9) gives a slope of noise: keep
            // each entry within what the lattice shows (strengths and
            // energy about proportional to their own parameter, weaker
            // cross-couplings).
            j[r][c] = if r == c {
                j[r][c].clamp(JACOBIAN_DIAGONAL[0], JACOBIAN_DIAGONAL[1])
            } else {
                j[r][c].clamp(-JACOBIAN_OFF_DIAGONAL, JACOBIAN_OFF_DIAGONAL)
            };
        }
    }
}

/// The range of a diagonal entry of the Jacobian in log-log terms.
const JACOBIAN_DIAGONAL: [f64; 2] = [0.2, 2.0];
/// The largest magnitude of an off-diagonal entry.
const JACOBIAN_OFF_DIAGONAL: f64 = 1.5;

// The index form of the elimination reads as the textbook's.
#[allow(clippy::needless_range_loop)]
/// The Newton step `-J^-1 f` on the first `n` unknowns (Gaussian
/// elimination with partial pivoting), scaled so that no logarithm moves by
/// more than ln 2; a singular Jacobian falls back to the diagonal.
fn newton_step(j: &[[f64; 3]; 3], f: &[f64; 3], n: usize) -> [f64; 3] {
    let mut a = *j;
    let mut b = [-f[0], -f[1], -f[2]];
    let mut ok = true;
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&p, &q| a[p][c].abs().total_cmp(&a[q][c].abs()))
            .unwrap_or(c);
        if a[piv][c].abs() < 1e-9 {
            ok = false;
            break;
        }
        a.swap(c, piv);
        b.swap(c, piv);
        for r in c + 1..n {
            let m = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= m * a[c][k];
            }
            b[r] -= m * b[c];
        }
    }
    let mut dx = [0.0; 3];
    if ok {
        for c in (0..n).rev() {
            let s: f64 = (c + 1..n).map(|k| a[c][k] * dx[k]).sum();
            dx[c] = (b[c] - s) / a[c][c];
        }
    } else {
        for c in 0..n {
            dx[c] = -f[c] / j[c][c].max(0.05);
        }
    }
    let big = dx.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    if big > MAX_LOG_STEP {
        for d in &mut dx {
            *d *= MAX_LOG_STEP / big;
        }
    }
    dx
}

/// One run of [`elastic_search`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticStep {
    /// `r_mu` run.
    pub r_mu: f64,
    /// `E_mu` run (Pa).
    pub e_mu: f64,
    /// `(E_M, nu_M)` measured; absent: the run failed.
    pub measured: Option<(f64, f64)>,
}

/// The runs of an elastic search, and which one met the tolerances.
#[derive(Clone, Debug, PartialEq)]
pub struct ElasticSearch {
    /// Every run, in order.
    pub steps: Vec<ElasticStep>,
    /// The index of the run within the tolerances.
    pub found: Option<usize>,
}

/// `(r_mu, E_mu)` for `target = (E_M, nu_M)` within `tol = (relative on
/// E_M, absolute on nu_M)`, from `start`, in at most `max_runs` runs of
/// `run(r_mu, E_mu) -> (E_M, nu_M)` (step 1 of the module's search; the
/// validation's check 1d runs it too).
pub fn elastic_search(
    target: (f64, f64),
    tol: (f64, f64),
    start: (f64, f64),
    max_runs: usize,
    mut run: impl FnMut(f64, f64) -> Option<(f64, f64)>,
) -> ElasticSearch {
    let (mut r, mut e_mu) = start;
    let mut s = ElasticSearch {
        steps: Vec::new(),
        found: None,
    };
    for k in 0..max_runs {
        let measured = run(r, e_mu);
        s.steps.push(ElasticStep {
            r_mu: r,
            e_mu,
            measured,
        });
        let Some((e, nu)) = measured else { return s };
        if (e / target.0 - 1.0).abs() <= tol.0 && (nu - target.1).abs() <= tol.1 {
            s.found = Some(k);
            return s;
        }
        // Secant on nu(r) over the last two distinct r (or the map's slope).
        let prev = (s.steps.iter().rev().skip(1))
            .find(|p| p.measured.is_some() && (p.r_mu - r).abs() > 1e-6);
        let slope = prev
            .and_then(|p| p.measured.map(|m| (nu - m.1) / (r - p.r_mu)))
            .filter(|d| d.is_finite() && *d < 0.0)
            .unwrap_or_else(|| maps::poisson_slope(r));
        let r_new = if (nu - target.1).abs() > 0.5 * tol.1 {
            (r + (target.1 - nu) / slope).clamp(maps::R_MU_RANGE[0], maps::R_MU_RANGE[1])
        } else {
            r
        };
        // E_M / E_mu measured here, carried to r_new by the map's ratio.
        let k_new = e / e_mu * maps::stiffness_ratio(r_new) / maps::stiffness_ratio(r);
        e_mu = target.0 / k_new;
        r = r_new;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elastic_search_finds_a_synthetic_lattice() {
        // A lattice 10 % stiffer and 0.02 less Poisson than the map.
        let lattice = |r: f64, e_mu: f64| {
            Some((
                1.1 * e_mu * maps::stiffness_ratio(r),
                maps::poisson_at(r) - 0.02,
            ))
        };
        let s = elastic_search((30e9, 0.2), (0.005, 0.005), (0.6, 150e9), 8, lattice);
        let i = s.found.expect("converges");
        let (e, nu) = s.steps[i].measured.unwrap();
        assert!((e / 30e9 - 1.0).abs() <= 0.005 && (nu - 0.2).abs() <= 0.005);
        assert!(s.steps.len() <= 4, "{} runs", s.steps.len());
    }

    #[test]
    fn a_failed_run_ends_the_elastic_search() {
        let s = elastic_search((30e9, 0.2), (0.005, 0.005), (0.6, 150e9), 8, |_, _| None);
        assert_eq!(s.steps.len(), 1);
        assert_eq!(s.found, None);
    }

    #[test]
    fn newton_step_solves_and_limits() {
        let j = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 0.0, 0.5]];
        let dx = newton_step(&j, &[0.1, 0.2, 0.15], 3);
        assert!((dx[0] + 0.1).abs() < 1e-12 && (dx[1] + 0.1).abs() < 1e-12);
        assert!((dx[2] + 0.1).abs() < 1e-12, "{dx:?}");
        let big = newton_step(&j, &[5.0, 0.0, 0.0], 2);
        assert!((big[0] + MAX_LOG_STEP).abs() < 1e-12);
    }
}
