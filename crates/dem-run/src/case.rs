//! The case file: one JSON object with the specimen, the material, the models,
//! the solver settings, the loading path and the outputs.
//!
//! Parsing refuses unknown fields and reports the JSON path of the first
//! syntax or type error; [`Case::validate`] then reports every physical
//! problem, each with its path. `docs/cases.md` documents the format and
//! `dem-run schema` prints its JSON Schema.

use std::path::{Path, PathBuf};

use dem_geometry::{InputError, SpecimenSpec};
use dem_solver::config::{LoadingSpec, MaterialSpec, ModelSpec, SolverSpec};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A case: what to simulate and what to write.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Free text shown in the outputs.
    #[serde(default)]
    pub title: String,
    /// The specimen to prepare (domain, packing, element sets).
    pub specimen: SpecimenSpec,
    /// A prepared specimen to reuse, relative to the case file: loaded when it
    /// exists (and refused unless it was prepared from `specimen`), written
    /// after preparation otherwise.
    #[serde(default)]
    pub specimen_file: Option<PathBuf>,
    /// Lattice material.
    pub material: MaterialSpec,
    /// Models of the scene: damage, closure, prestress (absent = off).
    #[serde(default)]
    pub model: ModelSpec,
    /// Numerical settings.
    #[serde(default)]
    pub solver: SolverSpec,
    /// The loading path.
    pub loading: LoadingSpec,
    /// What to write.
    #[serde(default)]
    pub output: OutputSpec,
}

/// Outputs of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// A row of `series.csv` each time the gauge strain moves by this much.
    #[serde(default = "default_strain_increment")]
    pub strain_increment: f64,
    /// And at least every this many steps.
    #[serde(default = "default_max_steps")]
    pub max_steps_between_rows: u64,
    /// VTK time series (`.vtu` + `.pvd`); absent: none.
    #[serde(default)]
    pub vtk: Option<VtkSpec>,
    /// Write `stress_strain.png` and `.svg`.
    #[serde(default = "yes")]
    pub plot: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            strain_increment: default_strain_increment(),
            max_steps_between_rows: default_max_steps(),
            vtk: None,
            plot: true,
        }
    }
}

/// VTK time series.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VtkSpec {
    /// A frame every this many rows of `series.csv` (and the last state).
    pub every_rows: u64,
}

fn default_strain_increment() -> f64 {
    2e-6
}

fn default_max_steps() -> u64 {
    5000
}

fn yes() -> bool {
    true
}

/// A serde_path_to_error path as shown to the user: the root is `(case)`,
/// and an empty key (`{"": ...}`) is shown as `""` rather than vanishing.
fn display_path(path: &str) -> String {
    if path.is_empty() || path == "." {
        return "(case)".into();
    }
    let mut out = String::with_capacity(path.len() + 2);
    let mut prev_dot = true;
    for c in path.chars() {
        if c == '.' && prev_dot {
            out.push_str("\"\"");
        }
        prev_dot = c == '.';
        out.push(c);
    }
    if prev_dot {
        out.push_str("\"\"");
    }
    out
}

/// Why a case could not be used.
#[derive(Debug)]
pub enum CaseError {
    /// The file could not be read.
    Io(PathBuf, std::io::Error),
    /// Syntax, type, or unknown / missing field, at a JSON path.
    Parse(InputError),
    /// Physical validation failed.
    Invalid(Vec<InputError>),
}

impl std::fmt::Display for CaseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CaseError::Io(p, e) => write!(f, "cannot read {}: {e}", p.display()),
            CaseError::Parse(e) => write!(f, "{e}"),
            CaseError::Invalid(v) => {
                for (k, e) in v.iter().enumerate() {
                    if k > 0 {
                        writeln!(f)?;
                    }
                    write!(f, "{e}")?;
                }
                Ok(())
            }
        }
    }
}

