#!/usr/bin/env python3
"""Golden fixtures for the feature registry: LibEMG 2.0's own `FeatureExtractor`
(`libemg/feature_extractor.py`, loaded alone from LibEMG's sdist: the package pins NumPy < 2
and pulls GUI packages) on real and synthetic windows, and scipy's periodogram for EEG band
power.

Writes tests/golden/libemg.json. Run from the repository root:

    python3 -m venv venv && venv/bin/pip install "numpy<2" scipy scikit-learn PyWavelets librosa matplotlib
    pip download --no-deps --no-binary :all: libemg==2.0.3 && tar xzf libemg-2.0.3.tar.gz
    LIBEMG_SRC=libemg-2.0.3/libemg/feature_extractor.py venv/bin/python tests/golden/gen_libemg.py

Windows (channels × samples, as myograsp conditions them: each channel minus its mean over the
subject's recording, divided by its peak 250 ms moving RMS):
- `uci`: 16 windows of UCI DB1 female_1 (2 channels, 500 Hz, 125 samples), across classes;
- `myo`: 6 windows of myo-armband Male2 training0 (8 channels, 200 Hz, 50 samples), for the
  channel-pair (phasor) features and a 200 Hz rate;
- `params`: the UCI windows with every LibEMG parameter away from its default;
- `edge`: 77-sample windows of 3 channels at 1000 Hz that LibEMG meets in the field: noise,
  a constant, silence with two spikes, and coarse steps with ties and exact zeros;
- `eeg`: synthetic 2 s windows at 250 Hz (an alpha rhythm, theta, noise) for band power.

Every `*_fs` is given the recording's rate. COMP and MAVSLP (segments > 2) are computed one
window and one channel at a time, where LibEMG's batch forms are wrong (docs/features.md).
"""
import importlib.util
import json
import os
import sys

import numpy as np
import scipy.io as sio
from scipy import signal

SRC = os.environ.get("LIBEMG_SRC", "libemg-2.0.3/libemg/feature_extractor.py")
spec = importlib.util.spec_from_file_location("feature_extractor", SRC)
fe_mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fe_mod)
FE = fe_mod.FeatureExtractor()
FEATURES = FE.get_feature_list()
FS_PARAMS = ["MDF", "MNF", "SM", "DFTR", "WENG", "WV", "WWL", "WENT"]


def condition(x, rms_len):
    """x: samples × channels of a whole recording → (x − mean) / peak moving RMS."""
    x = x - x.mean(axis=0)
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x**2]), axis=0)
    ms = (c[rms_len:] - c[:-rms_len]) / rms_len
    return x / np.sqrt(ms.max(axis=0))


def uci_windows():
    m = sio.loadmat("../shared/datasets/uci-semg-db1/female_1.mat")
    classes = ["cyl", "hook", "lat", "palm", "spher", "tip"]
    trials = {c: np.stack([m[f"{c}_ch1"], m[f"{c}_ch2"]], axis=-1) for c in classes}
    whole = np.concatenate([t.reshape(-1, 2) for t in trials.values()])
    mean = whole.mean(axis=0)
    # Peak moving RMS over every trial (within trials), as myograsp's calibration.
    peak = np.zeros(2)
    for t in trials.values():
        for row in t:
            y = row - mean
            c = np.cumsum(np.vstack([np.zeros((1, 2)), y**2]), axis=0)
            ms = (c[125:] - c[:-125]) / 125
            peak = np.maximum(peak, np.sqrt(ms.max(axis=0)))
    out = []
    for k, c in enumerate(classes):
        for trial, start in [(k, 1000), (k + 7, 1750), (k + 13, 2250)][: 3 if k < 4 else 2]:
            w = (trials[c][trial, start : start + 125, :] - mean) / peak
            out.append(w.T)
    return np.array(out[:16]), 500.0


def myo_windows():
    path = "../shared/datasets/myo-armband/Male2/training0.csv"
    rows = [l for l in open(path) if not l.startswith("#")][1:]
    x = np.array([[float(v) for v in r.split(",")[2:]] for r in rows])
    y = condition(x, 50)
    starts = [100, 600, 1500, 2400, 3300, 4200]
    return np.array([y[s : s + 50].T for s in starts]), 200.0


def eeg_windows():
    rng = np.random.default_rng(3)
    fs = 250.0
    t = np.arange(500) / fs
    out = []
    for k in range(3):
        a = 2.0 * np.sin(2 * np.pi * 10.0 * t + k) + 0.7 * np.sin(2 * np.pi * 6.0 * t)
        b = 0.5 * np.sin(2 * np.pi * 20.0 * t) + 1.5 * np.sin(2 * np.pi * 2.0 * t + k)
        out.append(np.stack([a + 0.3 * rng.standard_normal(500), b + 0.3 * rng.standard_normal(500) + 1.0]))
    return np.array(out), fs


def edge_windows():
    rng = np.random.default_rng(11)
    n = 77
    noise = rng.standard_normal((3, n)) * 0.2
    const = np.full((3, n), 0.5)
    spikes = np.zeros((3, n))
    spikes[:, 20] = 1.0
    spikes[1, 50] = -0.7
    steps = np.round(rng.standard_normal((3, n)) * 2.0) / 4.0
    return np.array([noise, const, spikes, steps]), 1000.0


