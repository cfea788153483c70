#!/usr/bin/env bash
# Ten minutes from an emulated Cyton in real time (250 Hz, 8 channels, gain 24) through
# `myograsp record`: prints record's report (samples lost, gaps) and the emulator's count.
#   scripts/experiments/cyton_realtime.sh [seconds]   (default 600)
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds="${1:-600}"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
half=$(python3 -c "print($seconds / 2)")
cat >"$dir/protocol.toml" <<TOML
fs_hz = 250.0
channels = 8
repetitions = 1
contraction_s = $half
rest_s = $half
countdown_s = 0
[[cues]]
label = "fist"
prompt = "make a fist"
TOML
cargo build --release -q
python3 scripts/cyton_emulator.py --link "$dir/cyton" --realtime --dump "$dir/dump.csv" >/dev/null &
emu=$!
sleep 1
start=$(date +%s.%N)
target/release/myograsp record --input "cyton:$dir/cyton" --protocol "$dir/protocol.toml" --out "$dir/session.csv" 2>&1 | grep -v '^\s*\[\|in [0-9]…'
end=$(date +%s.%N)
wait "$emu" || true
rows=$(grep -vc '^#' "$dir/session.csv")
echo "recorded rows (header included): $rows; emulator sent $(wc -l <"$dir/dump.csv") samples; wall $(python3 -c "print(round($end - $start, 1))") s"
