#!/usr/bin/env bash
# `myograsp features` on UCI DB1 against the NumPy/SciPy/PyWavelets reference
# (tests/golden/uci_features.py full), alternating, ROUNDS times, wall time of each whole
# command (reading the MAT-files, calibrating, extracting, writing the CSV), and the two
# tables compared value by value at the end.
#   scripts/experiments/features_vs_reference.sh [out-dir] [rounds]   (after cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-target/features-vs-reference}
ROUNDS=${2:-3}
BIN=${BIN:-target/release/myograsp}
mkdir -p "$OUT"
for r in $(seq 1 "$ROUNDS"); do
  t0=$(date +%s.%N)
  $BIN features --data ../shared/datasets/uci-semg-db1 --out "$OUT/myograsp.csv" >/dev/null 2>&1
  t1=$(date +%s.%N)
  python3 tests/golden/uci_features.py full "$OUT/reference.csv" >/dev/null
  t2=$(date +%s.%N)
  echo "$r myograsp $(echo "$t1 - $t0" | bc) s, reference $(echo "$t2 - $t1" | bc) s"
done | tee "$OUT/times.txt"
python3 tests/golden/uci_features.py compare "$OUT/myograsp.csv"
