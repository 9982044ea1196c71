//! Frame invariance and momentum conservation (docs/model.md section 2,
//! "required properties"), as property tests over random bonds and motions.

use crate::common;

use common::{Pair, rng};
use dem_beam::BeamLoads;
use glam::{DQuat, DVec3};
use proptest::prelude::*;

/// Any rotation, as a rotation vector with components in `[-3, 3]`.
fn arb_quat() -> impl Strategy<Value = DQuat> {
    prop::array::uniform3(-3.0f64..3.0).prop_map(|v| DQuat::from_scaled_axis(DVec3::from_array(v)))
}

fn arb_vec(s: f64) -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-s..s).prop_map(DVec3::from_array)
}

/// A bond at rest with random orientation, length, radius and element orientations.
fn arb_pair() -> impl Strategy<Value = Pair> {
    (
        arb_vec(3.0),
        arb_quat(),
        0.5f64..2.0,
        0.1f64..0.4,
        arb_quat(),
        arb_quat(),
    )
        .prop_map(|(p1, dir, l0, r_ratio, q1, q2)| {
            Pair::at_rest(p1, dir * DVec3::X, l0, r_ratio * l0, q1, q2)
        })
}

/// Applies the rigid motion `p -> Q p + t`, `q -> Q q` to both elements.
fn rigidly_moved(pair: &Pair, rot: DQuat, t: DVec3) -> Pair {
    Pair {
        p1: rot * pair.p1 + t,
        q1: (rot * pair.q1).normalize(),
        p2: rot * pair.p2 + t,
        q2: (rot * pair.q2).normalize(),
        ..*pair
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// A rigid motion of a pair at rest: zero theta's and zero loads, to 1e-9
    /// of the loads of a unit deformation.
    #[test]
    fn rigid_motion_at_rest_gives_no_load(pair in arb_pair(), rot in arb_quat(), t in arb_vec(10.0)) {
        let moved = rigidly_moved(&pair, rot, t);
        let kin = moved.kinematics();
        prop_assert!((kin.length - pair.section.l0).abs() < 1e-12 * pair.section.l0);
        for theta in [kin.theta_1y, kin.theta_1z, kin.theta_2y, kin.theta_2z, kin.theta_t] {
            prop_assert!(theta.abs() < 1e-12, "theta = {theta:e}");
        }
        let l = moved.loads();
        let (axial, shear, torsion, bending) = pair.unit_scales();
        prop_assert!(l.n.abs() < 1e-9 * axial, "N = {:e}", l.n);
        prop_assert!(l.mt.abs() < 1e-9 * torsion, "Mt = {:e}", l.mt);
        for m in [l.m1y, l.m1z, l.m2y, l.m2z] {
            prop_assert!(m.abs() < 1e-9 * bending, "M = {m:e}");
        }
        prop_assert!(l.vy.abs() < 1e-9 * shear && l.vz.abs() < 1e-9 * shear);
        let e = l.element_loads(&kin);
        prop_assert!(e.f1.length() < 1e-9 * axial && e.t1.length() < 1e-9 * bending);
        prop_assert!(e.f2.length() < 1e-9 * axial && e.t2.length() < 1e-9 * bending);
    }

    /// A rigid motion of a deformed pair changes neither the generalised loads
    /// nor the deformation measures, and turns the element loads with it (objectivity).
    #[test]
    fn rigid_motion_of_deformed_pair_is_objective(
        pair in arb_pair(), seed in any::<u64>(), rot in arb_quat(), t in arb_vec(10.0),
    ) {
        let deformed = pair.deformed(&mut rng(seed), 1e-2);
        let moved = rigidly_moved(&deformed, rot, t);
        let (k0, k1) = (deformed.kinematics(), moved.kinematics());
        let (l0, l1) = (deformed.loads(), moved.loads());
        let (axial, shear, torsion, bending) = pair.unit_scales();
        let close = |a: f64, b: f64, s: f64| (a - b).abs() <= 1e-11 * s;
        prop_assert!(close(l0.n, l1.n, axial) && close(l0.mt, l1.mt, torsion));
        prop_assert!(close(l0.m1y, l1.m1y, bending) && close(l0.m1z, l1.m1z, bending));
        prop_assert!(close(l0.m2y, l1.m2y, bending) && close(l0.m2z, l1.m2z, bending));
        prop_assert!(close(l0.vy, l1.vy, shear) && close(l0.vz, l1.vz, shear));
        prop_assert!(close(k0.delta_ii(pair.r_beam), k1.delta_ii(pair.r_beam), pair.section.l0));
        let (e0, e1) = (l0.element_loads(&k0), l1.element_loads(&k1));
        prop_assert!((rot * e0.f1 - e1.f1).length() <= 1e-11 * axial);
        prop_assert!((rot * e0.t2 - e1.t2).length() <= 1e-11 * bending);
    }

    /// Action = reaction and zero total moment about any point, to round-off,
    /// for random deformed states (strains and rotations up to 5e-2).
    #[test]
    fn momentum_is_conserved(pair in arb_pair(), seed in any::<u64>(), c in arb_vec(10.0)) {
        let d = pair.deformed(&mut rng(seed), 5e-2);
        let kin = d.kinematics();
        let e = BeamLoads::elastic(&d.section, &kin).element_loads(&kin);
        let f_scale = e.f1.length() + e.f2.length();
        prop_assert!((e.f1 + e.f2).length() <= 1e-14 * f_scale);
        let moment = e.t1 + e.t2 + (d.p1 - c).cross(e.f1) + (d.p2 - c).cross(e.f2);
        let m_scale = e.t1.length() + e.t2.length()
            + ((d.p1 - c).length() + (d.p2 - c).length()) * f_scale;
        prop_assert!(moment.length() <= 1e-13 * m_scale, "moment {moment:?} scale {m_scale:e}");
    }
}
