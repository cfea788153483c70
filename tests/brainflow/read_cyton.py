#!/usr/bin/env python3
"""BrainFlow's reading of an OpenBCI board, for tests/openbci.rs: opens the Cyton (or Cyton +
Daisy) on `--port` with BrainFlow's own serial driver, sets every channel's gain with the
board's channel-setting commands (BrainFlow scales by the gains it was told), streams until
`--samples` samples are in, and writes its EEG channels (µV, full precision) as CSV rows.

  python3 tests/brainflow/read_cyton.py --port /tmp/cyton0 [--daisy] --gain 8 --samples N --out bf.csv
"""

import argparse
import time

from brainflow.board_shim import BoardIds, BoardShim, BrainFlowInputParams

GAIN_DIGIT = {1: 0, 2: 1, 4: 2, 6: 3, 8: 4, 12: 5, 24: 6}
LETTERS = "12345678QWERTYUI"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", required=True)
    ap.add_argument("--daisy", action="store_true")
    ap.add_argument("--gain", type=int, default=24)
    ap.add_argument("--samples", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()

    BoardShim.disable_board_logger()
    board_id = BoardIds.CYTON_DAISY_BOARD if a.daisy else BoardIds.CYTON_BOARD
    params = BrainFlowInputParams()
    params.serial_port = a.port
    board = BoardShim(board_id, params)
    board.prepare_session()
    channels = 16 if a.daisy else 8
    if a.gain != 24:
        # One call for all channels: BrainFlow waits out its read timeout once per call.
        board.config_board(
            "".join(f"x{LETTERS[c]}0{GAIN_DIGIT[a.gain]}0110X" for c in range(channels))
        )
    board.start_stream()
    deadline = time.monotonic() + a.timeout
    while board.get_board_data_count() < a.samples and time.monotonic() < deadline:
        time.sleep(0.05)
    board.stop_stream()
    data = board.get_board_data()
    board.release_session()
    eeg = BoardShim.get_eeg_channels(board_id)
    n = data.shape[1]
    if n < a.samples:
        raise SystemExit(f"BrainFlow read {n} samples of {a.samples} within {a.timeout} s")
    with open(a.out, "w") as f:
        for i in range(a.samples):
            f.write(",".join(repr(float(data[c][i])) for c in eeg) + "\n")


if __name__ == "__main__":
    main()
