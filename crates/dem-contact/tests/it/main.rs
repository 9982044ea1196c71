//! Integration tests of `dem-contact`.
//! One binary, a module per file: why, in ARCHITECTURE.md ("The crates").

mod common;

mod broad;
mod contact;
mod manifold;
mod serde;
