#!/usr/bin/env python3
"""Independent NumPy/SciPy/PyWavelets computation of myograsp's feature table for the UCI
sEMG DB1 layout, following docs/signal.md and docs/features.md:

  offset  = per-subject, per-channel mean of all samples
  MVC     = peak over trials of the 125-sample moving RMS (step 1) of the offset-removed trial
  window  = 125 samples, increment 125, starting at sample 0 of each trial
  x       = (raw - offset) / MVC
  A3      = pywt.wavedec(x, w, mode='symmetric', level=3)[0] for sym4, coif2, db4, bior4.4, haar
  features of A3: energy, zc (sign changes of the samples above the noise floor), tp (strict
          local extrema, differences within the noise floor count as equal),
          mav, rms, var (ddof=1), sum

Usage (from the repository root; needs numpy, scipy, pywavelets):
  python3 tests/golden/uci_features.py sample           # writes tests/golden/uci_features_sample.csv
  python3 tests/golden/uci_features.py compare OUT.csv  # checks a full `myograsp features` CSV
  python3 tests/golden/uci_features.py full OUT.csv     # the whole table, timed (the reference
                                                        # `myograsp features` is measured against)
"""
import csv
import glob
import os
import sys

import numpy as np
import pywt
import scipy.io

DATA = "../shared/datasets/uci-semg-db1"
WAVELETS = ["sym4", "coif2", "db4", "bior4.4", "haar"]
FEATURES = ["energy", "zc", "tp", "mav", "rms", "var", "sum"]
L = 125
SAMPLE_EVERY = 97  # rows kept in the committed fixture


TOL = 1e-10  # relative noise floor for counts, as in docs/features.md


def zc(a):
    tol = TOL * np.max(np.abs(a))
    s = np.sign(a[np.abs(a) > tol])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def tp(a):
    tol = TOL * np.max(np.abs(a))
    left = a[1:-1] - a[:-2]
    right = a[1:-1] - a[2:]
    ok = (np.abs(left) > tol) & (np.abs(right) > tol) & ((left > 0) == (right > 0))
    return int(np.count_nonzero(ok))


def describe(a):
    return [
        float(np.sum(a * a)),
        zc(a),
        tp(a),
        float(np.mean(np.abs(a))),
        float(np.sqrt(np.mean(a * a))),
        float(np.var(a, ddof=1)),
        float(np.sum(a)),
    ]


def subject_rows(path):
    subject = os.path.splitext(os.path.basename(path))[0]
    mat = scipy.io.loadmat(path)
    grasps = []
    for k in mat:
        if "_ch" in k and not k.startswith("__"):
            g = k.rsplit("_ch", 1)[0]
            if g not in grasps:
                grasps.append(g)
    # trials: (grasp, row, samples x channels)
    trials = []
    for g in grasps:
        ch = [mat[f"{g}_ch{c}"].astype(np.float64) for c in (1, 2)]
        for r in range(ch[0].shape[0]):
            trials.append((g, r, np.stack([ch[0][r], ch[1][r]], axis=1)))
    allx = np.concatenate([t[2] for t in trials], axis=0)
    offset = allx.mean(axis=0)
    mvc = np.zeros(2)
    for _, _, x in trials:
        d = (x - offset) ** 2
        c = np.cumsum(np.vstack([np.zeros((1, 2)), d]), axis=0)
        ms = (c[L:] - c[:-L]) / L
        mvc = np.maximum(mvc, np.sqrt(ms.max(axis=0)))
    rows = []
    for g, r, x in trials:
        for start in range(0, x.shape[0] - L + 1, L):
            w = (x[start : start + L] - offset) / mvc
            vals = []
            for wav in WAVELETS:
                for c in range(2):
                    a3 = pywt.wavedec(w[:, c], wav, mode="symmetric", level=3)[0]
                    vals.extend(describe(a3))
            rows.append((subject, r, g, start, vals))
    return rows


def all_rows():
    out = []
    for path in sorted(glob.glob(os.path.join(DATA, "*.mat"))):
        out.extend(subject_rows(path))
    return out


def header():
    names = [f"{w}.ch{c}.{f}" for w in WAVELETS for c in (1, 2) for f in FEATURES]
    return ["subject", "trial", "label", "start_sample"] + names


def write_sample():
    rows = all_rows()
    with open("tests/golden/uci_features_sample.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header())
        for i, (s, r, g, start, vals) in enumerate(rows):
            if i % SAMPLE_EVERY == 0:
                w.writerow([s, r, g, start] + [repr(v) for v in vals])
    print(f"{len(rows)} windows, {len(rows[::SAMPLE_EVERY])} kept")


def write_full(path):
    """The whole table, as `myograsp features` writes it: the reference's wall time for #18."""
    import time

    t0 = time.perf_counter()
    rows = all_rows()
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header())
        for s, r, g, start, vals in rows:
            w.writerow([s, r, g, start] + [repr(v) for v in vals])
    print(f"{len(rows)} windows in {time.perf_counter() - t0:.2f} s")


def compare(path):
    ref = {(s, str(r), g, str(st)): vals for s, r, g, st, vals in all_rows()}
    names = header()[4:]
    worst, seen = 0.0, 0
    with open(path) as f:
        rd = csv.reader(f)
        hdr = next(rd)
        assert hdr == header(), "header differs"
        for row in rd:
            key = tuple(row[:4])
            want = ref.pop(key)
            for name, got, exp in zip(names, map(float, row[4:]), want):
                if name.endswith((".zc", ".tp")):
                    assert got == exp, f"{key} {name}: {got} != {exp}"
                else:
                    rel = abs(got - exp) / max(abs(exp), 1e-300)
                    if abs(got - exp) > 1e-300:
                        worst = max(worst, rel if abs(exp) > 1e-9 else abs(got - exp))
            seen += 1
    assert not ref, f"{len(ref)} reference windows missing from {path}"
    print(f"{seen} windows agree; counts exact; worst relative difference {worst:.3e}")
    assert worst < 1e-6


if __name__ == "__main__":
    if sys.argv[1:2] == ["sample"]:
        write_sample()
    elif sys.argv[1:2] == ["full"]:
        write_full(sys.argv[2])
    elif sys.argv[1:2] == ["compare"]:
        compare(sys.argv[2])
    else:
        sys.exit(__doc__)
