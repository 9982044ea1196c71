//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::process::Command;

/// Whether external tools are required (`DEM_REQUIRE_EXTERNAL=1`, as in CI).
pub fn external_required() -> bool {
    std::env::var("DEM_REQUIRE_EXTERNAL").is_ok_and(|v| v == "1")
}

/// Whether `cmd args` runs; if not, prints a SKIP line, or panics when
/// external tools are required.
pub fn have_tool(what: &str, cmd: &str, args: &[&str]) -> bool {
    let ok = Command::new(cmd)
        .args(args)
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        assert!(
            !external_required(),
            "{what} is required (DEM_REQUIRE_EXTERNAL=1) but `{cmd}` is not usable"
        );
        println!(
            "SKIP: {what} not available (`{cmd}`); set DEM_REQUIRE_EXTERNAL=1 to make this a failure"
        );
    }
    ok
}

/// Runs `f` in a rayon pool of `n` threads.
pub fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .expect("thread pool")
        .install(f)
}