def libemg_all(w, fs, params):
    res = {}
    for f in FEATURES:
        p = {k: v for k, v in params.items() if k.startswith(f + "_")}
        if f in FS_PARAMS:
            p[f + "_fs"] = fs
        if f == "COMP" or (f == "MAVSLP" and p.get("MAVSLP_segment", 2) > 2):
            # One window (and for COMP one channel) at a time: LibEMG's batch form mixes them.
            rows = []
            for i in range(w.shape[0]):
                if f == "COMP":
                    rows.append([float(FE.getCOMPfeat(w[i : i + 1, c : c + 1, :])) for c in range(w.shape[1])])
                else:
                    rows.append(FE.getMAVSLPfeat(w[i : i + 1], **p).reshape(-1).tolist())
            res[f] = rows
            continue
        with np.errstate(all="ignore"):
            v = getattr(FE, f"get{f}feat")(w, **p)
        res[f] = np.asarray(v, dtype=float).reshape(w.shape[0], -1).tolist()
    return res


def checks(w, fs):
    """What the Rust test needs beside LibEMG's values: WENT with 0 · ln 0 taken as 0 (where
    LibEMG's is NaN: a band with an exact zero coefficient), and whether each MDF's
    half-power point is a tie (a flat spectrum puts it on a bin edge, decided by rounding)."""
    import pywt

    order = int(np.floor(np.log(fs / 2) / np.log(2) - 1))
    with np.errstate(all="ignore"):
        bands = pywt.wavedec(w, wavelet="sym8", level=order, axis=2)
        went = []
        for c in bands:
            p = c**2 / np.sum(c**2, axis=2, keepdims=True)
            went.append(-np.sum(np.where(p > 0, p * np.log(np.where(p > 0, p, 1.0)), 0.0), axis=2))
        went = np.hstack(went)
    nfft = 1 << (w.shape[2] - 1).bit_length()
    spec = np.fft.fft(w, nfft, axis=2) / w.shape[2]
    pw = np.real(spec * np.conj(spec))[:, :, : nfft // 2]
    total = pw.sum(axis=2, keepdims=True)
    cum = np.cumsum(pw, axis=2)
    tie = np.any(np.abs(cum - total / 2) <= 1e-9 * total, axis=2)
    return {"WENT_defined": went.tolist(), "MDF_tie": tie.tolist()}


def nan_to_null(o):
    if isinstance(o, float):
        return o if np.isfinite(o) else None
    if isinstance(o, list):
        return [nan_to_null(v) for v in o]
    if isinstance(o, dict):
        return {k: nan_to_null(v) for k, v in o.items()}
    return o


def band_powers(w, fs):
    bands = [(0.5, 4.0), (4.0, 8.0), (8.0, 13.0), (13.0, 30.0), (30.0, 45.0)]
    nfft = 1 << (w.shape[2] - 1).bit_length()
    f, p = signal.periodogram(w, fs=fs, window="boxcar", nfft=nfft, detrend="constant", scaling="density", axis=2)
    df = f[1] - f[0]
    absolute = np.stack([p[:, :, (f >= lo) & (f < hi)].sum(axis=2) * df for lo, hi in bands], axis=2)
    relative = absolute / absolute.sum(axis=2, keepdims=True)
    return absolute, relative


def main():
    out = {"generator": f"LibEMG 2.0.3 feature_extractor.py, numpy {np.__version__}", "cases": []}
    uci, fs = uci_windows()
    out["cases"].append({"name": "uci", "fs": fs, "params": {}, "windows": uci.tolist(), "features": libemg_all(uci, fs, {})})
    myo, fs2 = myo_windows()
    out["cases"].append({"name": "myo", "fs": fs2, "params": {}, "windows": myo.tolist(), "features": libemg_all(myo, fs2, {})})
    params = {
        "WAMP_threshold": 0.05, "SSC_threshold": 1e-4, "AR_order": 6, "CC_order": 6,
        "MAVSLP_segment": 3, "TM_order": 4, "SM_order": 3, "SAMPEN_dim": 3,
        "SAMPEN_tolerance": 0.2, "FUZZYEN_dim": 3, "FUZZYEN_tolerance": 0.25, "FUZZYEN_win": 3,
    }
    out["cases"].append({"name": "params", "fs": fs, "params": params, "windows": uci.tolist(), "features": libemg_all(uci, fs, params)})
    edge, fs4 = edge_windows()
    out["cases"].append({"name": "edge", "fs": fs4, "params": {}, "windows": edge.tolist(), "features": libemg_all(edge, fs4, {})})
    for case in out["cases"]:
        case["checks"] = checks(np.array(case["windows"]), case["fs"])
    eeg, fs3 = eeg_windows()
    a, r = band_powers(eeg, fs3)
    out["eeg"] = {"fs": fs3, "windows": eeg.tolist(), "absolute": a.tolist(), "relative": r.tolist()}
    with open("tests/golden/libemg.json", "w") as f:
        json.dump(nan_to_null(out), f)


if __name__ == "__main__":
    main()
