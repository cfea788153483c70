#!/usr/bin/env python3
"""Bounds on cross-day adaptation: how far labels-free and one-repetition methods can go.

A scikit-learn reimplementation of myograsp's LDA path on the shared recordings, used to ask
whether a goal is out of reach of a whole family of methods rather than of one setting:

- unibo-inail (MAV of the 4 envelopes, 250 ms windows, LDA with envelope-lda.toml's fixed
  shrinkage; scikit-learn shrinks the pooled covariance, myograsp each class's, the same here),
  day 1 -> days 2-8 and days 1-2 -> days 3-8 (each training day mapped onto the pooled
  statistics, as `[model] per_session`):
  - `none`, the feature tracker, and tracker + decision-directed EM: myograsp's own causal
    methods, reproduced (they match `scripts/experiments/cross_session.sh` to 0.1 point);
  - a causal batch EM re-run every 20 windows over every window seen so far;
  - non-causal bounds: batch EM over the whole day, the best affine map of the feature space
    fitted to the day's true class means, and the LDA with the day's true class means.
- myo-armband (log-MAV, 8 channels, armband-lda.toml's weights): labelled:1 as myograsp does it, labelled:1 followed by
  unsupervised adaptation, and each wearer's within-session ceiling (grouped CV over the
  session's own repetitions).
- The SVM's labelled:1 variants on unibo-inail (envelope.toml's C = 8, gamma = 1/4).

Needs numpy, scipy and scikit-learn. Run from the repository root:
    python3 scripts/experiments/cross_day_bounds.py [--shared ../shared]
It takes under a minute on 2 cores and prints Markdown tables.
"""
import argparse
import functools
import os

import numpy as np
import scipy.io as sio
from scipy.special import logsumexp
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis as LDA
from sklearn.model_selection import GroupKFold, cross_val_score
from sklearn.svm import SVC

ap = argparse.ArgumentParser()
ap.add_argument("--shared", default="../shared")
ARGS = ap.parse_args()
UNIBO = os.path.join(ARGS.shared, "datasets/unibo-inail")
MYO = os.path.join(ARGS.shared, "datasets/myo-armband")
WEARERS = [4, 5, 6, 7]


def lda(shrinkage="auto"):
    """Ledoit-Wolf's shrinkage ("auto", armband-lda.toml) or a fixed one (envelope-lda.toml)."""
    return LDA(solver="lsqr", shrinkage=shrinkage)


ENVELOPE_SHRINKAGE = 0.3  # docs/configs/envelope-lda.toml
ARMBAND_EM_PRIOR = 20  # docs/configs/armband-lda.toml


def discriminants(z, means, precision, log_prior):
    """LDA discriminants of rows z (n x d) for class means (k x d)."""
    return z @ precision @ means.T - 0.5 * np.einsum("ij,jk,ik->i", means, precision, means) + log_prior


# ---------------------------------------------------------------- windows
@functools.lru_cache(None)
def unibo_day(u, d, w=125):
    """MAV windows of one day: a trial is a run of one label and one repetition."""
    m = sio.loadmat(f"{UNIBO}/user_{u}_day_{d}_posture_1.mat")
    x = m["emg"].astype(np.float64)
    y = m["relabel"][:, 0].astype(int)
    r = m["gestureCounter"][:, 0].astype(int)
    b = np.r_[0, np.flatnonzero((np.diff(y) != 0) | (np.diff(r) != 0)) + 1, len(y)]
    X, Y, T = [], [], []
    for i in range(len(b) - 1):
        for s in range(b[i], b[i + 1] - w + 1, w):
            X.append(np.abs(x[s : s + w]).mean(0))
            Y.append(y[b[i]])
            T.append(i)
    return np.array(X), np.array(Y), np.array(T)


@functools.lru_cache(None)
def myo_raw(s, f):
    return np.loadtxt(f"{MYO}/{s}/{f}.csv", delimiter=",", comments="#", skiprows=5)


