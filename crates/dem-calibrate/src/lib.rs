//! Calibration of the Damaging Beam Model from a material's own properties.
//!
//! A user knows their material by its Young modulus, Poisson ratio,
//! tensile strength, fracture energy and compressive strength; a case needs
//! the lattice's `E_mu`, `nu_mu`, `r_mu` and the law's `eps_eI`, `G_fI`,
//! `alpha`. This crate holds what turns the first into the second at one
//! element size (docs/model.md section 9):
//!
//! * [`targets`]: the material file ([`MaterialTargets`]), its checks, and
//!   the goals;
//! * [`maps`]: the shipped maps of what the lattice reaches (Poisson ratio
//!   against `r_mu`, `f_c/f_t` against `alpha`), which refuse unreachable
//!   targets before any run and give the search its starting point;
//! * [`specimens`]: the four calibration tests, sized in element sizes;
//! * [`search`]: the search over a [`search::Probe`] that runs them (the
//!   `dem-run` library runs them in `dem-run calibrate`; the validation's
//!   xtask runs its elastic calibration through [`search::elastic_search`]);
//! * [`file`]: the calibration file and its cache key.
//!
//! It runs nothing itself: a probe does, so the search is tested here on
//! synthetic materials.
#![deny(missing_docs)]

pub mod file;
pub mod maps;
pub mod search;
pub mod specimens;
pub mod targets;

pub use file::{Calibration, MODEL_VERSION};
pub use search::{Failure, Probe, calibrate};
pub use targets::{MaterialTargets, Properties, PropertyErrors};

use dem_solver::config::MaterialSpec;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// What a calibration finds: the lattice's and the law's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Parameters {
    /// `material.e_mu` (Pa).
    pub e_mu: f64,
    /// `material.nu_mu`.
    pub nu_mu: f64,
    /// `material.r_mu`.
    pub r_mu: f64,
    /// `model.damage.eps_ei`.
    pub eps_ei: f64,
    /// `model.damage.g_fi` (J/m^2).
    pub g_fi: f64,
    /// `model.damage.alpha`.
    pub alpha: f64,
}

impl Parameters {
    /// The case's `material` of these parameters.
    pub fn material(&self, density: f64) -> MaterialSpec {
        MaterialSpec {
            density,
            e_mu: self.e_mu,
            nu_mu: self.nu_mu,
            r_mu: self.r_mu,
            stiff_bonds: None,
        }
    }
}
