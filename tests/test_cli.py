"""The CLI frame: help everywhere, version, info, and one-line errors with exit 2."""

from __future__ import annotations

import json

import pytest

from anc_cli import __version__
from anc_cli.cli import app
from tests.test_artefacts import BAD_FILES

STAGES = ["pretrain", "record", "evolve", "replay", "report", "info"]


def _commands():
    from typer.main import get_command

    return get_command(app).commands


def test_every_stage_is_a_command():
    assert set(STAGES) <= set(_commands())


@pytest.mark.parametrize("name", STAGES)
def test_every_command_has_help_with_an_example(runner, name):
    result = runner.invoke(app, [name, "--help"])
    assert result.exit_code == 0
    assert "Example" in result.output
    assert _commands()[name].help


def test_root_help_lists_the_stages(runner):
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for stage in STAGES:
        assert stage in result.output


def test_version(runner):
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    # (built by make install, with a compiler)
    assert result.output.strip() == (f"anc {__version__} "
                                     "(in C: n-flops, nets, sensors, physics calls, products)")


@pytest.mark.parametrize("kind", ["weights", "trace", "evolution", "trajectory"])
def test_info_json_has_the_documented_keys(runner, make_artefact, kind):
    path = make_artefact(kind)
    result = runner.invoke(app, ["info", str(path), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    for key in ("kind", "schema", "anc_version", "created_utc", "seed", "config", "inputs",
                "datasets", "summary"):
        assert key in report
    assert report["kind"] == kind
    assert report["summary"] == {"figure": 1.5}


def test_info_human_readable(runner, make_artefact):
    trace = make_artefact("trace")
    from anc_cli.store.format import input_ref

    path = make_artefact("evolution", inputs=[input_ref(trace)])
    result = runner.invoke(app, ["info", str(path)])
    assert result.exit_code == 0, result.output
    for text in ("evolution artefact", "history/fitness", "192", "inputs", "ok", "figure"):
        assert text in result.stdout


def _assert_one_line_error(result, *fragments):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("anc: error: ")
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0]


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_info_bad_file_exits_2_with_one_line(runner, make_artefact, case):
    damage, expected = BAD_FILES[case]
    path = make_artefact("weights")
    damage(path)
    _assert_one_line_error(runner.invoke(app, ["info", str(path)]), str(path), expected)


def test_info_on_directory_and_missing_path(runner, tmp_path):
    _assert_one_line_error(runner.invoke(app, ["info", str(tmp_path)]), "is a directory")
    _assert_one_line_error(runner.invoke(app, ["info", str(tmp_path / "no.h5")]), "no such file")


def test_bad_option_exits_2_with_one_line(runner):
    _assert_one_line_error(runner.invoke(app, ["info", "--bogus", "x"]), "--bogus")
    _assert_one_line_error(runner.invoke(app, ["info"]), "Missing argument")
    _assert_one_line_error(runner.invoke(app, ["nosuchstage"]), "nosuchstage")
