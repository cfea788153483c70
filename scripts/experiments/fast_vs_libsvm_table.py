#!/usr/bin/env python3
"""Table of scripts/experiments/fast_vs_libsvm.sh's output: per unit, the search's points and
seconds and the window accuracy of each search (UCI: 10-fold CV at the chosen point;
multi-day: mean over the later sessions, no adaptation), and the difference fast - libsvm.

    python3 scripts/experiments/fast_vs_libsvm_table.py OUT_DIR
"""
import glob
import json
import os
import sys

out = sys.argv[1]


def load(p):
    with open(p) as f:
        return json.load(f)


def unit(name, g):
    r = load(os.path.join(out, f"{name}.{g}.json"))
    grid = r["grid"]
    evals = sorted(glob.glob(os.path.join(out, f"{name}_*.{g}.eval.json")))
    later = [load(e)["accuracy_window"] for e in evals] if evals else []
    return {
        "points": grid["points"],
        "search_s": grid["seconds"],
        "train_s": r["seconds"],
        "best": (grid["best"]["log2_c"], grid["best"]["log2_gamma"]),
        "cv": r["cv"]["accuracy_window"],
        "later": sum(later) / len(later) if later else None,
    }


names = sorted({os.path.basename(p).split(".")[0] for p in glob.glob(os.path.join(out, "*.libsvm.json"))})
print("| unit | fast: points, search s, train s, (log2 C, log2 γ) | libsvm: points, search s, train s, (log2 C, log2 γ) | CV window % fast / libsvm | later sessions % fast / libsvm |")
print("|---|---|---|---|---|")
worst_cv, worst_later = 0.0, 0.0
for n in names:
    try:
        f, l = unit(n, "fast"), unit(n, "libsvm")
    except FileNotFoundError:
        continue
    d = 100 * (f["cv"] - l["cv"])
    worst_cv = min(worst_cv, d)
    later = "—"
    if f["later"] is not None and l["later"] is not None:
        dl = 100 * (f["later"] - l["later"])
        worst_later = min(worst_later, dl)
        later = f"{100 * f['later']:.1f} / {100 * l['later']:.1f} ({dl:+.1f})"
    print(
        f"| {n} | {f['points']}, {f['search_s']:.1f}, {f['train_s']:.1f}, {f['best']} "
        f"| {l['points']}, {l['search_s']:.1f}, {l['train_s']:.1f}, {l['best']} "
        f"| {100 * f['cv']:.1f} / {100 * l['cv']:.1f} ({d:+.1f}) | {later} |"
    )
print(f"\nworst CV difference {worst_cv:+.2f} pp; worst later-session difference {worst_later:+.2f} pp")
