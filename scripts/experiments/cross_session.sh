#!/usr/bin/env bash
# Cross-session protocol (docs/cross-session.md): for each wearer, train on the first
# session(s), evaluate every later session with each --adapt level, and print one table.
#   scripts/experiments/cross_session.sh [unibo-config.toml] [myo-config.toml] [out-dir]
# Defaults: docs/configs/envelope.toml for the MyoBock envelopes of unibo-inail,
# docs/configs/recommended.toml for the raw sEMG of myo-armband. `default` for either
# trains with no --config (the built-in configuration).
# Needs a release build (cargo build --release) and ../shared/datasets beside the repo.
# ADAPT (environment) lists the --adapt levels; the tables get a column for each.
set -euo pipefail
cd "$(dirname "$0")/../.."
CFG=${1:-docs/configs/envelope.toml}
CFG_MYO=${2:-docs/configs/recommended.toml}
OUT=${3:-target/cross-session/$(basename "$CFG" .toml)-$(basename "$CFG_MYO" .toml)}
BIN=${BIN:-target/release/myograsp}
U=../shared/datasets/unibo-inail
M=../shared/datasets/myo-armband
mkdir -p "$OUT"
cfg_args() { [ "$1" = default ] || printf -- '--config\n%s\n' "$1"; }
mapfile -t UNIBO_CFG < <(cfg_args "$CFG")
mapfile -t MYO_CFG < <(cfg_args "$CFG_MYO")
ADAPT=${ADAPT:-none unsupervised labelled:1}  # e.g. ADAPT="none labelled:1+unsupervised"
run_eval() { # model data tag
  for a in $ADAPT; do
    $BIN eval --model "$1" --data "$2" --adapt "$a" --report "$OUT/$3.${a/:/}.json" >/dev/null
  done
}
# unibo-inail: day 1 -> days 2-8, and days 1-2 -> days 3-8.
for u in 4 5 6 7; do
  $BIN train --data $U/user_${u}_day_1_posture_1.mat "${UNIBO_CFG[@]}" --out "$OUT/unibo_u${u}_d1.json" >/dev/null
  $BIN train --data $U/user_${u}_day_1_posture_1.mat --data $U/user_${u}_day_2_posture_1.mat \
    "${UNIBO_CFG[@]}" --out "$OUT/unibo_u${u}_d12.json" >/dev/null
  for d in 2 3 4 5 6 7 8; do
    run_eval "$OUT/unibo_u${u}_d1.json" $U/user_${u}_day_${d}_posture_1.mat "unibo_d1_u${u}_day${d}"
    if [ "$d" -ge 3 ]; then
      run_eval "$OUT/unibo_u${u}_d12.json" $U/user_${u}_day_${d}_posture_1.mat "unibo_d12_u${u}_day${d}"
    fi
  done
  echo "unibo user $u done" >&2
done
# myo-armband: training0 -> Test0, Test1.
for s in $(ls $M | grep '^Male'); do
  $BIN train --data $M/$s/training0.csv "${MYO_CFG[@]}" --out "$OUT/myo_${s}.json" >/dev/null
  for t in Test0 Test1; do
    run_eval "$OUT/myo_${s}.json" $M/$s/$t.csv "myo_${s}_${t}"
  done
  echo "myo $s done" >&2
done
python3 scripts/experiments/cross_session_table.py "$OUT"
