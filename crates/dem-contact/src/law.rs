//! The contact law: penalty normal spring, elastic tangential spring with
//! Coulomb slip.

use glam::{DMat3, DVec3};

use crate::error::ContactError;

/// Default [`ContactLaw::depth_tolerance`]: interpenetration below
/// `1e-9 (r_i + r_j)` is round-off of a shared facet, not a contact.
pub const DEFAULT_DEPTH_TOLERANCE: f64 = 1e-9;

/// Parameters of the contact law, the same for every pair.
///
/// **Normal** (penalty): `F_n = k_n (d - d_0)` along the contact normal for
/// `d > d_0`, zero otherwise, `d` the penetration depth and `d_0 =
/// depth_tolerance L_c` (below); between polyhedra, for a uniform penetration
/// `d` over the contact manifold, of which [`crate::evaluate`] takes the
/// mean square weighted by the penetration otherwise (a tilted face, an
/// edge, a corner), with
///
/// ```text
/// k_n = E A_c / L_c,   A_c = area_factor pi r_i r_j,   L_c = r_i + r_j
/// ```
///
/// `r` the cells' stiffness radii (by default the equivalent radii
/// `(3 V / 4 pi)^(1/3)`, [`crate::CellShapes::equivalent_radius`]; the sphere
/// radii with [`crate::evaluate_spheres`]) and `E` the
/// lattice Young modulus `E_mu`. This is the axial stiffness `E A / L` of a
/// prism as long as the two cells (`L_c`, the centre distance of two touching
/// cells) with a section of the cells' size (`pi r^2` for equal cells, the
/// geometric mean in general, so that the softer, smaller cell governs), i.e.
/// the stiffness an intact bond's material would oppose to the two cells
/// being pushed into each other. With `area_factor = 1` it is
/// `E pi r / 2` for equal cells. The elastic energy is `k_n (d - d_0)^2 / 2`.
///
/// **Tangential** (Coulomb with an elastic spring): `k_t = tangential_ratio k_n`;
/// the default ratio `G / E = 1 / (2 (1 + nu))` makes `k_t = G A_c / L_c`, the
/// shear stiffness of the same prism. The spring stretches with the
/// tangential relative displacement of the contact points and is capped at the
/// Coulomb limit `|F_t| <= friction F_n` (see [`coulomb`]).
///
/// **Depth tolerance** `d_0 = depth_tolerance L_c`: the penetration a contact
/// ignores. Cells that share a facet touch with `d` at round-off level; with
/// the default [`DEFAULT_DEPTH_TOLERANCE`] (1e-9) they exert no force, and
/// the law is shifted by a negligible `d_0` (continuous and conservative:
/// no force jump where a contact opens or closes). A larger value (e.g.
/// 1e-3) makes the contacts between intact neighbours inactive up to
/// compressive strains of that order, leaving the bonds alone in charge of
/// the elastic lattice.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactLaw {
    /// Lattice Young modulus `E` (Pa), > 0.
    pub young_modulus: f64,
    /// `A_c / (pi r_i r_j)`, > 0 (default 1).
    pub area_factor: f64,
    /// `k_t / k_n`, >= 0 (0: frictionless).
    pub tangential_ratio: f64,
    /// Coulomb friction coefficient `mu`, >= 0 (0: frictionless).
    pub friction: f64,
    /// Ignored penetration `d_0`, relative to `L_c = r_i + r_j`, >= 0.
    pub depth_tolerance: f64,
}

impl ContactLaw {
    /// The law for the lattice Young modulus `young_modulus` (Pa), its Poisson
    /// ratio `poisson` (for `k_t / k_n = 1 / (2 (1 + nu))`) and the friction
    /// coefficient `friction`; `area_factor` 1, default depth tolerance.
    pub fn new(young_modulus: f64, poisson: f64, friction: f64) -> Result<Self, ContactError> {
        if !(poisson > -1.0 && poisson < 0.5) {
            return Err(ContactError::Parameter {
                name: "poisson",
                reason: format!("{poisson} is not in (-1, 0.5)"),
            });
        }
        let law = ContactLaw {
            young_modulus,
            area_factor: 1.0,
            tangential_ratio: 1.0 / (2.0 * (1.0 + poisson)),
            friction,
            depth_tolerance: DEFAULT_DEPTH_TOLERANCE,
        };
        law.validate()?;
        Ok(law)
    }

    /// Checks every parameter (see the field docs).
    pub fn validate(&self) -> Result<(), ContactError> {
        let check = |name, ok: bool, v: f64, what: &str| {
            if ok {
                Ok(())
            } else {
                Err(ContactError::Parameter {
                    name,
                    reason: format!("{v} is not {what}"),
                })
            }
        };
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        check(
            "young_modulus",
            pos(self.young_modulus),
            self.young_modulus,
            "> 0",
        )?;
        check(
            "area_factor",
            pos(self.area_factor),
            self.area_factor,
            "> 0",
        )?;
        check(
            "tangential_ratio",
            nonneg(self.tangential_ratio),
            self.tangential_ratio,
            ">= 0",
        )?;
        check("friction", nonneg(self.friction), self.friction, ">= 0")?;
        check(
            "depth_tolerance",
            nonneg(self.depth_tolerance),
            self.depth_tolerance,
            ">= 0",
        )
    }

