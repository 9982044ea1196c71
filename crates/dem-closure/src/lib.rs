//! Crack closure and prestress.
#![deny(missing_docs)]
