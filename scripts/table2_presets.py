#!/usr/bin/env python3
"""Table II in simulation on both presets: the same SAC-EPR K3 cells (three seeds each) of the
default task's Table I and of the lab-workspace preset's, each thrown by scripts/table2_sim.sh
(sneaker, 3 obstacles, 500 scenes from seed 600,000,000) on its own task. Per setting: the mean
success over seeds with its range, and the loss against the same policies unperturbed ("none"),
per seed, which is what the comparison reads: the two tasks' scenes differ, their policies' drops
under the same real-robot errors do not depend on it. A drop is resolved when every seed of one
preset lost less than every seed of the other.

    python3 scripts/table2_presets.py [OUT]   (default: results/table2/presets.md)
"""
import csv
import pathlib
import sys

root = pathlib.Path(__file__).resolve().parent.parent / "results" / "table2"
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else root / "presets.md"
presets = {"default task (Table I cells)": "table1-sac-epr-k3-milk-s", "lab workspace (its Table I cells)": "lab_workspace-sac-epr-k3-milk-s"}
settings = [
    ("none", "none (the task's own execution errors only)"),
    ("camera_depth", "camera depth noise, σ = 0.0016 r²"),
    ("gripper_latency", "gripper latency 20 ms + 0–10 ms"),
    ("grasp_pose", "object pose in the gripper, σ = 2 mm, 1.5°"),
    ("real_robot", "all three"),
    ("wide_basket", "1.5× wider basket"),
    ("real_robot_wide_basket", "1.5× wider basket and all three"),
    ("latency_0.01", "latency 10 ms + 0–10 ms"),
    ("latency_0.04", "latency 40 ms + 0–10 ms"),
    ("latency_0.08", "latency 80 ms + 0–10 ms"),
]


def success(folder: pathlib.Path, name: str) -> float:
    with open(folder / f"{name}.csv") as f:
        return float(next(csv.DictReader(f))["success_rate"])


runs = {}
for label, prefix in presets.items():
    folders = sorted(p for p in root.glob(prefix + "*") if (p / "summary.md").exists())
    if not folders:
        sys.exit(f"table2_presets: no folders {root}/{prefix}*: run scripts/table2_sim.sh first")
    runs[label] = folders

fmt = lambda xs: f"{sum(xs) / len(xs):.3f} [{min(xs):.3f}–{max(xs):.3f}]"
lines = ["# Table II in simulation on both presets: SAC-EPR, 3 obstacles, sneaker", "",
         "Made by `python3 scripts/table2_presets.py` from " + ", ".join(f"`{p.name}/`" for f in runs.values() for p in f) + ".",
         "Success per setting: mean over seeds [lowest–highest]; loss: success unperturbed minus success",
         "under the setting, per seed (mean [lowest–highest]); resolved: every seed of one preset lost less.", ""]
labels = list(runs)
lines.append("| setting | " + " | ".join(f"{l}: success | loss" for l in labels) + " | smaller loss, beyond the seed range |")
lines.append("| --- |" + " --- | --- |" * len(labels) + " --- |")
for name, text in settings:
    cells, losses = [], []
    for l in labels:
        s = [success(f, name) for f in runs[l]]
        d = [success(f, "none") - x for f, x in zip(runs[l], s)]
        losses.append(d)
        cells += [fmt(s), "—" if name == "none" else fmt(d)]
    (a, b) = losses
    verdict = "—" if name == "none" else (labels[0] if max(a) < min(b) else labels[1] if max(b) < min(a) else "unresolved")
    lines.append(f"| {text} | " + " | ".join(cells) + f" | {verdict} |")
out.write_text("\n".join(lines) + "\n")
print("\n".join(lines))
