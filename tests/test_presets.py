"""``anc evolve --preset`` (and ``anc sweep --preset``): make all's and make paper's option
sets by name, listed in --help, recorded in the artefact, each option given beside a preset
overriding it."""

from __future__ import annotations

import dataclasses
import json

import pytest

from anc_cli.cli import app
from anc_cli.evolve.presets import PRESETS
from anc_cli.store.format import read_artefact
from tests.test_evolve import evolve_args, one_error_line, same_run


def test_every_preset_is_listed_with_its_options_in_help(runner):
    text = runner.invoke(app, ["evolve", "--help"], terminal_width=200).output
    for name in ("Inputs and output", "Budget", "Search", "Scoring", "Controller extensions",
                 "Compute"):
        assert name in text  # the help's panels
    flat = "".join(text.split())  # (rich wraps where it likes)
    assert "--preset" in text
    for preset in PRESETS.values():
        assert "".join(f"{preset.name}: {preset.about} ({preset.describe()})".split()) in flat


def test_a_preset_is_its_options_recorded_and_one_given_beside_it_overrides_it(
        runner, short_trace, tmp_path):
    named, spelled = tmp_path / "named.h5", tmp_path / "spelled.h5"
    budget = ["--evaluations", "3", "--workers", "1"]  # (beside the preset: overrides its 800)
    assert runner.invoke(app, evolve_args(short_trace, named, "--preset", "low", *budget))\
        .exit_code == 0
    assert runner.invoke(app, evolve_args(short_trace, spelled, "--win-height", "exit",
                                          "--effort-cost", "0.02", "--initiator-gene",
                                          "--effort-basis", "rate", "--effort-clock", "0.15",
                                          "--touch-gene", "--latch-weight", "1.0",
                                          "--ball-weight", "0.0", "--touch-patience", "25",
                                          "--restart-unwon", "200", *budget)).exit_code == 0
    assert same_run(named, spelled)
    config = read_artefact(named).config
    assert config["preset"] == "low" and "preset" not in read_artefact(spelled).config
    assert config["evolve"]["effort_cost"] == 0.02 and config["controller"]["initiator_gene"]
    assert config["evolve"]["effort_clock"] == 0.15 and config["controller"]["touch_gene"]
    assert config == {**read_artefact(spelled).config, "preset": "low"}
    high = tmp_path / "high.h5"
    result = runner.invoke(app, evolve_args(short_trace, high, "--preset", "high",
                                            "--compare", "stored", *budget))
    evolve = read_artefact(high).config["evolve"]
    assert evolve["compare"] == "stored" and evolve["resolution"] == 0.01
    assert json.loads(result.stdout)["preset"] == "high"


@pytest.mark.parametrize("command", ["evolve", "sweep"])
def test_an_unknown_preset_is_one_line(runner, short_trace, tmp_path, command):
    args = (evolve_args(short_trace, tmp_path / "x.h5", "--preset", "fast") if command ==
            "evolve" else ["sweep", "--seeds", "0", "--trace", str(short_trace),
                           "--out-dir", str(tmp_path / "s"), "--preset", "fast"])
    line = one_error_line(runner.invoke(app, args))
    assert f"anc {command}: --preset must be one of low, high, partners" in line


def test_a_preset_makes_the_library_configs_of_its_options():
    """Preset.configs(): each option is a field of the climber, the controller or the budget,
    with the preset's value (the long tests run make all's presets through it)."""
    for preset in PRESETS.values():
        made = preset.configs()
        for name, value in preset.options.items():
            holders = [c for c in made if name in {f.name for f in dataclasses.fields(c)}]
            assert len(holders) == 1 and getattr(holders[0], name) == value, (preset, name)
