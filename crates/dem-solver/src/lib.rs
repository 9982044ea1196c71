//! Solver of the Damaging Beam Model.
#![deny(missing_docs)]
