#!/usr/bin/env python3
"""Any board BrainFlow reads, as myograsp's CSV recording format on standard output, so that
`myograsp stream --input -` (or `myograsp record --input -`) decides from it live:

  python3 scripts/brainflow_bridge.py --board synthetic --channels 1-2 \
    | myograsp stream --model models/w01.json --input - --hand sim

`--board` takes a BrainFlow board name (`synthetic`, `cyton`, `ganglion`, `cyton-daisy`, any
`BoardIds` member in lower case with `-` or `_`) or its number; `--serial-port`,
`--mac-address`, `--ip-address`, `--ip-port`, `--serial-number` and `--other-info` are
BrainFlow's `BrainFlowInputParams`. The board's EXG channels (EMG/EEG, µV) are written,
`--channels` choosing among them (1-based: `1-4`, `1,3,5`). The header carries `# fs_hz:`
(the board's rate), `# subject:` and the channel names; a row per sample follows, flushed
every `--chunk-ms`. Ends after `--seconds` (default: until stopped), or when myograsp stops
reading; the session is always released. Needs `pip install brainflow`.
"""

import argparse
import signal
import sys
import time

from brainflow.board_shim import BoardIds, BoardShim, BrainFlowInputParams


def board_id(name):
    try:
        return int(name)
    except ValueError:
        pass
    key = name.upper().replace("-", "_")
    for candidate in (key, key + "_BOARD"):
        if candidate in BoardIds.__members__:
            return BoardIds[candidate].value
    known = ", ".join(sorted(m.lower().removesuffix("_board") for m in BoardIds.__members__))
    raise SystemExit(f"--board {name}: BrainFlow has no such board (it knows: {known})")


def pick(spec, available):
    if not spec:
        return list(range(len(available)))
    out = []
    for part in spec.replace("+", ",").split(","):
        a, _, b = part.partition("-")
        lo, hi = int(a), int(b or a)
        if not 1 <= lo <= hi <= len(available):
            raise SystemExit(f"--channels {spec}: the board has EXG channels 1-{len(available)}")
        out.extend(range(lo - 1, hi))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--board", required=True)
    ap.add_argument("--channels", help="EXG channels to write, 1-based (default: all)")
    ap.add_argument("--seconds", type=float, help="stop after this long (default: until stopped)")
    ap.add_argument("--subject", help="the wearer (default: none; the model's own calibration then)")
    ap.add_argument("--chunk-ms", type=float, default=20.0)
    for p in ("serial-port", "mac-address", "ip-address", "serial-number", "other-info"):
        ap.add_argument(f"--{p}", default="")
    ap.add_argument("--ip-port", type=int, default=0)
    a = ap.parse_args()

    BoardShim.disable_board_logger()
    bid = board_id(a.board)
    params = BrainFlowInputParams()
    params.serial_port = a.serial_port
    params.mac_address = a.mac_address
    params.ip_address = a.ip_address
    params.ip_port = a.ip_port
    params.serial_number = a.serial_number
    params.other_info = a.other_info
    exg = BoardShim.get_exg_channels(bid)
    chosen = [exg[i] for i in pick(a.channels, exg)]
    try:
        names = BoardShim.get_eeg_names(bid)
    except Exception:
        names = []
    labels = [
        names[exg.index(c)] if exg.index(c) < len(names) else f"ch{exg.index(c) + 1}"
        for c in chosen
    ]
    fs = BoardShim.get_sampling_rate(bid)

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    board = BoardShim(bid, params)
    out = sys.stdout
    written = 0
    board.prepare_session()
    try:
        board.start_stream()
        out.write(f"# myograsp recording v1\n# fs_hz: {fs}\n")
        if a.subject:
            out.write(f"# subject: {a.subject}\n")
        out.write(f"# source: BrainFlow board {bid}\n")
        out.write(",".join(labels) + "\n")
        out.flush()
        start = time.monotonic()
        while not stop and (a.seconds is None or time.monotonic() - start < a.seconds):
            time.sleep(a.chunk_ms / 1000.0)
            data = board.get_board_data()
            rows = data.shape[1]
            if rows:
                lines = (
                    ",".join(repr(float(data[c][i])) for c in chosen) for i in range(rows)
                )
                out.write("\n".join(lines) + "\n")
                out.flush()
                written += rows
    except BrokenPipeError:
        pass  # myograsp stopped reading
    finally:
        try:
            board.stop_stream()
        except Exception:
            pass
        board.release_session()
        print(f"brainflow_bridge: {written} samples at {fs} Hz", file=sys.stderr)
        try:
            out.close()
        except BrokenPipeError:
            pass


if __name__ == "__main__":
    main()
