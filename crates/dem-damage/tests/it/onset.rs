//! Damage onset on the eq. 3 ellipse, and the paper's Table 3 onset strain.

use crate::common;

use common::{brittle_law, paper_law, radial};
use dem_damage::{BondMaterial, MixedModeLaw};

/// Directions over the quarter plane, both axes included exactly.
fn directions() -> impl Iterator<Item = (f64, f64)> {
    (0..=720).map(|k| {
        let phi = f64::from(k) / 720.0 * std::f64::consts::FRAC_PI_2;
        match k {
            0 => (1.0, 0.0),
            720 => (0.0, 1.0),
            _ => (phi.cos(), phi.sin()),
        }
    })
}

fn check_ellipse(law: &MixedModeLaw) {
    let (ei, eii) = (law.mode_i().delta_e, law.mode_ii().delta_e);
    for (c, s) in directions() {
        // (dI/delta_eI)^2 + (dII/delta_eII)^2 = r^2.
        let on = |r: f64| (r * ei * c, r * eii * s);
        for r in [0.0, 0.3, 0.9, 1.0 - 1e-6, 1.0 - 1e-9] {
            let (di, dii) = on(r);
            assert_eq!(law.damage(di, dii, 0.0), 0.0, "inside at {c} {s} r {r}");
            assert!(!law.mix(di, dii).onset() || r == 1.0);
            // Compression does not count: same dII, any negative delta_I.
            assert_eq!(law.damage(-di - 1.0, dii, 0.0), 0.0);
        }
        for r in [1.0 + 1e-9, 1.0 + 1e-6, 1.1] {
            let (di, dii) = on(r);
            assert!(law.mix(di, dii).onset());
            assert!(law.damage(di, dii, 0.0) > 0.0, "outside at {c} {s} r {r}");
        }
    }
}

#[test]
fn onset_is_the_eq_3_ellipse() {
    check_ellipse(&paper_law());
    check_ellipse(&brittle_law());
}

#[test]
fn delta_em_is_where_the_ray_meets_the_ellipse() {
    let law = paper_law();
    let (ei, eii) = (law.mode_i().delta_e, law.mode_ii().delta_e);
    for beta in [0.0, 1e-3, 0.1, 1.0, 10.0, 1e3, f64::INFINITY] {
        let (c, s) = radial(beta, 1.0);
        let d_em = law.mix(c, s).delta_em;
        let ellipse = (d_em * c / ei).powi(2) + (d_em * s / eii).powi(2);
        approx::assert_relative_eq!(ellipse, 1.0, max_relative = 1e-14);
        // Damage is zero up to it along the ray.
        for k in 0..=100 {
            let (di, dii) = radial(beta, d_em * f64::from(k) / 100.0 * (1.0 - 1e-12));
            assert_eq!(law.damage(di, dii, 0.0), 0.0);
        }
    }
}

#[test]
fn paper_table3_onset_strain_in_pure_tension() {
    let material = BondMaterial::paper_table3(182.29e9, 0.3);
    for l0 in [1e-4, 1.3e-3, 2.5e-3, 1e-2, 4e-2] {
        let mut geometry = common::paper_geometry();
        geometry.l0 = l0;
        let (law, _) = material.bond_law(&geometry).unwrap();
        assert_eq!(law.damage(7.17999e-5 * l0, 0.0, 0.0), 0.0, "L0 {l0}");
        assert!(law.damage(7.18001e-5 * l0, 0.0, 0.0) > 0.0, "L0 {l0}");
        // And not in compression at any strain.
        assert_eq!(law.damage(-l0, 0.0, 0.0), 0.0);
    }
    // Mode II* needs 2 G_I > alpha K_I delta_eI^2, i.e. L0 < 2 G_I / (alpha E0 eps_eI^2)
    // = 42.2 mm with these data: a longer bond is refused, with the numbers.
    let mut geometry = common::paper_geometry();
    geometry.l0 = 0.0421;
    assert!(material.bond_law(&geometry).is_ok());
    geometry.l0 = 0.0422;
    assert!(matches!(
        material.bond_law(&geometry),
        Err(dem_damage::LawError::EnergyBelowElastic { mode: "II*", .. })
    ));
}
