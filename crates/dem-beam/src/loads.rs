//! Generalised loads of a bond and the forces and torques they put on its
//! two elements (docs/model.md section 2).

use crate::{BeamKinematics, BeamSection};
use glam::DVec3;

/// Generalised loads of one beam in its chord frame (docs/model.md section 2),
/// tension positive:
///
/// ```text
/// N   = E S (L - L0) / L0
/// Mt  = G J theta_t / L0
/// M1z = (2 E I / L0)(2 theta_1z + theta_2z),  M2z = (2 E I / L0)(theta_1z + 2 theta_2z)
/// M1y = (2 E I / L0)(2 theta_1y + theta_2y),  M2y = (2 E I / L0)(theta_1y + 2 theta_2y)
/// Vy  = (M1z + M2z) / L,  Vz = (M1y + M2y) / L     (current L)
/// ```
///
/// The moments are those the elements exert on the beam ends (the beam
/// puts `-M` on each element); [`BeamLoads::element_loads`] turns them into
/// world-frame forces and torques.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BeamLoads {
    /// Normal force, tension positive (N).
    pub n: f64,
    /// Torsion moment about `x` (N m).
    pub mt: f64,
    /// Bending moment about `y` at end 1 (N m).
    pub m1y: f64,
    /// Bending moment about `z` at end 1 (N m).
    pub m1z: f64,
    /// Bending moment about `y` at end 2 (N m).
    pub m2y: f64,
    /// Bending moment about `z` at end 2 (N m).
    pub m2z: f64,
    /// Shear force along `y`, `(M1z + M2z) / L` (N).
    pub vy: f64,
    /// Shear force along `z`, `(M1y + M2y) / L` (N).
    pub vz: f64,
}

impl BeamLoads {
    /// Loads of the intact beam (`E = E0`, stiffness factor 1) for the current
    /// kinematics (docs/model.md section 2).
    #[inline]
    #[must_use]
    pub fn elastic(section: &BeamSection, kin: &BeamKinematics) -> Self {
        let inv_l0 = section.l0.recip();
        let kb = 2.0 * section.e * section.i * inv_l0;
        let m1z = kb * (2.0 * kin.theta_1z + kin.theta_2z);
        let m2z = kb * (kin.theta_1z + 2.0 * kin.theta_2z);
        let m1y = kb * (2.0 * kin.theta_1y + kin.theta_2y);
        let m2y = kb * (kin.theta_1y + 2.0 * kin.theta_2y);
        // Current L in the shear: the couple of the shear pair then balances
        // the end moments exactly (angular momentum conserved).
        let inv_l = kin.length.recip();
        Self {
            n: section.e * section.area * (kin.length - section.l0) * inv_l0,
            mt: section.g * section.j * kin.theta_t * inv_l0,
            m1y,
            m1z,
            m2y,
            m2z,
            vy: (m1z + m2z) * inv_l,
            vz: (m1y + m2y) * inv_l,
        }
    }

    /// All components times `factor`: the solver passes `1 - D` (paper eq. 1,
    /// `G` follows `E`); closure adds `D` times the intact bending, torsion and
    /// shear (docs/model.md section 4).
    #[inline]
    #[must_use]
    pub fn scaled(&self, factor: f64) -> Self {
        Self {
            n: self.n * factor,
            mt: self.mt * factor,
            m1y: self.m1y * factor,
            m1z: self.m1z * factor,
            m2y: self.m2y * factor,
            m2z: self.m2z * factor,
            vy: self.vy * factor,
            vz: self.vz * factor,
        }
    }

    /// Forces and torques on both elements in world frame; torques are about
    /// each element's centre, where the beam attaches (docs/model.md section 2):
    ///
    /// ```text
    /// f1 = +N x - Vy y + Vz z     t1 = +Mt x - M1z z - M1y y
    /// f2 = -f1                    t2 = -Mt x - M2z z - M2y y
    /// ```
    ///
    /// For any loads, `f1 + f2 = 0` and `t1 + t2 + p1 x f1 + p2 x f2 = 0` when
    /// `Vy, Vz` use the current length, as [`BeamLoads::elastic`] does.
    #[inline]
    #[must_use]
    pub fn element_loads(&self, kin: &BeamKinematics) -> ElementLoads {
        let f1 = self.n * kin.x - self.vy * kin.y + self.vz * kin.z;
        let twist = self.mt * kin.x;
        ElementLoads {
            f1,
            t1: twist - self.m1z * kin.z - self.m1y * kin.y,
            f2: -f1,
            t2: -twist - self.m2z * kin.z - self.m2y * kin.y,
        }
    }

    /// Shear magnitude of paper eq. 6, `|F_y| + |F_z| = |Vy| + |Vz|`.
    #[inline]
    #[must_use]
    pub fn shear_force(&self) -> f64 {
        self.vy.abs() + self.vz.abs()
    }

    /// Bending magnitude of paper eq. 6 as a force, `(|T_y| + |T_z|) / L`.
    ///
    /// The paper does not say which end's moment `T_y`, `T_z` are; our reading
    /// is the mean of both ends' magnitudes, `T_y = (|M1y| + |M2y|)/2` and
    /// `T_z = (|M1z| + |M2z|)/2`, so that pure bending (equal and opposite end
    /// moments) and a cantilever (one end moment zero) are both counted, and
    /// the result does not depend on which element is called 1.
    /// `length` is the beam length the caller uses in eq. 6 (the current `L`).
    #[inline]
    #[must_use]
    pub fn bending_force(&self, length: f64) -> f64 {
        let t_y = 0.5 * (self.m1y.abs() + self.m2y.abs());
        let t_z = 0.5 * (self.m1z.abs() + self.m2z.abs());
        (t_y + t_z) / length
    }

