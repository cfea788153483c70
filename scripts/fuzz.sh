#!/usr/bin/env bash
# Fuzzes every parser of outside bytes with cargo-fuzz (libFuzzer, nightly toolchain).
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]   (default 600 s, every target;
# two targets at a time on 2 cores). Needs `cargo install cargo-fuzz` and `rustup toolchain
# install nightly`. The corpus grows in fuzz/corpus/<target> (minimise it with
# `cargo +nightly fuzz cmin <target>` before committing); each run's statistics are in
# fuzz/logs/<target>.log; an input that crashes a target is copied to
# fuzz/regressions/<target>/, which tests/fuzz_corpus.rs replays in every `cargo test`.
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-600}
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(mat csv frame protocol model config grasps)
mkdir -p fuzz/logs
cargo +nightly fuzz build --release
one() {
  local t=$1 secs=$2
  mkdir -p "fuzz/corpus/$t" "fuzz/artifacts/$t"
  # -rss_limit_mb: a parser must not need more than 1 GB for any input.
  if ! cargo +nightly fuzz run --release "$t" "fuzz/corpus/$t" "fuzz/seeds/$t" -- \
      -max_total_time="$secs" -rss_limit_mb=1024 -print_final_stats=1 >"fuzz/logs/$t.log" 2>&1; then
    echo "$t: CRASH (see fuzz/logs/$t.log)"
  fi
  if compgen -G "fuzz/artifacts/$t/*" >/dev/null; then
    mkdir -p "fuzz/regressions/$t"
    cp fuzz/artifacts/"$t"/* "fuzz/regressions/$t/"
  fi
  echo "$t: $(grep -E 'stat::number_of_executed_units' "fuzz/logs/$t.log" | awk '{print $2}') execs in $secs s"
}
export -f one
printf '%s\n' "${TARGETS[@]}" | xargs -P 2 -I{} bash -c "one {} $SECS"
