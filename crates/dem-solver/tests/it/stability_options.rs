//! The options of the stability checks (issue 5, `cargo xtask validate`
//! check 6e and 6l), on a small prepared box:
//! * `material.stiff_bonds`: the factor is folded into the chosen bonds'
//!   sections (E and G) and damage laws (K), the others are untouched, and
//!   the time step sees the stiffer bonds (the frequency bound grows by
//!   `sqrt(factor)` when one of them dominates); a stiff bond that snaps
//!   back is refused or capped as `snap_back` says.
//! * `specimen.edits.short_bonds`: the scene of a specimen with very short
//!   bonds starts with no load and no elastic energy, and its time step
//!   shrinks with the short bonds' stiffness.

use std::sync::OnceLock;

use dem_geometry::{
    DomainSpec, EditsSpec, InputError, PackingSpec, SetsSpec, ShortBondsSpec, Specimen,
    SpecimenSpec, prepare,
};
use dem_solver::config::{MaterialSpec, ModelSpec, PlatenSpec, SolverSpec, StiffBondsSpec};
use dem_solver::pass::{self, bond_pass};
use dem_solver::scene::{Scene, frequency_bound, max_frequency};

const E_MU: f64 = 182.29e9;

fn spec(edits: EditsSpec) -> SpecimenSpec {
    SpecimenSpec {
        domain: DomainSpec::Box {
            size: [0.02, 0.03, 0.02],
            origin: [0.0; 3],
        },
        packing: PackingSpec {
            seed: 1,
            ..PackingSpec::with_elements(300)
        },
        sets: SetsSpec::default(),
        edits,
        boundary: Default::default(),
        rotation: None,
    }
}

fn plain() -> &'static Specimen {
    static S: OnceLock<Specimen> = OnceLock::new();
    S.get_or_init(|| prepare(&spec(EditsSpec::default())).expect("prepares"))
}

const SHORT: ShortBondsSpec = ShortBondsSpec {
    count: 4,
    length_factor: 1e-3,
    seed: 2,
};

fn short() -> &'static Specimen {
    static S: OnceLock<Specimen> = OnceLock::new();
    S.get_or_init(|| {
        prepare(&spec(EditsSpec {
            short_bonds: Some(SHORT),
        }))
        .expect("prepares")
    })
}

fn material(stiff: Option<StiffBondsSpec>) -> MaterialSpec {
    MaterialSpec {
        density: 2400.0,
        e_mu: E_MU,
        nu_mu: 0.3,
        r_mu: 0.6,
        stiff_bonds: stiff,
    }
}

fn stiff(fraction: f64, factor: f64, seed: u64) -> Option<StiffBondsSpec> {
    Some(StiffBondsSpec {
        fraction,
        factor,
        seed,
    })
}

/// The paper's damage law (Table 3) with the given `snap_back`.
fn damage(snap_back: &str) -> ModelSpec {
    serde_json::from_value(serde_json::json!({
        "damage": {"g_fi": 101.0, "eps_ei": 7.18e-5, "alpha": 8.0, "snap_back": snap_back}
    }))
    .unwrap()
}

/// [`damage`] capping on purpose: `cap_strength`, whatever share of the bonds.
fn damage_capped(max_capped_fraction: f64) -> ModelSpec {
    let mut m = damage("cap_strength");
    m.damage.as_mut().unwrap().max_capped_fraction = max_capped_fraction;
    m
}

fn scene(s: &Specimen, m: &MaterialSpec, model: &ModelSpec) -> Result<Scene, Vec<InputError>> {
    Scene::assemble(s, m, model, &SolverSpec::default(), PlatenSpec::Glued)
}

/// The scene's index of specimen bond `k`.
fn scene_bond(scene: &Scene, k: usize) -> usize {
    scene
        .bonds
        .source
        .iter()
        .position(|&s| s as usize == k)
        .unwrap()
}

