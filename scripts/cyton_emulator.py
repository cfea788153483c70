#!/usr/bin/env python3
"""An OpenBCI Cyton (or Cyton + Daisy) on a pseudo-terminal, as the board and its dongle
speak over serial (docs.openbci.com: Cyton SDK, Cyton data format).

It answers the soft reset `v` with a banner ending in `$$$`, `d` (defaults), `c`/`C`
(8/16 channels) and the channel-setting commands `x…X` (each channel's gain is tracked),
starts streaming on `b` and stops on `s`. Packets are 33 bytes: 0xA0, the sample number,
8 channels of 24-bit big-endian two's complement, 6 aux bytes, footer 0xC0. With a Daisy,
an even sample number carries channels 9-16 and the odd one after it channels 1-8.

The signal is a recording's (a myograsp CSV file, `--recording`; its channels are laid
round the board's, channel k taking the recording's channel k mod n, the Daisy's channels
taken `--daisy-offset` rows later) or, without one, a seeded synthetic sEMG. Values are
physical (µV, `--uv-per-unit` converts the recording's units) and become counts at the
gain the host set: counts = round(µV / (4.5 V / gain / (2^23 - 1))), clamped to 24 bits.

  scripts/cyton_emulator.py --link /tmp/cyton0 [--daisy] [--recording rec.csv] [--samples N]

prints `ready <device>` once the device exists (`--link` is a symlink to it). Standard
library only. Tests use `--dump` (the counts of every sample sent, one CSV row each) and
`--log` (every command received).
"""

import argparse
import math
import os
import random
import select
import sys
import time
import tty

GAINS = [1, 2, 4, 6, 8, 12, 24]
LETTERS = "12345678QWERTYUI"
BANNER = (
    "OpenBCI V3 8-16 channel\n"
    "On Board ADS1299 Device ID: 0x3E\n"
    "{daisy}"
    "LIS3DH Device ID: 0x33\n"
    "Firmware: v3.1.2\n"
    "$$$"
)


def uv_per_count(gain):
    return 4.5 / 8388607.0 / gain * 1e6


def read_recording(path, uv_per_unit):
    """The channel columns of a myograsp CSV file, as rows of µV."""
    rows, header = [], None
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            cells = line.split(",")
            if header is None:
                header = cells
                keep = [i for i, h in enumerate(header) if h not in ("label", "trial", "sample")]
                continue
            rows.append([float(cells[i]) * uv_per_unit for i in keep])
    if not rows:
        sys.exit(f"{path}: no samples")
    return rows


