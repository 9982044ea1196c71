//! Chord frame and end rotations of a bond (docs/model.md section 2).

use glam::{DMat3, DQuat, DVec3};

/// Each end's body-frame view of the initial axis `x0` and of a reference
/// `y0 _|_ x0` (docs/model.md section 2): `a_i = R_i^T x0`, `b_i = R_i^T y0`.
///
/// Stored once when the bond is created; with them, the current end axes
/// `u_i = R_i a_i` and `w_i = R_i b_i` follow each element's rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondAnchors {
    /// `x0` in the body frame of element 1.
    pub a1: DVec3,
    /// `y0` in the body frame of element 1.
    pub b1: DVec3,
    /// `x0` in the body frame of element 2.
    pub a2: DVec3,
    /// `y0` in the body frame of element 2.
    pub b2: DVec3,
}

impl BondAnchors {
    /// Anchors of a bond created between elements at `p1`, `p2` with
    /// orientations `q1`, `q2` (unit quaternions, body to world).
    ///
    /// `x0 = (p2 - p1)/|p2 - p1|` (needs `p1 != p2`); `y0` is taken in the
    /// body frame of element 1: `b1 =` [`BondAnchors::reference_y0`]`(a1)`,
    /// `y0 = R_1 b1`. Choosing it from the element's own axes rather than the
    /// world's keeps the lattice objective: the twist depends on `y0` at
    /// second order in the bending, so a world-axis choice made a rotated
    /// specimen respond differently (by ~1e-7 of its peak). The rest length
    /// `L0` is not stored here (it lives in [`crate::BeamSection`]), so a
    /// prestressed bond (docs/model.md section 5) uses the same anchors.
    #[inline]
    #[must_use]
    pub fn new(p1: DVec3, q1: DQuat, p2: DVec3, q2: DQuat) -> Self {
        Self::from_matrices(p1, &DMat3::from_quat(q1), p2, &DMat3::from_quat(q2))
    }

    /// As [`BondAnchors::new`], with rotation matrices (body to world).
    #[inline]
    #[must_use]
    pub fn from_matrices(p1: DVec3, r1: &DMat3, p2: DVec3, r2: &DMat3) -> Self {
        let x0 = (p2 - p1).normalize();
        let a1 = r1.transpose() * x0;
        let y0 = *r1 * Self::reference_y0(a1);
        // Both ends take y0 back into their body frames by the same
        // operations, so that two elements of one orientation get the same
        // anchors bit for bit (no round-off twist at rest).
        Self {
            a1,
            b1: r1.transpose() * y0,
            a2: r2.transpose() * x0,
            b2: r2.transpose() * y0,
        }
    }

    /// The deterministic reference `y0 _|_ x0` used by [`BondAnchors::new`],
    /// in the frame `x0` is given in (element 1's body frame there): the
    /// coordinate axis least aligned with the unit vector `x0`, made
    /// orthogonal to it and normalised (well conditioned: that axis is at
    /// least ~55 deg away from `x0`).
    #[inline]
    #[must_use]
    pub fn reference_y0(x0: DVec3) -> DVec3 {
        let ax = x0.abs();
        let e = if ax.x <= ax.y && ax.x <= ax.z {
            DVec3::X
        } else if ax.y <= ax.z {
            DVec3::Y
        } else {
            DVec3::Z
        };
        (e - e.dot(x0) * x0).normalize()
    }
}

/// Current chord frame and end rotations of a bond (docs/model.md section 2).
///
/// `x` is the chord (element 1 to element 2), `y` the mean of both ends'
/// reference directions made orthogonal to `x`, `z = x cross y`. End
/// rotations are relative to the chord frame: `theta_iz = u_i . y` (end slope
/// in the x-y plane, rotation about `z`), `theta_iy = -u_i . z` (rotation
/// about `y`), and `theta_t` is the twist of end 2 relative to end 1 about `x`.
///
/// `Default` is all zeros (no valid beam: a filler for buffers).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BeamKinematics {
    /// Current length `L = |p2 - p1|`.
    pub length: f64,
    /// Chord axis `x = (p2 - p1)/L`.
    pub x: DVec3,
    /// First transverse axis of the chord frame.
    pub y: DVec3,
    /// Second transverse axis, `z = x cross y`.
    pub z: DVec3,
    /// Rotation of end 1 about `y` relative to the chord, `-u_1 . z`.
    pub theta_1y: f64,
    /// Rotation of end 1 about `z` relative to the chord, `u_1 . y`.
    pub theta_1z: f64,
    /// Rotation of end 2 about `y` relative to the chord, `-u_2 . z`.
    pub theta_2y: f64,
    /// Rotation of end 2 about `z` relative to the chord, `u_2 . y`.
    pub theta_2z: f64,
    /// Twist of end 2 relative to end 1 about `x`, in `(-pi, pi]`.
    pub theta_t: f64,
}

