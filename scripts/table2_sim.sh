#!/usr/bin/env bash
# The paper's Table II in simulation: a policy thrown with the real robot's error sources
# (configs/perturb/, levels fixed from cited sources before this ran), sneaker, 3 obstacles, 500
# scenes from a range nothing else reads (seed 600,000,000), and each source swept over levels
# around its cited value. Writes results/table2/<run>/: one grid CSV per setting and summary.md
# beside the paper's 20-trial results with their Wilson intervals (normal and 1.5x wider basket),
# levels.csv (success per source at multiples of its cited level) and levels.png drawn from it.
#
#   bash scripts/table2_sim.sh [RUN_DIR ...]   (default: results/runs/sac_epr_milk_k3)
#   PREFIX=lab_workspace- bash scripts/table2_sim.sh results/sweeps/table1_lab/sac-epr-k3-milk-s0
#     (results/table2/<PREFIX><run>/: a run of another preset beside a same-named one of the default)
# Each run is thrown on its own config's task (a preset's workspace and execution errors stay on).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
st=./target/release/safethrow
runs=("$@")
[ ${#runs[@]} -eq 0 ] && runs=(results/runs/sac_epr_milk_k3)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
settings=("none:" "camera_depth:configs/perturb/camera_depth.json" "gripper_latency:configs/perturb/gripper_latency.json" "grasp_pose:configs/perturb/grasp_pose.json" "real_robot:configs/perturb/real_robot.json" "wide_basket:configs/perturb/wide_basket.json" "real_robot_wide_basket:configs/perturb/real_robot_wide_basket.json")
for k in 0.0008 0.0032 0.0064; do
  echo "{\"perturb\": {\"depth_noise_per_m2\": $k}}" > "$tmp/depth_$k.json"
  settings+=("depth_$k:$tmp/depth_$k.json")
done
for d in 0.01 0.04 0.08; do
  echo "{\"perturb\": {\"release_delay\": $d, \"release_jitter\": 0.01}}" > "$tmp/latency_$d.json"
  settings+=("latency_$d:$tmp/latency_$d.json")
done
# Grasp pose at 0.5, 2 and 4 times the cited 2 mm / 1.5 degrees.
for g in 0.001:0.75 0.004:3 0.008:6; do
  echo "{\"perturb\": {\"grasp_shift_sd\": ${g%%:*}, \"grasp_tilt_sd_deg\": ${g#*:}}}" > "$tmp/grasp_${g%%:*}.json"
  settings+=("grasp_${g%%:*}:$tmp/grasp_${g%%:*}.json")
done
for run in "${runs[@]}"; do
  out=results/table2/${PREFIX:-}$(basename "$run")
  mkdir -p "$out"
  for s in "${settings[@]}"; do
    name=${s%%:*}; file=${s#*:}
    [ -s "$out/$name.csv" ] && continue
    extra=(); [ -n "$file" ] && extra=(--perturb "$file")
    echo "[$(date -u +%H:%M:%S)] $run: $name"
    $st eval --run "$run" --objects sneaker --obstacles 3 --episodes 500 --seed 600000000 "${extra[@]}" --csv "$out/$name.csv" > /dev/null
  done
  python3 - "$out" <<'PY'
import csv, math, sys, pathlib
out = pathlib.Path(sys.argv[1])
def wilson(k, n, z=1.96):
    p = k / n; d = 1 + z * z / n; c = (p + z * z / (2 * n)) / d; h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h
rows = []
for f in sorted(p for p in out.glob("*.csv") if p.stem != "levels"):
    r = next(csv.DictReader(open(f)))
    rows.append((f.stem, float(r["success_rate"]), float(r["ci95_lo"]), float(r["ci95_hi"]), float(r["collision_rate"])))
order = ["none", "camera_depth", "gripper_latency", "grasp_pose", "real_robot", "wide_basket", "real_robot_wide_basket"]
rows.sort(key=lambda r: (order.index(r[0]) if r[0] in order else 10, r[0]))
lines = [f"# {out.name}: sneaker, 3 obstacles, 500 scenes from seed 600000000", "",
         "| setting | success | 95 % interval | collision |", "| --- | --- | --- | --- |"]
lines += [f"| {n} | {s:.3f} | [{lo:.3f}, {hi:.3f}] | {c:.3f} |" for n, s, lo, hi, c in rows]
lines += ["", "The paper's Table II (real robot, sneaker, 3 obstacles, 20 trials each; Wilson 95 % intervals):", "",
          "| basket | SAC-EPR | SAC-PFR |", "| --- | --- | --- |"]
for basket, e, p in [("normal", 12, 14), ("1.5x wider", 14, 18)]:
    (a, b), (c, d) = wilson(e, 20), wilson(p, 20)
    lines.append(f"| {basket} | {e}/20 [{a:.2f}, {b:.2f}] | {p}/20 [{c:.2f}, {d:.2f}] |")
(out / "summary.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
# Each source at multiples of its cited level (camera 0.0016 m^-1; latency 20 ms + 0-10 ms, the
# sweep moving the delay; grasp 2 mm / 1.5 degrees), the unperturbed run at level 0.
by = {n: (s, lo, hi) for n, s, lo, hi, _ in rows}
levels = {"camera depth": [(0, "none"), (0.5, "depth_0.0008"), (1, "camera_depth"), (2, "depth_0.0032"), (4, "depth_0.0064")],
          "gripper latency": [(0, "none"), (0.5, "latency_0.01"), (1, "gripper_latency"), (2, "latency_0.04"), (4, "latency_0.08")],
          "grasp pose": [(0, "none"), (0.5, "grasp_0.001"), (1, "grasp_pose"), (2, "grasp_0.004"), (4, "grasp_0.008")]}
with open(out / "levels.csv", "w") as f:
    f.write("source,level,success,ci95_lo,ci95_hi\n")
    for src, pts in levels.items():
        for level, name in pts:
            if name in by:
                f.write(f"{src},{level},{by[name][0]:.4f},{by[name][1]:.4f},{by[name][2]:.4f}\n")
PY
  $st report levels --csv "$out/levels.csv" --out "$out/levels.png" --title "$(basename "$run"): sneaker, 3 obstacles, success against error level" > /dev/null
done
