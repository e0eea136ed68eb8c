"""Every output path is checked before any work starts: a folder where a file is wanted (or
the reverse), a parent that is a file, a place that cannot be written -> one line, exit 2."""

from __future__ import annotations

import pytest

from anc_cli.cli import app
from tests.test_evolve import GOLDEN, ROOT, one_error_line

LOW = str(ROOT / "traces" / "low.h5")


@pytest.fixture
def places(tmp_path):
    (tmp_path / "a-file").write_text("not a folder")
    (tmp_path / "a-folder").mkdir()
    return {"folder": str(tmp_path / "a-folder"), "file": str(tmp_path / "a-file"),
            "under-file": str(tmp_path / "a-file" / "x.h5"), "proc": "/proc/anc-nope/x.h5"}


COMMANDS = {  # command -> (its arguments before the output, the output option, a folder?)
    "record": (["record", "--bot", "low", "--seconds", "2"], "--out", False),
    "evolve": (["evolve", "--trace", LOW, "--weights-dir", str(GOLDEN), "--evaluations",
                "400"], "--out", False),
    "replay": (["replay", "--trace", LOW, "--baseline", "wave"], "--out", False),
    "gif": (["replay", "--trace", LOW, "--baseline", "wave"], "--gif", False),
    "pretrain": (["pretrain", "all"], "--out-dir", True),
    "report": (["report", str(ROOT / "artefacts")], "--out", True),
    "sweep": (["sweep", "--seeds", "0-9", "--trace", LOW, "--weights-dir", str(GOLDEN),
               "--evaluations", "400"], "--out-dir", True),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("place", ["wrong-kind", "under-file", "proc"])
def test_an_output_that_cannot_be_written_is_refused_before_the_work(runner, places, command,
                                                                     place):
    args, option, folder = COMMANDS[command]
    target = {"wrong-kind": places["file"] if folder else places["folder"],
              "under-file": places["under-file"], "proc": places["proc"]}[place]
    line = one_error_line(runner.invoke(app, [*args, option, target]))
    assert f"{option} {target}" in line
    said = {"wrong-kind": "is a file" if folder else "is a folder",
            "under-file": "is not a folder", "proc": "cannot be written"}[place]
    assert said in line
