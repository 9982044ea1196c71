//! Energy consistency of the loads, `L_curve - L` against quadrature of the
//! elastic line, and the paper eq. 5-6 quantities in pure modes.

use crate::common;

use approx::assert_relative_eq;
use common::{Dofs, Pair, block, is_translation, random_unit, rng};
use glam::{DQuat, DVec3};

/// The loads are minus the gradient of `BeamEnergy` with respect to the
/// element translations and (left) rotations, for small deformations: each
/// chord-frame component agrees to 1e-3 of the load of the deformation's size.
#[test]
fn loads_are_minus_energy_gradient() {
    let amp = 1e-4;
    for seed in 0..16 {
        let mut r = rng(seed);
        let base = Pair::random(&mut r);
        let pair = base.deformed(&mut r, amp);
        let grad = pair.energy_gradient(1e-7);
        let loads = pair.load_vector();
        let kin = pair.kinematics();
        let (axial, shear, torsion, bending) = pair.unit_scales();
        for k in (0..12).step_by(3) {
            let (g, l) = (block(&grad, k), block(&loads, k));
            let is_force = is_translation(k);
            let scale_x = amp * if is_force { axial } else { torsion };
            let scale_t = amp * if is_force { shear } else { bending };
            for (axis, scale) in [(kin.x, scale_x), (kin.y, scale_t), (kin.z, scale_t)] {
                let (gl, ll) = (-g.dot(axis), l.dot(axis));
                assert!(
                    (gl - ll).abs() < 1e-3 * scale,
                    "seed {seed}, block {k}: -grad {gl:e} vs load {ll:e} (scale {scale:e})"
                );
            }
        }
    }
}

/// At rest the tangent stiffness is symmetric (it is the Hessian of the energy).
#[test]
fn stiffness_at_rest_is_symmetric() {
    for seed in 0..8 {
        let pair = Pair::random(&mut rng(50 + seed));
        let k = pair.stiffness(1e-5);
        let l0 = pair.section.l0;
        // Make every entry a force or moment per length or radian, in N/m units.
        let unit = |a: usize| if is_translation(a) { 1.0 } else { l0 };
        let max = (0..144).map(|i| (k[i / 12][i % 12] / (unit(i / 12) * unit(i % 12))).abs());
        let max = max.fold(0.0, f64::max);
        for (a, row) in k.iter().enumerate() {
            for (b, &kab) in row.iter().enumerate().take(a) {
                let asym = (kab - k[b][a]) / (unit(a) * unit(b));
                assert!(
                    asym.abs() < 1e-7 * max,
                    "K[{a}][{b}] asymmetry {asym:e} of {max:e}"
                );
            }
        }
    }
}

/// Work of the loads over a closed loop of motion (a small ellipse in the 12
/// dofs, around rest and around a deformed state): ~0 compared with the
/// energy the loop's displacements store. The chord-frame beam is
/// conservative only to leading order, so the residual shrinks with the
/// deformation of the state the loop goes around.
#[test]
fn work_over_closed_loop_vanishes() {
    let steps = 2000;
    for (seed, base_amp, loop_amp) in [
        (0, 0.0, 1e-4),
        (1, 0.0, 1e-3),
        (2, 1e-3, 1e-4),
        (3, 1e-2, 1e-4),
        (4, 1e-4, 1e-5),
    ] {
        let mut r = rng(70 + seed);
        let rest = Pair::random(&mut r);
        let base = if base_amp > 0.0 {
            rest.deformed(&mut r, base_amp)
        } else {
            rest
        };
        let l0 = rest.section.l0;
        let dir = |r: &mut _| -> Dofs {
            let mut d = [0.0; 12];
            for k in (0..12).step_by(3) {
                let s = if is_translation(k) { l0 } else { 1.0 };
                d[k..k + 3].copy_from_slice(&(s * random_unit(r)).to_array());
            }
            d
        };
        let (da, db) = (dir(&mut r), dir(&mut r));
        let at = |s: f64| {
            let (c, sn) = (
                (std::f64::consts::TAU * s).cos(),
                (std::f64::consts::TAU * s).sin(),
            );
            let mut d = [0.0; 12];
            for k in 0..12 {
                d[k] = loop_amp * (c * da[k] + sn * db[k]);
            }
            (base.moved(&d), rest.moved(&d).energy())
        };
        let (mut work, mut e_loop) = (0.0, 0.0f64);
        let mut prev = at(0.0).0;
        let mut prev_loads = prev.load_vector();
        for i in 1..=steps {
            let (next, e_shape) = at(i as f64 / steps as f64);
            e_loop = e_loop.max(e_shape);
            let next_loads = next.load_vector();
            // Increments: translations, and the world-frame spin taking q_prev to q_next.
            let dp1 = next.p1 - prev.p1;
            let dp2 = next.p2 - prev.p2;
            let dw1 = (next.q1 * prev.q1.conjugate()).to_scaled_axis();
            let dw2 = (next.q2 * prev.q2.conjugate()).to_scaled_axis();
            for (k, inc) in [(0, dp1), (3, dw1), (6, dp2), (9, dw2)] {
                let mean = 0.5 * (block(&prev_loads, k) + block(&next_loads, k));
                work += mean.dot(inc);
            }
            prev = next;
            prev_loads = next_loads;
        }
        let ratio = work.abs() / e_loop;
        // The chord-frame loads are the energy gradient only to leading order:
        // the residual, relative to the energy the loop shape stores from rest,
        // is ~0.7 x the base deformation (~0.2 x loop^2 about rest).
        let bound = if base_amp > 0.0 {
            2.0 * base_amp
        } else {
            loop_amp * loop_amp
        };
        assert!(
            ratio < bound,
            "seed {seed}: loop work {work:e}, loop energy {e_loop:e}, ratio {ratio:e}"
        );
    }
}