def myo_windows(s, f, offset, w=50):
    a = myo_raw(s, f)
    tr, y, x = a[:, 0].astype(int), a[:, 1].astype(int), a[:, 2:] - offset
    b = np.r_[0, np.flatnonzero(np.diff(tr) != 0) + 1, len(tr)]
    X, Y, T = [], [], []
    for i in range(len(b) - 1):
        for st in range(b[i], b[i + 1] - w + 1, w):
            X.append(np.log(np.abs(x[st : st + w]).mean(0) + 1e-12))
            Y.append(y[b[i]])
            T.append(i)
    return np.array(X), np.array(Y), np.array(T)


def first_repetition(Y, T):
    """The windows of each class's first trial (myograsp's labelled:1)."""
    first, out = {}, np.zeros(len(Y), bool)
    for i, (y, t) in enumerate(zip(Y, T)):
        first.setdefault(y, t)
        out[i] = first[y] == t
    return out


# ---------------------------------------------------------------- methods
def causal(X, mu, sd, means, precision, log_prior, track=True, em=0.0, prior=400, memory=2400):
    """myograsp's causal adaptation: the feature tracker (prior weight `prior`, memory
    `memory`) and, with em > 0, the decision-directed EM step of the decided class's mean
    (posterior >= 0.5, stored means worth `em` windows). Each window is decided first."""
    n, m1, m2 = prior, mu.copy(), sd**2 + mu**2
    M, count, out = means.copy(), np.full(len(means), float(em)), []
    for x in X:
        z = (x - m1) / np.sqrt(np.maximum(m2 - m1**2, 1e-30)) if track else (x - mu) / sd
        g = discriminants(z[None], M, precision, log_prior)[0]
        k = int(np.argmax(g))
        out.append(k)
        if em:
            p = np.exp(g[k] - logsumexp(g))
            if p >= 0.5:
                count[k] += p
                M[k] += p * (z - M[k]) / count[k]
        if track:
            w = 1.0 / min(n + 1, memory)
            n += 1
            m1, m2 = (1 - w) * m1 + w * x, (1 - w) * m2 + w * x * x
    return np.array(out)


def batch_em(Z, means, precision, log_prior, prior, iters=15):
    """Soft EM of the class means over rows Z, the stored means worth `prior` windows each."""
    M = means.copy()
    for _ in range(iters):
        g = discriminants(Z, M, precision, log_prior)
        R = np.exp(g - logsumexp(g, 1, keepdims=True))
        M = (R.T @ Z + prior * means) / (R.sum(0) + prior)[:, None]
    return M


def periodic_em(X, mu, sd, means, precision, log_prior, prior=50, every=20):
    """Causal: the tracker's z-scoring, and a batch EM over every window seen so far, re-run
    every `every` windows; a window is decided with the means of the last run."""
    n, m1, m2 = 400, mu.copy(), sd**2 + mu**2
    M, seen, out = means.copy(), [], []
    for i, x in enumerate(X):
        s = np.sqrt(np.maximum(m2 - m1**2, 1e-30))
        out.append(int(np.argmax(discriminants(((x - m1) / s)[None], M, precision, log_prior))))
        seen.append(x)
        w = 1.0 / min(n + 1, 2400)
        n += 1
        m1, m2 = (1 - w) * m1 + w * x, (1 - w) * m2 + w * x * x
        if (i + 1) % every == 0:
            s = np.sqrt(np.maximum(m2 - m1**2, 1e-30))
            M = batch_em((np.array(seen) - m1) / s, means, precision, log_prior, prior)
    return np.array(out)


def unibo_model(u, days):
    parts = [unibo_day(u, d) for d in days]
    pooled = np.vstack([p[0] for p in parts])
    mu, sd = pooled.mean(0), pooled.std(0)
    if len(days) > 1:  # per_session: each day mapped onto the pooled statistics
        X = np.vstack([(p[0] - p[0].mean(0)) / p[0].std(0) * sd + mu for p in parts])
    else:
        X = pooled
    Y = np.concatenate([p[1] for p in parts])
    mu, sd = X.mean(0), X.std(0)
    return lda(ENVELOPE_SHRINKAGE).fit((X - mu) / sd, Y), X, Y, mu, sd


