"""A study with people (``anc serve --study FILE.toml``): its file, and its record in SQLite.

The study file declares an intro (the consent text), the games each participant plays in each
condition, and the conditions: like the paper's two experiments, each an instruction shown
before its games and the partner robot::

    [study]
    name = "busy and passive"
    intro = "You will play the coconut dance beside a robot. No personal data is asked."
    games_per_condition = 2
    seconds = 20
    held_out_every = 3          # every 3rd participant's games are held out

    [[conditions]]
    name = "busy"
    instruction = "Do most of the work: lift the ball out yourself."
    partner = "baseline:straight"

    [[conditions]]
    name = "passive"
    instruction = "Stay mostly passive: let the robot do the work."
    robot = "artefacts/evolved-low-partners.h5"

Each participant gets an id and a number from the server (nothing personal is asked) and the
conditions in a counterbalanced order (participant k starts at condition k mod n: a Latin
square's rows). The record (``study.sqlite`` in the study's folder: participants, sessions,
games and outcomes) takes several players at once, from several processes (SQLite's own
locking, WAL). :func:`export` writes a folder per condition split into ``train/`` and
``held-out/`` by participant, for ``anc evolve --trace`` and ``anc replay --trace``.
"""

from __future__ import annotations

import json
import sqlite3
import statistics
import tomllib
from collections.abc import Iterator
from contextlib import closing, contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from anc_cli.atomic import write_bytes
from anc_cli.sim.baselines import BASELINE_IDS, baseline_id, robot_id
from anc_cli.store.format import ArtefactError, read_header

DATABASE = "study.sqlite"
STUDY_KEYS = {"name", "intro", "games_per_condition", "seconds", "held_out_every"}
CONDITION_KEYS = {"name", "instruction", "partner", "robot", "learn", "probe_every",
                  "questions"}
SCALE = (1, 7)  # a question's ratings: 1 to 7, as HRI questionnaires ask them
MAX_QUESTIONS, MAX_QUESTION_CHARS = 8, 200


@dataclass(frozen=True)
class Condition:
    """One condition: its name, the instruction shown before its games, and its partner (a
    baseline's id, or an evolution artefact)."""

    name: str
    instruction: str
    partner: str = baseline_id("straight")
    robot: Path | None = None
    learn: bool = False  # the robot learns from each participant's games (anc serve's --learn)
    probe_every: int = 0  # every k-th game of it beside the frozen start robot (0: none)
    questions: tuple[str, ...] = ()  # rated 1-7 after the condition's last game


@dataclass(frozen=True)
class Study:
    name: str
    intro: str
    conditions: tuple[Condition, ...]
    games_per_condition: int = 2
    seconds: float = 20.0
    held_out_every: int = 3
    source: str = ""  # the study file's text, kept in the record

    def order_for(self, number: int) -> list[str]:
        """Participant ``number``'s conditions: the list rotated by it (counterbalanced)."""
        names = [c.name for c in self.conditions]
        shift = number % len(names)
        return names[shift:] + names[:shift]

    def condition(self, name: str) -> Condition:
        return next(c for c in self.conditions if c.name == name)


def read_study(path: Path) -> Study:
    """The study ``path`` declares (ArtefactError, one line naming it, for every problem)."""
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except FileNotFoundError:
        raise ArtefactError(path, "no such study file") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise ArtefactError(path, f"is not a TOML study file ({err})") from None
    _only(path, data, {"study", "conditions"}, "the file")
    head = data.get("study", {})
    _only(path, head, STUDY_KEYS, "[study]")
    raw = data.get("conditions", [])
    if not isinstance(raw, list) or not raw:
        raise ArtefactError(path, "declares no [[conditions]]")
    conditions = tuple(_condition(path, k, entry) for k, entry in enumerate(raw))
    if len({c.name for c in conditions}) != len(conditions):
        raise ArtefactError(path, "names a condition twice")
    study = Study(name=str(head.get("name", path.stem)), intro=str(head.get("intro", "")),
                  conditions=conditions,
                  games_per_condition=_positive(path, head, "games_per_condition", 2),
                  seconds=float(_positive(path, head, "seconds", 20)),
                  held_out_every=_positive(path, head, "held_out_every", 3), source=text)
    return study


