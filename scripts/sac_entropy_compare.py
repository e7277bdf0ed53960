#!/usr/bin/env python3
"""SAC on the lab-workspace preset with its entropy coefficient started at SB3's 1.0 (Table I's cells)
against 0.05 (the remedy column, configs/sweeps/table1_lab_sac_ent0.05.json), per entry that both
have: the seed means with their ranges, the difference, whether every seed of one side is above
every seed of the other, and whether the pooled 95 % Wilson intervals are apart (the rules of
`safethrow report claims`). Also writes the remedy's rows beside Table I's TD3 and DDPG rows as one
CSV, so that `report claims` reads the paper's claims with the remedy in SAC's place.

    python3 scripts/sac_entropy_compare.py DEFAULT.csv REMEDY.csv OUT.md COMBINED.csv
"""
import csv
import math
import subprocess
import sys
from collections import defaultdict

if len(sys.argv) != 5:
    sys.exit("usage: python3 scripts/sac_entropy_compare.py DEFAULT.csv REMEDY.csv OUT.md COMBINED.csv")
default_csv, remedy_csv, out_md, combined_csv = sys.argv[1:5]


def rows_of(path):
    try:
        with open(path) as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"sac_entropy_compare.py: cannot read {path}: {e.strerror}")
    if not rows:
        sys.exit(f"sac_entropy_compare.py: {path} holds no rows")
    return rows


def wilson95(k, n):
    if n == 0:
        return 0.0, 1.0
    z, p = 1.959964, k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def sides(rows):
    by = defaultdict(list)
    for r in rows:
        if r["algorithm"] == "sac":
            by[(r["representation"], r["grid"], r["object"], int(r["obstacles"]))].append(r)
    return by


default, remedy = rows_of(default_csv), rows_of(remedy_csv)
a_by, b_by = sides(remedy), sides(default)


def summary(rs):
    s = [float(r["success_rate"]) for r in rs]
    n = sum(int(r["episodes"]) for r in rs)
    k = sum(round(float(r["success_rate"]) * int(r["episodes"])) for r in rs)
    return {"mean": sum(s) / len(s), "min": min(s), "max": max(s), "seeds": len(s), "ci": wilson95(k, n)}


def ahead(a, b):
    """Which side's interval (lo, hi) lies wholly above the other's: "0.05" (a), "1.0" (b) or "—"."""
    return "0.05" if a[0] > b[1] else "1.0" if b[0] > a[1] else "—"


lines, tally = [], defaultdict(lambda: [0, 0, 0])
for key in sorted(a_by, key=lambda k: (k[0], k[1], ["milk", "banana", "coke_can", "sneaker"].index(k[2]), k[3])):
    if key not in b_by:
        continue
    a, b = summary(a_by[key]), summary(b_by[key])
    if a["seeds"] < 2 or b["seeds"] < 2:
        seeds = "1 seed"
    else:
        seeds = ahead((a["min"], a["max"]), (b["min"], b["max"]))
    ci = ahead(a["ci"], b["ci"])
    repr_ = key[0] + (key[1] or "")
    t = tally[repr_]
    t[{"0.05": 0, "1.0": 1}.get(seeds, 2)] += 1
    fmt = lambda x: f'{x["mean"]:.3f} [{x["min"]:.3f}–{x["max"]:.3f}] ({x["seeds"]})'
    lines.append(f"| {repr_}, {key[2]}, {key[3]} obstacles | {fmt(a)} | {fmt(b)} | {a['mean'] - b['mean']:+.3f} | {seeds} | {ci} |")

with open(out_md, "w") as f:
    f.write("# SAC on the lab workspace: entropy coefficient started at 0.05 against SB3's 1.0\n\n")
    f.write("Test success per entry (500 test scenes per seed; seeds: mean [min–max] (count)). \"seeds\": the side whose every seed is above every seed of the other; \"95 %\": the side whose pooled Wilson interval is above the other's; `—`: not resolved.\n\n")
    for r, (a, b, u) in sorted(tally.items()):
        f.write(f"- {r}: 0.05 ahead beyond the seed range in {a}, 1.0 ahead in {b}, unresolved in {u}.\n")
    f.write("\n| entry | init 0.05 | init 1.0 (Table I) | 0.05 − 1.0 | seeds | 95 % |\n| --- | --- | --- | --- | --- | --- |\n")
    f.write("\n".join(lines) + "\n\n")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip() or "unknown"
    f.write(f"Made by `python3 scripts/sac_entropy_compare.py {default_csv} {remedy_csv} {out_md} {combined_csv}` at commit {commit}.\n")

with open(combined_csv, "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(default[0].keys()))
    w.writeheader()
    w.writerows(r for r in remedy if r["algorithm"] == "sac")
    w.writerows(r for r in default if r["algorithm"] != "sac")
print(f"{out_md}: {len(lines)} entries; {combined_csv}: the remedy's SAC rows with Table I's TD3 and DDPG rows")
