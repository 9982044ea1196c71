//! `dem-run`: the command-line driver.
fn main() {}
