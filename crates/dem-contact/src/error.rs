//! Errors of the crate.

use std::fmt;

/// What went wrong building shapes or checking parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum ContactError {
    /// A cell's vertex set does not make a convex polyhedron.
    Shape {
        /// Cell (element) index.
        cell: usize,
        /// Why.
        reason: String,
    },
    /// A parameter of the contact law or the broad phase is out of range.
    Parameter {
        /// The parameter's name.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// Inconsistent inputs (array lengths, offsets).
    Input(String),
}

impl fmt::Display for ContactError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ContactError::Shape { cell, reason } => write!(f, "cell {cell}: {reason}"),
            ContactError::Parameter { name, reason } => write!(f, "{name}: {reason}"),
            ContactError::Input(reason) => f.write_str(reason),
        }
    }
}

impl std::error::Error for ContactError {}
