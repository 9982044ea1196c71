//! Placeholder until the bad_cases tests land.