#[test]
fn stiff_bonds_scale_e_and_g_of_the_chosen_bonds_only() {
    let s = plain();
    let nb = s.bonds.len();
    let spec = stiff(0.05, 1000.0, 3).unwrap();
    let f = spec.factors(nb);
    let count = f.iter().filter(|&&x| x == 1000.0).count();
    assert_eq!(count, spec.count(nb));
    assert_eq!(count, (0.05 * nb as f64).round() as usize);
    assert_eq!(f, spec.factors(nb), "seeded");
    assert_ne!(f, stiff(0.05, 1000.0, 4).unwrap().factors(nb));
    let a = scene(s, &material(None), &ModelSpec::default()).unwrap();
    let b = scene(s, &material(Some(spec)), &ModelSpec::default()).unwrap();
    assert_eq!(a.bonds.source, b.bonds.source);
    for (k, (x, y)) in a.bonds.constant.iter().zip(&b.bonds.constant).enumerate() {
        let (p, q) = (x.section(), y.section());
        // The factors are drawn per specimen bond.
        let f = f[a.bonds.source[k] as usize];
        assert_eq!(q.e, f * p.e, "bond {k}");
        assert!(
            (q.g / (f * p.g) - 1.0).abs() < 1e-15,
            "bond {k}: G follows E"
        );
        assert_eq!((q.area, q.i, q.j, q.l0), (p.area, p.i, p.j, p.l0));
        assert_eq!(x.anchors, y.anchors);
        assert_eq!(x.a_closure, y.a_closure);
    }
    // Every bond at factor 1: the same scene as without the option.
    let c = scene(s, &material(stiff(1.0, 1.0, 0)), &ModelSpec::default()).unwrap();
    for (x, y) in a.bonds.constant.iter().zip(&c.bonds.constant) {
        assert_eq!(x.section(), y.section());
    }
    assert_eq!(a.params.dt, c.params.dt);
}

#[test]
fn stiff_bonds_have_a_stiffer_law_with_the_same_fracture_energy() {
    let s = plain();
    let nb = s.bonds.len();
    let spec = stiff(0.05, 2.0, 3).unwrap();
    let f = spec.factors(nb);
    let a = scene(s, &material(None), &damage("refuse")).unwrap();
    let b = scene(s, &material(Some(spec)), &damage("refuse")).unwrap();
    for (k, (x, y)) in a.bonds.law.iter().zip(&b.bonds.law).enumerate() {
        let f = f[a.bonds.source[k] as usize];
        let (p, q) = (x.law.mode_i(), y.law.mode_i());
        assert!((q.stiffness / (f * p.stiffness) - 1.0).abs() < 1e-15);
        assert_eq!(q.delta_e, p.delta_e);
        assert_eq!(q.fracture_energy, p.fracture_energy);
        let (p, q) = (x.mode_ii, y.mode_ii);
        for (u, v) in [
            (p.k_shear, q.k_shear),
            (p.k_bending, q.k_bending),
            (p.k_torsion, q.k_torsion),
        ] {
            assert!((v / (f * u) - 1.0).abs() < 1e-15, "bond {k}");
        }
    }
}

#[test]
fn stiff_bonds_that_snap_back_are_refused_or_capped() {
    let s = plain();
    let nb = s.bonds.len();
    let spec = stiff(0.02, 1000.0, 1);
    let count = spec.as_ref().unwrap().count(nb);
    let errors = scene(s, &material(spec.clone()), &damage("refuse")).unwrap_err();
    assert!(!errors.is_empty());
    for e in &errors {
        assert_eq!(e.path, "material.stiff_bonds.factor", "{e}");
        assert!(
            e.reason.contains("stiff bond") || e.reason.contains("of them stiff bonds"),
            "{e}"
        );
    }
    let base = scene(s, &material(None), &damage("cap_strength")).unwrap();
    let capped = scene(s, &material(spec), &damage_capped(1.0)).unwrap();
    assert!(
        capped.params.capped_bonds >= base.params.capped_bonds + count,
        "{} capped, {} without stiff bonds, {count} stiff",
        capped.params.capped_bonds,
        base.params.capped_bonds
    );
}