def unibo_table(days):
    rows = {}
    for u in WEARERS:
        m, X, Y, mu, sd = unibo_model(u, days)
        cls, P, lp = m.classes_, np.linalg.inv(m.covariance_), np.log(m.priors_)
        train_means = np.array([X[Y == c].mean(0) for c in cls])
        for d in range(max(days) + 1, 9):
            Xt, Yt, _ = unibo_day(u, d)
            Zt = (Xt - mu) / sd
            day_means = np.array([Xt[Yt == c].mean(0) for c in cls])
            acc = lambda k: float((cls[k] == Yt).mean())  # noqa: E731
            # The best affine map x -> A x + b taking training class means to the day's.
            B, *_ = np.linalg.lstsq(np.c_[train_means, np.ones(len(cls))], day_means, rcond=None)
            mapped = ((Xt - B[-1]) @ np.linalg.pinv(B[:-1]) - mu) / sd
            r = {
                "none": acc(causal(Xt, mu, sd, m.means_, P, lp, track=False)),
                "tracker": acc(causal(Xt, mu, sd, m.means_, P, lp)),
                "tracker + EM (myograsp unsupervised)": acc(causal(Xt, mu, sd, m.means_, P, lp, em=100)),
                "causal batch EM every 20 windows": acc(periodic_em(Xt, mu, sd, m.means_, P, lp)),
                "batch EM over the whole day (not causal)": acc(
                    discriminants(Zt, batch_em(Zt, m.means_, P, lp, 10), P, lp).argmax(1)
                ),
                "best affine map, from the day's labels": acc(np.searchsorted(cls, m.predict(mapped))),
                "the day's true class means": acc(
                    discriminants(Zt, (day_means - mu) / sd, P, lp).argmax(1)
                ),
            }
            for k, v in r.items():
                rows.setdefault(k, {}).setdefault(u, []).append(v)
    return rows


def print_table(title, rows, columns):
    print(f"\n{title}\n")
    print("| method | " + " | ".join(columns) + " | mean |")
    print("|---|" + "---|" * (len(columns) + 1))
    for k, per in rows.items():
        means = [100 * np.mean(per[c]) for c in per]
        print(f"| {k} | " + " | ".join(f"{v:.1f}" for v in means) + f" | **{np.mean(means):.1f}** |")


def labelled_refit(m, Zt, Yt, lab, mean_weight, shrinkage="auto"):
    """myograsp's LDA labelled refit: each labelled class mean (1 - w) stored + w session,
    the covariance 0.7 stored + 0.3 the session's; returns the means and the precision."""
    M = m.means_.copy()
    for i, c in enumerate(m.classes_):
        M[i] = (1 - mean_weight) * M[i] + mean_weight * Zt[lab & (Yt == c)].mean(0)
    S = 0.7 * m.covariance_ + 0.3 * lda(shrinkage).fit(Zt[lab], Yt[lab]).covariance_
    return M, np.linalg.inv(S)


def after_refit_rows(Xt, Yt, lab, mu, sd, m, M, P, em):
    """labelled:1 and what may follow it, every window decided in order (the first
    repetition too, as myograsp's eval and stream do), scored without the first repetition."""
    cls, lp, scored = m.classes_, np.log(m.priors_), ~lab
    acc = lambda k: float((cls[k][scored] == Yt[scored]).mean())  # noqa: E731
    return {
        "labelled:1 (myograsp)": acc(causal(Xt, mu, sd, M, P, lp, track=False)),
        "labelled:1+unsupervised (myograsp: then EM of the means)": acc(
            causal(Xt, mu, sd, M, P, lp, track=False, em=em)
        ),
        "labelled:1, then tracker + EM": acc(causal(Xt, mu, sd, M, P, lp, em=em)),
    }


def unibo_labelled_table():
    rows = {}
    for u in WEARERS:
        m, X, Y, mu, sd = unibo_model(u, [1])
        for d in range(2, 9):
            Xt, Yt, Tt = unibo_day(u, d)
            lab = first_repetition(Yt, Tt)
            M, P = labelled_refit(m, (Xt - mu) / sd, Yt, lab, 0.8, ENVELOPE_SHRINKAGE)
            for k, v in after_refit_rows(Xt, Yt, lab, mu, sd, m, M, P, em=100).items():
                rows.setdefault(k, {}).setdefault(u, []).append(v)
    return rows


