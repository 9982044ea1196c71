//! Errors of invalid law parameters.

use std::fmt;

use crate::law::{ENERGY_MARGIN, MAX_PARAMETER, MIN_PARAMETER};

/// Invalid parameters of a [`MixedModeLaw`](crate::MixedModeLaw) or of a bond's
/// material or geometry, with the parameter's name and value(s).
///
/// Every constructor of this crate returns this instead of panicking, so a bad
/// case file is reported with its numbers rather than turning into NaN later.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LawError {
    /// A parameter is NaN or infinite.
    NonFinite {
        /// Parameter name, in the paper's vocabulary (`K_I`, `delta_eII`, `L0`...).
        param: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A parameter that must be strictly positive is not.
    NotPositive {
        /// Parameter name.
        param: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A law parameter lies outside [`MIN_PARAMETER`](crate::MIN_PARAMETER),
    /// [`MAX_PARAMETER`](crate::MAX_PARAMETER): the bound that keeps every
    /// intermediate of the mixed law finite and normal (no overflow, no 0/0).
    OutOfRange {
        /// Parameter name.
        param: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A pure mode stores more elastic energy at onset than it may dissipate
    /// (eq. 2 needs `2 G > K delta_e^2`, else the softening rate is infinite
    /// or negative).
    EnergyBelowElastic {
        /// `"I*"` or `"II*"`.
        mode: &'static str,
        /// `G` of the mode [J/m^2].
        fracture_energy: f64,
        /// `K delta_e^2 / 2` of the mode [J/m^2].
        elastic_energy: f64,
    },
    /// Both pure modes are valid but a mixture is not: `2 G_m <= K_m delta_em^2`
    /// at the mixity `beta` (eq. 2 with eq. 7).
    MixtureBelowElastic {
        /// The worst mixity `beta = delta_II / delta_I`.
        beta: f64,
        /// `G_m` at that mixity [J/m^2].
        g_m: f64,
        /// `K_m delta_em^2 / 2` at that mixity [J/m^2].
        elastic_energy: f64,
    },
}

impl fmt::Display for LawError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonFinite { param, value } => {
                write!(f, "parameter {param} = {value} is not finite")
            }
            Self::NotPositive { param, value } => {
                write!(f, "parameter {param} = {value} must be strictly positive")
            }
            Self::OutOfRange { param, value } => write!(
                f,
                "parameter {param} = {value} is outside the supported range \
                 [{MIN_PARAMETER:e}, {MAX_PARAMETER:e}]"
            ),
            Self::EnergyBelowElastic {
                mode,
                fracture_energy,
                elastic_energy,
            } => write!(
                f,
                "mode {mode}: fracture energy G = {fracture_energy} J/m^2 does not exceed the \
                 elastic energy K delta_e^2 / 2 = {elastic_energy} J/m^2 \
                 (eq. 2 needs 2 G > K delta_e^2, relative margin {ENERGY_MARGIN:e})"
            ),
            Self::MixtureBelowElastic {
                beta,
                g_m,
                elastic_energy,
            } => write!(
                f,
                "mixed mode at beta = {beta}: G_m = {g_m} J/m^2 does not exceed the elastic \
                 energy K_m delta_em^2 / 2 = {elastic_energy} J/m^2 although both pure modes \
                 are valid (eq. 2 and 7 need 2 G_m > K_m delta_em^2 at every mixity, \
                 relative margin {ENERGY_MARGIN:e})"
            ),
        }
    }
}

impl std::error::Error for LawError {}
