"""The player's keys: terminal bytes -> key names, and which keys are held down.

A terminal sends nothing when a key is released. While a key is held, it sends the key once,
then, after the autorepeat delay (typically 250-600 ms), again about 30 times a second. So a key
counts as held from its press until its repeats stop: it is released ``first_gap`` seconds
after a lone press (longer than the autorepeat delay) or ``repeat_gap`` after its last repeat.
Of two opposite keys, the one pressed last wins.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from anc_cli.sim.wall import HumanAction

ARROWS = {b"A": "up", b"B": "down", b"C": "right", b"D": "left"}
LETTERS = {b"w": "up", b"s": "down", b"d": "right", b"a": "left", b" ": "release",
           b"p": "pause", b"q": "quit"}
OPPOSITE = {"up": "down", "down": "up", "left": "right", "right": "left"}
HOLDABLE = tuple(OPPOSITE)


def decode(data: bytes) -> tuple[list[str], bytes]:
    """Key names in ``data`` and the bytes of an escape sequence cut short at its end (to
    prepend to the next read). Unknown bytes are skipped; letters count in either case."""
    keys, i = [], 0
    while i < len(data):
        if data[i:i + 1] == b"\x1b":
            if len(data) - i < 3:  # maybe the rest of an arrow arrives with the next read
                return keys, data[i:]
            if data[i + 1:i + 2] in (b"[", b"O") and data[i + 2:i + 3] in ARROWS:
                keys.append(ARROWS[data[i + 2:i + 3]])
                i += 3
                continue
            i += 1
            continue
        name = LETTERS.get(data[i:i + 1].lower())
        if name is not None:
            keys.append(name)
        i += 1
    return keys, b""


@dataclass
class HeldKeys:
    """Which of the arrow (WASD) keys are held, from their presses and autorepeats (s)."""

    first_gap: float = 0.6
    repeat_gap: float = 0.15
    deadlines: dict[str, float] = field(default_factory=dict)

    def press(self, key: str, now: float) -> None:
        """Key ``key`` arrived at time ``now`` (a new press or an autorepeat)."""
        if key not in OPPOSITE:
            return
        repeat = self.deadlines.get(key, -1.0) > now
        self.deadlines[key] = now + (self.repeat_gap if repeat else self.first_gap)
        self.deadlines.pop(OPPOSITE[key], None)

    def held(self, now: float) -> set[str]:
        """The keys held at ``now``."""
        return {key for key, deadline in self.deadlines.items() if deadline > now}

    def action(self, now: float) -> HumanAction:
        """The human's action from the held keys (:func:`action_of`)."""
        return action_of(self.held(now))


def action_of(held: set[str] | list[str]) -> HumanAction:
    """The human's action from the keys held, the one rule of the terminal and the browser:
    left moves the wall toward the robot, up rolls the bulge up; of two opposite keys held
    at once, neither (the terminal's :class:`HeldKeys` never holds both: the later press
    wins there)."""
    move = ("right" in held) - ("left" in held)
    bend = ("up" in held) - ("down" in held)
    return HumanAction(int(move), int(bend))
