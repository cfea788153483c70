"""Golden values for myograsp-core/src/model/probability.rs from independent references.

- Platt sigmoids: scikit-learn's `_sigmoid_calibration` (the same objective and Platt's
  prior-corrected targets as libsvm, minimised with L-BFGS instead of Newton's method).
- Pairwise coupling: the linear system of Wu, Lin & Weng's method 2 solved directly with
  NumPy, min p'Qp subject to sum(p) = 1, rather than libsvm's fixed-point iteration.

Run: python3 tests/golden/gen_probability.py > tests/golden/probability.json
"""
import json

import numpy as np
from sklearn.calibration import _sigmoid_calibration

rng = np.random.default_rng(20261216)
sigmoids = []
for n, shift, noise, share in [(200, 0.0, 1.0, 0.5), (500, 0.7, 0.5, 0.3), (60, -0.4, 2.0, 0.8)]:
    y = (rng.random(n) < share).astype(float)
    dec = (2 * y - 1) * 1.3 + shift + noise * rng.normal(size=n)
    a, b = _sigmoid_calibration(dec, y)
    sigmoids.append({"dec": dec.tolist(), "pos": (y > 0).tolist(), "a": float(a), "b": float(b)})

couplings = []
for k in [3, 6]:
    for _ in range(3):
        r = np.zeros((k, k))
        for i in range(k):
            for j in range(i + 1, k):
                r[i, j] = rng.uniform(0.05, 0.95)
                r[j, i] = 1 - r[i, j]
        q = np.zeros((k, k))
        for t in range(k):
            for j in range(k):
                if j != t:
                    q[t, t] += r[j, t] ** 2
                    q[t, j] = -r[j, t] * r[t, j]
        m = np.zeros((k + 1, k + 1))
        m[:k, :k] = q
        m[:k, k] = 1
        m[k, :k] = 1
        rhs = np.zeros(k + 1)
        rhs[k] = 1
        p = np.linalg.solve(m, rhs)[:k]
        pairs = [[i, j] for i in range(k) for j in range(i + 1, k)]
        couplings.append({"k": k, "pairs": pairs, "r": [r[i, j] for i, j in pairs], "p": p.tolist()})

print(json.dumps({"sigmoids": sigmoids, "couplings": couplings}))