    /// `k_n = E area_factor pi r_i r_j / (r_i + r_j)` (N/m) for stiffness radii
    /// `r_i`, `r_j`.
    #[inline]
    pub fn normal_stiffness(&self, r_i: f64, r_j: f64) -> f64 {
        self.young_modulus * self.area_factor * std::f64::consts::PI * r_i * r_j / (r_i + r_j)
    }

    /// The largest `k_n` of any pair of `shapes`: `k_n(r_max, r_max) =
    /// E area_factor pi r_max / 2` (`k_n` grows with both radii), a bound for
    /// the critical time step (N/m). The moment of a contact force about a
    /// cell's centre has a lever arm up to its bounding radius.
    pub fn max_normal_stiffness(&self, shapes: &crate::CellShapes) -> f64 {
        let r = (0..shapes.len())
            .map(|c| shapes.equivalent_radius(c))
            .fold(0.0, f64::max);
        self.normal_stiffness(r, r)
    }

    /// `k_t = tangential_ratio k_n` (N/m).
    #[inline]
    pub fn tangential_stiffness(&self, r_i: f64, r_j: f64) -> f64 {
        self.tangential_ratio * self.normal_stiffness(r_i, r_j)
    }

    /// Whether the law has a tangential response (`friction > 0` and
    /// `tangential_ratio > 0`).
    #[inline]
    pub fn has_friction(&self) -> bool {
        self.friction > 0.0 && self.tangential_ratio > 0.0
    }
}

/// The result of one Coulomb update of a tangential spring ([`coulomb`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoulombStep {
    /// The spring's elastic tangential displacement after the update (m); the
    /// tangential force on the second body is `-k_t spring`.
    pub spring: DVec3,
    /// Slip of this update (m, >= 0): `|trial| - |spring|`.
    pub slip: f64,
    /// Friction work of this update (J, >= 0): `limit x slip`.
    pub work: f64,
    /// Whether the spring was capped at the Coulomb limit.
    pub slipping: bool,
}

/// One update of an elastic-slip (spring-slider) Coulomb element.
///
/// `trial` is the spring's previous elastic displacement (transported to the
/// current tangent plane, [`transport_spring`]) plus the tangential relative
/// displacement of this step; `k_t` its stiffness and `limit = mu F_n` the
/// Coulomb limit (N). Stick when `k_t |trial| <= limit` (the spring takes the
/// trial value, no work); otherwise slip: the spring is reset to the Coulomb
/// limit along the trial direction, `|spring| = limit / k_t`, the slip is
/// `|trial| - |spring|` and the friction work `limit x slip`, exactly the work
/// of a Coulomb slider that moves by the slip at a force `limit`. The elastic
/// energy `k_t |spring|^2 / 2` is what remains stored.
///
/// Usable alone, e.g. for the crack-lip friction of a closed bond.
#[inline]
pub fn coulomb(trial: DVec3, k_t: f64, limit: f64) -> CoulombStep {
    let t = trial.length();
    if k_t * t <= limit {
        return CoulombStep {
            spring: trial,
            slip: 0.0,
            work: 0.0,
            slipping: false,
        };
    }
    // Slip (t > 0 here since limit >= 0).
    let s = if k_t > 0.0 { limit / k_t } else { 0.0 };
    let slip = t - s;
    CoulombStep {
        spring: trial * (s / t),
        slip,
        work: limit * slip,
        slipping: true,
    }
}

/// Carries a tangential spring stored in the two bodies' frames to the current
/// contact: the mean of its two world images `(R_i s_i + R_j s_j) / 2`
/// (follows the pair's rigid rotation, spin about the normal included),
/// projected onto the plane normal to the current unit `normal` and rescaled
/// to the stored length (the mean of `|s_i|` and `|s_j|`), so the transport
/// neither creates nor destroys elastic energy. Zero if the projection vanishes.
#[inline]
pub fn transport_spring(
    spring_i: DVec3,
    spring_j: DVec3,
    rot_i: &DMat3,
    rot_j: &DMat3,
    normal: DVec3,
) -> DVec3 {
    let length = 0.5 * (spring_i.length() + spring_j.length());
    if length == 0.0 {
        return DVec3::ZERO;
    }
    let s = 0.5 * (*rot_i * spring_i + *rot_j * spring_j);
    let p = s - s.dot(normal) * normal;
    let lp = p.length();
    if lp > 0.0 {
        p * (length / lp)
    } else {
        DVec3::ZERO
    }
}
