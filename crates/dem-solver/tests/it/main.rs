//! Integration tests of `dem-solver`.
//! One binary, a module per file: why, in ARCHITECTURE.md ("The crates").

mod dynamics;
mod prestress;
mod stability_options;