def _only(path: Path, table: Any, keys: set[str], where: str) -> None:
    if not isinstance(table, dict):
        raise ArtefactError(path, f"{where} is not a table")
    unknown = sorted(set(table) - keys)
    if unknown:
        raise ArtefactError(path, f"{where}: unknown key '{unknown[0]}' (known: "
                                  f"{', '.join(sorted(keys))})")


def _positive(path: Path, table: dict, key: str, default: int) -> int:
    value = table.get(key, default)
    if not isinstance(value, int | float) or isinstance(value, bool) or value < 1:
        raise ArtefactError(path, f"[study] {key} must be a number of at least 1")
    return int(value) if key != "seconds" else value


def _condition(path: Path, k: int, entry: Any) -> Condition:
    _only(path, entry, CONDITION_KEYS, f"condition {k + 1}")
    if "name" not in entry or not str(entry["name"]).strip():
        raise ArtefactError(path, f"condition {k + 1} has no name")
    name = str(entry["name"])
    if "partner" in entry and "robot" in entry:
        raise ArtefactError(path, f"condition '{name}': give partner or robot, not both")
    if "robot" in entry:
        robot = Path(entry["robot"])
        robot = robot if robot.is_absolute() else path.parent / robot
        if not robot.is_file():
            raise ArtefactError(path, f"condition '{name}': robot {entry['robot']} is missing")
        if read_header(robot)["anc_kind"] != "evolution":
            raise ArtefactError(path, f"condition '{name}': robot {entry['robot']} is not an "
                                      f"evolution artefact")
        return Condition(name, str(entry.get("instruction", "")), robot_id(robot.stem), robot,
                         *_learning(path, name, entry), _questions(path, name, entry))
    if entry.get("learn") is True:
        raise ArtefactError(path, f"condition '{name}': learn = true needs a robot (a "
                                  f"reference robot has no chromosome to learn)")
    partner = str(entry.get("partner", baseline_id("straight")))
    if partner not in BASELINE_IDS:
        raise ArtefactError(path, f"condition '{name}': partner must be one of "
                                  f"{', '.join(BASELINE_IDS)} (or give a robot)")
    return Condition(name, str(entry.get("instruction", "")), partner,
                     questions=_questions(path, name, entry))


def _questions(path: Path, name: str, entry: dict) -> tuple[str, ...]:
    """A condition's questions (each rated 1-7 after its last game)."""
    questions = entry.get("questions", [])
    if not (isinstance(questions, list) and len(questions) <= MAX_QUESTIONS and
            all(isinstance(q, str) and 0 < len(q.strip()) <= MAX_QUESTION_CHARS
                for q in questions)):
        raise ArtefactError(path, f"condition '{name}': questions must be a list of at most "
                                  f"{MAX_QUESTIONS} texts of 1-{MAX_QUESTION_CHARS} characters")
    return tuple(q.strip() for q in questions)


def _learning(path: Path, name: str, entry: dict) -> tuple[bool, int]:
    """A condition's ``learn`` (true: its robot learns from each participant's games; false:
    a frozen control) and ``probe_every``."""
    learn, probe = entry.get("learn", False), entry.get("probe_every", 0)
    if not isinstance(learn, bool):
        raise ArtefactError(path, f"condition '{name}': learn must be true or false")
    if not isinstance(probe, int) or isinstance(probe, bool) or probe < 0:
        raise ArtefactError(path, f"condition '{name}': probe_every must be a whole number "
                                  f"of at least 0")
    if probe and not learn:
        raise ArtefactError(path, f"condition '{name}': probe_every needs learn = true")
    return learn, probe


# ------------------------------------------------------------------ the record
VERSION = 2  # the record's schema (``pragma user_version``): 2 adds the answers to a
# condition's questions; a record of 1 (or of 0, made before the version was kept) is read
# as it is and gains the table when a server opens it again
SCHEMA = """
create table if not exists meta (key text primary key, value text not null);
create table if not exists participants (
    id text primary key, number integer unique not null, conditions text not null,
    created_utc text not null);
create table if not exists sessions (
    id integer primary key, participant text not null references participants(id),
    started_utc text not null, ended_utc text);
create table if not exists games (
    id integer primary key, participant text not null references participants(id),
    session integer references sessions(id), condition text not null,
    game integer not null, file text not null, outcome text, finished integer not null,
    partner text not null, ticks integer not null, created_utc text not null);
create table if not exists answers (
    participant text not null references participants(id), condition text not null,
    item integer not null, question text not null, rating integer not null,
    created_utc text not null, primary key (participant, condition, item));
"""