# ---------------------------------------------------------------- myo-armband
def myo_table():
    subjects = sorted(s for s in os.listdir(MYO) if s.startswith("Male"))
    rows = {}
    for s in subjects:
        offset = myo_raw(s, "training0")[:, 2:].mean(0)
        X, Y, T = myo_windows(s, "training0", offset)
        mu, sd = X.mean(0), X.std(0)
        m = lda().fit((X - mu) / sd, Y)
        cls, lp = m.classes_, np.log(m.priors_)
        for t in ["Test0", "Test1"]:
            Xt, Yt, Tt = myo_windows(s, t, offset)
            lab = first_repetition(Yt, Tt)
            # labelled:1 with armband-lda.toml's mean weight, 0.6.
            M, P = labelled_refit(m, (Xt - mu) / sd, Yt, lab, 0.6)
            scored = ~lab
            r = {
                "none, on the same scored windows": float(
                    (m.predict((Xt[scored] - mu) / sd) == Yt[scored]).mean()
                ),
                **after_refit_rows(Xt, Yt, lab, mu, sd, m, M, P, em=ARMBAND_EM_PRIOR),
                "within-session ceiling (grouped CV, own repetitions)": float(
                    cross_val_score(lda(), (Xt - Xt.mean(0)) / Xt.std(0), Yt, groups=Tt, cv=GroupKFold(4)).mean()
                ),
            }
            for k, v in r.items():
                rows.setdefault(k, {}).setdefault(s, []).append(v)
    return rows, subjects


# ---------------------------------------------------------------- SVM labelled:1 variants
def svm_table():
    rows = {}
    for u in WEARERS:
        X, Y, _ = unibo_day(u, 1)
        mu, sd = X.mean(0), X.std(0)
        svm = lambda: SVC(C=8, gamma=0.25)  # noqa: E731
        stored = svm().fit((X - mu) / sd, Y)
        for d in range(2, 9):
            Xt, Yt, Tt = unibo_day(u, d)
            lab = first_repetition(Yt, Tt)
            Zl, Zs = (Xt[lab] - mu) / sd, (Xt[~lab] - mu) / sd
            ml, sl = Xt[lab].mean(0), Xt[lab].std(0)
            keep = (stored.predict(Zl) == Yt[lab]).mean() >= 0.8
            both = np.vstack([(X - mu) / sd, Zl]), np.r_[Y, Yt[lab]]
            weight = np.r_[np.ones(len(Y)), np.full(lab.sum(), len(Y) / lab.sum())]
            r = {
                "old + new when the stored model decides >= 80 % of the new (myograsp's auto; all old rows, not only support vectors)": (
                    svm().fit(*both) if keep else svm().fit(Zl, Yt[lab])
                ).predict(Zs),
                "the new repetition alone": svm().fit(Zl, Yt[lab]).predict(Zs),
                "old + new, new weighted to equal old": svm().fit(*both, sample_weight=weight).predict(Zs),
                "old + new, the session z-scored by its labelled windows": svm()
                .fit(np.vstack([(X - mu) / sd, (Xt[lab] - ml) / sl]), np.r_[Y, Yt[lab]])
                .predict((Xt[~lab] - ml) / sl),
            }
            for k, p in r.items():
                rows.setdefault(k, {}).setdefault(u, []).append(float((p == Yt[~lab]).mean()))
    return rows


if __name__ == "__main__":
    cols = [f"u{u}" for u in WEARERS]
    print_table("unibo-inail, day 1 -> days 2-8, LDA on MAV (% of windows)", unibo_table([1]), cols)
    print_table("unibo-inail, days 1-2 -> days 3-8, per_session (% of windows)", unibo_table([1, 2]), cols)
    print_table(
        "unibo-inail, day 1 -> days 2-8, after a labelled refit (% of windows, the first repetition not scored)",
        unibo_labelled_table(),
        cols,
    )
    rows, subjects = myo_table()
    print_table("myo-armband, training0 -> Test0/Test1, LDA on log-MAV (% of windows)", rows, subjects)
    print_table("unibo-inail, day 1 -> days 2-8, SVM labelled:1 variants (% of windows)", svm_table(), cols)