/// Arc length minus chord of the Hermite cubic with zero end deflections and
/// end slopes `v'(0) = s1`, `v'(L) = s2` (and `w'` likewise), by composite Simpson.
fn hermite_excess(length: f64, sv: (f64, f64), sw: (f64, f64)) -> f64 {
    let n = 2000;
    let slope = |(s1, s2): (f64, f64), xi: f64| {
        s1 * (1.0 - 4.0 * xi + 3.0 * xi * xi) + s2 * (3.0 * xi * xi - 2.0 * xi)
    };
    let f = |xi: f64| {
        let q = slope(sv, xi).powi(2) + slope(sw, xi).powi(2);
        // sqrt(1 + q) - 1 without cancellation.
        q / ((1.0 + q).sqrt() + 1.0)
    };
    let h = 1.0 / n as f64;
    let mut sum = f(0.0) + f(1.0);
    for i in 1..n {
        sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    length * sum * h / 3.0
}

/// `L_curve - L` against the quadrature of the elastic line: relative error
/// O(theta^2), shrinking ~theta^2 (a factor ~100 per decade of theta).
#[test]
fn curve_excess_matches_elastic_line_arc_length() {
    for seed in 0..6 {
        let mut r = rng(90 + seed);
        let rest = Pair::random(&mut r);
        let (w1, w2, v2) = (
            random_unit(&mut r),
            random_unit(&mut r),
            random_unit(&mut r),
        );
        let mut errors = Vec::new();
        for theta in [1e-1, 1e-2, 1e-3] {
            let mut d = [0.0; 12];
            d[3..6].copy_from_slice(&(theta * w1).to_array());
            d[9..12].copy_from_slice(&(theta * w2).to_array());
            d[6..9].copy_from_slice(&(0.5 * theta * rest.section.l0 * v2).to_array());
            let pair = rest.moved(&d);
            let kin = pair.kinematics();
            // True end slopes of each end axis u_i in the chord frame.
            let u1 = pair.q1 * rest.anchors.a1;
            let u2 = pair.q2 * rest.anchors.a2;
            let sl = |u: DVec3, a: DVec3| u.dot(a) / u.dot(kin.x);
            let quad = hermite_excess(
                kin.length,
                (sl(u1, kin.y), sl(u2, kin.y)),
                (sl(u1, kin.z), sl(u2, kin.z)),
            );
            let rel = (kin.curve_excess() - quad).abs() / quad;
            assert!(
                rel < 2.0 * theta * theta,
                "seed {seed}, theta {theta}: rel {rel:e}"
            );
            errors.push(rel);
        }
        for w in errors.windows(2) {
            let drop = w[0] / w[1];
            assert!(
                (30.0..300.0).contains(&drop),
                "seed {seed}: error drop {drop} per decade"
            );
        }
    }
}

/// Pure bending (theta_1z = -theta_2z, equal and opposite end moments): no
/// shear, `L_curve - L = L theta^2 / 6` (the circular arc), no torsion.
#[test]
fn pure_bending_has_no_shear() {
    for seed in 0..8 {
        let mut r = rng(110 + seed);
        let rest = Pair::random(&mut r);
        let x0 = rest.x0();
        let v = random_unit(&mut r);
        let b = (v - v.dot(x0) * x0).normalize();
        let theta = 1e-3;
        let mut d = [0.0; 12];
        d[3..6].copy_from_slice(&(theta * b).to_array());
        d[9..12].copy_from_slice(&(-theta * b).to_array());
        let pair = rest.moved(&d);
        let kin = pair.kinematics();
        let loads = pair.loads();
        let (_, shear, _, bending) = pair.unit_scales();
        // Zero up to the round-off of theta_1z + theta_2z (measured <= 6e-12 relative).
        assert!(
            loads.shear_force() < 1e-10 * shear * theta,
            "shear {:e}",
            loads.shear_force()
        );

        // End moments 2 E I theta / L0 about b; eq. 6 sums |components| along y and z.
        let t_sum = 2.0 * bending * theta * (b.dot(kin.y).abs() + b.dot(kin.z).abs());
        assert_relative_eq!(
            loads.bending_force(kin.length),
            t_sum / kin.length,
            max_relative = 1e-6
        );
        assert_relative_eq!(
            kin.curve_excess(),
            kin.length * theta * theta / 6.0,
            max_relative = 1e-6
        );
        // No twist but round-off (the reference y0 is a generic direction).
        assert!(kin.theta_t.abs() < 1e-15);
        assert!(
            (kin.delta_ii(pair.r_beam) - kin.curve_excess()).abs() <= pair.r_beam * 1e-15,
            "delta_II* {} against the curve excess {}",
            kin.delta_ii(pair.r_beam),
            kin.curve_excess()
        );
        assert!(kin.elongation(pair.section.l0).abs() < 1e-14);
    }
}

/// Pure torsion: no curve excess, `delta_II* = R_beam |theta_t|`, no bending.
#[test]
fn pure_torsion_has_no_curve_excess() {
    for seed in 0..8 {
        let rest = Pair::random(&mut rng(130 + seed));
        let x0 = rest.x0();
        let phi = 2e-3;
        let mut d = [0.0; 12];
        d[3..6].copy_from_slice(&(-0.25 * phi * x0).to_array());
        d[9..12].copy_from_slice(&(0.75 * phi * x0).to_array());
        let pair = rest.moved(&d);
        let kin = pair.kinematics();
        let loads = pair.loads();
        assert!(kin.curve_excess() < 1e-28 * kin.length);
        assert_relative_eq!(kin.theta_t, phi, max_relative = 1e-9);
        assert_relative_eq!(
            kin.delta_ii(pair.r_beam),
            pair.r_beam * phi,
            max_relative = 1e-9
        );
        let s = pair.section;
        assert_relative_eq!(loads.mt, s.g * s.j * phi / s.l0, max_relative = 1e-9);
        assert!(loads.bending_force(kin.length) < 1e-9 * loads.mt / kin.length);
        assert!(loads.shear_force() < 1e-9 * loads.mt / kin.length);
    }
}

/// Pure stretch: delta_I* = L - L0, delta_II* = 0; and a cantilever counts in
/// both eq. 6 magnitudes.
#[test]
fn pure_stretch_and_cantilever_magnitudes() {
    let (p1, q) = (DVec3::new(0.3, -0.2, 0.1), DQuat::from_rotation_y(0.4));
    let x0 = DVec3::new(1.0, 2.0, -0.5).normalize();
    let rest = Pair::at_rest(p1, x0, 1.2, 0.3, q, q);
    let mut d = [0.0; 12];
    d[6..9].copy_from_slice(&(1e-4 * x0).to_array());
    let kin = rest.moved(&d).kinematics();
    assert_relative_eq!(kin.elongation(1.2), 1e-4, max_relative = 1e-9);
    assert!(kin.delta_ii(0.3) < 1e-24);

    // Cantilever, tip pushed by delta along n with the tip rotation that frees its moment.
    // Along the bond's reference y0 (element 1's b1 in the world), so that
    // the shear lies on one chord-frame axis.
    let n = rest.q1 * rest.anchors.b1;
    let delta = 1e-5;
    d[6..9].copy_from_slice(&(delta * n).to_array());
    d[9..12].copy_from_slice(&(1.5 * delta / 1.2 * x0.cross(n)).to_array());
    let pair = rest.moved(&d);
    let loads = pair.loads();
    let s = pair.section;
    let p = 3.0 * s.e * s.i * delta / 1.2f64.powi(3);
    assert_relative_eq!(loads.shear_force(), p, max_relative = 1e-4);
    // T = (|M1| + |M2|)/2 = P L / 2 with M2 = 0.
    assert_relative_eq!(loads.bending_force(1.2), 0.5 * p, max_relative = 1e-4);
}
