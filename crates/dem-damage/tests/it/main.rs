//! Integration tests of `dem-damage`.
//!
//! One test binary for all of them, a module per file: with the release
//! profile's thin LTO every test binary took 8-35 s to build and link
//! (`cargo test --workspace --release --no-run --timings`), and CI builds
//! them all (`.ci/run`).

mod common;

mod energy;
mod lanes;
mod limits;
mod material;
mod onset;
mod props;
mod serde;
mod validation;
