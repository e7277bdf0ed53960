//! SanitizerCoverage's counter registry, for the fuzz harness (tests/fuzz, `scripts/fuzz.sh`).
//!
//! A build with `-C passes=sancov-module … -sanitizer-coverage-inline-8bit-counters` gives every
//! module a counter array and a constructor that calls `__sanitizer_cov_8bit_counters_init`
//! before main. The function must be defined in every binary such a build links (the CLI as well
//! as the harness), so it lives here; in a normal build nothing calls it and no region exists.
use std::sync::Mutex;

static REGIONS: Mutex<Vec<(usize, usize)>> = Mutex::new(Vec::new());

/// # Safety
/// Called by instrumented modules' constructors with a counter array that lives as long as the
/// process.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn __sanitizer_cov_8bit_counters_init(start: *mut u8, stop: *mut u8) {
    if start < stop
        && let Ok(mut r) = REGIONS.lock()
    {
        r.push((start as usize, stop as usize));
    }
}

/// The counter arrays registered so far, as (start, end) addresses; empty in a normal build.
pub fn regions() -> Vec<(usize, usize)> {
    REGIONS.lock().map(|r| r.clone()).unwrap_or_default()
}
