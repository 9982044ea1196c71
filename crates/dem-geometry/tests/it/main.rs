//! Integration tests of `dem-geometry`.
//! One binary, a module per file: why, in ARCHITECTURE.md ("The crates").

mod common;

mod edits;
mod packing;
mod shapes;
mod specimen;
mod tessellation;
