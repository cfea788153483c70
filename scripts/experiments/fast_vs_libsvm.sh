#!/usr/bin/env bash
# The default coarse-to-fine search against the exhaustive libsvm grid, same build, same
# machine (issue #18): UCI DB1 per subject (10-fold CV window accuracy at the chosen point,
# and the search's points and seconds), and the multi-day sets (train on the first session,
# accuracy on every later one without adaptation: unibo-inail day 1 -> days 2-8 with
# docs/configs/envelope.toml's features, myo-armband training0 -> Test0, Test1 with
# docs/configs/recommended.toml's). The configurations' own [grid] is replaced by --grid.
#   scripts/experiments/fast_vs_libsvm.sh [out-dir]     (after cargo build --release)
# Then: python3 scripts/experiments/fast_vs_libsvm_table.py out-dir
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-target/fast-vs-libsvm}
BIN=${BIN:-target/release/myograsp}
D=../shared/datasets
mkdir -p "$OUT"
for g in fast libsvm; do
  for s in female_1 female_2 female_3 male_1 male_2; do
    [ -f "$OUT/uci_${s}.$g.json" ] || $BIN train --data $D/uci-semg-db1/$s.mat --grid $g \
      --out "$OUT/uci_${s}.$g.model.json" --report "$OUT/uci_${s}.$g.json" >/dev/null
  done
  echo "uci $g done" >&2
  for u in 4 5 6 7; do
    m="$OUT/unibo_u${u}.$g.model.json"
    [ -f "$m" ] || $BIN train --data $D/unibo-inail/user_${u}_day_1_posture_1.mat \
      --config docs/configs/envelope.toml --grid $g --out "$m" --report "$OUT/unibo_u${u}.$g.json" >/dev/null
    for d in 2 3 4 5 6 7 8; do
      r="$OUT/unibo_u${u}_day${d}.$g.eval.json"
      [ -f "$r" ] || $BIN eval --model "$m" --data $D/unibo-inail/user_${u}_day_${d}_posture_1.mat --report "$r" >/dev/null
    done
  done
  echo "unibo $g done" >&2
  for s in $(ls $D/myo-armband | grep '^Male'); do
    m="$OUT/myo_${s}.$g.model.json"
    [ -f "$m" ] || $BIN train --data $D/myo-armband/$s/training0.csv \
      --config docs/configs/recommended.toml --grid $g --out "$m" --report "$OUT/myo_${s}.$g.json" >/dev/null
    for t in Test0 Test1; do
      r="$OUT/myo_${s}_${t}.$g.eval.json"
      [ -f "$r" ] || $BIN eval --model "$m" --data $D/myo-armband/$s/$t.csv --report "$r" >/dev/null
    done
  done
  echo "myo $g done" >&2
done
