#!/usr/bin/env python3
"""scikit-learn's 10-fold cross-validation of one (C, gamma) point on myograsp's own windows:
the reference that issue #18's training-time goal is measured against.

Reads a `myograsp features` CSV (the paper's set: 5 wavelets x 14 features), keeps one subject,
and for each of 10 StratifiedGroupKFold folds (grouped by trial) fits z-scoring, the paper's
wavelet-axis PCA (3 components, as myograsp's default) and an RBF SVC (libsvm) on the training
windows, then predicts the held-out windows. Prints the accuracy and the wall time of the whole
cross-validation (fitting and predicting; reading the CSV is not timed).

    python3 scripts/experiments/sklearn_point_cv.py features.csv --subject female_1 --log2-c 13 --log2-gamma -15
"""
import argparse
import csv
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "golden"))
from reference_pipeline import cross_validated_predictions  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("csv")
    ap.add_argument("--subject", required=True)
    ap.add_argument("--log2-c", type=float, required=True)
    ap.add_argument("--log2-gamma", type=float, required=True)
    ap.add_argument("--folds", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    x, labels, groups = [], [], []
    with open(a.csv) as f:
        r = csv.reader(f)
        header = next(r)
        first = header.index("start_sample") + 1
        for row in r:
            if row[0] != a.subject:
                continue
            labels.append(row[2])
            groups.append(row[2] + "/" + row[1])
            x.append([float(v) for v in row[first:]])
    x = np.array(x)
    names = sorted(set(labels))
    y = np.array([names.index(v) for v in labels])
    g = np.unique(groups, return_inverse=True)[1]
    c, gamma = 2.0**a.log2_c, 2.0**a.log2_gamma
    t0 = time.perf_counter()
    pred = cross_validated_predictions(x, y, g, c, gamma, a.folds, a.seed)
    seconds = time.perf_counter() - t0
    print(
        f"{a.subject}: {len(y)} windows, C=2^{a.log2_c:g} gamma=2^{a.log2_gamma:g}, "
        f"{a.folds}-fold accuracy {100 * np.mean(pred == y):.1f} %, {seconds:.2f} s"
    )


if __name__ == "__main__":
    main()