/// More capped bonds than `model.damage.max_capped_fraction` allows (the
/// default 1 %) are refused with that path, naming the count; a fraction
/// that covers them runs.
#[test]
fn more_capped_bonds_than_allowed_are_refused() {
    let s = plain();
    let nb = s.bonds.len();
    let spec = stiff(0.02, 1000.0, 1);
    let capped = scene(s, &material(spec.clone()), &damage_capped(1.0))
        .unwrap()
        .params
        .capped_bonds;
    assert!(capped as f64 > 0.01 * nb as f64, "{capped} of {nb}");
    let errors = scene(s, &material(spec.clone()), &damage("cap_strength")).unwrap_err();
    assert_eq!(errors.len(), 1, "{errors:?}");
    let e = &errors[0];
    assert_eq!(e.path, "model.damage.max_capped_fraction", "{e}");
    assert!(e.reason.contains(&format!("{capped} of {nb} bonds")), "{e}");
    // Half a bond above the share capped is allowed, half a bond below not.
    let above = (capped as f64 + 0.5) / nb as f64;
    assert!(scene(s, &material(spec.clone()), &damage_capped(above)).is_ok());
    let below = (capped as f64 - 0.5) / nb as f64;
    assert!(scene(s, &material(spec), &damage_capped(below)).is_err());
}

#[test]
fn the_time_step_sees_a_dominant_stiff_bond() {
    let s = plain();
    let nb = s.bonds.len();
    // One bond (the least fraction rounds up to one), a million times stiffer.
    let spec = stiff(1e-9, 1e6, 5).unwrap();
    let f = spec.factors(nb);
    let k = f.iter().position(|&x| x != 1.0).unwrap();
    assert_eq!(f.iter().filter(|&&x| x != 1.0).count(), 1);
    for closure in [false, true] {
        let model = if closure {
            serde_json::from_value(serde_json::json!({
                "damage": {"g_fi": 101.0, "eps_ei": 7.18e-5, "alpha": 8.0, "snap_back": "cap_strength"},
                "closure": {}
            }))
            .unwrap()
        } else {
            ModelSpec::default()
        };
        let a = scene(s, &material(None), &model).unwrap();
        let b = scene(s, &material(Some(spec.clone())), &model).unwrap();
        let w_a = max_frequency(&a.elements, &a.bonds.constant, closure);
        let w_b = max_frequency(&b.elements, &b.bonds.constant, closure);
        // That bond alone, before: its frequency grows by sqrt(factor) and dominates.
        let k = scene_bond(&a, k);
        let w_k = max_frequency(&a.elements, &a.bonds.constant[k..=k], closure);
        assert!(1e3 * w_k > w_a);
        assert!((w_b / (1e3 * w_k) - 1.0).abs() < 1e-12, "{w_b} {w_k}");
        assert!((b.params.dt / a.params.dt - w_a / w_b).abs() < 1e-12);
        // The Gershgorin bound of the quasi-static mode sees it too.
        let g_a = frequency_bound(&a.elements, &a.bonds.constant, closure);
        let g_b = frequency_bound(&b.elements, &b.bonds.constant, closure);
        assert!(g_b > 100.0 * g_a, "{g_b} {g_a}");
    }
}

