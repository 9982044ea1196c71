//! Placeholder until the fuzz_case tests land.