    /// Rotation-invariant alternative to [`BeamLoads::shear_force`]:
    /// `sqrt(Vy^2 + Vz^2)`.
    ///
    /// Eq. 6's `|F_y| + |F_z|` depends on where `y` points about the chord
    /// (fixed by the arbitrary reference `y0`): the same shear reads between
    /// `|V|` and `sqrt(2) |V|`. This reading does not (the solver's default).
    #[inline]
    #[must_use]
    pub fn shear_force_norm(&self) -> f64 {
        (self.vy * self.vy + self.vz * self.vz).sqrt()
    }

    /// Rotation-invariant alternative to [`BeamLoads::bending_force`]: the
    /// mean of both ends' bending-moment magnitudes over `length`,
    /// `(|M1| + |M2|) / (2 L)` with `|Mi| = sqrt(Miy^2 + Miz^2)`.
    #[inline]
    #[must_use]
    pub fn bending_force_norm(&self, length: f64) -> f64 {
        0.5 * ((self.m1y * self.m1y + self.m1z * self.m1z).sqrt()
            + (self.m2y * self.m2y + self.m2z * self.m2z).sqrt())
            / length
    }
}

impl std::ops::Add for BeamLoads {
    type Output = Self;

    /// Component-wise sum (e.g. damaged beam plus closure, paper eq. 9).
    #[inline]
    fn add(self, rhs: Self) -> Self {
        Self {
            n: self.n + rhs.n,
            mt: self.mt + rhs.mt,
            m1y: self.m1y + rhs.m1y,
            m1z: self.m1z + rhs.m1z,
            m2y: self.m2y + rhs.m2y,
            m2z: self.m2z + rhs.m2z,
            vy: self.vy + rhs.vy,
            vz: self.vz + rhs.vz,
        }
    }
}

/// Forces and torques a bond puts on its two elements, world frame; torques
/// about each element's centre (docs/model.md section 2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ElementLoads {
    /// Force on element 1.
    pub f1: DVec3,
    /// Torque on element 1 about its centre `p1`.
    pub t1: DVec3,
    /// Force on element 2.
    pub f2: DVec3,
    /// Torque on element 2 about its centre `p2`.
    pub t2: DVec3,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BondAnchors;
    use approx::assert_relative_eq;
    use glam::{DMat3, DQuat};

    fn sample() -> BeamLoads {
        BeamLoads {
            n: 1.0,
            mt: 2.0,
            m1y: 3.0,
            m1z: -4.0,
            m2y: 5.0,
            m2z: 6.0,
            vy: -7.0,
            vz: 8.0,
        }
    }

    #[test]
    fn scaled_and_add_are_component_wise() {
        let a = sample();
        assert_eq!(a.scaled(0.25) + a.scaled(0.75), a);
        assert_eq!(a.scaled(0.0), BeamLoads::default());
        assert_eq!((a + a).m1z, -8.0);
        assert_eq!(a.scaled(2.0).vz, 16.0);
    }

    #[test]
    fn eq6_magnitudes() {
        let a = sample();
        assert_eq!(a.shear_force(), 15.0);
        assert_eq!(a.bending_force(2.0), (4.0 + 5.0) / 2.0);
        assert_relative_eq!(a.shear_force_norm(), 113f64.sqrt(), max_relative = 1e-15);
        assert_relative_eq!(
            a.bending_force_norm(2.0),
            (5.0 + 61f64.sqrt()) / 4.0,
            max_relative = 1e-15
        );
    }

    /// The sign check of the brief: element 1 clamped, element 2 moved by
    /// +delta along y0 with its rotation free (here: set to the value that
    /// zeroes its end moment) feels -3 E I delta / L^3 along y0.
    #[test]
    fn cantilever_tip_force_restores() {
        let l0 = 1.5;
        let section = BeamSection::circular(1e9, 0.25, 0.05, l0);
        let (p1, p2) = (DVec3::ZERO, l0 * DVec3::X);
        let anchors = BondAnchors::new(p1, DQuat::IDENTITY, p2, DQuat::IDENTITY);
        let y0 = BondAnchors::reference_y0(DVec3::X);
        let z0 = DVec3::X.cross(y0);
        let delta = 1e-6;
        // Free tip: theta_1z = -delta/L, M2z = 0 gives theta_2z = delta/(2L),
        // i.e. an element rotation of delta/L + delta/(2L) = 3 delta/(2L) about z0.
        let r2 = DMat3::from_axis_angle(z0, 1.5 * delta / l0);
        let kin = BeamKinematics::new(&anchors, p1, &DMat3::IDENTITY, p2 + delta * y0, &r2);
        let loads = BeamLoads::elastic(&section, &kin);
        let el = loads.element_loads(&kin);
        let k_tip = 3.0 * section.e * section.i / l0.powi(3);
        assert!(loads.m2z.abs() < 1e-6 * loads.m1z.abs());
        assert_relative_eq!(el.f2.dot(y0), -k_tip * delta, max_relative = 1e-5);
        // Element 1 (the clamp) is pushed the other way and feels the root moment.
        assert_relative_eq!(el.f1.dot(y0), k_tip * delta, max_relative = 1e-5);
        assert_relative_eq!(el.t1.dot(z0), k_tip * delta * l0, max_relative = 1e-5);
    }
}
