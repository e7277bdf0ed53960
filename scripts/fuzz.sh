#!/usr/bin/env bash
# The long fuzzing run: every parser's campaign for MINUTES (per parser), on a build whose code
# carries SanitizerCoverage's 8-bit counters, so inputs that reach new code join the corpus
# (stable Rust: `-C passes=sancov-module`; the harness is tests/fuzz/, see docs/reliability.md).
#   bash scripts/fuzz.sh MINUTES [TARGET,TARGET…] [SEED]
# Writes the per-parser report to results/fuzz/report.txt (or $SAFETHROW_FUZZ_REPORT: inputs run,
# corpus, counters reached, findings), any finding's input under target/fuzz-findings/<target>/
# and the corpus of a target that found something under target/fuzz-corpus/<target>/; exits
# non-zero if anything was found.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
minutes="${1:?usage: scripts/fuzz.sh MINUTES [TARGETS] [SEED]}"
case "$minutes" in ''|*[!0-9.]*) echo "scripts/fuzz.sh: MINUTES must be a number, got '$minutes'" >&2; exit 2;; esac
host="$(rustc -vV | sed -n 's/^host: //p')"
# --target keeps the flags off build scripts and proc macros (they would need the counters'
# init function too); a separate target folder keeps the normal build warm.
export CARGO_TARGET_DIR="$root/target/fuzz-build"
export RUSTFLAGS="-C passes=sancov-module -C llvm-args=-sanitizer-coverage-level=3 -C llvm-args=-sanitizer-coverage-inline-8bit-counters"
cargo test --release --target "$host" --test fuzz --no-run
mkdir -p results/fuzz
export SAFETHROW_FUZZ_SECONDS="$(awk -v m="$minutes" 'BEGIN { print m * 60 }')"
export SAFETHROW_FUZZ_REPORT="${SAFETHROW_FUZZ_REPORT:-$root/results/fuzz/report.txt}"
export SAFETHROW_FUZZ_OUT="$root/target/fuzz-findings"
export SAFETHROW_FUZZ_CORPUS_OUT="$root/target/fuzz-corpus"
if [ -n "${2:-}" ]; then export SAFETHROW_FUZZ_TARGETS="$2"; fi
if [ -n "${3:-}" ]; then export SAFETHROW_FUZZ_SEED="$3"; fi
cargo test --release --target "$host" --test fuzz -- --nocapture
