//! Skipping a test that needs what this machine lacks (software Vulkan, PocketSphinx and its
//! model, espeak-ng): under CI it fails instead, saying what is missing and how to get it.

use std::io::Write as _;

/// Reports the running test as skipped because `missing`. Under CI (`CI` set) it panics with
/// that reason: CI installs everything, so there a skip would be a test passing on nothing.
/// Elsewhere it prints the reason and appends it to the file `DYNAFEX_SKIP_LOG` names, which
/// `scripts/test` counts.
#[doc(hidden)]
pub fn skip(missing: &str) {
    assert!(std::env::var_os("CI").is_none(), "{missing} (scripts/test installs it)");
    let test = std::thread::current().name().unwrap_or("a test").to_string();
    eprintln!("skipped: {test}: {missing}");
    if let Some(log) = std::env::var_os("DYNAFEX_SKIP_LOG")
        && let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(log)
    {
        let _ = writeln!(f, "{test}: {missing}");
    }
}