/// `atan2(s, c)`, with a series for the small twists of a bond in service:
/// for `c > 0` and `|s| <= 1e-2 c`, `atan(r) = r - r^3/3 + r^5/5 - r^7/7`
/// with `r = s/c` is exact to `r^9/9 < 1.2e-19` relative (below round-off),
/// at a fraction of the libm call's cost.
#[inline(always)]
fn twist_angle(s: f64, c: f64) -> f64 {
    if c > 0.0 && s.abs() <= 1e-2 * c {
        let r = s / c;
        let r2 = r * r;
        r * (1.0 - r2 * (1.0 / 3.0 - r2 * (1.0 / 5.0 - r2 * (1.0 / 7.0))))
    } else {
        s.atan2(c)
    }
}

impl BeamKinematics {
    /// Chord frame and end rotations for elements at `p1`, `p2` with rotation
    /// matrices `r1`, `r2` (body to world): the hot path, so the solver can
    /// build each element's matrix once per step.
    ///
    /// Valid while `p1 != p2` and the end axes stay within 90 deg of the
    /// chord and the twist within 180 deg (a bond long broken before that).
    // Always inlined: the solver's bond loop calls it once per bond and step,
    // and a call (with the result returned through memory) costs ~10 %.
    #[inline(always)]
    #[must_use]
    pub fn new(anchors: &BondAnchors, p1: DVec3, r1: &DMat3, p2: DVec3, r2: &DMat3) -> Self {
        let d = p2 - p1;
        let length = d.length();
        let x = d * length.recip();
        let u1 = *r1 * anchors.a1;
        let w1 = *r1 * anchors.b1;
        let u2 = *r2 * anchors.a2;
        let w2 = *r2 * anchors.b2;
        // m = (w1 + w2)/2; the 1/2 drops out in the normalisation.
        let m = w1 + w2;
        // m vanishes only at a twist of 180 deg; fall back to w1 there so the
        // frame stays finite (theta_t = pi then).
        let y = (m - m.dot(x) * x)
            .try_normalize()
            .unwrap_or_else(|| (w1 - w1.dot(x) * x).normalize_or(x.any_orthonormal_vector()));
        let z = x.cross(y);
        // (w1p cross w2p) . x = det(w1, w2, x): the components along x drop out,
        // and w1p . w2p = w1 . w2 - (w1 . x)(w2 . x).
        let sin_t = w1.cross(w2).dot(x);
        let cos_t = w1.dot(w2) - w1.dot(x) * w2.dot(x);
        Self {
            length,
            x,
            y,
            z,
            theta_1y: -u1.dot(z),
            theta_1z: u1.dot(y),
            theta_2y: -u2.dot(z),
            theta_2z: u2.dot(y),
            theta_t: twist_angle(sin_t, cos_t),
        }
    }

    /// As [`BeamKinematics::new`], from unit quaternions (body to world).
    #[inline]
    #[must_use]
    pub fn from_quats(anchors: &BondAnchors, p1: DVec3, q1: DQuat, p2: DVec3, q2: DQuat) -> Self {
        Self::new(
            anchors,
            p1,
            &DMat3::from_quat(q1),
            p2,
            &DMat3::from_quat(q2),
        )
    }

    /// Pseudo-mode I* opening `delta_I* = L - L0` (paper eq. 4; negative in compression).
    #[inline]
    #[must_use]
    pub fn elongation(&self, l0: f64) -> f64 {
        self.length - l0
    }

