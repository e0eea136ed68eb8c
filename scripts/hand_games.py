"""Play games in the real terminal recorder, as a person at the keyboard would: ``anc record``
on a pseudo-terminal, keys written when the screen says so.

The player reads the recorder's status line: it taps the left arrow (the wall moves in) until
the squeeze reads "in range", waits a while, releases the ball with space, and then either
idles (``low``: a passive wall) or rolls bulges by holding the up arrow in bursts (``high``),
tapping left again when the squeeze slackens. Its habits (the squeeze it aims for, the waits,
the bursts) are drawn from its seed; the keys land when the real clock says, so a game is
recorded data, not a reproducible computation: the trace it writes is what replays exactly.

    python scripts/hand_games.py low 1 traces/low/held-out/hand-1.h5
"""

from __future__ import annotations

import os
import pty
import re
import select
import sys
import time
from pathlib import Path

import numpy as np

ANC = Path(sys.executable).parent / "anc"
LEFT, UP, SPACE, QUIT = b"\x1b[D", b"\x1b[A", b" ", b"q"
SQUEEZE = re.compile(rb"squeeze\s+([\d.]+) cm")
REPEAT_S = 0.033  # a terminal's autorepeat: every 33 ms


class Terminal:
    """``anc record`` on a pseudo-terminal; what it prints is kept."""

    def __init__(self, args: list[str]) -> None:
        self.pid, self.fd = pty.fork()
        if self.pid == 0:
            os.environ.update(COLUMNS="110", LINES="45", TERM="xterm-256color")
            os.execv(args[0], args)
        self.screen = bytearray()
        self.status: int | None = None  # the exit status, once the recorder has ended

    def alive(self) -> bool:
        """Whether the recorder still runs (its game may end before the player stops)."""
        if self.status is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.status = os.waitstatus_to_exitcode(status)
        return self.status is None

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            if select.select([self.fd], [], [], min(left, 0.01))[0]:
                try:
                    self.screen.extend(os.read(self.fd, 65536))
                except OSError:
                    return

    def key(self, data: bytes, hold_s: float = 0.0) -> None:
        """Press a key, holding it ``hold_s`` as autorepeat sends it (nothing once the
        recorder has ended: no one would read it, and the writes would fill the terminal)."""
        end = time.monotonic() + hold_s
        while self.alive():
            os.write(self.fd, data)
            if time.monotonic() >= end:
                return
            self.pump(REPEAT_S)

    def squeeze_cm(self) -> float:
        """The squeeze the status line shows now, cm."""
        found = SQUEEZE.findall(bytes(self.screen[-4000:]))
        return float(found[-1]) if found else 0.0

    def finish(self, timeout: float = 60.0) -> int:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.pump(0.1)
            if not self.alive():
                return self.status
        os.kill(self.pid, 9)
        raise RuntimeError("the recorder did not end")


def play(kind: str, seed: int, out: Path, seconds: float = 20.0) -> int:
    rng = np.random.default_rng(seed)
    aim_cm = rng.uniform(1.5, 5.0)  # the squeeze this player is happy with
    term = Terminal([str(ANC), "record", "--seconds", str(seconds), "--tap-hold", "0.15",
                     "--out", str(out), "--quiet"])
    began = time.monotonic()
    term.pump(rng.uniform(1.0, 2.5))  # looks at the screen, then starts
    while term.squeeze_cm() < aim_cm and time.monotonic() - began < seconds / 2:
        term.key(LEFT, rng.uniform(0.0, 0.2))  # a tap, or a short hold
        term.pump(rng.uniform(0.25, 0.5))  # watches the wall settle
    term.pump(rng.uniform(0.3, 3.0))
    term.key(SPACE)
    released, delay = time.monotonic(), rng.uniform(0.2, 1.0)
    while term.alive() and time.monotonic() - began < seconds + 5.0:
        if kind == "high" and time.monotonic() - released > delay:
            term.key(UP, rng.uniform(0.5, 2.5))
            if term.squeeze_cm() < 0.5 * aim_cm:
                term.key(LEFT, 0.1)
            term.pump(rng.uniform(0.1, 0.6))
        else:
            term.pump(0.2)
    return term.finish()


def main() -> None:
    kind, seed, out = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
    if kind not in ("low", "high"):
        raise SystemExit("usage: hand_games.py low|high SEED OUT.h5")
    status = play(kind, seed, out)
    print(f"{out}: recorder exit {status}")
    raise SystemExit(status)


if __name__ == "__main__":
    main()
