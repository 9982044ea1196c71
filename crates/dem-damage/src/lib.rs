//! Mixed-mode exponential cohesive damage law of the Damaging Beam Model.
#![deny(missing_docs)]
