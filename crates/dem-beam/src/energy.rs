//! Stored elastic energy of a bond (the potential of docs/model.md section 2's loads).

use crate::{BeamKinematics, BeamSection};

/// Stored elastic energy of the intact beam for the current kinematics, split
/// per mode (J):
///
/// ```text
/// axial   = 1/2 E S (L - L0)^2 / L0
/// torsion = 1/2 G J theta_t^2 / L0
/// bending = (2 E I / L0) (t1z^2 + t1z t2z + t2z^2 + t1y^2 + t1y t2y + t2y^2)
/// ```
///
/// [`crate::BeamLoads::elastic`] is minus its gradient with respect to the
/// element positions and rotations, to leading order in the deformation; a
/// damaged beam stores `(1 - D)` times it (paper eq. 1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BeamEnergy {
    /// Axial (mode I*) part.
    pub axial: f64,
    /// Torsion part.
    pub torsion: f64,
    /// Bending part, both planes (the shear of an Euler-Bernoulli beam stores nothing of its own).
    pub bending: f64,
}

impl BeamEnergy {
    /// Energy of the intact beam (`E = E0`) for the current kinematics.
    #[inline]
    #[must_use]
    pub fn elastic(section: &BeamSection, kin: &BeamKinematics) -> Self {
        let inv_l0 = section.l0.recip();
        let dl = kin.length - section.l0;
        let plane = |a: f64, b: f64| a * a + a * b + b * b;
        Self {
            axial: 0.5 * section.e * section.area * dl * dl * inv_l0,
            torsion: 0.5 * section.g * section.j * kin.theta_t * kin.theta_t * inv_l0,
            bending: 2.0
                * section.e
                * section.i
                * inv_l0
                * (plane(kin.theta_1z, kin.theta_2z) + plane(kin.theta_1y, kin.theta_2y)),
        }
    }

    /// Sum of the three parts.
    #[inline]
    #[must_use]
    pub fn total(&self) -> f64 {
        self.axial + self.torsion + self.bending
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BeamLoads, BondAnchors};
    use approx::assert_relative_eq;
    use glam::{DMat3, DQuat, DVec3};

    /// With both end rotations known, the energy equals half the work of the
    /// end moments, `1/2 (M1 t1 + M2 t2)` per plane (Clapeyron).
    #[test]
    fn clapeyron_per_mode() {
        let section = BeamSection::circular(3e10, 0.2, 0.1, 1.0);
        let anchors = BondAnchors::new(DVec3::ZERO, DQuat::IDENTITY, DVec3::X, DQuat::IDENTITY);
        let r2 = DMat3::from_euler(glam::EulerRot::XYZ, 2e-4, -3e-4, 5e-4);
        let r1 = DMat3::from_euler(glam::EulerRot::XYZ, -1e-4, 1e-4, 2e-4);
        let p2 = DVec3::new(1.0 + 1e-5, 2e-4, -1e-4);
        let kin = BeamKinematics::new(&anchors, DVec3::ZERO, &r1, p2, &r2);
        let l = BeamLoads::elastic(&section, &kin);
        let en = BeamEnergy::elastic(&section, &kin);
        let half_work = 0.5
            * (l.m1z * kin.theta_1z
                + l.m2z * kin.theta_2z
                + l.m1y * kin.theta_1y
                + l.m2y * kin.theta_2y);
        assert_relative_eq!(en.bending, half_work, max_relative = 1e-12);
        assert_relative_eq!(en.torsion, 0.5 * l.mt * kin.theta_t, max_relative = 1e-12);
        assert_relative_eq!(
            en.axial,
            0.5 * l.n * (kin.length - 1.0),
            max_relative = 1e-12
        );
        assert_relative_eq!(en.total(), en.axial + en.torsion + en.bending);
    }
}