def synthetic(n, channels, seed):
    """Bursts of band-limited noise, 100 µV at rest, 1 mV in a contraction."""
    rng = random.Random(seed)
    state = [0.0] * channels
    out = []
    for i in range(n):
        level = 1000.0 if (i // 500) % 2 else 100.0
        row = []
        for c in range(channels):
            state[c] = 0.6 * state[c] + rng.gauss(0.0, level)
            row.append(state[c] + 50.0 * math.sin(2 * math.pi * 50 * i / 250))
        out.append(row)
    return out


def packet(sample, counts):
    b = bytearray([0xA0, sample & 0xFF])
    for c in counts:
        c = max(-(1 << 23), min((1 << 23) - 1, c))
        b += (c & 0xFFFFFF).to_bytes(3, "big")
    b += bytes(6)
    b.append(0xC0)
    return bytes(b)


class Board:
    def __init__(self, args, rows):
        self.args = args
        self.rows = rows
        self.daisy_present = args.daisy
        self.channels = 16 if args.daisy else 8
        self.gains = [24] * 16
        self.streaming = False
        self.sent = 0
        self.sessions = 0
        self.pending = b""
        self.log = open(args.log, "w") if args.log else None
        self.dump = open(args.dump, "w") if args.dump else None
        self.t0 = None

    def note(self, text):
        if self.log:
            self.log.write(text + "\n")
            self.log.flush()

    def counts(self, i):
        """The counts of sample i (all 16 channels; a Cyton sends the first 8)."""
        n = len(self.rows)
        width = len(self.rows[0])
        out = []
        for ch in range(16):
            row = self.rows[(i + (self.args.daisy_offset if ch >= 8 else 0)) % n]
            uv = row[ch % width]
            out.append(round(uv / uv_per_count(self.gains[ch])))
        return out

    def command(self, data):
        """Handles the bytes the host wrote; returns the answer."""
        self.pending += data
        answer = b""
        while self.pending:
            c = chr(self.pending[0])
            if c == "x":
                if len(self.pending) < 9:
                    break
                cmd = self.pending[:9].decode("latin-1")
                self.pending = self.pending[9:]
                self.note(cmd)
                ch = LETTERS.find(cmd[1])
                if cmd[8] != "X" or ch < 0 or ch >= self.channels or not "0" <= cmd[3] <= "6":
                    answer += b"Failure: invalid channel setting$$$"
                else:
                    self.gains[ch] = GAINS[int(cmd[3])]
                    answer += f"Success: Channel set for {ch + 1}$$$".encode()
                continue
            self.pending = self.pending[1:]
            self.note(c)
            if c == "v":
                self.streaming = False
                self.gains = [24] * 16
                daisy = "On Daisy ADS1299 Device ID: 0x3E\n" if self.daisy_present else ""
                answer += BANNER.format(daisy=daisy).encode()
            elif c == "d":
                self.gains = [24] * 16
                answer += b"updating channel settings to default$$$"
            elif c == "C":
                if self.daisy_present:
                    self.channels = 16
                    answer += b"daisy attached16$$$"
                else:
                    answer += b"no daisy to attach!8$$$"
            elif c == "c":
                self.channels = 8
                answer += b"daisy removed$$$" if self.daisy_present else b"no daisy to remove$$$"
            elif c == "b":
                self.streaming = True
                self.sent = 0
                self.t0 = time.monotonic()
            elif c == "s":
                if self.streaming:
                    self.sessions += 1
                self.streaming = False
        return answer

    def packets(self, budget):
        """The next packets of the session, at most `budget` samples' worth."""
        limit = self.args.samples
        out = bytearray()
        rate = 250.0 if self.channels == 8 else 125.0
        if self.args.realtime:
            due = int((time.monotonic() - self.t0) * rate) + 1
            budget = min(budget, due - self.sent)
        while budget > 0 and (limit is None or self.sent < limit):
            c = self.counts(self.sent)
            if self.dump:
                self.dump.write(",".join(str(v) for v in c[: self.channels]) + "\n")
            if self.channels == 8:
                out += packet(self.sent, c[:8])
            else:
                out += packet(2 * self.sent, c[8:])
                out += packet(2 * self.sent + 1, c[:8])
            self.sent += 1
            budget -= 1
        return bytes(out)

    def done(self):
        return self.args.samples is not None and self.sent >= self.args.samples


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--link", required=True, help="a symlink to the emulated device")
    ap.add_argument("--daisy", action="store_true", help="a Cyton with a Daisy (16 channels)")
    ap.add_argument("--recording", help="a myograsp CSV recording to play (else synthetic)")
    ap.add_argument("--uv-per-unit", type=float, default=1.0, help="µV per recording unit")
    ap.add_argument("--daisy-offset", type=int, default=1000, help="rows between the board's and the Daisy's samples")
    ap.add_argument("--samples", type=int, help="samples per session (default: unbounded)")
    ap.add_argument("--after", choices=["wait", "unplug"], default="wait",
                    help="when the samples run out: wait silently for `s`, or unplug (close the device)")
    ap.add_argument("--realtime", action="store_true", help="pace packets at the board's rate")
    ap.add_argument("--sessions", type=int, default=1, help="exit after this many sessions (a `b` then an `s`)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dump", help="write the counts of every sample sent (CSV) here")
    ap.add_argument("--log", help="write every command received here")
    args = ap.parse_args()

    if args.recording:
        rows = read_recording(args.recording, args.uv_per_unit)
    else:
        rows = synthetic(5000, 16, args.seed)
    board = Board(args, rows)

    master, slave = os.openpty()
    tty.setraw(slave)
    # Never blocked by a host that stopped reading: its `s` must still be heard.
    os.set_blocking(master, False)
    name = os.ttyname(slave)
    # The slave stays open here too, so the device outlives a host that closes it between
    # BrainFlow's calls; it is closed to unplug.
    try:
        os.unlink(args.link)
    except FileNotFoundError:
        pass
    os.symlink(name, args.link)
    print(f"ready {name}", flush=True)

    out = b""
    try:
        while board.sessions < args.sessions:
            # In real time the packets come due with the clock (the select's timeout paces
            # the loop); as fast as possible, whenever the host can take more.
            more = board.streaming and not board.done() and not args.realtime
            want_write = bool(out) or more
            r, w, _ = select.select([master], [master] if want_write else [], [], 0.004)
            if r:
                try:
                    data = os.read(master, 4096)
                except BlockingIOError:
                    data = b""
                except OSError:
                    break  # the host side is gone for good
                if data:
                    out += board.command(data)
            if board.streaming and not board.done() and len(out) < 8192:
                out += board.packets(64)
            if out and w:
                try:
                    out = out[os.write(master, out[:4096]):]
                except BlockingIOError:
                    pass
            if board.streaming and board.done() and not out and args.after == "unplug":
                # A moment for the host to read the last packet, then the cable goes.
                time.sleep(0.3)
                board.note("unplugged")
                break
    finally:
        os.close(master)
        os.close(slave)
        try:
            os.unlink(args.link)
        except FileNotFoundError:
            pass


if __name__ == "__main__":
    main()
