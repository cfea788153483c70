#!/usr/bin/env python3
"""Golden fixtures for the causal filters of `[signal]`: scipy designs each filter
(`signal.butter(order, [lo, hi], btype='bandpass', fs=fs, output='sos')`, then one
`signal.iirnotch(k * f0, Q, fs=fs)` section per harmonic below Nyquist) and
`signal.sosfilt` runs the cascade, band-pass first, from zero state.

Writes tests/golden/filters.json. Run from the repository root (needs numpy and scipy):

    python3 tests/golden/gen_filters.py

Inputs: a synthetic signal per case (mains hum and its harmonics, a slow drift, EMG-like
noise from a seeded generator, a step) and, for the last case, channel 1 of the first
trial of UCI DB1 female_1 (read with scipy.io.loadmat from ../shared/datasets, the same
file the Rust test reads).
"""
import json
import os

import numpy as np
import scipy
from scipy import io as sio
from scipy import signal

UCI = "../shared/datasets/uci-semg-db1/female_1.mat"

CASES = [
    # name, fs, bandpass (lo, hi) or None, order, notch f0 or None, harmonics, Q, n
    ("bandpass_notch50_500hz", 500.0, (20.0, 200.0), 4, 50.0, 3, 30.0, 1500),
    ("bandpass_notch60_2khz", 2000.0, (20.0, 450.0), 4, 60.0, 3, 30.0, 2000),
    ("notch50_200hz_harmonic_at_nyquist_dropped", 200.0, None, 4, 50.0, 3, 30.0, 800),
    ("bandpass_order2_1khz", 1000.0, (10.0, 300.0), 2, None, 1, 30.0, 1000),
    ("bandpass_order3_wide_500hz", 500.0, (5.0, 240.0), 3, 50.0, 1, 10.0, 1000),
]


def design(fs, band, order, f0, harmonics, q):
    sos = []
    if band is not None:
        sos.extend(signal.butter(order, list(band), btype="bandpass", fs=fs, output="sos"))
    if f0 is not None:
        for k in range(1, harmonics + 1):
            f = k * f0
            if f >= fs / 2:
                break
            b, a = signal.iirnotch(f, q, fs=fs)
            sos.append(np.concatenate([b, a]))
    return np.array(sos)


def synthetic(fs, n, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    x = 0.3 * rng.standard_normal(n)
    for k, amp in [(1, 1.0), (2, 0.3), (3, 0.2)]:
        f = 50.0 * k if fs != 2000.0 else 60.0 * k
        if f < fs / 2:
            x += amp * np.sin(2 * np.pi * f * t + 0.1 * k)
    x += 0.5 * np.sin(2 * np.pi * 0.7 * t) + 2.0  # drift and offset
    x[n // 2 :] += 1.0  # a step
    return x


def main():
    out = {
        "generator": f"scipy {scipy.__version__}, numpy {np.__version__}",
        "cases": [],
    }
    for i, (name, fs, band, order, f0, harm, q, n) in enumerate(CASES):
        x = synthetic(fs, n, seed=i)
        sos = design(fs, band, order, f0, harm, q)
        y = signal.sosfilt(sos, x)
        out["cases"].append(
            {
                "name": name,
                "fs": fs,
                "bandpass_hz": list(band) if band else None,
                "bandpass_order": order,
                "notch_hz": f0,
                "notch_harmonics": harm,
                "notch_q": q,
                "sections": len(sos),
                "input": x.tolist(),
                "output": y.tolist(),
            }
        )
    if os.path.exists(UCI):
        m = sio.loadmat(UCI)
        # The first variable in the UCI layout order: cyl_ch1, first trial (row).
        x = np.asarray(m["cyl_ch1"][0], dtype=float)
        sos = design(500.0, (20.0, 200.0), 4, 50.0, 3, 30.0)
        out["uci"] = {
            "file": "female_1.mat",
            "variable": "cyl_ch1",
            "trial": 0,
            "fs": 500.0,
            "bandpass_hz": [20.0, 200.0],
            "bandpass_order": 4,
            "notch_hz": 50.0,
            "notch_harmonics": 3,
            "notch_q": 30.0,
            "output": signal.sosfilt(sos, x).tolist(),
        }
    with open("tests/golden/filters.json", "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
