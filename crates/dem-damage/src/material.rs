//! From the paper's material data (Table 3) to the two pseudo-modes of one
//! bond (eq. 4, 5), and the mode II* stiffness weighting (eq. 5-6).

use crate::error::LawError;
use crate::law::{MixedModeLaw, ModeParams};

/// Which area ratio scales `G_fI` into `G_I` (eq. 4, last line).
///
/// docs/model.md section 3: the printed ratio `A_beam/A_vorono`
/// contradicts the paper's own energy argument (a broken beam opens its
/// Voronoi facet, so `G_I A_beam = G_fI A_vorono`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum AreaRatio {
    /// Energy-consistent (default): `G_I = (A_vorono / A_beam) G_fI`.
    #[default]
    VoronoiOverBeam,
    /// As printed in eq. 4: `G_I = (A_beam / A_vorono) G_fI`.
    BeamOverVoronoi,
}

impl AreaRatio {
    /// The factor applied to `G_fI` for a bond of these areas.
    pub fn factor(self, a_beam: f64, a_vorono: f64) -> f64 {
        match self {
            Self::VoronoiOverBeam => a_vorono / a_beam,
            Self::BeamOverVoronoi => a_beam / a_vorono,
        }
    }
}

/// Multipliers of the default mode II* stiffnesses (docs/model.md section 3, "our
/// defaults; options"): `K_shear = shear E0/L0`, `K_bending = bending E0/L0`,
/// `K_torsion = torsion G0/L0`, `G0 = E0 / (2 (1 + nu))`. Default all 1.0.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ModeIIFactors {
    /// Multiplier of `K_shear = E0 / L0`.
    pub shear: f64,
    /// Multiplier of `K_bending = E0 / L0`.
    pub bending: f64,
    /// Multiplier of `K_torsion = G0 / L0`.
    pub torsion: f64,
}

impl Default for ModeIIFactors {
    fn default() -> Self {
        Self {
            shear: 1.0,
            bending: 1.0,
            torsion: 1.0,
        }
    }
}

/// What to do with a bond whose pure mode would snap back, `2 G <= K delta_e^2`
/// (its fracture energy does not exceed the elastic energy at onset).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SnapBack {
    /// An input error (default): the parameters are not valid for this bond.
    #[default]
    Refuse,
    /// Lower that mode's onset opening to `delta_e = sqrt(G / K)`, keeping
    /// its stiffness and fracture energy: the bond dissipates its `G` with
    /// a lower strength (then `2 G = 2 K delta_e^2`, softening rate `2 / delta_e`).
    CapStrength,
}

/// Material data of the paper (Table 2-3) for one bond.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BondMaterial {
    /// `E0` = `E_mu` \[Pa\]: intact beam Young modulus.
    pub e0: f64,
    /// `nu_mu`: beam Poisson ratio (gives `G0 = E0 / (2 (1 + nu))`).
    pub nu: f64,
    /// `eps_eI`: onset strain in pure tension.
    pub eps_ei: f64,
    /// `G_fI` [J/m^2]: macroscopic mode I fracture energy.
    pub g_fi: f64,
    /// `alpha`: mode II* to mode I* ratio of onset opening and of energy (eq. 5).
    pub alpha: f64,
    /// Which area ratio turns `G_fI` into `G_I` (eq. 4).
    pub area_ratio: AreaRatio,
    /// Multipliers of the mode II* stiffnesses.
    pub mode_ii_stiffness: ModeIIFactors,
}

/// Bond geometry the law needs (docs/model.md section 1, item 4).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BondGeometry {
    /// `L0` \[m\]: rest length.
    pub l0: f64,
    /// `A_beam = pi R_beam^2` [m^2].
    pub a_beam: f64,
    /// `A_vorono` [m^2]: area of the Voronoi facet the two cells share.
    pub a_vorono: f64,
}

/// The three stiffnesses of eq. 5 for one bond [Pa/m].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ModeIIStiffness {
    /// `K_shear` [Pa/m].
    pub k_shear: f64,
    /// `K_bending` [Pa/m].
    pub k_bending: f64,
    /// `K_torsion` [Pa/m].
    pub k_torsion: f64,
}

/// What eq. 6 needs from the beam at one instant.
///
/// All four are used by magnitude (signs dropped, NaN counting as 0), so a
/// slightly negative `L_curve - L` from rounding counts by its negligible size.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ModeIISplit {
    /// `|F_y| + |F_z|` \[N\]: shear forces.
    pub shear_force: f64,
    /// `(|T_y| + |T_z|) / L` \[N\]: bending moments over the current length.
    pub bending_force: f64,
    /// `delta_II = L_curve - L` \[m\]: shear-bending displacement.
    pub delta_shear_bending: f64,
    /// `delta_III = R_beam |theta_t|` \[m\]: torsion displacement.
    pub delta_torsion: f64,
}

