#!/usr/bin/env python3
"""scikit-learn's `predict` of one window at the reference's model size, on this machine, for
docs/benchmarks.md ("Against the reference at its size"): the reference pipeline's features
(NumPy/PyWavelets), z-scoring and wavelet PCA fitted on four UCI DB1 subjects (17 280 windows,
like the reference's 4/5 of the pooled data), SVC(C = 8, gamma = 2^-5), then `predict` of one
held-out window at a time (the fifth subject's), timed window by window.

    pip install numpy scipy pywavelets scikit-learn
    python3 scripts/experiments/sklearn_predict_latency.py [repeats]
Prints the support vectors and the per-call median, p99 and range in microseconds.
"""
import glob
import os
import sys
import time

import numpy as np
import sklearn
from sklearn.svm import SVC

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tests", "golden"))
from uci_features import DATA, subject_rows  # noqa: E402
from reference_pipeline import wavelet_pca  # noqa: E402

repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
paths = sorted(glob.glob(os.path.join(DATA, "*.mat")))
labels = {}


def xy(rows):
    x = np.array([r[4] for r in rows])
    y = np.array([labels.setdefault(r[2], len(labels)) for r in rows])
    return x, y


train = [r for p in paths[:4] for r in subject_rows(p)]
test = subject_rows(paths[4])
xt, yt = xy(train)
xv, _ = xy(test)
mu, sd = xt.mean(axis=0), xt.std(axis=0)
sd[sd < 1e-12] = 1.0
project = wavelet_pca((xt - mu) / sd)
clf = SVC(C=8.0, gamma=2.0**-5, kernel="rbf", tol=1e-3).fit(project((xt - mu) / sd), yt)
zv = project((xv - mu) / sd)
times = []
for i in range(repeats):
    row = zv[i % len(zv)][None, :]
    t = time.perf_counter()
    clf.predict(row)
    times.append(time.perf_counter() - t)
us = np.array(times) * 1e6
print(
    f"scikit-learn {sklearn.__version__}: {len(xt)} training windows, {clf.support_.size} support "
    f"vectors of dimension {zv.shape[1]}; predict of one window over {repeats} calls: median "
    f"{np.median(us):.0f} us, p99 {np.percentile(us, 99):.0f} us, range {us.min():.0f}-{us.max():.0f} us"
)
