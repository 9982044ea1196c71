//! Integration tests of `dem-contact`.
//!
//! One test binary for all of them, a module per file: with the release
//! profile's thin LTO every test binary took 8-35 s to build and link
//! (`cargo test --workspace --release --no-run --timings`), and CI builds
//! them all (`.ci/run`).

mod common;

mod broad;
mod contact;
mod manifold;
mod serde;
