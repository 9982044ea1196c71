//! Integration tests of `dem-geometry`.
//! One binary, a module per file: why, in ARCHITECTURE.md ("The crates").

mod common;

mod clip;
mod edits;
mod packing;
mod sets;
mod shapes;
mod specimen;
mod tessellation;