/// `|x|`, NaN as 0.
fn magnitude(x: f64) -> f64 {
    if x.is_nan() { 0.0 } else { x.abs() }
}

/// `x / (x + y)` for `x, y >= 0`, in `[0, 1]`, with `both_zero` for `0/0` and
/// the limits for infinite inputs (never NaN).
fn share(x: f64, y: f64, both_zero: f64) -> f64 {
    match (x == f64::INFINITY, y == f64::INFINITY) {
        (true, true) => 0.5,
        (true, false) => 1.0,
        (false, true) => 0.0,
        (false, false) => {
            let sum = x + y;
            if sum == 0.0 {
                both_zero
            } else if sum.is_finite() {
                x / sum
            } else {
                // Both near f64::MAX: halve first so the sum stays finite.
                (0.5 * x) / (0.5 * x + 0.5 * y)
            }
        }
    }
}

impl ModeIIStiffness {
    /// Current mode II* stiffness, eq. 5-6:
    /// `f_shear K_shear + f_bending K_bending + f_torsion K_torsion` with
    ///
    /// ```text
    /// f_shear   = F_s / (F_s + F_b) * delta_II / delta_II*
    /// f_bending = F_b / (F_s + F_b) * delta_II / delta_II*
    /// f_torsion = delta_III / delta_II*,       delta_II* = delta_II + delta_III
    /// ```
    ///
    /// i.e. `(1 - f_torsion) K_sb + f_torsion K_torsion` with the force-weighted
    /// shear/bending stiffness `K_sb = w K_shear + (1 - w) K_bending`,
    /// `w = F_s / (F_s + F_b)`. Degenerate cases (our choices, never NaN):
    /// both forces zero: `w = 1/2` (half and half); `delta_II* = 0`: then
    /// `beta = 0` and `K_II` does not enter the law, `f_torsion = 0` and the
    /// result is `K_sb`. The result is a convex combination, so it lies
    /// between the smallest and the largest of the three.
    pub fn weighted(&self, split: &ModeIISplit) -> f64 {
        let w_shear = share(
            magnitude(split.shear_force),
            magnitude(split.bending_force),
            0.5,
        );
        let k_sb = w_shear * self.k_shear + (1.0 - w_shear) * self.k_bending;
        let f_torsion = share(
            magnitude(split.delta_torsion),
            magnitude(split.delta_shear_bending),
            0.0,
        );
        (1.0 - f_torsion) * k_sb + f_torsion * self.k_torsion
    }

    /// The largest of the three: the `K_II` a [`MixedModeLaw`] must be built
    /// with so that every weighted value passes its clamp unchanged.
    pub fn max(&self) -> f64 {
        self.k_shear.max(self.k_bending).max(self.k_torsion)
    }
}

fn finite_positive(param: &'static str, value: f64) -> Result<f64, LawError> {
    if !value.is_finite() {
        Err(LawError::NonFinite { param, value })
    } else if value <= 0.0 {
        Err(LawError::NotPositive { param, value })
    } else {
        Ok(value)
    }
}

impl BondMaterial {
    /// The paper's Table 3 (`G_fI` = 101 J/m^2, `eps_eI` = 7.18e-5,
    /// `alpha` = 8) with the given lattice `E_mu`, `nu_mu` (Table 2: 182.29e9,
    /// 0.3) and the default area ratio and mode II* factors.
    pub fn paper_table3(e0: f64, nu: f64) -> Self {
        Self {
            e0,
            nu,
            eps_ei: 7.18e-5,
            g_fi: 101.0,
            alpha: 8.0,
            area_ratio: AreaRatio::default(),
            mode_ii_stiffness: ModeIIFactors::default(),
        }
    }

    /// Builds (law, mode II* stiffnesses) for one bond.
    ///
    /// Mode I* (eq. 4): `K_I = E0/L0`, `delta_eI = eps_eI L0`, `G_I` = `G_fI`
    /// times [`AreaRatio::factor`]. Mode II* (eq. 5): `delta_eII = alpha delta_eI`,
    /// `G_II = alpha G_I`, stiffness [`ModeIIStiffness::max`] (so the clamp of
    /// [`MixedModeLaw::mix_with_k_ii`] never bites on a weighted value).
    /// Errors name the offending input (`E0`, `L0`, `A_beam`, `1 + nu`...) or
    /// come from [`MixedModeLaw::new`].
    ///
    /// Mode II* is the binding energy condition: `2 alpha G_I > K_I (alpha delta_eI)^2`
    /// means `L0 < 2 G_I / (alpha E0 eps_eI^2)`, 42.2 mm for the paper's data
    /// with the default area ratio `A_vorono/A_beam = 1.57` (17.1 mm with the
    /// printed ratio); a longer bond is refused with
    /// [`LawError::EnergyBelowElastic`]. With the default stiffnesses
    /// (`K_II = K_I`) the pure modes then imply every mixture.
    pub fn bond_law(
        &self,
        geometry: &BondGeometry,
    ) -> Result<(MixedModeLaw, ModeIIStiffness), LawError> {
        self.bond_law_with(geometry, SnapBack::Refuse)
            .map(|(law, stiffness, _)| (law, stiffness))
    }

