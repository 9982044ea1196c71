//! The calibration file (`dem-run calibrate --out`), what a case's
//! `material.calibrated` reads, and the key of the calibration cache.

use serde::{Deserialize, Serialize};

use crate::Parameters;
use crate::search::{Found, RunRecord};
use crate::targets::{GOALS, MaterialTargets, Properties, PropertyErrors};

/// The version of the model's response that a calibration depends on.
/// Change it whenever a default that changes the response changes (of the
/// law, the lattice, the packing, the solver or the calibration tests):
/// cached calibrations with another version are not reused. The test
/// `defaults_are_those_of_the_model_version` fails when a default of the
/// case's objects changes without it.
pub const MODEL_VERSION: &str = "dbm-1";

/// Format of the calibration file.
pub const FORMAT: u32 = 1;

/// A calibration: the targets it was made for, the parameters it found,
/// and how well they reproduce the targets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// [`FORMAT`].
    pub format: u32,
    /// [`MODEL_VERSION`] when it was made.
    pub model_version: String,
    /// The material file it was made from (targets, packing, model options).
    pub targets: MaterialTargets,
    /// What it found.
    pub parameters: Parameters,
    /// The five properties measured at `parameters` on the calibration seed.
    pub achieved: Properties,
    /// Their errors (relative; nu absolute).
    pub achieved_error: PropertyErrors,
    /// The same measured on another seed.
    pub verified: Properties,
    /// Their errors.
    pub verified_error: PropertyErrors,
    /// The verification's seed.
    pub verified_seed: u64,
    /// `achieved` within the goals and `verified` within twice them.
    pub within_goals: bool,
    /// What the calibration cannot vouch for (a verification beyond twice
    /// the goals).
    pub warnings: Vec<String>,
    /// Every run made, in order.
    pub runs: Vec<RunRecord>,
    /// Wall seconds of the whole calibration.
    pub runtime_s: f64,
}

impl Calibration {
    /// The calibration file of a search that found its parameters.
    pub fn new(targets: &MaterialTargets, found: Found, runtime_s: f64) -> Calibration {
        let target = targets.properties();
        let achieved_error = found.achieved.errors(&target);
        let verified_error = found.verified.errors(&target);
        let mut warnings = Vec::new();
        let a = achieved_error.beyond(1.0);
        if !a.is_empty() {
            warnings.push(format!("achieved beyond the goals: {}", a.join(", ")));
        }
        let v = verified_error.beyond(2.0);
        if !v.is_empty() {
            warnings.push(format!(
                "verified (seed {}) beyond twice the goals: {} (the packing's scatter at this element \
                 count; a larger packing.cube_elements narrows it)",
                found.verified_seed,
                v.join(", ")
            ));
        }
        Calibration {
            format: FORMAT,
            model_version: MODEL_VERSION.into(),
            targets: targets.clone(),
            parameters: found.parameters,
            achieved: found.achieved,
            achieved_error,
            verified: found.verified,
            verified_error,
            verified_seed: found.verified_seed,
            within_goals: warnings.is_empty(),
            warnings,
            runs: found.runs,
            runtime_s,
        }
    }

    /// Whether this calibration answers `targets` with today's model.
    pub fn answers(&self, targets: &MaterialTargets) -> bool {
        self.format == FORMAT && self.model_version == MODEL_VERSION && &self.targets == targets
    }

    /// Parses a calibration file.
    pub fn parse(text: &str) -> Result<Calibration, String> {
        serde_json::from_str(text).map_err(|e| e.to_string())
    }
}

/// The cache's key of `targets`: the model version and the material file
/// (targets, packing, model options), as canonical JSON.
pub fn cache_key(targets: &MaterialTargets) -> String {
    serde_json::to_string(&(MODEL_VERSION, FORMAT, targets)).expect("targets serialise")
}

/// The cache file's name for `targets`: `calibration-<crc32 of the key>.json`
/// (the key itself is compared whole on reading, [`Calibration::answers`]).
pub fn cache_file_name(targets: &MaterialTargets) -> String {
    format!(
        "calibration-{:08x}.json",
        crc32fast::hash(cache_key(targets).as_bytes())
    )
}

/// The errors of `GOALS` as a sentence (for messages).
pub fn goals_in_words() -> String {
    format!(
        "E {} %, nu {}, f_t {} %, G_f {} %, f_c {} %",
        100.0 * GOALS.youngs_modulus,
        GOALS.poisson_ratio,
        100.0 * GOALS.tensile_strength,
        100.0 * GOALS.fracture_energy,
        100.0 * GOALS.compressive_strength.unwrap_or(f64::NAN)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_solver::config::{ClosureSpec, DamageSpec, ModelSpec, QuasiStaticSpec, SolverSpec};

    fn material() -> MaterialTargets {
        MaterialTargets::parse(
            r#"{"youngs_modulus": 30e9, "poisson_ratio": 0.2, "tensile_strength": 3e6,
                "fracture_energy": 100, "compressive_strength": 30e6,
                "packing": {"element_size": 0.004}}"#,
        )
        .unwrap()
    }

    #[test]
    fn the_key_changes_with_what_changes_the_response() {
        let a = material();
        let mut b = a.clone();
        assert_eq!(cache_file_name(&a), cache_file_name(&b));
        b.model.closure = None;
        assert_ne!(cache_file_name(&a), cache_file_name(&b));
        let mut c = a.clone();
        c.packing.seed = 2;
        assert_ne!(cache_key(&a), cache_key(&c));
        let mut d = a.clone();
        d.tensile_strength *= 1.0 + 1e-12;
        assert_ne!(cache_key(&a), cache_key(&d));
    }

    /// The defaults a calibration depends on, as JSON: when one changes,
    /// this test fails; bump [`MODEL_VERSION`] and record the new text.
    #[test]
    fn defaults_are_those_of_the_model_version() {
        let m = material();
        let defaults = serde_json::json!({
            "targets": m,
            "damage": DamageSpec::new(1.0, 1.0, 1.0),
            "closure": ClosureSpec::default(),
            "model": ModelSpec::default(),
            "solver": SolverSpec::default(),
            "quasi_static": QuasiStaticSpec::default(),
        });
        let fingerprint = crc32fast::hash(defaults.to_string().as_bytes());
        assert_eq!(
            (MODEL_VERSION, fingerprint),
            ("dbm-1", 3578019374),
            "a default changed: bump MODEL_VERSION and record the new fingerprint ({defaults})"
        );
    }
}
