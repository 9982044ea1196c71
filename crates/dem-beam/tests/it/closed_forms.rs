//! Small-displacement responses against the classical closed forms
//! (docs/model.md section 2): `E S / L0`, `3 E I / L0^3`, `E I / L0`, `G J / L0`.
//!
//! The stiffness is the central finite difference of the load function at
//! rest; element 1 is clamped and the 6 dofs of element 2 are solved for a
//! load applied to it, along several random bond orientations.

use crate::common;

use approx::assert_relative_eq;
use common::{Pair, block, random_unit, rng, solve};
use glam::DVec3;

const BONDS: u64 = 8;
const TOL: f64 = 1e-6;

/// Displacement and rotation of element 2 (element 1 clamped) under a force
/// `f` and a torque `t` applied to it.
fn clamped_response(pair: &Pair, f: DVec3, t: DVec3) -> (DVec3, DVec3) {
    let k = pair.stiffness(1e-5);
    let mut k22 = [[0.0; 6]; 6];
    for (a, row) in k22.iter_mut().enumerate() {
        row.copy_from_slice(&k[6 + a][6..]);
    }
    let mut rhs = [0.0; 6];
    rhs[..3].copy_from_slice(&f.to_array());
    rhs[3..].copy_from_slice(&t.to_array());
    let x = solve(k22, rhs);
    let mut full = [0.0; 12];
    full[6..].copy_from_slice(&x);
    (block(&full, 6), block(&full, 9))
}

/// A random pair and a random unit vector `n _|_ x0`.
fn pair_and_normal(seed: u64) -> (Pair, DVec3, DVec3) {
    let mut r = rng(seed);
    let pair = Pair::random(&mut r);
    let x0 = pair.x0();
    let v = random_unit(&mut r);
    let n = (v - v.dot(x0) * x0).normalize();
    (pair, x0, n)
}

#[test]
fn axial_stiffness_is_es_over_l0() {
    for seed in 0..BONDS {
        let (pair, x0, _) = pair_and_normal(seed);
        let s = pair.section;
        let (u, phi) = clamped_response(&pair, x0, DVec3::ZERO);
        let expected = s.l0 / (s.e * s.area);
        assert_relative_eq!(u.dot(x0), expected, max_relative = TOL);
        assert!((u - u.dot(x0) * x0).length() < TOL * expected);
        assert!(phi.length() < TOL * expected / s.l0);
    }
}

#[test]
fn cantilever_tip_stiffness_is_3ei_over_l0_cubed() {
    for seed in 0..BONDS {
        let (pair, x0, n) = pair_and_normal(100 + seed);
        let s = pair.section;
        let (u, phi) = clamped_response(&pair, n, DVec3::ZERO);
        let tip = s.l0.powi(3) / (3.0 * s.e * s.i);
        assert_relative_eq!(u.dot(n), tip, max_relative = TOL);
        assert!((u - u.dot(n) * n).length() < TOL * tip);
        // The free tip turns by P L^2 / (2 E I) about x0 cross n.
        let slope = s.l0 * s.l0 / (2.0 * s.e * s.i);
        assert_relative_eq!(phi.dot(x0.cross(n)), slope, max_relative = TOL);
        assert!((phi - phi.dot(x0.cross(n)) * x0.cross(n)).length() < TOL * slope);
    }
}

#[test]
fn end_moment_rotation_is_ml0_over_ei() {
    for seed in 0..BONDS {
        let (pair, x0, n) = pair_and_normal(200 + seed);
        let s = pair.section;
        let (u, phi) = clamped_response(&pair, DVec3::ZERO, n);
        let rot = s.l0 / (s.e * s.i);
        assert_relative_eq!(phi.dot(n), rot, max_relative = TOL);
        assert!((phi - phi.dot(n) * n).length() < TOL * rot);
        // ... and deflects by M L^2 / (2 E I) along n cross x0.
        let defl = s.l0 * s.l0 / (2.0 * s.e * s.i);
        assert_relative_eq!(u.dot(n.cross(x0)), defl, max_relative = TOL);
    }
}

#[test]
fn torsion_stiffness_is_gj_over_l0() {
    for seed in 0..BONDS {
        let (pair, x0, _) = pair_and_normal(300 + seed);
        let s = pair.section;
        let (u, phi) = clamped_response(&pair, DVec3::ZERO, x0);
        let rot = s.l0 / (s.g * s.j);
        assert_relative_eq!(phi.dot(x0), rot, max_relative = TOL);
        assert!((phi - phi.dot(x0) * x0).length() < TOL * rot);
        assert!(u.length() < TOL * rot * s.l0);
    }
}

/// Both ends clamped, element 2 translated sideways: `12 E I / L0^3` force
/// and `6 E I / L0^2` moment on it (the classical beam stiffness column).
#[test]
fn guided_end_stiffness_is_12ei_over_l0_cubed() {
    for seed in 0..BONDS {
        let (pair, x0, n) = pair_and_normal(400 + seed);
        let s = pair.section;
        let k = pair.stiffness(1e-5);
        let column = |l: usize| DVec3::new(k[6][l], k[7][l], k[8][l]);
        let col_t = |l: usize| DVec3::new(k[9][l], k[10][l], k[11][l]);
        // K times a unit translation of element 2 along n.
        let f = column(6) * n.x + column(7) * n.y + column(8) * n.z;
        let t = col_t(6) * n.x + col_t(7) * n.y + col_t(8) * n.z;
        let kf = 12.0 * s.e * s.i / s.l0.powi(3);
        let kt = 6.0 * s.e * s.i / s.l0.powi(2);
        assert_relative_eq!(f.dot(n), kf, max_relative = TOL);
        // Reaction moment needed to keep element 2 from turning: about -(x0 cross n).
        assert_relative_eq!(t.dot(-x0.cross(n)), kt, max_relative = TOL);
    }
}