def _now() -> str:
    return datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


@contextmanager
def record(folder: Path) -> Iterator[sqlite3.Connection]:
    """The study's record in ``folder`` (made if new), one transaction. ArtefactError for a
    record of a newer schema than :data:`VERSION` (made by a newer anc)."""
    with closing(sqlite3.connect(folder / DATABASE, timeout=30.0)) as db:
        version = db.execute("pragma user_version").fetchone()[0]
        if version > VERSION:
            raise ArtefactError(folder / DATABASE, f"is a study record of schema {version}, "
                                f"newer than this anc reads ({VERSION}): upgrade anc")
        db.execute("pragma journal_mode=wal")
        with db:
            yield db


def open_record(folder: Path, study: Study) -> None:
    """Make (or reopen) ``folder``'s record of ``study``; ArtefactError if it records another
    study."""
    folder.mkdir(parents=True, exist_ok=True)
    with record(folder) as db:
        db.executescript(SCHEMA)
        db.execute(f"pragma user_version = {VERSION}")
        found = db.execute("select value from meta where key = 'study'").fetchone()
        if found is None:
            db.execute("insert into meta values ('study', ?)", (study.source,))
        elif found[0] != study.source:
            raise ArtefactError(folder / DATABASE, "records another study file (give "
                                                   "another --out-dir)")


def new_participant(folder: Path, study: Study, participant: str) -> tuple[int, list[str]]:
    """Register ``participant`` (the server's id); their number and condition order."""
    with record(folder) as db:
        db.execute("begin immediate")  # (the number is taken once, across processes)
        number = db.execute("select coalesce(max(number), -1) + 1 from participants")\
            .fetchone()[0]
        order = study.order_for(number)
        db.execute("insert into participants values (?, ?, ?, ?)",
                   (participant, number, json.dumps(order), _now()))
    return number, order


def participant_record(folder: Path, participant: str) -> tuple[int, list[str], int] | None:
    """A registered participant's number, condition order and finished games (None: not
    registered): where a returning participant resumes."""
    with record(folder) as db:
        found = db.execute("select number, conditions from participants where id = ?",
                           (participant,)).fetchone()
        if found is None:
            return None
        finished = db.execute("select count(*) from games where participant = ? and "
                              "finished = 1", (participant,)).fetchone()[0]
    return found[0], json.loads(found[1]), finished


def new_session(folder: Path, participant: str) -> int:
    with record(folder) as db:
        return db.execute("insert into sessions (participant, started_utc) values (?, ?)",
                          (participant, _now())).lastrowid


def end_session(folder: Path, session: int) -> None:
    with record(folder) as db:
        db.execute("update sessions set ended_utc = ? where id = ?", (_now(), session))


def add_game(folder: Path, participant: str, session: int, condition: str, game: int,
             file: Path, played: dict[str, Any]) -> None:
    """One game, as its trace records it (``played``: the trace's ``meta['played']``)."""
    with record(folder) as db:
        db.execute("insert into games (participant, session, condition, game, file, outcome, "
                   "finished, partner, ticks, created_utc) values (?, ?, ?, ?, ?, ?, ?, ?, ?, "
                   "?)", (participant, session, condition, game, file.name, played["outcome"],
                          int(played["finished"]), played["partner"], played["ticks_played"],
                          _now()))


def add_answers(folder: Path, participant: str, condition: Condition,
                ratings: list[int]) -> None:
    """``participant``'s ratings of ``condition``'s questions, one each (ValueError for a
    wrong count or a rating off the scale; answered once: a second answer is ignored)."""
    low, high = SCALE
    if len(ratings) != len(condition.questions) or \
            not all(isinstance(r, int) and low <= r <= high for r in ratings):
        raise ValueError(f"{len(condition.questions)} ratings of {low}-{high} expected")
    with record(folder) as db:
        db.executemany("insert or ignore into answers values (?, ?, ?, ?, ?, ?)",
                       [(participant, condition.name, k, question, rating, _now())
                        for k, (question, rating) in enumerate(zip(condition.questions,
                                                                   ratings, strict=True))])


def answered(folder: Path, participant: str, condition: str) -> bool:
    """Whether ``participant`` has rated ``condition``'s questions."""
    with record(folder) as db:
        return db.execute("select count(*) from answers where participant = ? and "
                          "condition = ?", (participant, condition)).fetchone()[0] > 0


