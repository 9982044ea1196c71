//! Initial internal prestress of the lattice (paper section 3,
//! docs/model.md section 5) and the virial stress that measures it.
//!
//! A prestressed specimen keeps the packing's interpenetration as a
//! prestrain: its beams are created with the non-interpenetrating length
//! `L0 = c_ij (R_i + R_j) / d_ij` (`c_ij` the centroid distance, `d_ij` the
//! sphere-centre distance), while the elements stay where the interrupted
//! relaxation left them. The solver then equilibrates the free specimen and
//! reports the mean internal stress with [`mean_stress_magnitude`].

use glam::{DMat3, DVec3};

/// How beams get their rest length (docs/model.md sections 1 and 5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RestLength {
    /// `L0` = the centroid distance at preparation: stress-free start.
    #[default]
    Initial,
    /// `L0 = c_ij (R_i + R_j) / d_ij`: the packing's interpenetration becomes
    /// a prestrain.
    Prestressed,
}

impl RestLength {
    /// The rest length of a bond from its centroid distance `l0` and its
    /// non-interpenetrating length `l0_free`.
    #[inline]
    pub fn of(self, l0: f64, l0_free: f64) -> f64 {
        match self {
            RestLength::Initial => l0,
            RestLength::Prestressed => l0_free,
        }
    }
}

/// Virial (Love-Weber) stress of one bond, summed over the volume it acts in:
/// `-d (x) F2` with `d = p2 - p1` and `F2` the bond's force on element 2
/// (tension positive). Units: N m. Half of it goes to each element.
#[inline]
pub fn bond_virial(d: DVec3, f2: DVec3) -> DMat3 {
    // Outer product -d f2^T, column-major: column k is -d * f2[k].
    DMat3::from_cols(-d * f2.x, -d * f2.y, -d * f2.z)
}

/// Symmetric part of a tensor.
#[inline]
pub fn symmetric(m: DMat3) -> DMat3 {
    (m + m.transpose()) * 0.5
}

/// Magnitude of a stress tensor: the Frobenius norm of its symmetric part,
/// `sqrt(sigma : sigma)` (Pa). Our choice of the "magnitude" the paper leaves undefined.
#[inline]
pub fn stress_magnitude(sigma: DMat3) -> f64 {
    let s = symmetric(sigma);
    (s.x_axis.length_squared() + s.y_axis.length_squared() + s.z_axis.length_squared()).sqrt()
}

/// Per-element virial stresses (Pa) from per-element summed bond virials
/// (N m, [`bond_virial`] halves added to both elements) and cell volumes.
pub fn element_stresses(virial_sum: &[DMat3], volume: &[f64]) -> Vec<DMat3> {
    virial_sum
        .iter()
        .zip(volume)
        .map(|(w, v)| symmetric(*w) * (1.0 / v))
        .collect()
}

/// Volume-averaged magnitude of the element stresses (Pa): the "mean internal
/// stress" of a prestressed specimen (paper: about 64 kPa).
pub fn mean_stress_magnitude(stresses: &[DMat3], volume: &[f64]) -> f64 {
    let total: f64 = volume.iter().sum();
    if total <= 0.0 {
        return 0.0;
    }
    stresses
        .iter()
        .zip(volume)
        .map(|(s, v)| stress_magnitude(*s) * v)
        .sum::<f64>()
        / total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_length_options() {
        assert_eq!(RestLength::Initial.of(1.0, 1.1), 1.0);
        assert_eq!(RestLength::Prestressed.of(1.0, 1.1), 1.1);
    }

    #[test]
    fn tension_bond_virial_is_positive_along_the_axis() {
        // Bond along x in tension: element 2 is pulled back towards element 1.
        let w = bond_virial(DVec3::new(2.0, 0.0, 0.0), DVec3::new(-3.0, 0.0, 0.0));
        assert_eq!(w.x_axis.x, 6.0);
        assert_eq!(w.y_axis.y, 0.0);
        assert!((stress_magnitude(w) - 6.0).abs() < 1e-15);
    }

    #[test]
    fn uniform_stress_of_a_row_of_bonds() {
        // A chain of bonds with tension N, spacing a, in cells of volume a^3
        // carries sigma_xx = N / a^2.
        let (n, a) = (5.0, 0.1);
        let w = bond_virial(DVec3::new(a, 0.0, 0.0), DVec3::new(-n, 0.0, 0.0));
        // Each element gets half of the bond on its left and half on its right.
        let per_element = w * 0.5 + w * 0.5;
        let s = element_stresses(&[per_element], &[a * a * a]);
        assert!((s[0].x_axis.x - n / (a * a)).abs() < 1e-9);
        assert!((mean_stress_magnitude(&s, &[a * a * a]) - n / (a * a)).abs() < 1e-9);
    }
}
