//! Integration tests of the whole pipeline (the `dem-run` library and binary).
//! One binary, a module per file: why, in ARCHITECTURE.md ("The crates").
//!
//! The case fuzzer is a binary of its own (`fuzz_case.rs`), which CI runs
//! once more for longer.

mod common;

mod bad_cases;
mod calibration;
mod checkpoint;
mod cli;
mod contact;
mod fresh_state;
mod pipeline;
mod prestress;
mod scenes;
mod shapes;
mod warnings;
