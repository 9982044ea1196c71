//! Beam section and material (docs/model.md section 2).

use std::f64::consts::PI;

/// Circular beam section and material (docs/model.md section 2):
/// `S = pi R^2`, `I = pi R^4 / 4`, `J = pi R^4 / 2`, `G = E / (2 (1 + nu))`.
///
/// `e` is the intact modulus `E0` (paper eq. 1): damage scales the loads
/// through [`crate::BeamLoads::scaled`], not this value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamSection {
    /// Young modulus of the beam `E` (Pa).
    pub e: f64,
    /// Shear modulus `G` (Pa).
    pub g: f64,
    /// Cross-section area `S = A_beam` (m^2).
    pub area: f64,
    /// Second moment of area `I` about either transverse axis (m^4).
    pub i: f64,
    /// Polar moment `J` (m^4).
    pub j: f64,
    /// Rest length `L0` (m).
    pub l0: f64,
}

impl BeamSection {
    /// Circular section of radius `r_beam` (docs/model.md section 1:
    /// `R_beam = r_mu (R_i + R_j) / 2`) made of a material `(e, nu)`, rest length `l0`.
    #[inline]
    #[must_use]
    pub fn circular(e: f64, nu: f64, r_beam: f64, l0: f64) -> Self {
        Self::circular_with_g(e, e / (2.0 * (1.0 + nu)), r_beam, l0)
    }

    /// [`BeamSection::circular`] with the shear modulus `g` given instead
    /// of Poisson's ratio: the section a solver rebuilds from `E`, `G`,
    /// `R_beam` and `L0` rather than store `A`, `I`, `J`, bit for bit the
    /// one `circular` made (it calls this with the `g` it computed).
    #[inline(always)]
    #[must_use]
    pub fn circular_with_g(e: f64, g: f64, r_beam: f64, l0: f64) -> Self {
        let r2 = r_beam * r_beam;
        Self {
            e,
            g,
            area: PI * r2,
            i: PI * r2 * r2 / 4.0,
            j: PI * r2 * r2 / 2.0,
            l0,
        }
    }

    /// Axial stiffness `E S / L0` (N/m): also the critical time step's axial term (docs/model.md section 6).
    #[inline]
    #[must_use]
    pub fn axial_stiffness(&self) -> f64 {
        self.e * self.area / self.l0
    }

    /// Rotational bending stiffness of one end with the other clamped, `4 E I / L0` (N m/rad),
    /// the bending term of the critical time step (docs/model.md section 6).
    #[inline]
    #[must_use]
    pub fn bending_stiffness(&self) -> f64 {
        4.0 * self.e * self.i / self.l0
    }

    /// Torsional stiffness `G J / L0` (N m/rad).
    #[inline]
    #[must_use]
    pub fn torsion_stiffness(&self) -> f64 {
        self.g * self.j / self.l0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn circular_section_formulas() {
        let s = BeamSection::circular(182.29e9, 0.3, 0.5, 2.0);
        assert_relative_eq!(s.area, PI * 0.25, max_relative = 1e-15);
        assert_relative_eq!(s.i, PI * 0.0625 / 4.0, max_relative = 1e-15);
        assert_relative_eq!(s.j, 2.0 * s.i, max_relative = 1e-15);
        assert_relative_eq!(s.g, 182.29e9 / 2.6, max_relative = 1e-15);
        assert_relative_eq!(
            s.axial_stiffness(),
            s.e * s.area / 2.0,
            max_relative = 1e-15
        );
        assert_relative_eq!(s.bending_stiffness(), 2.0 * s.e * s.i, max_relative = 1e-15);
        assert_relative_eq!(s.torsion_stiffness(), s.g * s.j / 2.0, max_relative = 1e-15);
    }

    #[test]
    fn the_section_rebuilt_from_g_is_circulars_bit_for_bit() {
        for (e, nu, r, l0) in [
            (182.29e9, 0.3, 0.5, 2.0),
            (4.1e10, 0.2, 3.7e-4, 1.3e-3),
            (1.0, 0.0, 1e-9, 1e-8),
        ] {
            let s = BeamSection::circular(e, nu, r, l0);
            assert_eq!(BeamSection::circular_with_g(s.e, s.g, r, s.l0), s);
        }
    }
}
