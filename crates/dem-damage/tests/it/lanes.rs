//! `lanes::damage_trial_x4` (and `damage_trial_lanes`) and `lanes::onset_x4`
//! against the scalar law, lane for lane and bit for bit: random laws and
//! openings (before and past onset, compression, zeros, tiny and huge values), random eq. 6 splits, and lanes of special
//! values (NaN, infinities) beside ordinary ones.
#![cfg(feature = "lanes")]

use crate::common;

use common::{law, log_uniform, opening};
use dem_damage::lanes::{LawInput, PastOnsetLaw, damage_trial_lanes, damage_trial_x4, onset_x4};
use dem_damage::{MixedModeLaw, ModeIISplit, ModeIIStiffness};
use proptest::prelude::*;

/// One bond's law, stiffnesses and opening.
#[derive(Clone, Debug)]
struct Bond {
    law: MixedModeLaw,
    mode_ii: ModeIIStiffness,
    delta_i: f64,
    split: ModeIISplit,
}

fn bond() -> BoxedStrategy<Bond> {
    (
        prop_oneof![law(), Just(common::paper_law())],
        prop::array::uniform3(log_uniform(1e-3, 1.0)),
        opening(1e-6),
        prop_oneof![3 => opening(1e-6), 1 => Just(0.0)],
        prop_oneof![3 => opening(1e-6), 1 => Just(0.0)],
        prop::array::uniform2(prop_oneof![3 => opening(1e3), 1 => Just(0.0)]),
    )
        .prop_map(|(law, f, delta_i, d_sb, d_t, [shear, bending])| {
            // K_II of the law is the largest the solver passes (BondLaw::new).
            let k = law.mix(1.0, 0.0).k_m;
            Bond {
                law,
                mode_ii: ModeIIStiffness {
                    k_shear: f[0] * k,
                    k_bending: f[1] * k,
                    k_torsion: f[2] * k,
                },
                delta_i,
                split: ModeIISplit {
                    shear_force: shear,
                    bending_force: bending,
                    delta_shear_bending: d_sb,
                    delta_torsion: d_t,
                },
            }
        })
        .boxed()
}

/// The packed laws of four bonds, for [`quad`].
fn packed(bonds: &[Bond; 4]) -> [PastOnsetLaw; 4] {
    bonds
        .each_ref()
        .map(|b| PastOnsetLaw::new(&b.law, &b.mode_ii))
}

/// The law inputs of four bonds, with their packed laws `packed(bonds)`.
fn quad<'a>(bonds: &'a [Bond; 4], packed: &'a [PastOnsetLaw; 4]) -> [LawInput<'a>; 4] {
    [0, 1, 2, 3].map(|l| LawInput {
        law: &bonds[l].law,
        mode_ii: &bonds[l].mode_ii,
        packed: &packed[l],
        delta_i: bonds[l].delta_i,
        split: bonds[l].split,
    })
}

