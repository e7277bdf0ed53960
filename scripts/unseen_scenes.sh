#!/usr/bin/env bash
# Unseen obstacle counts and sizes (issue 10, §5): a PFR policy trained on 0–5 obstacles of one
# size, thrown at every count the scene sampler can place (up to its 8 slots) and at obstacles
# 0.5–1.5x that size; an EPR policy beside it at its own count only (its input has one slot per
# trained obstacle, so another count cannot be read; larger obstacles it is simply not told of).
# First `safethrow scenes` measures, per size, which counts place at all and which only by
# redrawing the basket (those scenes leave the basket distribution the policy trained on; the
# summary marks them). 500 test scenes from seed 700,000,000 per cell: at scale 1 and counts 0–5
# the cells are Table I's own. Writes results/unseen/: capacity_<scale>.json, <policy>_scale<scale>.csv,
# unseen.csv (tidy) and summary.md.
#
#   bash scripts/unseen_scenes.sh [PFR_RUN [EPR_RUN]]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
st=./target/release/safethrow
pfr=${1:-results/sweeps/table1/sac-pfr15-kmixed-milk-s0}
epr=${2:-results/sweeps/table1/sac-epr-k3-milk-s0}
out=results/unseen
mkdir -p "$out"
scales=(0.5 0.75 1 1.25 1.5)
epr_count=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["train"]["obstacles"])' "$epr/config.json")
for s in "${scales[@]}"; do
  cap=$out/capacity_$s.json
  [ -s "$cap" ] || $st --config "$pfr/config.json" scenes --scenes 1000 --obstacle-scale "$s" --json > "$cap"
  # Every count the sampler placed in all 1000 scenes (an evaluation stops at a scene it cannot place).
  counts=$(python3 -c 'import json,sys; print(",".join(str(r["obstacles"]) for r in json.load(open(sys.argv[1]))["counts"] if r["failed"] == 0))' "$cap")
  if [ ! -s "$out/pfr_scale$s.csv" ]; then
    echo "[$(date -u +%H:%M:%S)] PFR, obstacles x$s, counts $counts"
    $st eval --run "$pfr" --obstacles "$counts" --obstacle-scale "$s" --episodes 500 --seed 700000000 --csv "$out/pfr_scale$s.csv" > /dev/null
  fi
  if [[ ",$counts," == *",$epr_count,"* ]] && [ ! -s "$out/epr_scale$s.csv" ]; then
    echo "[$(date -u +%H:%M:%S)] EPR, obstacles x$s, count $epr_count"
    $st eval --run "$epr" --obstacles "$epr_count" --obstacle-scale "$s" --episodes 500 --seed 700000000 --csv "$out/epr_scale$s.csv" > /dev/null
  fi
  # How many of these scenes any safe throw solves at all (the CEM oracle, milk, first 100 test
  # scenes at 3 obstacles): larger obstacles block more arcs, whatever the policy reads.
  if [[ ",$counts," == *",3,"* ]] && [ ! -s "$out/oracle_scale${s}_k3.json" ]; then
    echo "$(python3 -c 'import json,sys; print(json.dumps({"scene": {"obstacle_half_size": [0.2 * float(sys.argv[1]), 0.2 * float(sys.argv[1]), 0.35 * float(sys.argv[1])]}}))' "$s")" > "$out/.scale.json"
    echo "[$(date -u +%H:%M:%S)] oracle, obstacles x$s, 3 obstacles"
    $st --config "$out/.scale.json" oracle --obstacles 3 --episodes 100 --seed 700000000 --budget 200 --json > "$out/oracle_scale${s}_k3.json"
    rm -f "$out/.scale.json"
  fi
done
python3 - "$out" "$pfr" "$epr" "$epr_count" <<'PY'
import csv, json, sys, pathlib
out, pfr, epr, epr_count = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4])
scales = ["0.5", "0.75", "1", "1.25", "1.5"]
cap = {s: {r["obstacles"]: r for r in json.load(open(out / f"capacity_{s}.json"))["counts"]} for s in scales}
rows = []
for policy in ["pfr", "epr"]:
    for s in scales:
        f = out / f"{policy}_scale{s}.csv"
        if not f.exists():
            continue
        for r in csv.DictReader(open(f)):
            k = int(r["obstacles"])
            rows.append({"policy": policy, "obstacle_scale": s, "obstacles": k, "object": r["object"],
                         "episodes": r["episodes"], "success": r["success_rate"], "ci95_lo": r["ci95_lo"], "ci95_hi": r["ci95_hi"],
                         "collision": r["collision_rate"], "basket_redrawn_share": f'{cap[s][k]["basket_redrawn_share"]:.3f}',
                         "seen_in_training": s == "1" and (k <= 5 if policy == "pfr" else k == epr_count)})
with open(out / "unseen.csv", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]))
    w.writeheader(); w.writerows(rows)
objects = ["milk", "banana", "coke_can", "sneaker"]
def cell(policy, s, k, obj):
    m = [r for r in rows if r["policy"] == policy and r["obstacle_scale"] == s and r["obstacles"] == k and r["object"] == obj]
    if not m:
        return "—"
    mark = "†" if float(m[0]["basket_redrawn_share"]) > 0.01 else ""
    return f'{float(m[0]["success"]):.3f}{mark}'
lines = [f"# Unseen obstacle counts and sizes", "",
         f"PFR: `{pfr}` (trained on milk, 0–5 obstacles of half-size 0.2 × 0.2 × 0.35 m, mixed). EPR: `{epr}` (trained at {epr_count} obstacles).",
         "Success on 500 test scenes per cell from seed 700,000,000 (`bash scripts/unseen_scenes.sh`). Scale multiplies every obstacle half-size, height included.",
         "— : the sampler cannot place that many obstacles of that size in every scene (`safethrow scenes --obstacle-scale S`), or the policy cannot read the count.",
         "† : placed only by drawing the basket again in more than 1 % of scenes, so the basket distribution differs from training's.", "",
         "Share of scenes that needed a basket redraw (`capacity_<scale>.json`, 1000 scenes):", "",
         "| obstacles | " + " | ".join(f"×{s}" for s in scales) + " |", "| --- |" + " --- |" * len(scales)]
for k in range(9):
    lines.append(f"| {k} | " + " | ".join(("failed " + str(cap[s][k]["failed"])) if cap[s][k]["failed"] else f'{cap[s][k]["basket_redrawn_share"]:.3f}' for s in scales) + " |")
for obj in objects:
    lines += ["", f"## {obj}", "", "| policy | obstacles | " + " | ".join(f"×{s}" for s in scales) + " |", "| --- | --- |" + " --- |" * len(scales)]
    for k in range(9):
        lines.append(f"| SAC-PFR15 | {k} | " + " | ".join(cell("pfr", s, k, obj) for s in scales) + " |")
    lines.append(f"| SAC-EPR | {epr_count} | " + " | ".join(cell("epr", s, epr_count, obj) for s in scales) + " |")
    lines.append(f"| SAC-EPR | other counts | " + " | ".join("cannot read" for _ in scales) + " |")
def solvable(s):
    f = out / f"oracle_scale{s}_k3.json"
    return f'{json.load(open(f))["solvable_fraction"]:.2f}' if f.exists() else "—"
lines += ["", "The CEM oracle's solvable share at 3 obstacles (milk, the first 100 test scenes, 200 throws a scene; a lower bound):", "",
          "| | " + " | ".join(f"×{s}" for s in scales) + " |", "| --- |" + " --- |" * len(scales),
          "| solvable | " + " | ".join(solvable(s) for s in scales) + " |"]
(out / "summary.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
