//! Integration tests of `dem-beam`.
//! One binary, a module per file: why, in ARCHITECTURE.md ("The crates").

mod common;

mod closed_forms;
mod consistency;
mod invariance;
mod lanes;
