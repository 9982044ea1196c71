//! The search on synthetic materials: a probe that answers each test from a
//! closed-form response (no simulation), so that convergence, the goals,
//! the refusals and the failure with its best point are tested alone.

use dem_calibrate::maps;
use dem_calibrate::search::{Failure, NotConverged, Probe};
use dem_calibrate::specimens::{Response, Setup, Test};
use dem_calibrate::{Calibration, MaterialTargets, calibrate};
use dem_solver::Sample;

/// A lattice whose properties are smooth functions of the parameters, with
/// cross-couplings the first Jacobian does not know, a packing-dependent
/// factor (`seed_scatter` per seed) and a snap-back threshold on `g_fi`.
struct Synthetic {
    seed_scatter: f64,
    min_g_fi: f64,
    runs: usize,
}

impl Synthetic {
    fn seed_factor(&self, seed: u64) -> f64 {
        1.0 + self.seed_scatter * if seed.is_multiple_of(2) { 1.0 } else { -1.0 }
    }

    /// A series whose measure is `value` for the setup's test.
    fn response(&self, s: &Setup) -> Response {
        let m = &s.material;
        let d = s.model.damage.as_ref();
        let k = 1.07 * maps::stiffness_ratio(m.r_mu);
        let e = k * m.e_mu * self.seed_factor(s.specimen.packing.seed);
        let nu = maps::poisson_at(m.r_mu) - 0.012;
        let sample = |strain: f64, stress: f64, w: f64| Sample {
            strain,
            stress_pa: stress,
            strain_x: -nu * strain,
            strain_z: -nu * strain,
            w_damage_j: w,
            ..Sample::default()
        };
        let samples = match s.test {
            Test::Elastic => (0..20)
                .map(|i| sample(i as f64 * 3e-6, e * i as f64 * 3e-6, 0.0))
                .collect(),
            _ => {
                let d = d.expect("a damage law");
                let ft = 1.7 * e * d.eps_ei * (d.g_fi / 50.0).powf(0.05);
                let peak = match s.test {
                    Test::Compression => -ft * 5.0 * d.alpha.powf(0.4),
                    _ => ft,
                };
                let gf = 1.9
                    * d.g_fi
                    * (d.eps_ei / 5e-5).powf(0.1)
                    * self.seed_factor(s.specimen.packing.seed);
                // Up to the peak, then down to 1 % of it; the energy over
                // the unit ligament at the end.
                vec![
                    sample(0.0, 0.0, 0.0),
                    sample(1e-4, 0.5 * peak, 0.0),
                    sample(2e-4, peak, 0.0),
                    sample(3e-4, 0.5 * peak, 0.5 * gf),
                    sample(4e-4, 0.01 * peak, gf),
                ]
            }
        };
        Response {
            samples,
            net_section_area: 1.0,
            elements: 1000,
            runtime_s: 0.0,
        }
    }
}

impl Probe for Synthetic {
    fn run(&mut self, setups: &[Setup]) -> Vec<Result<Response, String>> {
        self.runs += setups.len();
        setups.iter().map(|s| Ok(self.response(s))).collect()
    }

    fn law_refusal(&mut self, setup: &Setup) -> Result<Option<String>, String> {
        let g = setup
            .model
            .damage
            .as_ref()
            .map_or(f64::INFINITY, |d| d.g_fi);
        Ok((g < self.min_g_fi).then(|| format!("bond 7 snaps back at g_fi {g}")))
    }
}

fn concrete() -> MaterialTargets {
    MaterialTargets::parse(
        r#"{"youngs_modulus": 30e9, "poisson_ratio": 0.2, "tensile_strength": 3e6,
            "fracture_energy": 100, "compressive_strength": 30e6,
            "packing": {"element_size": 0.004}}"#,
    )
    .unwrap()
}

#[test]
fn the_search_meets_the_goals_on_a_coupled_lattice() {
    let t = concrete();
    let mut probe = Synthetic {
        seed_scatter: 0.0,
        min_g_fi: 0.0,
        runs: 0,
    };
    let mut lines = Vec::new();
    let found = calibrate(&t, &mut probe, &mut |l| lines.push(l.to_string())).unwrap();
    let c = Calibration::new(&t, found, 1.0);
    assert!(c.within_goals, "{:?} {:?}", c.achieved_error, c.warnings);
    assert!(
        c.achieved_error.beyond(0.5).is_empty(),
        "{:?}",
        c.achieved_error
    );
    // Every run is listed and logged; few iterations are needed.
    assert_eq!(c.runs.len(), probe.runs);
    assert_eq!(
        lines.iter().filter(|l| !l.starts_with("G_f")).count(),
        probe.runs
    );
    assert!(probe.runs <= 2 + 4 * 6 + 6, "{} runs", probe.runs);
    let p = c.parameters;
    assert_eq!(p.nu_mu, maps::NU_MU);
    assert!(p.alpha > maps::ALPHA_RANGE[0] && p.alpha < maps::ALPHA_RANGE[1]);
}

