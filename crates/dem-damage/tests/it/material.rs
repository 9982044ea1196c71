//! Paper material data to the two modes (eq. 4, 5) and the K_II weighting (eq. 5-6).

use crate::common;

use approx::assert_relative_eq;
use common::paper_geometry;
use dem_damage::{
    AreaRatio, BondGeometry, BondMaterial, LawError, ModeIIFactors, ModeIISplit, ModeIIStiffness,
    SnapBack,
};

#[test]
fn bond_law_with_both_area_ratios() {
    let g = paper_geometry();
    let mut material = BondMaterial::paper_table3(182.29e9, 0.3);
    assert_eq!(material.area_ratio, AreaRatio::VoronoiOverBeam);
    assert_eq!(material.mode_ii_stiffness, ModeIIFactors::default());
    let (law, k2) = material.bond_law(&g).unwrap();
    let (mi, mii) = (law.mode_i(), law.mode_ii());
    assert_relative_eq!(mi.stiffness, 182.29e9 / 2.5e-3, max_relative = 1e-15);
    assert_relative_eq!(mi.delta_e, 7.18e-5 * 2.5e-3, max_relative = 1e-15);
    assert_relative_eq!(mi.fracture_energy, 1.57 * 101.0, max_relative = 1e-14);
    assert_relative_eq!(mii.delta_e, 8.0 * mi.delta_e, max_relative = 1e-15);
    assert_relative_eq!(
        mii.fracture_energy,
        8.0 * mi.fracture_energy,
        max_relative = 1e-15
    );
    assert_eq!(mii.stiffness, k2.max());
    assert_eq!(k2.k_shear, mi.stiffness);
    assert_eq!(k2.k_bending, mi.stiffness);
    assert_relative_eq!(k2.k_torsion, 182.29e9 / 2.6 / 2.5e-3, max_relative = 1e-15);

    material.area_ratio = AreaRatio::BeamOverVoronoi;
    let (law, _) = material.bond_law(&g).unwrap();
    assert_relative_eq!(
        law.mode_i().fracture_energy,
        101.0 / 1.57,
        max_relative = 1e-14
    );
    assert_relative_eq!(
        law.mode_ii().fracture_energy,
        8.0 * 101.0 / 1.57,
        max_relative = 1e-14
    );
}

#[test]
fn mode_ii_factors_scale_the_stiffnesses() {
    let mut material = BondMaterial::paper_table3(182.29e9, 0.3);
    material.mode_ii_stiffness = ModeIIFactors {
        shear: 0.5,
        bending: 0.25,
        torsion: 4.0,
    };
    let (law, k2) = material.bond_law(&paper_geometry()).unwrap();
    let k = 182.29e9 / 2.5e-3;
    assert_relative_eq!(k2.k_shear, 0.5 * k, max_relative = 1e-15);
    assert_relative_eq!(k2.k_bending, 0.25 * k, max_relative = 1e-15);
    assert_relative_eq!(k2.k_torsion, 4.0 * k / 2.6, max_relative = 1e-15);
    assert_eq!(law.mode_ii().stiffness, k2.k_torsion);
}

#[test]
fn bond_law_names_bad_inputs() {
    let material = BondMaterial::paper_table3(182.29e9, 0.3);
    let mut g = paper_geometry();
    g.l0 = 0.0;
    let err = material.bond_law(&g).unwrap_err();
    assert_eq!(
        err,
        LawError::NotPositive {
            param: "L0",
            value: 0.0
        }
    );
    assert!(err.to_string().contains("L0"));
    let mut g = paper_geometry();
    g.a_vorono = f64::NAN;
    assert!(matches!(
        material.bond_law(&g),
        Err(LawError::NonFinite {
            param: "A_vorono",
            ..
        })
    ));
    let mut m = material;
    m.nu = -1.0;
    assert!(matches!(
        m.bond_law(&paper_geometry()),
        Err(LawError::NotPositive {
            param: "1 + nu",
            ..
        })
    ));
    let mut m = material;
    m.g_fi = 1e-3; // below the elastic energy of mode I*
    assert!(matches!(
        m.bond_law(&paper_geometry()),
        Err(LawError::EnergyBelowElastic { mode: "I*", .. })
    ));
}

fn stiffness() -> ModeIIStiffness {
    ModeIIStiffness {
        k_shear: 7.0e13,
        k_bending: 5.0e13,
        k_torsion: 2.0e13,
    }
}