fn assert_lanes_match(bonds: &[Bond; 4]) -> Result<(), TestCaseError> {
    let onsets = [0, 1, 2, 3].map(|l| bonds[l].law.onset_criterion());
    let delta_ii =
        [0, 1, 2, 3].map(|l| bonds[l].split.delta_shear_bending + bonds[l].split.delta_torsion);
    let (measure, kappa) = onset_x4(
        [&onsets[0], &onsets[1], &onsets[2], &onsets[3]],
        [0, 1, 2, 3].map(|l| bonds[l].delta_i),
        delta_ii,
    );
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    for l in 0..4 {
        let m = onsets[l].measure(bonds[l].delta_i, delta_ii[l]);
        prop_assert!(
            same(measure[l], m) && same(kappa[l], m.sqrt()),
            "onset, lane {}: {} vs {}",
            l,
            measure[l],
            m
        );
    }
    let packed = packed(bonds);
    let quad = quad(bonds, &packed);
    let lanes = damage_trial_x4(&quad);
    for (l, q) in quad.iter().enumerate() {
        let scalar = q.damage_trial();
        prop_assert_eq!(
            lanes[l].to_bits(),
            scalar.to_bits(),
            "lane {}: {} vs {}",
            l,
            lanes[l],
            scalar
        );
    }
    // A short quad: the first n lanes as in full, the rest 0.
    for n in 0..4 {
        let short = damage_trial_lanes(&quad, n);
        for l in 0..4 {
            let expected = if l < n { lanes[l] } else { 0.0 };
            prop_assert_eq!(
                short[l].to_bits(),
                expected.to_bits(),
                "{} lanes, lane {}",
                n,
                l
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    #[test]
    fn lanes_match_the_scalar_law(b in prop::array::uniform4(bond())) {
        assert_lanes_match(&b)?;
    }

    /// Non-finite inputs in some lanes leave the others exact.
    #[test]
    fn special_values_in_some_lanes(
        b in prop::array::uniform4(bond()),
        lane in 0usize..4,
        which in 0usize..6,
        value in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        let mut b = b;
        let s = &mut b[lane];
        match which {
            0 => s.delta_i = value,
            1 => s.split.shear_force = value,
            2 => s.split.bending_force = value,
            3 => s.split.delta_shear_bending = value,
            4 => s.split.delta_torsion = value,
            _ => (s.split.delta_shear_bending, s.split.delta_torsion) = (value, -value),
        }
        assert_lanes_match(&b)?;
    }
}

/// The paper's law with mode II* stiffnesses below its `K_II`.
fn paper_bond_law() -> (MixedModeLaw, ModeIIStiffness) {
    let law = common::paper_law();
    let k = law.mix(1.0, 0.0).k_m;
    let mode_ii = ModeIIStiffness {
        k_shear: 0.3 * k,
        k_bending: 0.2 * k,
        k_torsion: 0.1 * k,
    };
    (law, mode_ii)
}

/// Past onset the law runs in the lanes (not only the scalar fallback), and
/// damages: the property test above is not vacuous.
#[test]
fn paper_law_past_onset_in_lanes() {
    let (law, mode_ii) = paper_bond_law();
    let l0 = 2.5e-3;
    let bonds = [1.0, 2.0, 5.0, 20.0].map(|x| Bond {
        law,
        mode_ii,
        delta_i: x * 7.18e-5 * l0,
        split: ModeIISplit {
            shear_force: 3.0,
            bending_force: 1.0,
            delta_shear_bending: 0.1 * x * 7.18e-5 * l0,
            delta_torsion: 0.02 * x * 7.18e-5 * l0,
        },
    });
    let packed = packed(&bonds);
    let quad = quad(&bonds, &packed);
    let d = damage_trial_x4(&quad);
    assert!(
        d[1] > 0.0 && d[1] < d[2] && d[2] < d[3] && d[3] < 1.0,
        "{d:?}"
    );
    for (l, q) in quad.iter().enumerate() {
        assert_eq!(d[l].to_bits(), q.damage_trial().to_bits());
    }
}

/// The ends of eq. 2 in the lanes: exactly on the ellipse, an opening so
/// large that `delta_m` overflows (finite inputs, `D = 1`), and a rate so
/// steep that `expm1` saturates, each beside an ordinary lane.
#[test]
fn eq2_ends_in_lanes_match_the_scalar_law() {
    let (law, mode_ii) = paper_bond_law();
    let de = law.mode_i().delta_e;
    let bond = |delta_i: f64, d_sb: f64| Bond {
        law,
        mode_ii,
        delta_i,
        split: ModeIISplit {
            shear_force: 3.0,
            bending_force: 1.0,
            delta_shear_bending: d_sb,
            delta_torsion: 0.0,
        },
    };
    let bonds = [
        bond(de, 0.0),
        bond(f64::MAX, f64::MAX),
        bond(1e6 * de, 0.0),
        bond(3.0 * de, 0.0),
    ];
    let packed = packed(&bonds);
    let quad = quad(&bonds, &packed);
    let d = damage_trial_x4(&quad);
    assert_eq!(d[0], 0.0, "on the ellipse");
    assert_eq!(d[1], 1.0, "delta_m overflows");
    assert!(d[2] > 0.999 && d[3] > 0.0 && d[3] < d[2], "{d:?}");
    for (l, q) in quad.iter().enumerate() {
        assert_eq!(d[l].to_bits(), q.damage_trial().to_bits(), "lane {l}");
    }
}
