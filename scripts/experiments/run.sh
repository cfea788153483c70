#!/usr/bin/env bash
# Reproduces the training figures in docs/training.md on UCI DB1 (2 cores: about 2 hours,
# and about 2 more for the pooled libsvm-grid search, which is last and resumable).
# Usage: scripts/experiments/run.sh [OUTDIR]   (run from the repository root, after
# `cargo build --release`). Each run writes OUTDIR/<name>.json and OUTDIR/<name>.log.
set -euo pipefail
BIN=${BIN:-target/release/myograsp}
DATA=../shared/datasets/uci-semg-db1
OUT=${1:-target/experiments}
CFG=scripts/experiments
mkdir -p "$OUT"
run() { # name, then train arguments
  local name=$1; shift
  [ -f "$OUT/$name.json" ] && return 0
  /usr/bin/time -f "%e s wall" "$BIN" train --data "$DATA" "$@" --report "$OUT/$name.json" >"$OUT/$name.log" 2>&1
}
# Variants on a 3 × 3 grid around the best region, per subject (fast).
for v in baseline window500 featurepca none hudgins; do
  run "variant_$v" --per-subject --config "$CFG/$v.toml" --out "$OUT/models_$v"
done
# The required grids.
run paper_per_subject --per-subject --grid paper --out "$OUT/models_paper"
run paper_pooled --grid paper --loso --out "$OUT/paper_pooled_model.json"
run libsvm_per_subject --per-subject --grid libsvm --out "$OUT/models_libsvm"
run featurepca_libsvm_per_subject --per-subject --grid libsvm --config "$CFG/featurepca_libsvm.toml" --out "$OUT/models_fpca"
run reference_point_pooled --loso --config "$CFG/reference_point.toml" --out "$OUT/ref_pooled_model.json"
# The slow one: a checkpoint lets an interrupted run resume where it stopped.
run libsvm_pooled --grid libsvm --checkpoint "$OUT/libsvm_pooled.ckpt.json" --out "$OUT/libsvm_pooled_model.json"