#[test]
fn weighted_pure_cases() {
    let k = stiffness();
    let bending = ModeIISplit {
        shear_force: 0.0,
        bending_force: 12.0,
        delta_shear_bending: 1e-7,
        delta_torsion: 0.0,
    };
    assert_eq!(k.weighted(&bending), k.k_bending);
    let shear = ModeIISplit {
        shear_force: 3.0,
        bending_force: 0.0,
        ..bending
    };
    assert_eq!(k.weighted(&shear), k.k_shear);
    let torsion = ModeIISplit {
        shear_force: 0.0,
        bending_force: 0.0,
        delta_shear_bending: 0.0,
        delta_torsion: 1e-7,
    };
    assert_eq!(k.weighted(&torsion), k.k_torsion);
    // Torsion displacement only, but with (elastic) forces present: still pure torsion.
    let torsion_with_forces = ModeIISplit {
        shear_force: 1.0,
        bending_force: 2.0,
        ..torsion
    };
    assert_eq!(k.weighted(&torsion_with_forces), k.k_torsion);
    assert_eq!(k.max(), k.k_shear);
}

#[test]
fn weighted_degenerate_cases() {
    let k = stiffness();
    // All zero: half shear, half bending, no torsion.
    let zero = ModeIISplit::default();
    assert_eq!(k.weighted(&zero), 0.5 * (k.k_shear + k.k_bending));
    // delta_II* = 0 with forces: force-weighted shear/bending mean.
    let forces = ModeIISplit {
        shear_force: 1.0,
        bending_force: 3.0,
        ..zero
    };
    assert_relative_eq!(
        k.weighted(&forces),
        0.25 * k.k_shear + 0.75 * k.k_bending,
        max_relative = 1e-15
    );
    // Signs are dropped.
    let signed = ModeIISplit {
        shear_force: -1.0,
        bending_force: -3.0,
        delta_shear_bending: -2e-7,
        delta_torsion: -2e-7,
    };
    let positive = ModeIISplit {
        shear_force: 1.0,
        bending_force: 3.0,
        delta_shear_bending: 2e-7,
        delta_torsion: 2e-7,
    };
    assert_eq!(k.weighted(&signed), k.weighted(&positive));
    // Mixed split: eq. 6 term by term.
    let f_sb = 0.5;
    let expected = 0.25 * f_sb * k.k_shear + 0.75 * f_sb * k.k_bending + 0.5 * k.k_torsion;
    assert_relative_eq!(k.weighted(&positive), expected, max_relative = 1e-15);
    // Non-finite inputs: never NaN, always within [min, max].
    for x in [
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
        0.0,
        1e-300,
        f64::MAX,
    ] {
        for split in [
            ModeIISplit {
                shear_force: x,
                ..positive
            },
            ModeIISplit {
                bending_force: x,
                ..positive
            },
            ModeIISplit {
                delta_shear_bending: x,
                ..positive
            },
            ModeIISplit {
                delta_torsion: x,
                ..zero
            },
            ModeIISplit {
                shear_force: x,
                bending_force: x,
                delta_shear_bending: x,
                delta_torsion: x,
            },
        ] {
            let w = k.weighted(&split);
            assert!(w >= k.k_torsion && w <= k.k_shear, "{split:?} -> {w}");
        }
    }
}

#[test]
fn snap_back_is_refused_or_capped() {
    // A long bond with a small facet: mode II* would snap back.
    let material = BondMaterial::paper_table3(182.29e9, 0.3);
    let a_beam = 1e-6;
    let geometry = BondGeometry {
        l0: 9.3e-3,
        a_beam,
        a_vorono: 0.13 * a_beam,
    };
    let err = material.bond_law(&geometry).unwrap_err().to_string();
    assert!(err.contains("II*"), "{err}");
    let (law, _, capped) = material
        .bond_law_with(&geometry, SnapBack::CapStrength)
        .unwrap();
    assert!(capped);
    let m = law.mode_ii();
    // Energy kept, onset lowered to sqrt(G/K).
    assert_eq!(m.fracture_energy, 8.0 * 0.13 * 101.0);
    assert!((m.delta_e - (m.fracture_energy / m.stiffness).sqrt()).abs() <= 1e-15 * m.delta_e);
    assert!(m.delta_e < 8.0 * 7.18e-5 * 9.3e-3);
    // Mode I* was valid: untouched.
    assert_eq!(law.mode_i().delta_e, 7.18e-5 * 9.3e-3);
    // A valid bond is never capped.
    let ok = BondGeometry {
        l0: 2.5e-3,
        a_beam,
        a_vorono: 1.57 * a_beam,
    };
    let (a, _, capped) = material.bond_law_with(&ok, SnapBack::CapStrength).unwrap();
    assert!(!capped);
    assert_eq!(a, material.bond_law(&ok).unwrap().0);
}
