//! beta -> 0 and beta -> inf agree with the pure modes, with no 0/0.

use crate::common;

use approx::assert_relative_eq;
use common::{brittle_law, paper_law};
use dem_damage::{MixedMode, MixedModeLaw};

fn same(a: &MixedMode, b: &MixedMode, tol: f64) {
    assert_relative_eq!(a.k_m, b.k_m, max_relative = tol);
    assert_relative_eq!(a.delta_em, b.delta_em, max_relative = tol);
    assert_relative_eq!(a.g_m, b.g_m, max_relative = tol);
    assert_relative_eq!(a.softening_rate, b.softening_rate, max_relative = tol);
}

fn check(law: &MixedModeLaw) {
    let (mi, mii) = (law.mode_i(), law.mode_ii());
    let pure_i = law.mix(1.0, 0.0);
    let pure_ii = law.mix(0.0, 1.0);
    assert_eq!(pure_i.beta, 0.0);
    assert_eq!(pure_ii.beta, f64::INFINITY);
    assert_eq!(
        (pure_i.k_m, pure_i.delta_em, pure_i.g_m),
        (mi.stiffness, mi.delta_e, mi.fracture_energy)
    );
    assert_relative_eq!(pure_ii.k_m, mii.stiffness, max_relative = 1e-15);
    assert_relative_eq!(pure_ii.delta_em, mii.delta_e, max_relative = 1e-15);
    assert_relative_eq!(pure_ii.g_m, mii.fracture_energy, max_relative = 1e-15);
    // Pure-mode softening rate: 2 K / (2 G / delta_e - K delta_e).
    for (m, s) in [(mi, pure_i), (mii, pure_ii)] {
        let a = 2.0 * m.stiffness / (2.0 * m.fracture_energy / m.delta_e - m.stiffness * m.delta_e);
        assert_relative_eq!(s.softening_rate, a, max_relative = 1e-12);
    }

    // Extreme mixities, exact zeros, subnormals, huge values.
    let toward_i = [
        (1.0, 1e-300),
        (1e-300, 1e-320),
        (1e300, 1.0),
        (1.0, 5e-324),
        (1.0, -1e-300),
    ];
    let toward_ii = [
        (0.0, 1.0),
        (-0.0, 1.0),
        (-1e300, 1.0),
        (1e-300, 1.0),
        (5e-324, 1e-300),
        (1.0, 1e300),
    ];
    for (di, dii) in toward_i {
        same(&law.mix(di, dii), &pure_i, 1e-15);
    }
    for (di, dii) in toward_ii {
        same(&law.mix(di, dii), &pure_ii, 1e-15);
    }
    // Continuity: beta = 1e-8 and 1e8 are within 1e-12 of the pure modes.
    same(&law.mix(1.0, 1e-8), &pure_i, 1e-12);
    same(&law.mix(1e-8, 1.0), &pure_ii, 1e-12);

    // Damage along the axes equals the pure-mode law, including tiny cross terms.
    for k in [1.0, 1.01, 2.0, 10.0, 1e3] {
        let r_i = k * mi.delta_e;
        let r_ii = k * mii.delta_e;
        let d_i = law.damage(r_i, 0.0, 0.0);
        let d_ii = law.damage(0.0, r_ii, 0.0);
        let pure = |a: f64, de: f64, r: f64| 1.0 - de / r * (a * (de - r)).exp();
        assert_relative_eq!(
            d_i,
            pure(pure_i.softening_rate, mi.delta_e, r_i),
            max_relative = 1e-12,
            epsilon = 1e-15
        );
        assert_relative_eq!(
            d_ii,
            pure(pure_ii.softening_rate, mii.delta_e, r_ii),
            max_relative = 1e-12,
            epsilon = 1e-15
        );
        assert_eq!(law.damage(r_i, 1e-300, 0.0), d_i);
        assert_eq!(law.damage(-1e-300, r_ii, 0.0), d_ii);
        assert_eq!(law.damage(1e-300, r_ii, 0.0), d_ii);
    }

    // No opening at all: pure mode I values, no damage, no NaN.
    let zero = law.mix(0.0, 0.0);
    assert_eq!(
        (zero.beta, zero.delta_m, zero.k_m),
        (0.0, 0.0, mi.stiffness)
    );
    assert_eq!(zero.damage_trial(), 0.0);
    assert_eq!(zero.traction(0.0), 0.0);
}

#[test]
fn limits_agree_with_pure_modes() {
    check(&paper_law());
    check(&brittle_law());
}
