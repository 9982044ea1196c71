//! Integration tests of the whole pipeline (the `dem-run` library and binary).
//!
//! One test binary for all of them, a module per file: with the release
//! profile's thin LTO every test binary took 8-35 s to build and link
//! (`cargo test --workspace --release --no-run --timings`), and CI builds
//! them all (`.ci/run`).
//!
//! The case fuzzer is a binary of its own (`fuzz_case.rs`), which CI runs
//! once more for longer.

mod common;

mod bad_cases;
mod checkpoint;
mod cli;
mod contact;
mod pipeline;
