//! Integration tests of `dem-closure`.
//! One binary, a module per file: why, in ARCHITECTURE.md ("The crates").

mod closure;
