#!/usr/bin/env python3
"""Independent scikit-learn reference of the training pipeline, for the accuracy floor in
tests/train_uci.rs: UCI DB1 features as in uci_features.py (NumPy/PyWavelets), z-scoring
and the paper's wavelet-axis PCA (5 x 5 pooled covariance, 3 components) fitted inside each
fold, RBF SVC (libsvm, one-vs-one) at C = 8, gamma = 2^-5, 10-fold StratifiedGroupKFold
grouped by trial. Writes tests/golden/reference_cv.json.

    pip install numpy scipy pywavelets scikit-learn
    python3 tests/golden/reference_pipeline.py
"""
import glob
import json
import os
import sys

import numpy as np
import sklearn
from sklearn.model_selection import StratifiedGroupKFold
from sklearn.svm import SVC

sys.path.insert(0, os.path.dirname(__file__))
from uci_features import DATA, subject_rows  # noqa: E402

C, GAMMA, FOLDS, SEED = 8.0, 2.0**-5, 10, 0


def wavelet_pca(z_train, rows=5, k=3):
    n, d = z_train.shape
    cols = d // rows
    obs = z_train.reshape(n, rows, cols).transpose(0, 2, 1).reshape(-1, rows)
    mean = obs.mean(axis=0)
    cov = np.cov(obs - mean, rowvar=False)
    vals, vecs = np.linalg.eigh(cov)
    basis = vecs[:, np.argsort(vals)[::-1][:k]].T  # k x rows

    def project(z):
        m = z.reshape(z.shape[0], rows, cols) - mean[None, :, None]
        return np.einsum("kw,nwf->nkf", basis, m).reshape(z.shape[0], -1)

    return project


def cross_validated_predictions(x, y, groups, c, gamma, folds, seed):
    """Each window's class from the fold that held it out: z-scoring, wavelet PCA and an RBF
    SVC fitted on the fold's training windows (StratifiedGroupKFold, grouped by trial)."""
    pred = np.empty_like(y)
    for train, test in StratifiedGroupKFold(folds, shuffle=True, random_state=seed).split(x, y, groups):
        mu, sd = x[train].mean(axis=0), x[train].std(axis=0)
        sd[sd < 1e-12] = 1.0
        zt, zv = (x[train] - mu) / sd, (x[test] - mu) / sd
        project = wavelet_pca(zt)
        clf = SVC(C=c, gamma=gamma, kernel="rbf", tol=1e-3).fit(project(zt), y[train])
        pred[test] = clf.predict(project(zv))
    return pred


def evaluate(x, y, groups):
    pred = cross_validated_predictions(x, y, groups, C, GAMMA, FOLDS, SEED)
    window = float(np.mean(pred == y))
    trial_ok = []
    for g in np.unique(groups):
        m = groups == g
        votes = np.bincount(pred[m], minlength=6)
        trial_ok.append(int(np.argmax(votes)) == int(y[m][0]))
    return window, float(np.mean(trial_ok))


def main():
    out = {"generator": f"scikit-learn {sklearn.__version__}", "C": C, "gamma": GAMMA, "folds": FOLDS, "subjects": {}}
    for path in sorted(glob.glob(os.path.join(DATA, "*.mat"))):
        rows = subject_rows(path)
        subject = rows[0][0]
        labels = sorted({r[2] for r in rows})
        x = np.array([r[4] for r in rows])
        y = np.array([labels.index(r[2]) for r in rows])
        groups = np.array([labels.index(r[2]) * 1000 + r[1] for r in rows])
        window, trial = evaluate(x, y, groups)
        out["subjects"][subject] = {"accuracy_window": window, "accuracy_trial_vote": trial}
        print(f"{subject}: window {100 * window:.1f} %, trial {100 * trial:.1f} %")
    w = np.mean([s["accuracy_window"] for s in out["subjects"].values()])
    t = np.mean([s["accuracy_trial_vote"] for s in out["subjects"].values()])
    out["mean"] = {"accuracy_window": w, "accuracy_trial_vote": t}
    print(f"mean: window {100 * w:.1f} %, trial {100 * t:.1f} %")
    with open("tests/golden/reference_cv.json", "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