def _answers(db: sqlite3.Connection) -> list[tuple]:
    """Every answer (participant, condition, item, question, rating); none in a record of
    schema 1, which has no answers table."""
    if db.execute("select count(*) from sqlite_master where name = 'answers'").fetchone()[0]:
        return db.execute("select participant, condition, item, question, rating from "
                          "answers order by participant, condition, item").fetchall()
    return []


def _answers_by_condition(answers: list[tuple]) -> dict[str, list[dict[str, Any]]]:
    """Each condition's questions: the question, how many rated it, their mean and median."""
    by: dict[str, dict[int, tuple[str, list[int]]]] = {}
    for _, condition, item, question, rating in answers:
        by.setdefault(condition, {}).setdefault(item, (question, []))[1].append(rating)
    return {condition: [{"item": item, "question": question, "n": len(ratings),
                         "mean": round(statistics.mean(ratings), 3),
                         "median": float(statistics.median(ratings))}
                        for item, (question, ratings) in sorted(items.items())]
            for condition, items in sorted(by.items())}


def held_out_every_of(folder: Path) -> int:
    """The ``held_out_every`` of the study ``folder``'s record was made for (its file's text
    is kept in the record)."""
    path = folder / DATABASE
    if not path.is_file():
        raise ArtefactError(folder, f"holds no study record ({DATABASE})")
    with record(folder) as db:
        found = db.execute("select value from meta where key = 'study'").fetchone()
    return int(tomllib.loads(found[0]).get("study", {}).get("held_out_every", 3))


def status(folder: Path) -> dict[str, Any]:
    """What the record holds: participants, games and outcomes by condition and participant.
    ArtefactError when ``folder`` holds no study record."""
    path = folder / DATABASE
    if not path.is_file():
        raise ArtefactError(folder, f"holds no study record ({DATABASE})")
    try:
        with record(folder) as db:
            participants = db.execute("select id, number, conditions from participants "
                                      "order by number").fetchall()
            games = db.execute("select participant, condition, game, file, outcome, finished "
                               "from games order by id").fetchall()
            sessions = db.execute("select count(*) from sessions").fetchone()[0]
            answers = _answers(db)
    except sqlite3.DatabaseError as err:
        raise ArtefactError(path, f"cannot be read as a study record ({err})") from None
    by_condition: dict[str, dict[str, int]] = {}
    for _, condition, _, _, outcome, finished in games:
        tally = by_condition.setdefault(condition, {"games": 0, "finished": 0, "won": 0,
                                                    "lost": 0, "undecided": 0})
        tally["games"] += 1
        tally["finished"] += finished
        tally[outcome or "undecided"] += 1
    return {"folder": str(folder), "participants": len(participants), "sessions": sessions,
            "games": len(games), "conditions": by_condition,
            "answers": _answers_by_condition(answers),
            "by_participant": [{"id": pid, "number": number, "order": json.loads(order),
                                "games": [{"condition": c, "game": g, "file": f,
                                           "outcome": o, "finished": bool(done)}
                                          for p, c, g, f, o, done in games if p == pid],
                                "answers": {c: [r for p, c2, _, _, r in answers
                                                if p == pid and c2 == c]
                                            for c in sorted({a[1] for a in answers
                                                             if a[0] == pid})}}
                               for pid, number, order in participants]}


def export(folder: Path, games_dir: Path, out: Path, held_out_every: int) -> dict[str, Any]:
    """Copy each finished game into ``out/<condition>/{train,held-out}/`` (participant
    number k is held out when ``k % held_out_every == held_out_every - 1``); the counts."""
    found = status(folder)
    counts: dict[str, dict[str, int]] = {}
    for participant in found["by_participant"]:
        held = participant["number"] % held_out_every == held_out_every - 1
        for game in participant["games"]:
            if not game["finished"]:
                continue
            split = "held-out" if held else "train"
            target = out / game["condition"] / split
            target.mkdir(parents=True, exist_ok=True)
            name = f"{participant['id']}-{game['game']}.h5"
            write_bytes(target / name, (games_dir / game["file"]).read_bytes())
            tally = counts.setdefault(game["condition"], {"train": 0, "held-out": 0})
            tally[split] += 1
    return {"out": str(out), "conditions": counts}
