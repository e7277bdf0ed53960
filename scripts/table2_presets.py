#!/usr/bin/env python3
"""Table II in simulation on both presets: the same SAC cells of the default task's Table I and of
the lab-workspace preset's (SAC-EPR trained at 3 obstacles and SAC-PFR15 trained on mixed counts,
the two policies of the paper's Table II; up to three seeds each), each thrown by scripts/table2_sim.sh
(sneaker, 3 obstacles, 500 scenes from seed 600,000,000) on its own task. Per setting: the mean
success over seeds with its range, and the loss against the same policies unperturbed ("none"),
per seed, which is what the comparison reads: the two tasks' scenes differ, their policies' drops
under the same real-robot errors do not depend on it. A drop is resolved when every seed of one
preset lost less than every seed of the other (a side with a single seed has no range: "1 seed").

    python3 scripts/table2_presets.py [OUT]   (default: results/table2/presets.md)
"""
import csv
import pathlib
import sys

root = pathlib.Path(__file__).resolve().parent.parent / "results" / "table2"
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else root / "presets.md"
presets = {"default task (Table I cells)": "table1-", "lab workspace (its Table I cells)": "lab_workspace-"}
policies = [("SAC-EPR, trained at 3 obstacles", "sac-epr-k3-milk-s"), ("SAC-PFR15, trained on mixed obstacle counts", "sac-pfr15-kmixed-milk-s")]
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


fmt = lambda xs: f"{sum(xs) / len(xs):.3f} [{min(xs):.3f}–{max(xs):.3f}]"
sections, used = [], []
for policy, cell in policies:
    runs = {}
    for label, prefix in presets.items():
        runs[label] = sorted(p for p in root.glob(prefix + cell + "*") if (p / "summary.md").exists())
    if not all(runs.values()):
        missing = [f"{prefix}{cell}*" for label, prefix in presets.items() if not runs[label]]
        sections += [f"## {policy}", "", f"Not yet thrown: no folder {', '.join(missing)} (run scripts/table2_sim.sh).", ""]
        continue
    used += [p.name for f in runs.values() for p in f]
    labels = list(runs)
    seeds = " and ".join(f"{len(runs[l])} seed{'s' if len(runs[l]) > 1 else ''} on the {l.split(' (')[0]}" for l in labels)
    sections += [f"## {policy} ({seeds})", ""]
    sections.append("| setting | " + " | ".join(f"{l}: success | loss" for l in labels) + " | smaller loss, beyond the seed range |")
    sections.append("| --- |" + " --- | --- |" * len(labels) + " --- |")
    unperturbed = {l: [success(f, "none") for f in runs[l]] for l in labels}
    for name, text in settings:
        cells, losses = [], []
        for l in labels:
            per_seed = [success(f, name) for f in runs[l]]
            d = [u - x for u, x in zip(unperturbed[l], per_seed)]
            losses.append(d)
            cells += [fmt(per_seed), "—" if name == "none" else fmt(d)]
        (a, b) = losses
        if name == "none":
            verdict = "—"
        elif min(len(a), len(b)) < 2:
            verdict = "1 seed"
        else:
            verdict = labels[0] if max(a) < min(b) else labels[1] if max(b) < min(a) else "unresolved"
        sections.append(f"| {text} | " + " | ".join(cells) + f" | {verdict} |")
    sections.append("")

lines = ["# Table II in simulation on both presets: SAC, 3 obstacles, sneaker", "",
         "Made by `python3 scripts/table2_presets.py` from " + ", ".join(f"`{n}/`" for n in used) + ".",
         "Success per setting: mean over seeds [lowest–highest]; loss: success unperturbed minus success",
         "under the setting, per seed (mean [lowest–highest]); resolved: every seed of one preset lost less", "(a side with a single seed has no range: \"1 seed\").", ""]
lines += sections
out.write_text("\n".join(lines))
print("\n".join(lines))
