//! Integration tests of `dem-damage`.
//! One binary, a module per file: why, in ARCHITECTURE.md ("The crates").

mod common;

mod energy;
mod lanes;
mod limits;
mod material;
mod onset;
mod props;
mod serde;
mod validation;