impl Case {
    /// Parses a case from JSON text. Errors carry the JSON path.
    pub fn parse(text: &str) -> Result<Case, CaseError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let case: Case = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
            let path = display_path(&e.path().to_string());
            CaseError::Parse(InputError {
                path,
                reason: e.into_inner().to_string(),
            })
        })?;
        // Nothing but whitespace may follow the case object.
        de.end().map_err(|e| {
            CaseError::Parse(InputError {
                path: "(case)".into(),
                reason: e.to_string(),
            })
        })?;
        Ok(case)
    }

    /// Reads, parses and validates a case file.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let text =
            std::fs::read_to_string(path).map_err(|e| CaseError::Io(path.to_path_buf(), e))?;
        let case = Case::parse(&text)?;
        let errors = case.validate();
        if errors.is_empty() {
            Ok(case)
        } else {
            Err(CaseError::Invalid(errors))
        }
    }

    /// Every physical problem of the case, each with its JSON path.
    pub fn validate(&self) -> Vec<InputError> {
        let mut e = self.specimen.validate("specimen");
        e.extend(self.material.validate("material"));
        e.extend(self.model.validate("model"));
        e.extend(self.solver.validate("solver"));
        e.extend(self.loading.validate("loading"));
        if self.specimen.edits.short_bonds.is_some() && self.model.contact.is_some() {
            // The moved element's sphere overlaps its partner's unbonded
            // neighbours: the contacts would start loaded.
            e.push(InputError {
                path: "specimen.edits.short_bonds".into(),
                reason: "a shortened bond's moved element overlaps its partner's neighbours, which are not bonded to it: with model.contact the contacts would start prestressed".into(),
            });
        }
        if !(self.output.strain_increment.is_finite() && self.output.strain_increment > 0.0) {
            e.push(InputError {
                path: "output.strain_increment".into(),
                reason: format!(
                    "must be a finite number > 0, got {}",
                    self.output.strain_increment
                ),
            });
        }
        if self.output.max_steps_between_rows == 0 {
            e.push(InputError {
                path: "output.max_steps_between_rows".into(),
                reason: "must be > 0".into(),
            });
        }
        if let Some(v) = &self.output.vtk
            && v.every_rows == 0
        {
            e.push(InputError {
                path: "output.vtk.every_rows".into(),
                reason: "must be > 0".into(),
            });
        }
        e
    }

    /// JSON Schema of the case format.
    pub fn schema() -> serde_json::Value {
        serde_json::to_value(schemars::schema_for!(Case)).expect("a schema is valid JSON")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_errors_carry_the_path() {
        let err = Case::parse(r#"{"specimen": {"domain": {"kind": "box", "size": [1, 1]}}}"#)
            .unwrap_err();
        let CaseError::Parse(e) = err else {
            panic!("expected a parse error")
        };
        assert!(e.path.starts_with("specimen.domain"), "{e}");
    }

    #[test]
    fn trailing_content_and_empty_keys_are_reported_with_a_path() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../cases/small/elastic_tension.json"
        ))
        .unwrap();
        assert!(Case::parse(&text).is_ok());
        let Err(CaseError::Parse(e)) = Case::parse(&format!("{text} }}")) else {
            panic!("trailing characters accepted")
        };
        assert_eq!(e.path, "(case)");
        assert!(e.reason.contains("trailing"), "{e}");
        for (json, path) in [
            (r#"{"": null}"#, "(case)"),
            (r#"{"material": {"": 1}}"#, r#"material."""#),
        ] {
            let Err(CaseError::Parse(e)) = Case::parse(json) else {
                panic!("{json} accepted")
            };
            assert!(!e.path.is_empty() && !e.path.ends_with('.'), "{json}: {e}");
            assert_eq!(e.path, path, "{json}: {e}");
        }
    }

    #[test]
    fn schema_names_the_sections() {
        let s = Case::schema().to_string();
        for k in ["specimen", "material", "loading", "strain_rate"] {
            assert!(s.contains(k), "{k}");
        }
    }
}
