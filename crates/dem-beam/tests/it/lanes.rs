//! `KinematicsX4`, `BeamLoadsX4` and `elastic_energy_x4` against the scalar
//! `BeamKinematics::new`, its opening measures, `BeamLoads::elastic` /
//! `element_loads` (also scaled), the eq. 6 forces and `BeamEnergy`: every
//! lane bit for bit, over random bonds in service and the rare cases where
//! a lane leaves the fast path (a twist past the `atan` series range, a
//! twist of 180 deg, coincident elements).

use dem_beam::{
    BeamEnergy, BeamKinematics, BeamLoads, BeamLoadsX4, BeamSection, BondAnchors, KinematicsInput,
    KinematicsX4, SectionX4, elastic_energy_x4,
};
use glam::{DMat3, DQuat, DVec3};
use proptest::prelude::*;

/// A rotation vector with components in `[-s, s]`.
fn arb_quat(s: f64) -> impl Strategy<Value = DQuat> {
    prop::array::uniform3(-s..s).prop_map(|v| DQuat::from_scaled_axis(DVec3::from_array(v)))
}

fn arb_vec(s: f64) -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-s..s).prop_map(DVec3::from_array)
}

/// One bond: anchors made at rest, then the elements moved by `dp` and
/// turned by `dq` (small or large, by strategy).
#[derive(Clone, Debug)]
struct Bond {
    section: BeamSection,
    r_beam: f64,
    anchors: BondAnchors,
    p1: DVec3,
    r1: DMat3,
    p2: DVec3,
    r2: DMat3,
}

fn arb_bond(turn: f64) -> impl Strategy<Value = Bond> {
    (
        arb_vec(3.0),
        arb_vec(1.0),
        arb_quat(3.0),
        arb_quat(3.0),
        arb_vec(0.05),
        arb_quat(turn),
        arb_quat(turn),
    )
        .prop_map(|(p1, d, q1, q2, dp, dq1, dq2)| {
            let p2 = p1 + d + DVec3::new(0.3, 0.0, 0.0);
            let anchors = BondAnchors::new(p1, q1, p2, q2);
            let l0 = (p2 - p1).length();
            let r_beam = 0.3 * l0 * (1.0 + d.x.abs());
            Bond {
                section: BeamSection::circular(3e10 * (2.0 + d.y), 0.2 + 0.1 * d.z, r_beam, l0),
                r_beam,
                anchors,
                p1,
                r1: DMat3::from_quat(dq1 * q1),
                p2: p2 + dp,
                r2: DMat3::from_quat(dq2 * q2),
            }
        })
}

fn input(b: &Bond) -> KinematicsInput<'_> {
    KinematicsInput {
        anchors: &b.anchors,
        p1: &b.p1,
        r1: &b.r1,
        p2: &b.p2,
        r2: &b.r2,
    }
}

/// The bits of every field, NaN as one value: the sign and payload of a NaN
/// follow operand order, which the compiler may choose per inlined copy.
fn bits(k: &BeamKinematics) -> Vec<u64> {
    bits_of(
        [
            k.length, k.x.x, k.x.y, k.x.z, k.y.x, k.y.y, k.y.z, k.z.x, k.z.y, k.z.z,
        ]
        .into_iter()
        .chain([k.theta_1y, k.theta_1z, k.theta_2y, k.theta_2z, k.theta_t]),
    )
}

fn bits_of(v: impl IntoIterator<Item = f64>) -> Vec<u64> {
    v.into_iter()
        .map(|v| {
            if v.is_nan() {
                f64::NAN.to_bits()
            } else {
                v.to_bits()
            }
        })
        .collect()
}