#[test]
fn short_bonds_have_the_requested_rest_length_and_no_prestrain() {
    let (p, s) = (plain(), short());
    assert_eq!(p.bonds.len(), s.bonds.len());
    let changed: Vec<usize> = (0..p.bonds.len())
        .filter(|&k| p.bonds.l0[k] != s.bonds.l0[k])
        .collect();
    let shortened: Vec<usize> = changed
        .iter()
        .copied()
        .filter(|&k| s.bonds.l0[k] < 0.01 * p.bonds.l0[k])
        .collect();
    assert_eq!(shortened.len(), SHORT.count);
    for &k in &shortened {
        let r = s.bonds.l0[k] / p.bonds.l0[k];
        assert!(
            (r / SHORT.length_factor - 1.0).abs() < 1e-9,
            "bond {k}: {r}"
        );
    }
    // Every rest length is the centroid distance: nothing is prestrained.
    let el = &s.elements;
    for k in 0..s.bonds.len() {
        let (i, j) = (s.bonds.i[k] as usize, s.bonds.j[k] as usize);
        let c = (el.centroid[j] - el.centroid[i]).length();
        assert_eq!(s.bonds.l0[k], c, "bond {k}");
        assert!(
            (s.bonds.l0_free[k] / s.bonds.l0[k] - p.bonds.l0_free[k] / p.bonds.l0[k]).abs() < 1e-12
        );
    }
    s.check_consistency().unwrap();
    let back = Specimen::from_bytes(&s.to_bytes()).unwrap();
    assert_eq!(&back, s);

    for model in [ModelSpec::default(), damage("cap_strength")] {
        let a = scene(p, &material(None), &model).unwrap();
        let mut b = scene(s, &material(None), &model).unwrap();
        let mut stats = Vec::new();
        bond_pass(&mut b, &mut stats);
        // Loads at rest: round-off only. The rotations of the anchors carry
        // ~1e-16 rad, which a short bond turns into a shear force
        // 12 E I / L0^2 x 1e-16 (~1e-5 N at L0 ~ 3e-6 m): compare with the
        // axial force of a bond at the elastic limit, E A eps_e.
        let sec = b.bonds.constant[0].section();
        let f_limit = sec.e * sec.area * 7.18e-5;
        let f_max = b
            .bonds
            .loads
            .iter()
            // The force on element 2 is -f1.
            .map(|l| l.f1.length())
            .fold(0.0, f64::max);
        assert!(
            f_max < 1e-5 * f_limit,
            "largest bond force at rest {f_max} N against {f_limit} N"
        );
        // And the elastic energy against that of one bond at the elastic
        // limit, E A eps_e^2 L0 / 2.
        let e = pass::elastic_energy(&b);
        let e_limit = 0.5 * f_limit * 7.18e-5 * sec.l0;
        assert!(
            e.abs() < 1e-12 * e_limit,
            "elastic energy at rest {e} J against {e_limit} J"
        );
        // The short bonds set the time step: shear stiffness 12 E I / L0^3.
        let w = max_frequency(&b.elements, &b.bonds.constant, false);
        let w_short = shortened
            .iter()
            .map(|&k| scene_bond(&b, k))
            .map(|k| max_frequency(&b.elements, &b.bonds.constant[k..=k], false))
            .fold(0.0, f64::max);
        assert_eq!(w, w_short);
        assert!(
            b.params.dt < a.params.dt / 1000.0,
            "dt {} against {}",
            b.params.dt,
            a.params.dt
        );
    }
}

fn quasi_static(excess: &str) -> SolverSpec {
    serde_json::from_value(serde_json::json!({
        "mode": "quasi_static",
        "quasi_static": {"mass_factor_excess": excess}
    }))
    .unwrap()
}

/// Quasi-static mass scaling: a plain packing needs small factors; the
/// short bonds' elements would need ~1e7-4e7, which is refused by default
/// (naming the element and its short bond) and capped on request, with a
/// time step that then shrinks because those elements stay stiffer than the
/// median.
#[test]
fn quasi_static_mass_factors_above_the_limit_are_refused_or_capped() {
    let model = damage("cap_strength");
    let m = material(None);
    let assemble = |s: &Specimen, excess: &str| {
        Scene::assemble(s, &m, &model, &quasi_static(excess), PlatenSpec::Glued)
    };
    let plain_qs = assemble(plain(), "refuse").expect("a plain packing is scaled");
    let max = plain_qs.params.max_mass_factor;
    assert!(max > 1.0 && max < 10.0, "max factor {max}");
    assert_eq!(plain_qs.params.mass_capped_elements, 0);

    let err = assemble(short(), "refuse").expect_err("refused");
    assert_eq!(err.len(), 1);
    assert_eq!(err[0].path, "solver.quasi_static.max_mass_factor");
    assert!(
        err[0].reason.contains("above max_mass_factor = 100")
            && err[0].reason.contains("x the median L0"),
        "{}",
        err[0].reason
    );

    let capped = assemble(short(), "cap").expect("capped");
    // Each short bond has two elements of its own (they share none).
    assert_eq!(capped.params.mass_capped_elements, 2 * SHORT.count);
    assert_eq!(capped.params.max_mass_factor, 100.0);
    // The capped elements keep (1e7 / 100)x the median frequency squared
    // or more: the step is far below the plain one.
    assert!(
        capped.params.dt < plain_qs.params.dt / 100.0,
        "dt {} against {}",
        capped.params.dt,
        plain_qs.params.dt
    );
    // Every element's mass is its true mass times a factor in [1, 100].
    let explicit = scene(short(), &m, &model).unwrap();
    for (e, (&a, &b)) in capped
        .elements
        .mass
        .iter()
        .zip(&explicit.elements.mass)
        .enumerate()
    {
        let f = a / b;
        assert!(
            (1.0..=100.0 * (1.0 + 1e-12)).contains(&f),
            "element {e}: {f}"
        );
    }
}