    /// `L_curve - L`: the arc length of the cubic elastic line in the chord
    /// frame minus the chord, to second order in the end rotations
    /// (docs/model.md section 3, our reading of paper eq. 5):
    /// `(L/30) [(2 t1z^2 - t1z t2z + 2 t2z^2) + (2 t1y^2 - t1y t2y + 2 t2y^2)]`.
    ///
    /// It is `(1/2) integral of (v'^2 + w'^2)` along the Hermite cubic with
    /// zero end deflections and end slopes the `theta`s; never negative.
    #[inline]
    #[must_use]
    pub fn curve_excess(&self) -> f64 {
        let (a, b) = (self.theta_1z, self.theta_2z);
        let (c, e) = (self.theta_1y, self.theta_2y);
        self.length / 30.0 * (2.0 * (a * a + b * b) - a * b + 2.0 * (c * c + e * e) - c * e)
    }

    /// Torsional displacement `R_beam |theta_t|` (the torsion term of paper eq. 5).
    #[inline]
    #[must_use]
    pub fn torsion_displacement(&self, r_beam: f64) -> f64 {
        r_beam * self.theta_t.abs()
    }

    /// Pseudo-mode II* displacement `delta_II* = (L_curve - L) + R_beam |theta_t|`
    /// (paper eq. 5, docs/model.md section 3).
    #[inline]
    #[must_use]
    pub fn delta_ii(&self, r_beam: f64) -> f64 {
        self.curve_excess() + self.torsion_displacement(r_beam)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn twist_series_matches_atan2() {
        for k in -2000..=2000 {
            let r = k as f64 * 1e-5; // up to the 1e-2 switch and past it
            for c in [1.0, 0.3, 1e-3] {
                let (s, c) = (r * c, c);
                let a = twist_angle(s, c);
                let b = s.atan2(c);
                assert!(
                    (a - b).abs() <= 4.0 * f64::EPSILON * b.abs(),
                    "{s} {c}: {a} vs {b}"
                );
            }
        }
        assert_eq!(twist_angle(0.0, -1.0), 0.0f64.atan2(-1.0));
        assert_eq!(twist_angle(1.0, 0.0), 1.0f64.atan2(0.0));
    }

    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn reference_y0_is_unit_and_orthogonal() {
        for x0 in [
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            DVec3::new(1.0, 1.0, 1.0).normalize(),
            DVec3::new(-0.3, 0.9, 1e-12).normalize(),
        ] {
            let y0 = BondAnchors::reference_y0(x0);
            assert_abs_diff_eq!(y0.length(), 1.0, epsilon = 1e-15);
            assert_abs_diff_eq!(y0.dot(x0), 0.0, epsilon = 1e-15);
        }
    }

    /// Rotating both elements (positions and orientations) by any `Q` leaves
    /// the body-frame anchors and every end rotation and twist unchanged:
    /// `y0` comes from element 1's axes, not the world's.
    #[test]
    fn anchors_and_rotations_are_objective() {
        let q1 = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.2, 2.0);
        let q2 = DQuat::from_euler(glam::EulerRot::ZXY, -0.7, 0.4, 0.1);
        let (p1, p2) = (DVec3::new(0.1, 0.2, 0.3), DVec3::new(1.0, -0.5, 0.7));
        // A deformed state: element 2 moved and both turned a little.
        let dq1 = DQuat::from_scaled_axis(DVec3::new(2e-3, -1e-3, 3e-3));
        let dq2 = DQuat::from_scaled_axis(DVec3::new(-1e-3, 4e-3, 2e-3));
        let dp2 = DVec3::new(1e-3, -2e-3, 5e-4);
        let reference = BondAnchors::new(p1, q1, p2, q2);
        let moved = BeamKinematics::from_quats(&reference, p1, dq1 * q1, p2 + dp2, dq2 * q2);
        for (axis, angle) in [(DVec3::new(0.3, -0.5, 0.8), 37.0f64), (DVec3::Z, 45.0)] {
            let q = DQuat::from_axis_angle(axis.normalize(), angle.to_radians());
            let turned = BondAnchors::new(q * p1, q * q1, q * p2, q * q2);
            for (a, b) in [
                (turned.a1, reference.a1),
                (turned.b1, reference.b1),
                (turned.a2, reference.a2),
                (turned.b2, reference.b2),
            ] {
                assert!((a - b).length() < 1e-14, "{a} vs {b}");
            }
            let kin = BeamKinematics::from_quats(
                &turned,
                q * p1,
                q * dq1 * q1,
                q * (p2 + dp2),
                q * dq2 * q2,
            );
            for (a, b) in [
                (kin.theta_1y, moved.theta_1y),
                (kin.theta_1z, moved.theta_1z),
                (kin.theta_2y, moved.theta_2y),
                (kin.theta_2z, moved.theta_2z),
                (kin.theta_t, moved.theta_t),
            ] {
                assert_abs_diff_eq!(a, b, epsilon = 1e-14);
            }
        }
    }

