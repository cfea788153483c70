#!/usr/bin/env bash
# Fuzzes every parser of outside bytes with AFL++ on the stable toolchain (`cargo afl`).
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]   (default 600 s, every target;
# two targets at a time on 2 cores). Needs `cargo install cargo-afl` (it builds AFL++ on
# first use). Targets are fuzz/afl/src/bin/<target>.rs, each calling
# myograsp::fuzzing::<target>; seeds are fuzz/seeds/<target>. Each run's statistics are in
# fuzz/logs/<target>.log; an input that crashes or hangs a target is copied to
# fuzz/regressions/<target>/, which tests/fuzz_corpus.rs replays in every `cargo test`.
# Memory is not limited here (AFL's -m limit on address space stalls the targets' start-up);
# tests/memory_bound.rs holds the memory bound on hostile files instead. -t 5000: an input
# that takes a parser more than 5 s is saved as a hang.
# (fuzz/fuzz_targets/ holds the same targets for cargo-fuzz, for a nightly toolchain.)
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-600}
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(mat csv edf frame protocol model config grasps cues decisions filters)
mkdir -p fuzz/logs
(cd fuzz/afl && cargo afl build --release)
export AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1 \
  AFL_NO_AFFINITY=1
one() {
  local t=$1 secs=$2 out="fuzz/afl/out/$1"
  rm -rf "$out"
  mkdir -p "$out"
  (cd fuzz/afl && cargo afl fuzz -i "../seeds/$t" -o "out/$t" -m none -t 5000 -V "$secs" \
    "target/release/$t") >"fuzz/logs/$t.log" 2>&1 || echo "$t: afl-fuzz exited $? (see fuzz/logs/$t.log)"
  for kind in crashes hangs; do
    if compgen -G "$out/default/$kind/id:*" >/dev/null; then
      mkdir -p "fuzz/regressions/$t"
      for f in "$out"/default/"$kind"/id:*; do
        cp "$f" "fuzz/regressions/$t/$kind-$(sha1sum "$f" | cut -c1-16)"
      done
      echo "$t: $(ls "$out"/default/"$kind"/id:* | wc -l) $kind, copied to fuzz/regressions/$t"
    fi
  done
  local stats="$out/default/fuzzer_stats"
  if [ -f "$stats" ]; then
    echo "$t: $(awk -F' : ' '/^execs_done/{e=$2} /^corpus_count/{c=$2} /^saved_crashes/{x=$2} /^saved_hangs/{h=$2} /^bitmap_cvg/{b=$2} END{print e" execs in '"$secs"' s, corpus "c", coverage "b", crashes "x", hangs "h}' "$stats")"
  fi
}
export -f one
printf '%s\n' "${TARGETS[@]}" | xargs -P 2 -I{} bash -c "one {} $SECS"
