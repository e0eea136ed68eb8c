"""What the page may send over the websocket, checked before anything reads it.

Every message is one JSON object of at most :data:`MAX_BYTES`, of a known ``type`` with the
fields that type takes and no others:

- ``{"type": "start", "partner": ID}``: begin a game beside the partner of that id (one of
  those the server listed; a fixed partner needs none);
- ``{"type": "keys", "held": [KEY, ...]}``: the keys held now, of ``left right up down``;
- ``{"type": "release"}``: let the ball go;
- ``{"type": "pong", "id": N}``: the answer to the server's ping ``N`` (the round trip);
- ``{"type": "answers", "ratings": [R, ...]}``: a study participant's ratings (whole numbers
  1-7) of the questions of the condition they played through.

A message that breaks a rule raises :class:`BadMessage`; the server drops it and counts it,
and a page that sends more than :class:`RateLimit` allows has the excess dropped too. Nothing a
page sends names a file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

MAX_BYTES = 512
KEYS = ("left", "right", "up", "down")
FIELDS = {"start": {"partner"}, "keys": {"held"}, "release": set(), "pong": {"id"},
          "answers": {"ratings"}}
MAX_RATINGS, RATING_RANGE = 8, (1, 7)
MAX_ID_CHARS = 120


class BadMessage(ValueError):
    """A message from the page that breaks the protocol (it is dropped, and counted)."""


def parse(text: str | bytes) -> dict[str, Any]:
    """The message ``text`` checked against the protocol (BadMessage if it is not one)."""
    if isinstance(text, bytes):
        raise BadMessage("binary message")
    if len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise BadMessage(f"over {MAX_BYTES} bytes")
    try:
        message = json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        raise BadMessage("not JSON") from None
    if not isinstance(message, dict) or message.get("type") not in FIELDS:
        raise BadMessage("not a message of a known type")
    kind = message["type"]
    extra = set(message) - {"type"} - FIELDS[kind]
    missing = FIELDS[kind] - set(message) - ({"partner"} if kind == "start" else set())
    if extra or missing:
        raise BadMessage(f"{kind}: fields {sorted(extra) or sorted(missing)}")
    _check_fields(kind, message)
    return message


def _check_fields(kind: str, message: dict[str, Any]) -> None:
    if kind == "start":
        partner = message.get("partner")
        if partner is not None and not (isinstance(partner, str)
                                        and 0 < len(partner) <= MAX_ID_CHARS):
            raise BadMessage("start: partner must be a partner's id")
    elif kind == "keys":
        held = message["held"]
        if not (isinstance(held, list) and len(held) <= len(KEYS)
                and all(isinstance(key, str) and key in KEYS for key in held)):
            raise BadMessage(f"keys: held must list some of {', '.join(KEYS)}")
    elif kind == "answers":
        ratings, (low, high) = message["ratings"], RATING_RANGE
        if not (isinstance(ratings, list) and 0 < len(ratings) <= MAX_RATINGS
                and all(isinstance(r, int) and not isinstance(r, bool) and low <= r <= high
                        for r in ratings)):
            raise BadMessage(f"answers: ratings must list whole numbers {low}-{high}")
    elif kind == "pong":
        if not (isinstance(message["id"], int) and not isinstance(message["id"], bool)
                and 0 <= message["id"] < 1 << 31):
            raise BadMessage("pong: id must be a ping's number")


@dataclass
class RateLimit:
    """A token bucket: ``per_second`` messages a second, ``burst`` at once (a person presses a
    few keys a second; the page sends a message only when the keys change)."""

    per_second: float = 60.0
    burst: float = 120.0
    tokens: float = 120.0
    last: float | None = None

    def allow(self, now: float) -> bool:
        if self.last is not None:
            self.tokens = min(self.burst, self.tokens + (now - self.last) * self.per_second)
        self.last = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True