    #[test]
    fn rest_state_has_no_rotation() {
        let q1 = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.2, 2.0);
        let q2 = DQuat::from_euler(glam::EulerRot::ZXY, -0.7, 0.4, 0.1);
        let (p1, p2) = (DVec3::new(0.1, 0.2, 0.3), DVec3::new(1.0, -0.5, 0.7));
        let anchors = BondAnchors::new(p1, q1, p2, q2);
        let kin = BeamKinematics::from_quats(&anchors, p1, q1, p2, q2);
        assert_abs_diff_eq!(kin.length, (p2 - p1).length(), epsilon = 1e-15);
        for t in [
            kin.theta_1y,
            kin.theta_1z,
            kin.theta_2y,
            kin.theta_2z,
            kin.theta_t,
        ] {
            assert_abs_diff_eq!(t, 0.0, epsilon = 1e-15);
        }
        // The chord frame is right handed and orthonormal.
        assert_abs_diff_eq!(kin.x.cross(kin.y).dot(kin.z), 1.0, epsilon = 1e-15);
        assert_abs_diff_eq!(kin.y.dot(kin.x), 0.0, epsilon = 1e-15);
    }

    #[test]
    fn signs_of_end_rotations_and_twist() {
        let p1 = DVec3::ZERO;
        let p2 = DVec3::X;
        let anchors = BondAnchors::new(p1, DQuat::IDENTITY, p2, DQuat::IDENTITY);
        let (eps, mat) = (1e-3, DMat3::IDENTITY);
        // Element 2 turned about +z: its axis tilts towards +y, theta_2z = sin(eps).
        let kin = BeamKinematics::new(&anchors, p1, &mat, p2, &DMat3::from_rotation_z(eps));
        assert_abs_diff_eq!(kin.theta_2z, eps.sin(), epsilon = 1e-12);
        // About +y: right-hand rotation about y, theta_2y = sin(eps).
        let kin = BeamKinematics::new(&anchors, p1, &mat, p2, &DMat3::from_rotation_y(eps));
        assert_abs_diff_eq!(kin.theta_2y, eps.sin(), epsilon = 1e-12);
        // Twist of element 2 about +x: theta_t = +eps (both y's move, y splits the difference).
        let kin = BeamKinematics::new(&anchors, p1, &mat, p2, &DMat3::from_rotation_x(eps));
        assert_abs_diff_eq!(kin.theta_t, eps, epsilon = 1e-15);
        assert_abs_diff_eq!(kin.theta_2z, 0.0, epsilon = 1e-15);
        // A translation of element 2 along +y turns the chord: both ends lag, theta_iz < 0.
        let kin = BeamKinematics::new(&anchors, p1, &mat, p2 + eps * DVec3::Y, &mat);
        assert!(kin.theta_1z < 0.0 && kin.theta_2z < 0.0);
        assert_abs_diff_eq!(kin.theta_1z, -eps, epsilon = 1e-9);
    }

    #[test]
    fn twist_of_half_turn_stays_finite() {
        let anchors = BondAnchors::new(DVec3::ZERO, DQuat::IDENTITY, DVec3::X, DQuat::IDENTITY);
        let r2 = DMat3::from_rotation_x(std::f64::consts::PI);
        let kin = BeamKinematics::new(&anchors, DVec3::ZERO, &DMat3::IDENTITY, DVec3::X, &r2);
        assert!(kin.y.is_finite() && kin.theta_t.is_finite());
        assert_abs_diff_eq!(kin.theta_t.abs(), std::f64::consts::PI, epsilon = 1e-12);
    }
}
