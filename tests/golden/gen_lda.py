"""Golden values for myograsp-train's LDA (train/lda.rs) from scikit-learn.

scikit-learn's LinearDiscriminantAnalysis(solver="lsqr") with shrinkage="auto" (Ledoit–Wolf
per class on standardised windows) and with a fixed shrinkage: the pooled covariance, the
class means and priors, and predict_proba / predict of held-out rows.

Run: python3 tests/golden/gen_lda.py > tests/golden/lda.json
"""
import json

import numpy as np
import sklearn
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

rng = np.random.default_rng(20261222)
cases = []
for classes, dim, sizes, shrinkage in [
    (4, 5, [40, 25, 60, 33], "auto"),
    (3, 8, [12, 9, 15], "auto"),  # fewer windows than a class's covariance has values
    (4, 5, [40, 25, 60, 33], 0.3),
    (2, 1, [20, 30], "auto"),
]:
    mix = rng.normal(size=(dim, dim))
    scales = np.exp(rng.normal(size=dim))  # features of different spreads
    x, y = [], []
    for k, n in enumerate(sizes):
        mean = 1.5 * rng.normal(size=dim)
        x.append(mean + (rng.normal(size=(n, dim)) @ mix) * scales)
        y += [k] * n
    x = np.vstack(x)
    y = np.array(y)
    lda = LinearDiscriminantAnalysis(solver="lsqr", shrinkage=shrinkage).fit(x, y)
    test = x.mean(0) + rng.normal(size=(30, dim)) * x.std(0) * 1.5
    cases.append(
        {
            "classes": classes,
            "dim": dim,
            "shrinkage": None if shrinkage == "auto" else shrinkage,
            "x": x.tolist(),
            "y": y.tolist(),
            "covariance": lda.covariance_.tolist(),
            "means": lda.means_.tolist(),
            "priors": lda.priors_.tolist(),
            "test": test.tolist(),
            "proba": lda.predict_proba(test).tolist(),
            "predict": lda.predict(test).tolist(),
        }
    )
print(json.dumps({"sklearn": sklearn.__version__, "cases": cases}))
