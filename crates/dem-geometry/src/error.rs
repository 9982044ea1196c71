//! Errors: [`InputError`] (one validation problem of an input, the workspace's
//! single input-error type) and [`GeometryError`] (everything that can go wrong
//! while preparing, saving or loading a specimen).

use std::fmt;
use std::path::PathBuf;

/// One validation error of an input, with its JSON path (e.g.
/// `"specimen.domain.notch_depth"`) and the reason.
///
/// The workspace's single input-error type: the solver and `dem-run` reuse it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct InputError {
    /// JSON path of the offending value, e.g. `"specimen.packing.elements"`.
    pub path: String,
    /// What is wrong with it, in words, with the numbers.
    pub reason: String,
}

impl InputError {
    /// An error at `path` with `reason`.
    pub fn new(path: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.reason)
    }
}

impl std::error::Error for InputError {}

/// Joins a JSON path prefix and a field name (`""` + `"a"` = `"a"`, `"s"` + `"a"` = `"s.a"`).
pub(crate) fn join_path(prefix: &str, field: &str) -> String {
    if prefix.is_empty() {
        field.to_string()
    } else {
        format!("{prefix}.{field}")
    }
}

/// Everything that can go wrong while preparing, saving or loading a specimen.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    /// The specimen description did not validate (every problem listed).
    #[error("invalid specimen description: {}", join_errors(.0))]
    Invalid(Vec<InputError>),
    /// The packer could not reach the requested state.
    #[error("packing failed: {0}")]
    Packing(String),
    /// A contact pair of the packing shares no facet of the radical tessellation
    /// (docs/model.md section 1: fail loudly).
    #[error(
        "bond between spheres {i} and {j} has no shared facet in the radical Voronoi tessellation (docs/model.md section 1)"
    )]
    MissingFacet {
        /// First sphere (packing index).
        i: usize,
        /// Second sphere (packing index).
        j: usize,
    },
    /// A cell of the tessellation came out empty or degenerate.
    #[error("Voronoi cell of sphere {id} is {reason}")]
    DegenerateCell {
        /// Sphere (packing index).
        id: usize,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A specimen file is not a valid specimen file of this version.
    #[error("{}: {reason}", .path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// Why it was refused.
        reason: String,
    },
}

fn join_errors(errors: &[InputError]) -> String {
    errors
        .iter()
        .map(|e| e.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}

impl GeometryError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn format(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Self::Format {
            path: path.into(),
            reason: reason.into(),
        }
    }
}