    /// [`BondMaterial::bond_law`] with a choice for a bond whose pure mode
    /// would snap back (`2 G <= K delta_e^2`, e.g. a long bond with a small
    /// Voronoi facet in a coarse packing). Returns whether a cap was applied.
    pub fn bond_law_with(
        &self,
        geometry: &BondGeometry,
        snap_back: SnapBack,
    ) -> Result<(MixedModeLaw, ModeIIStiffness, bool), LawError> {
        let e0 = finite_positive("E0", self.e0)?;
        let one_plus_nu = finite_positive("1 + nu", 1.0 + self.nu)?;
        let eps_ei = finite_positive("eps_eI", self.eps_ei)?;
        let g_fi = finite_positive("G_fI", self.g_fi)?;
        let alpha = finite_positive("alpha", self.alpha)?;
        let f = self.mode_ii_stiffness;
        let f_shear = finite_positive("mode II* shear factor", f.shear)?;
        let f_bending = finite_positive("mode II* bending factor", f.bending)?;
        let f_torsion = finite_positive("mode II* torsion factor", f.torsion)?;
        let l0 = finite_positive("L0", geometry.l0)?;
        let a_beam = finite_positive("A_beam", geometry.a_beam)?;
        let a_vorono = finite_positive("A_vorono", geometry.a_vorono)?;

        let k_i = e0 / l0;
        let delta_ei = eps_ei * l0;
        let g_i = self.area_ratio.factor(a_beam, a_vorono) * g_fi;
        let g0 = e0 / (2.0 * one_plus_nu);
        let stiffness = ModeIIStiffness {
            k_shear: f_shear * k_i,
            k_bending: f_bending * k_i,
            k_torsion: f_torsion * g0 / l0,
        };
        let mut mode_i = ModeParams {
            stiffness: k_i,
            delta_e: delta_ei,
            fracture_energy: g_i,
        };
        let mut mode_ii = ModeParams {
            stiffness: stiffness.max(),
            delta_e: alpha * delta_ei,
            fracture_energy: alpha * g_i,
        };
        let mut capped = false;
        if snap_back == SnapBack::CapStrength {
            for m in [&mut mode_i, &mut mode_ii] {
                if let Some(c) = m.strength_capped() {
                    *m = c;
                    capped = true;
                }
            }
        }
        let law = MixedModeLaw::new(mode_i, mode_ii)?;
        Ok((law, stiffness, capped))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn share_limits() {
        assert_eq!(share(0.0, 0.0, 0.5), 0.5);
        assert_eq!(share(1.0, 0.0, 0.5), 1.0);
        assert_eq!(share(0.0, 1.0, 0.5), 0.0);
        assert_eq!(share(f64::INFINITY, 1.0, 0.5), 1.0);
        assert_eq!(share(1.0, f64::INFINITY, 0.5), 0.0);
        assert_eq!(share(f64::INFINITY, f64::INFINITY, 0.0), 0.5);
        assert_eq!(share(f64::MAX, f64::MAX, 0.0), 0.5);
        assert_eq!(share(1.0, 3.0, 0.5), 0.25);
    }

    #[test]
    fn weighted_is_a_convex_combination() {
        let k = ModeIIStiffness {
            k_shear: 3.0,
            k_bending: 2.0,
            k_torsion: 1.0,
        };
        let s = ModeIISplit {
            shear_force: 1.0,
            bending_force: 3.0,
            delta_shear_bending: 3.0,
            delta_torsion: 1.0,
        };
        // f_shear = 1/4 * 3/4, f_bending = 3/4 * 3/4, f_torsion = 1/4.
        let expected = 3.0 * 3.0 / 16.0 + 2.0 * 9.0 / 16.0 + 1.0 / 4.0;
        approx::assert_relative_eq!(k.weighted(&s), expected, max_relative = 1e-15);
        let weird = ModeIISplit {
            shear_force: f64::NAN,
            bending_force: -f64::INFINITY,
            delta_shear_bending: -1.0,
            delta_torsion: f64::INFINITY,
        };
        assert_eq!(k.weighted(&weird), 1.0);
    }
}