fn assert_lanes_match(bonds: &[Bond; 4]) -> Result<(), TestCaseError> {
    let quad = bonds.each_ref().map(input);
    let lanes = KinematicsX4::new(&quad);
    let out = [0, 1, 2, 3].map(|l| lanes.lane(l));
    let section = SectionX4::new([0, 1, 2, 3].map(|l| &bonds[l].section));
    let loads = BeamLoadsX4::elastic(&section, &lanes);
    let loads_out = [0, 1, 2, 3].map(|l| loads.lane(l));
    let element = loads.element_loads(&lanes).lanes();
    let eq6 = [
        loads.shear_force(),
        loads.bending_force(&lanes),
        loads.shear_force_norm(),
        loads.bending_force_norm(&lanes),
    ];
    let psi0 = elastic_energy_x4(&section, &lanes);
    let factor = [0.25, 1.0, 0.0, 0.7];
    let scaled = loads.element_loads(&lanes).scaled(factor).lanes();
    let elongation = lanes.elongation(&section);
    let curve = lanes.curve_excess();
    let torsion = lanes.torsion_displacement([0, 1, 2, 3].map(|l| bonds[l].r_beam));
    for (l, b) in quad.iter().enumerate() {
        let kin = b.kinematics();
        prop_assert_eq!(bits(&out[l]), bits(&kin), "kinematics, lane {}", l);
        let intact = BeamLoads::elastic(&bonds[l].section, &kin);
        let e = intact.element_loads(&kin);
        let l_bits = |x: &BeamLoads| bits_of([x.n, x.mt, x.m1y, x.m1z, x.m2y, x.m2z, x.vy, x.vz]);
        prop_assert_eq!(l_bits(&loads_out[l]), l_bits(&intact), "loads, lane {}", l);
        let (f1, t1, t2) = element[l];
        prop_assert_eq!(
            bits_of([f1, t1, t2].iter().flat_map(|v| v.to_array())),
            bits_of([e.f1, e.t1, e.t2].iter().flat_map(|v| v.to_array())),
            "element loads, lane {}",
            l
        );
        let (g1, s1, s2) = scaled[l];
        let s = factor[l];
        prop_assert_eq!(
            bits_of([g1, s1, s2].iter().flat_map(|v| v.to_array())),
            bits_of(
                [e.f1 * s, e.t1 * s, e.t2 * s]
                    .iter()
                    .flat_map(|v| v.to_array())
            ),
            "scaled element loads, lane {}",
            l
        );
        prop_assert_eq!(
            bits_of(eq6.map(|f| f[l])),
            bits_of([
                intact.shear_force(),
                intact.bending_force(kin.length),
                intact.shear_force_norm(),
                intact.bending_force_norm(kin.length)
            ]),
            "eq. 6 forces, lane {}",
            l
        );
        prop_assert_eq!(
            bits_of([psi0[l]]),
            bits_of([BeamEnergy::elastic(&bonds[l].section, &kin).total()]),
            "elastic energy, lane {}",
            l
        );
        prop_assert_eq!(
            bits_of([elongation[l], curve[l], torsion[l]]),
            bits_of([
                kin.elongation(bonds[l].section.l0),
                kin.curve_excess(),
                kin.torsion_displacement(bonds[l].r_beam)
            ]),
            "openings, lane {}",
            l
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Bonds in service (end rotations up to 0.01 rad): the series branch
    /// of the twist in every lane.
    #[test]
    fn lanes_match_scalar_in_service(b in prop::array::uniform4(arb_bond(0.01))) {
        assert_lanes_match(&b)?;
    }

    /// Large rotations (up to 3 rad per axis): twists past the series range
    /// take `atan2`, mixed with lanes that do not.
    #[test]
    fn lanes_match_scalar_at_large_rotations(
        a in arb_bond(0.01), b in arb_bond(3.0), c in arb_bond(0.3), d in arb_bond(3.0)
    ) {
        assert_lanes_match(&[a, b, c, d])?;
    }
}

/// A twist of exactly 180 deg (the mean transverse axis vanishes: the
/// scalar fallback frame) and coincident elements (NaN frame), each beside
/// ordinary lanes.
#[test]
fn lanes_match_scalar_in_degenerate_lanes() {
    let q = DQuat::IDENTITY;
    let (p1, p2) = (DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0));
    let anchors = BondAnchors::new(p1, q, p2, q);
    let plain = Bond {
        section: BeamSection::circular(3e10, 0.2, 0.3, 1.0),
        r_beam: 0.3,
        anchors,
        p1,
        r1: DMat3::IDENTITY,
        p2,
        r2: DMat3::from_quat(DQuat::from_rotation_x(1e-3)),
    };
    let half_turn = Bond {
        r2: DMat3::from_quat(DQuat::from_rotation_x(std::f64::consts::PI)),
        ..plain.clone()
    };
    let coincident = Bond {
        p2: p1,
        ..plain.clone()
    };
    let s = input(&half_turn).kinematics();
    assert!(
        s.theta_t.abs() > 3.0,
        "the half turn takes the fallback: {s:?}"
    );
    let c = input(&coincident).kinematics();
    assert!(c.length == 0.0 && c.x.is_nan());
    assert_lanes_match(&[
        plain.clone(),
        half_turn.clone(),
        coincident.clone(),
        plain.clone(),
    ])
    .unwrap();
    assert_lanes_match(&[half_turn, coincident, plain.clone(), plain]).unwrap();
}
