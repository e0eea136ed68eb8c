"""The settings of an ``anc serve`` (:class:`ServeSettings`), and how its worker processes
get them: a JSON file only the server's user can read (:func:`settings_to_json`,
:func:`settings_from_file`), never the environment. A worker loads every robot again and holds
it to the sha256 the server loaded.
"""

from __future__ import annotations

import json
import secrets
from dataclasses import dataclass, field
from pathlib import Path

from anc_cli.learn.learner import Learner
from anc_cli.store.study import Study, read_study
from anc_cli.web.partners import Partner, baseline_partner, robot_partner
from anc_cli.web.session import COUNTDOWN_S


@dataclass
class ServeSettings:
    """What ``anc serve`` was asked: where games go, who the partners are (loaded), the game's
    length, the instruction shown, the token every request must carry (None: none needed),
    the games at once, and the secret the participant cookies are signed with."""

    out_dir: Path
    partners: list[Partner]
    fixed: Partner | None = None  # every game beside this partner (no choice on the page)
    seconds: float = 20.0
    instruction: str = ""
    token: str | None = None
    countdown_s: int = COUNTDOWN_S  # s of countdown before a game (the tests take 0)
    robots: Path | None = None  # its trajectories are /replay's, beside the games
    study_file: Path | None = None  # a study (anc_cli.store.study): its conditions fix the
    study: Study | None = None  # partners and instructions, its record is in out_dir
    study_partners: dict[str, Partner] = field(default_factory=dict)  # by condition name
    secret: bytes = field(default_factory=lambda: secrets.token_bytes(32), repr=False)
    max_games: int = 20  # pages playing at once (a page beyond is told the server is full)
    runtime_dir: Path | None = None  # the locks shared by the server's processes
    games_saved: list[Path] = field(default_factory=list)  # (this process's, for the tests)
    learner: Learner | None = None  # --learn: the lineages and their jobs (one process only)


def _partner_fields(partner: Partner | None) -> list | None:
    if partner is None:
        return None
    return [partner.id, partner.baseline if partner.robot is None else None,
            None if partner.robot is None else str(partner.robot.path),
            None if partner.robot is None else partner.robot.sha256]


def _partner_from(fields: list | None) -> Partner | None:
    """A partner of a worker's settings, loaded again: the same file (sha256) or an error."""
    if fields is None:
        return None
    _, baseline, path, sha256 = fields
    return baseline_partner(baseline) if path is None else robot_partner(Path(path), sha256)


def settings_to_json(settings: ServeSettings) -> str:
    """``settings`` for a worker process (:func:`settings_from_file`)."""
    return json.dumps({
        "out_dir": str(settings.out_dir),
        "partners": [_partner_fields(p) for p in settings.partners],
        "fixed": _partner_fields(settings.fixed), "seconds": settings.seconds,
        "instruction": settings.instruction, "token": settings.token,
        "countdown_s": settings.countdown_s,
        "robots": None if settings.robots is None else str(settings.robots),
        "study_file": None if settings.study_file is None else str(settings.study_file),
        "study_partners": {name: _partner_fields(p)
                           for name, p in settings.study_partners.items()},
        "secret": settings.secret.hex(), "max_games": settings.max_games,
        "runtime_dir": str(settings.runtime_dir)})


def settings_from_file(path: Path) -> ServeSettings:
    """The settings a worker process of ``anc serve --workers N`` is given, from the file its
    server wrote (:func:`anc_cli.web.server.write_settings`); every robot loaded again and
    held to the sha256 the server loaded."""
    given = json.loads(path.read_text())
    study_file = None if given["study_file"] is None else Path(given["study_file"])
    return ServeSettings(
        out_dir=Path(given["out_dir"]), partners=[_partner_from(p) for p in given["partners"]],
        fixed=_partner_from(given["fixed"]), seconds=given["seconds"],
        instruction=given["instruction"], token=given["token"],
        countdown_s=given["countdown_s"], study_file=study_file,
        robots=None if given["robots"] is None else Path(given["robots"]),
        study=None if study_file is None else read_study(study_file),
        study_partners={name: _partner_from(p) for name, p in given["study_partners"].items()},
        secret=bytes.fromhex(given["secret"]), max_games=given["max_games"],
        runtime_dir=Path(given["runtime_dir"]))
