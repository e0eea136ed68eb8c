"""Reading keys from the terminal without blocking (POSIX termios).

The terminal goes into cbreak mode (no echo, no line buffering; Ctrl-C still interrupts) for
the block, and its settings are restored on the way out whatever happens: a normal end, an
exception or Ctrl-C.

Ctrl-C only marks the keyboard; the next :meth:`TerminalKeyboard.poll` raises
KeyboardInterrupt, in the game loop. Python's own handler raises it wherever the main thread
happens to be, and if that is a finaliser (a garbage-collected object's destructor) the
interrupt is printed and swallowed: the game would play on.
"""

from __future__ import annotations

import os
import select
import signal
import termios
import tty
from collections.abc import Iterator
from contextlib import contextmanager

from anc_cli.view.keys import decode


class TerminalKeyboard:
    """Keys typed on the terminal ``fd``: ``poll()`` returns those that arrived."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self._pending = b""
        self.interrupted = False

    def interrupt(self, signum: int, frame: object) -> None:
        """The SIGINT handler while the keyboard is in use: marks it, raises nothing."""
        self.interrupted = True

    def poll(self) -> list[str]:
        """The keys typed since the last poll; KeyboardInterrupt after a Ctrl-C."""
        if self.interrupted:
            raise KeyboardInterrupt
        data = self._pending
        while select.select([self.fd], [], [], 0)[0]:
            chunk = os.read(self.fd, 1024)
            if not chunk:  # the terminal closed
                return [*decode(data)[0], "quit"]
            data += chunk
        if data and data == self._pending:  # a cut-short escape got no rest: a lone Esc
            data = data[1:]
        keys, self._pending = decode(data)
        return keys


@contextmanager
def keys_from_terminal(fd: int) -> Iterator[TerminalKeyboard]:
    """Cbreak mode on terminal ``fd`` for the block; the old settings come back after it."""
    saved = termios.tcgetattr(fd)
    keyboard = TerminalKeyboard(fd)
    previous = signal.signal(signal.SIGINT, keyboard.interrupt)
    try:
        tty.setcbreak(fd, termios.TCSANOW)
        yield keyboard
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        signal.signal(signal.SIGINT, previous)
