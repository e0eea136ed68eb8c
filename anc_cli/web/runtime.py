"""What an ``anc serve`` keeps beside its games, shared by its worker processes: who a page's
participant is, which participants are playing now, and how many games are under way.

- **Participants.** A participant's id is the server's (nothing personal is asked), carried
  by the page in a cookie signed with the out folder's secret (HMAC-SHA256), so a reload or a
  reconnect is the same participant, and a study's participant resumes at their next game. The
  secret is made once in the out folder (mode 0600): a restarted server knows its participants.
- **One page a participant.** While a page plays, its participant holds a lock; a second tab
  of the same participant is refused (after a short wait: a reloaded page's old connection
  may still be closing).
- **Games at once.** ``--max-games`` slots; a page holds one while connected, a page beyond
  them is told the server is full.

The two kinds of lock are ``flock`` locks on files of the server's runtime folder: held by an
open file, they are shared by the processes of one server and let go when a process dies, however
it dies.
"""

from __future__ import annotations

import asyncio
import fcntl
import hashlib
import hmac
import os
import re
import secrets
from pathlib import Path

from anc_cli.store.study import Study
from anc_cli.web.partners import Partner, baseline_partner, robot_partner

SECRET_FILE = ".anc-serve-secret"
PARTICIPANT = re.compile(r"p[0-9a-f]{8}")


def participant_secret(out_dir: Path) -> bytes:
    """The out folder's secret (made, mode 0600, the first time)."""
    path = out_dir / SECRET_FILE
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        return path.read_bytes()
    with os.fdopen(fd, "wb") as fh:
        fh.write(secrets.token_bytes(32))
    return path.read_bytes()


def new_participant() -> str:
    return f"p{secrets.token_hex(4)}"


def signed(participant: str, secret: bytes) -> str:
    """The cookie's value for ``participant``."""
    mac = hmac.new(secret, participant.encode(), hashlib.sha256).hexdigest()
    return f"{participant}.{mac}"


def participant_of(cookie: str | None, secret: bytes) -> str | None:
    """The participant a cookie names, if its signature is this server's (else None)."""
    if not cookie or "." not in cookie:
        return None
    participant = cookie.split(".", 1)[0]
    if PARTICIPANT.fullmatch(participant) is None:
        return None
    return participant if hmac.compare_digest(signed(participant, secret), cookie) else None


def study_partners(study: Study) -> dict[str, Partner]:
    """Each condition's partner, by condition name, loaded (ArtefactError for a robot that
    cannot be)."""
    return {condition.name: (robot_partner(condition.robot) if condition.robot is not None
                             else baseline_partner(condition.partner.split(":", 1)[1]))
            for condition in study.conditions}


class Held:
    """A lock held (an open file with its ``flock``); :meth:`release` lets it go."""

    def __init__(self, fd: int) -> None:
        self._fd: int | None = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # (closing the file lets its flock go)
            self._fd = None


def _try_lock(path: Path) -> Held | None:
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return Held(fd)


def take_slot(runtime_dir: Path, max_games: int) -> Held | None:
    """One of the server's ``max_games`` slots (None: all are taken)."""
    for k in range(max_games):
        held = _try_lock(runtime_dir / f"slot-{k}.lock")
        if held is not None:
            return held
    return None


def take_participant(runtime_dir: Path, participant: str) -> Held | None:
    """The participant's lock (None: another page of theirs holds it)."""
    if PARTICIPANT.fullmatch(participant) is None:
        raise ValueError(f"not a participant id: {participant!r}")
    return _try_lock(runtime_dir / f"participant-{participant}.lock")


RELOAD_GRACE_S = 3.0  # how long a page waits for its participant's other page to let go


async def wait_for_participant(runtime_dir: Path, participant: str) -> Held | None:
    """The participant's lock, waited for up to :data:`RELOAD_GRACE_S`: a reloaded page
    connects while its old page's connection may still be closing (on a busy machine the
    server learns of that close a moment later), and is the same participant once it has;
    a second tab, whose first page plays on, is refused after the wait."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + RELOAD_GRACE_S
    while (held := take_participant(runtime_dir, participant)) is None:
        if loop.time() >= deadline:
            return None
        await asyncio.sleep(0.05)
    return held
