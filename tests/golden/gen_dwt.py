#!/usr/bin/env python3
"""Golden fixtures for the DWT: `pywt.wavedec(x, w, mode='symmetric', level=L)` for every
wavelet myograsp supports, levels 1-4, and signal lengths between 50 and 300 (odd ones too).

Writes tests/golden/dwt.json. Run from the repository root (needs numpy and pywavelets):

    python3 tests/golden/gen_dwt.py

Each (wavelet, level) pair is checked on two lengths drawn from LENGTHS in rotation, so that
every length meets every filter size over the set without a fixture of many megabytes.
"""
import json
import warnings

import numpy as np
import pywt

LENGTHS = [50, 51, 64, 77, 100, 125, 128, 163, 199, 250, 255, 300]
LEVELS = [1, 2, 3, 4]
NAMES = (
    ["haar"]
    + [f"db{i}" for i in range(1, 11)]
    + [f"sym{i}" for i in range(2, 11)]
    + [f"coif{i}" for i in range(1, 6)]
    + list(pywt.wavelist(family="bior"))
)


def main():
    # Deep levels on short signals are meant: they exercise the boundary handling.
    warnings.simplefilter("ignore", UserWarning)
    rng = np.random.default_rng(20261213)
    signals = {n: rng.standard_normal(n) * 3.0 + 0.5 for n in LENGTHS}
    cases = []
    k = 0
    for name in NAMES:
        for level in LEVELS:
            for _ in range(2):
                n = LENGTHS[k % len(LENGTHS)]
                k += 1
                coeffs = pywt.wavedec(signals[n], name, mode="symmetric", level=level)
                cases.append(
                    {
                        "wavelet": name,
                        "level": level,
                        "n": n,
                        "coeffs": [c.tolist() for c in coeffs],
                    }
                )
    doc = {
        "generator": f"pywt {pywt.__version__}, numpy {np.__version__}",
        "signals": {str(n): s.tolist() for n, s in signals.items()},
        "cases": cases,
    }
    with open("tests/golden/dwt.json", "w") as f:
        json.dump(doc, f, separators=(",", ":"))
    print(f"{len(cases)} cases")


if __name__ == "__main__":
    main()
