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
import time

import numpy as np
from sklearn.model_selection import StratifiedGroupKFold
from sklearn.svm import SVC


def wavelet_pca(z_train, rows=5, k=3):
    n, d = z_train.shape
    cols = d // rows
    obs = z_train.reshape(n, rows, cols).transpose(0, 2, 1).reshape(-1, rows)
    mean = obs.mean(axis=0)
    vals, vecs = np.linalg.eigh(np.cov(obs - mean, rowvar=False))
    basis = vecs[:, np.argsort(vals)[::-1][:k]].T

    def project(z):
        m = z.reshape(z.shape[0], rows, cols) - mean[None, :, None]
        return np.einsum("kw,nwf->nkf", basis, m).reshape(z.shape[0], -1)

    return project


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
    pred = np.empty_like(y)
    for train, test in StratifiedGroupKFold(a.folds, shuffle=True, random_state=a.seed).split(x, y, g):
        mu, sd = x[train].mean(axis=0), x[train].std(axis=0)
        sd[sd < 1e-12] = 1.0
        zt, zv = (x[train] - mu) / sd, (x[test] - mu) / sd
        project = wavelet_pca(zt)
        clf = SVC(C=c, gamma=gamma, kernel="rbf", tol=1e-3).fit(project(zt), y[train])
        pred[test] = clf.predict(project(zv))
    seconds = time.perf_counter() - t0
    print(
        f"{a.subject}: {len(y)} windows, C=2^{a.log2_c:g} gamma=2^{a.log2_gamma:g}, "
        f"{a.folds}-fold accuracy {100 * np.mean(pred == y):.1f} %, {seconds:.2f} s"
    )


if __name__ == "__main__":
    main()
