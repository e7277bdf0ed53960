#!/usr/bin/env python3
"""Reads a run's tb/ folder with TensorBoard's own event reader and prints the scalar tags with
their number of points and last value: evidence that `tensorboard --logdir DIR` sees the run.
Needs `pip install tensorboard`.

    python3 scripts/check_tensorboard.py results/runs/sac_epr_milk_k0
"""
import sys

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

run = sys.argv[1]
acc = EventAccumulator(f"{run}/tb")
acc.Reload()
tags = acc.Tags()["scalars"]
if not tags:
    sys.exit(f"no scalars found in {run}/tb")
for tag in sorted(tags):
    events = acc.Scalars(tag)
    print(f"{tag:24s} {len(events):4d} points, last step {events[-1].step}, value {events[-1].value:.4f}")
