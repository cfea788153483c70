#!/usr/bin/env python3
"""Summarise the reports written by scripts/experiments/run.sh into a Markdown table.

    python3 scripts/experiments/table.py [OUTDIR]     (default target/experiments)
"""
import glob
import json
import os
import sys

out = sys.argv[1] if len(sys.argv) > 1 else "target/experiments"
rows = []
for path in sorted(glob.glob(os.path.join(out, "*.json"))):
    name = os.path.splitext(os.path.basename(path))[0]
    try:
        r = json.load(open(path))
    except (json.JSONDecodeError, OSError):
        continue
    if "subjects" in r and isinstance(r["subjects"], dict) and "mean" in r:
        subs = r["subjects"].values()
        grid_s = sum(s["grid"]["seconds"] for s in subs)
        best = ", ".join(f"2^{s['grid']['best']['log2_c']:g}/2^{s['grid']['best']['log2_gamma']:g}" for s in subs)
        pts = next(iter(subs))["grid"]["points"]
        rows.append((name, "per subject (mean of 5)", 100 * r["mean"]["accuracy_window"],
                     100 * r["mean"]["accuracy_trial_vote"], pts, grid_s, best, ""))
    elif "cv" in r:
        loso = ""
        if r.get("loso"):
            loso = f"LOSO {100 * r['loso']['mean_accuracy_window']:.1f} / {100 * r['loso']['mean_accuracy_trial_vote']:.1f}"
        b = r["grid"]["best"]
        rows.append((name, "pooled", 100 * r["cv"]["accuracy_window"], 100 * r["cv"]["accuracy_trial_vote"],
                     r["grid"]["points"], r["grid"]["seconds"], f"2^{b['log2_c']:g}/2^{b['log2_gamma']:g}", loso))
print("| run | scope | window % | trial (vote) % | grid points | grid-search s (sum) | chosen C/γ | LOSO window / trial % |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r[0]} | {r[1]} | {r[2]:.1f} | {r[3]:.1f} | {r[4]} | {r[5]:.0f} | {r[6]} | {r[7]} |")
