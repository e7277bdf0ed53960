//! Fuzzing every parser a user or a file feeds (see docs and `scripts/fuzz.sh`).
//!
//! The test suite runs each target for SAFETHROW_FUZZ_SECONDS (default 5) after replaying the
//! committed regressions; `scripts/fuzz.sh MINUTES` runs the same campaigns long on a build with
//! coverage counters. Environment: SAFETHROW_FUZZ_SECONDS (per target), SAFETHROW_FUZZ_TARGETS
//! (comma-separated names), SAFETHROW_FUZZ_SEED, SAFETHROW_FUZZ_OUT (where findings are written,
//! default target/fuzz-findings), SAFETHROW_FUZZ_REPORT (a file the per-target lines go to),
//! SAFETHROW_FUZZ_CORPUS_OUT (where a target that found something leaves its corpus, to be
//! committed under tests/fuzz/corpus/<target>/, which later campaigns start from).
mod driver;
mod targets;

use driver::{Counting, Limits, campaign, run_one, start_watchdog};
use std::path::{Path, PathBuf};
use std::time::Duration;

#[global_allocator]
static ALLOC: Counting = Counting;

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// Committed inputs that once broke a parser: tests/fuzz/regressions/<target>/<anything>.
fn regressions(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new("tests/fuzz/regressions").join(target);
    let mut out: Vec<(PathBuf, Vec<u8>)> =
        std::fs::read_dir(&dir).map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()).unwrap_or_default();
    out.sort();
    out
}

#[test]
fn every_parser_ends_in_a_value_or_a_one_line_error() {
    let scratch = std::env::temp_dir().join(format!("safethrow-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    let findings_dir = PathBuf::from(std::env::var("SAFETHROW_FUZZ_OUT").unwrap_or_else(|_| "target/fuzz-findings".into()));
    start_watchdog(findings_dir.clone(), Duration::from_secs(30));
    let seconds: f64 = env_or("SAFETHROW_FUZZ_SECONDS", 5.0);
    let seed: u64 = env_or("SAFETHROW_FUZZ_SEED", 1);
    let only: Option<Vec<String>> = std::env::var("SAFETHROW_FUZZ_TARGETS").ok().map(|v| v.split(',').map(str::to_string).collect());
    let limits = Limits::default();
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    for t in targets::all(&scratch) {
        if only.as_ref().is_some_and(|o| !o.iter().any(|n| n == t.name)) {
            continue;
        }
        for (path, input) in regressions(t.name) {
            if let Some(f) = run_one(&*t.parse, &input, limits) {
                failures.push(format!("{}: regression {} fails again: {f:?}", t.name, path.display()));
            }
        }
        let report = campaign(t.name, &*t.parse, t.seeds, Duration::from_secs_f64(seconds), limits, seed);
        println!("{}", report.line());
        lines.push(report.line());
        if let (Ok(dir), false) = (std::env::var("SAFETHROW_FUZZ_CORPUS_OUT"), report.findings.is_empty()) {
            let dir = Path::new(&dir).join(t.name);
            std::fs::create_dir_all(&dir).unwrap();
            for (i, input) in report.inputs.iter().enumerate() {
                std::fs::write(dir.join(format!("{i:05}")), input).unwrap();
            }
        }
        for (i, (f, input)) in report.findings.iter().enumerate() {
            std::fs::create_dir_all(findings_dir.join(t.name)).unwrap();
            let path = findings_dir.join(t.name).join(format!("{}-{i}.bin", f.kind()));
            std::fs::write(&path, input).unwrap();
            failures.push(format!("{}: {f:?} (input in {})", t.name, path.display()));
        }
    }
    if let Ok(path) = std::env::var("SAFETHROW_FUZZ_REPORT") {
        std::fs::write(path, lines.join("\n") + "\n").unwrap();
    }
    let _ = std::fs::remove_dir_all(&scratch);
    assert!(failures.is_empty(), "fuzzing found:\n{}", failures.join("\n"));
}