#[test]
fn the_verification_tells_a_packing_dependent_property() {
    let t = concrete();
    // Each packing moves E and G_f by 3 %, down on odd seeds (the
    // calibration's 1, 3, 5) and up on even ones (the verification's): the
    // verification is off by 1.03/0.97 - 1 = 6.2 %, beyond twice E's goal.
    let mut probe = Synthetic {
        seed_scatter: 0.03,
        min_g_fi: 0.0,
        runs: 0,
    };
    let found = calibrate(&t, &mut probe, &mut |_| {}).unwrap();
    let c = Calibration::new(&t, found, 1.0);
    assert!(!c.within_goals);
    assert!(
        (c.verified_error.youngs_modulus - 0.0619).abs() < 0.003,
        "{:?}",
        c.verified_error
    );
    assert!(
        c.warnings.iter().any(|w| w.contains("youngs_modulus")),
        "{:?}",
        c.warnings
    );
}

#[test]
fn a_fracture_energy_that_snaps_back_is_refused_with_the_smallest_that_works() {
    let t = concrete();
    let mut probe = Synthetic {
        seed_scatter: 0.0,
        min_g_fi: 400.0,
        runs: 0,
    };
    match calibrate(&t, &mut probe, &mut |_| {}) {
        Err(Failure::Invalid(e)) => {
            assert_eq!(e[0].path, "fracture_energy");
            let smallest = 400.0 * maps::ENERGY_FACTOR;
            let text = &e[0].reason;
            let named: f64 = text
                .split("smallest that works here is about ")
                .nth(1)
                .and_then(|s| s.split(' ').next())
                .and_then(|s| s.parse().ok())
                .unwrap_or_else(|| panic!("{text}"));
            assert!(
                (named / smallest - 1.0).abs() < 0.011,
                "{named} vs {smallest}"
            );
            assert!(text.contains("bond 7 snaps back"), "{text}");
        }
        other => panic!("{other:?}"),
    }
    // Only the elastic step ran before the refusal.
    assert!(probe.runs <= 8, "{}", probe.runs);
}

#[test]
fn unreachable_targets_are_refused_before_any_run() {
    let mut t = concrete();
    t.poisson_ratio = 0.45;
    t.compressive_strength = Some(300e6);
    let mut probe = Synthetic {
        seed_scatter: 0.0,
        min_g_fi: 0.0,
        runs: 0,
    };
    match calibrate(&t, &mut probe, &mut |_| {}) {
        Err(Failure::Invalid(e)) => {
            let paths: Vec<&str> = e.iter().map(|e| e.path.as_str()).collect();
            assert_eq!(paths, ["poisson_ratio", "compressive_strength"], "{e:?}");
            assert!(e[0].reason.contains("0.075 to 0.304"), "{}", e[0].reason);
            assert!(e[1].reason.contains("2.0 to 22.1"), "{}", e[1].reason);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(probe.runs, 0);
}

#[test]
fn a_search_that_cannot_converge_says_so_with_its_best_point() {
    /// A lattice whose tensile strength does not depend on eps_ei.
    struct Flat(Synthetic);
    impl Probe for Flat {
        fn run(&mut self, setups: &[Setup]) -> Vec<Result<Response, String>> {
            let mut r = self.0.run(setups);
            for (s, r) in setups.iter().zip(r.iter_mut()) {
                if s.test == Test::Tension
                    && let Ok(r) = r
                {
                    for x in &mut r.samples {
                        x.stress_pa =
                            x.stress_pa.signum() * 1e6 * (x.stress_pa.abs() > 0.0) as u8 as f64;
                    }
                }
            }
            r
        }
        fn law_refusal(&mut self, s: &Setup) -> Result<Option<String>, String> {
            self.0.law_refusal(s)
        }
    }
    let t = concrete();
    let mut probe = Flat(Synthetic {
        seed_scatter: 0.0,
        min_g_fi: 0.0,
        runs: 0,
    });
    match calibrate(&t, &mut probe, &mut |_| {}) {
        Err(Failure::NotConverged(f)) => {
            let NotConverged {
                reason,
                best_properties,
                runs,
                ..
            } = *f;
            assert!(reason.contains("not within"), "{reason}");
            assert!(best_properties.is_some());
            assert!(!runs.is_empty());
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_material_file_is_refused_with_paths() {
    let e = MaterialTargets::parse(r#"{"youngs_modulus": 30e9}"#).unwrap_err();
    assert!(e.reason.contains("poisson_ratio"), "{e}");
    let e = MaterialTargets::parse(
        r#"{"youngs_modulus": 30e9, "poisson_ratio": 0.2, "tensile_strength": 3e6,
            "fracture_energy": 100, "packing": {"element_size": 0.004, "elements": 5}}"#,
    )
    .unwrap_err();
    assert_eq!(e.path, "packing.elements", "{e}");
    let mut t = concrete();
    t.packing.element_size = -1.0;
    t.packing.cube_elements = 10;
    t.packing.radius_spread = 2.0;
    t.tensile_strength = f64::NAN;
    let paths: Vec<String> = t.validate().into_iter().map(|e| e.path).collect();
    for p in [
        "tensile_strength",
        "packing.element_size",
        "packing.cube_elements",
        "packing.radius_spread",
    ] {
        assert!(paths.iter().any(|x| x == p), "{p} not in {paths:?}");
    }
}
