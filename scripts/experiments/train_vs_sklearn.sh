#!/usr/bin/env bash
# Issue #18's training goal, side by side on one machine: for each UCI DB1 subject, the
# default `myograsp train` (search + 10-fold evaluation + final model, wall time of the whole
# command) and scikit-learn's 10-fold cross-validation of the one (C, gamma) point myograsp
# chose, on the same windows (`myograsp features`' CSV), alternating, ROUNDS times.
#   scripts/experiments/train_vs_sklearn.sh [out-dir] [rounds]   (after cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-target/train-vs-sklearn}
ROUNDS=${2:-3}
BIN=${BIN:-target/release/myograsp}
D=../shared/datasets/uci-semg-db1
mkdir -p "$OUT"
[ -f "$OUT/uci.csv" ] || $BIN features --data $D --out "$OUT/uci.csv" >/dev/null
for r in $(seq 1 "$ROUNDS"); do
  for s in female_1 female_2 female_3 male_1 male_2; do
    t0=$(date +%s.%N)
    $BIN train --data $D/$s.mat --out "$OUT/$s.model.json" --report "$OUT/$s.r$r.json" >/dev/null
    t1=$(date +%s.%N)
    read -r lc lg < <(python3 -c "import json;b=json.load(open('$OUT/$s.r$r.json'))['grid']['best'];print(b['log2_c'],b['log2_gamma'])")
    sk=$(python3 scripts/experiments/sklearn_point_cv.py "$OUT/uci.csv" --subject $s --log2-c "$lc" --log2-gamma "$lg")
    echo "$r $s myograsp $(echo "$t1 - $t0" | bc) s | sklearn: $sk"
  done
done | tee "$OUT/times.txt"
