//! The prestress mechanism on the smallest self-equilibrated system
//! (docs/model.md section 5): two rigid elements joined by two parallel
//! beams, `a` with a rest length shorter than their distance (tension) and
//! `b` longer (compression). With the damage law measuring the opening
//! from the equilibrated distance (`damage_from: equilibrium`), the system
//! starts undamaged; damaging `a` to `D` and unloading leaves the
//! permanent elongation the force balance gives,
//! `L_D = ((1 - D) k_a l_a + k_b l_b) / ((1 - D) k_a + k_b)` against
//! `L_eq = (k_a l_a + k_b l_b) / (k_a + k_b)`, `k = E A / l` each.

use dem_beam::{BeamKinematics, BeamLoads, BeamSection, BondAnchors};
use dem_damage::{MixedModeLaw, ModeParams};
use glam::{DQuat, DVec3};

const E: f64 = 30e9;
const R_BEAM: f64 = 1e-3;
/// The elements' distance at creation (m) and the prestrain of each beam.
const L0: f64 = 1e-2;
const P: f64 = 1.5e-4;

/// The axial force of a beam of rest length `l0` between the two elements
/// at distance `l`, scaled by `1 - d` (eq. 1), from the beam crate's loads.
fn axial(l0: f64, l: f64, d: f64) -> f64 {
    let section = BeamSection::circular(E, 0.3, R_BEAM, l0);
    let anchors = BondAnchors::new(DVec3::ZERO, DQuat::IDENTITY, L0 * DVec3::X, DQuat::IDENTITY);
    let kin = BeamKinematics::from_quats(
        &anchors,
        DVec3::ZERO,
        DQuat::IDENTITY,
        l * DVec3::X,
        DQuat::IDENTITY,
    );
    (1.0 - d) * BeamLoads::elastic(&section, &kin).n
}

/// The distance at which the two beams' forces balance (no external load),
/// `a` damaged to `d`: bisection on the net force, increasing with `l`.
fn balance(l_a: f64, l_b: f64, d: f64) -> f64 {
    let (mut lo, mut hi) = (l_a, l_b);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if axial(l_a, mid, d) + axial(l_b, mid, 0.0) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Beam `a`'s law: onset at half the prestrain, so that the prestrain read
/// as an opening would damage it at rest.
fn law_a() -> MixedModeLaw {
    let k = E / L0;
    let delta_e = 0.5 * P * L0;
    let mode = |delta_e: f64| ModeParams {
        stiffness: k,
        delta_e,
        fracture_energy: 50.0 * k * delta_e * delta_e,
    };
    MixedModeLaw::new(mode(delta_e), mode(8.0 * delta_e)).unwrap()
}

#[test]
fn a_damaged_tension_beam_leaves_the_inelastic_elongation_of_the_force_balance() {
    let (l_a, l_b) = (L0 * (1.0 - P), L0 * (1.0 + P));
    let (k_a, k_b) = (1.0 / l_a, 1.0 / l_b); // E A common to both
    let l_eq = balance(l_a, l_b, 0.0);
    let expected_eq = (k_a * l_a + k_b * l_b) / (k_a + k_b);
    assert!(
        (l_eq / expected_eq - 1.0).abs() < 1e-12,
        "{l_eq} vs {expected_eq}"
    );
    // Self-equilibrated: a in tension, b in compression, equal and opposite.
    let (n_a, n_b) = (axial(l_a, l_eq, 0.0), axial(l_b, l_eq, 0.0));
    assert!(n_a > 0.0 && n_b < 0.0 && (n_a + n_b).abs() < 1e-9 * n_a);

    let law = law_a();
    // Read from the prestressed rest length, the prestrain is an opening
    // past onset: the virgin system would be damaged before any loading.
    assert!(law.damage(l_eq - l_a, 0.0, 0.0) > 0.0);
    // Read from the equilibrium, nothing opens at rest.
    assert_eq!(law.damage(l_eq - l_eq, 0.0, 0.0), 0.0);

    // Pulled to twice the onset opening past the equilibrium, then unloaded.
    let l_max = l_eq + 2.0 * law.mode_i().delta_e;
    let d = law.damage(l_max - l_eq, 0.0, 0.0);
    assert!(d > 0.1 && d < 0.9, "D = {d}");
    let l_d = balance(l_a, l_b, d);
    let expected = ((1.0 - d) * k_a * l_a + k_b * l_b) / ((1.0 - d) * k_a + k_b);
    assert!((l_d / expected - 1.0).abs() < 1e-12, "{l_d} vs {expected}");
    let inelastic = l_d / l_eq - 1.0;
    // To first order in the prestrain: p D / (2 - D).
    let first_order = P * d / (2.0 - d);
    assert!(
        (inelastic / first_order - 1.0).abs() < 1e-3,
        "inelastic strain {inelastic:e} vs p D/(2 - D) = {first_order:e}"
    );
    // Without prestress (both rest lengths L0) the same damage leaves none.
    assert!((balance(L0, L0, d) / L0 - 1.0).abs() < 1e-12);
}
