#!/usr/bin/env bash
# Table I's SAC-EPR rows trained with and without object randomization (issue 10, §4): the same
# cells, the same 500 test scenes per object and count, the only difference the training config's
# object_randomization section (configs/object_randomization.json). Collects both sweeps and
# writes results/randomization/: collect.csv (the randomized sweep's tidy rows) and summary.md
# (per count and object: mean success over the seeds each side has, with the failure causes that
# moved most). Run it after `sweep run configs/sweeps/table1_randomized.json` has finished cells.
#
#   bash scripts/randomization_report.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
st=./target/release/safethrow
out=results/randomization
mkdir -p "$out"
$st sweep collect configs/sweeps/table1.json --csv results/table1/collect.csv > /dev/null
$st sweep collect configs/sweeps/table1_randomized.json --csv "$out/collect.csv" > /dev/null
python3 - "$out" <<'PY'
import csv, sys, pathlib, statistics
out = pathlib.Path(sys.argv[1])
def rows(path):
    return [r for r in csv.DictReader(open(path)) if r["algorithm"] == "sac" and r["representation"] == "epr"]
plain, rand = rows("results/table1/collect.csv"), rows(out / "collect.csv")
causes = [c for c in plain[0] if c.startswith("failed_")]
def cell(rs, k, obj):
    m = [r for r in rs if r["train_obstacles"] == k and r["object"] == obj]
    if not m:
        return None
    return statistics.mean(float(r["success_rate"]) for r in m), sorted(int(r["seed"]) for r in m), {c: sum(int(r[c]) for r in m) / len(m) for c in causes}
objects = ["milk", "banana", "coke_can", "sneaker"]
lines = ["# SAC-EPR with and without training-time object randomization", "",
         "Trained on milk for 30k steps, evaluated on 500 test scenes (seed 700,000,000) per object at the training count.",
         "Without: `configs/sweeps/table1.json`; with: `configs/sweeps/table1_randomized.json` (base config `configs/object_randomization.json`:",
         "mass ×0.3–1.2, size ×0.85–1.15, centre of mass ±2 cm, sliding friction ×0.6–1.4). Mean success over the seeds listed.", "",
         "| obstacles | object | without | seeds | with | seeds | difference | failures per 500 throws that moved most |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
for k in ["0", "1", "3", "5"]:
    for obj in objects:
        a, b = cell(plain, k, obj), cell(rand, k, obj)
        if a is None or b is None:
            continue
        moved = sorted(causes, key=lambda c: -abs(b[2][c] - a[2][c]))[:2]
        change = ", ".join(f'{c.removeprefix("failed_").replace("_", " ")} {a[2][c]:.1f} → {b[2][c]:.1f}' for c in moved if b[2][c] != a[2][c]) or "none"
        lines.append(f"| {k} | {obj} | {a[0]:.3f} | {','.join(map(str, a[1]))} | {b[0]:.3f} | {','.join(map(str, b[1]))} | {b[0] - a[0]:+.3f} | {change} |")
(out / "summary.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
