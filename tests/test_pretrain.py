"""``anc pretrain``: artefacts, golden weights, determinism, bars in ``anc info``, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from anc_cli.brain.controller import NETS
from anc_cli.brain.mlp import TrainConfig
from anc_cli.brain.wave import WaveRecipe
from anc_cli.cli import app
from anc_cli.config import WorldConfig
from anc_cli.stages import pretrain as pretrain_module
from anc_cli.store.format import ArtefactError, read_artefact
from anc_cli.store.weights import read_weights

GOLDEN = Path(__file__).parent / "golden"


def test_pretrain_all_writes_four_nets_that_meet_their_bars(pretrained):
    folder, result = pretrained
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["bars_met"] is True
    assert sorted(report["nets"]) == sorted(NETS)
    for name in NETS:
        artefact = read_artefact(folder / f"{name}.h5", "weights")
        assert artefact.config["net"] == name
        assert artefact.summary["bars_met"] is True
        assert all(bar["met"] for bar in artefact.summary["bars"].values())
        assert artefact["train/loss"].ndim == 1 and artefact["train/loss"].size > 10
        assert artefact["train/loss"][-1] < artefact["train/loss"][0]
        assert artefact.summary["seconds"] > 0


@pytest.mark.parametrize("name", NETS)
def test_golden_weights_are_reproduced_exactly(pretrained, name):
    """``anc pretrain all --seed 0`` gives the stored weights bit for bit (same machine, same
    numpy/scipy; remake them with ``make golden`` only on purpose)."""
    folder, _ = pretrained
    made = read_artefact(folder / f"{name}.h5")
    golden = read_artefact(GOLDEN / f"{name}.h5")
    assert sorted(made.datasets) == sorted(golden.datasets)
    for key, array in golden.datasets.items():
        assert np.array_equal(made[key], array), key
    assert made.summary["bars"] == golden.summary["bars"]
    assert made.config == golden.config


def test_the_wave_recipe_and_form_are_in_the_artefact(pretrained):
    folder, _ = pretrained
    config = read_artefact(folder / "wave.h5").config
    assert "bump" in config["recipe"]["wave_form"]
    assert config["recipe"]["sizes"] == [16, 9, 16]
    assert config["world"] == WorldConfig().to_dict()


def test_info_shows_every_bar(runner, pretrained):
    folder, _ = pretrained
    text = runner.invoke(app, ["info", str(folder / "timing.h5")])
    assert text.exit_code == 0
    assert "steps equal to the shift register" in text.stdout and "bars" in text.stdout
    data = json.loads(runner.invoke(app, ["info", str(folder / "presence.h5"), "--json"]).stdout)
    bars = data["summary"]["bars"]
    assert bars["accuracy on fresh white noise"]["value"] >= 0.99


def test_one_net_alone_equals_the_same_net_from_all(runner, tmp_path):
    result = runner.invoke(app, ["pretrain", "wave", "--seed", "0", "--out-dir", str(tmp_path),
                                 "--quiet"])
    assert result.exit_code == 0, result.output
    assert [p.name for p in tmp_path.iterdir()] == ["wave.h5"]
    assert np.array_equal(read_artefact(tmp_path / "wave.h5")["net/W0"],
                          read_artefact(GOLDEN / "wave.h5")["net/W0"])


def test_a_fresh_process_gives_bit_identical_weights(tmp_path):
    for run in ("a", "b"):
        subprocess.run([sys.executable, "-m", "anc_cli", "pretrain", "timing", "--seed", "3",
                        "--out-dir", str(tmp_path / run), "--quiet"], check=True)
    first, second = (read_artefact(tmp_path / run / "timing.h5") for run in ("a", "b"))
    for key in first.datasets:
        assert np.array_equal(first[key], second[key]), key


def test_a_bar_not_met_exits_1_and_says_which(runner, tmp_path, monkeypatch):
    impossible = WaveRecipe(restarts=1, max_abs_error=1e-9, train=TrainConfig(max_iterations=3))
    original = pretrain_module.recipe_for
    monkeypatch.setattr(pretrain_module, "recipe_for",
                        lambda name, cfg: impossible if name == "wave" else original(name, cfg))
    result = runner.invoke(app, ["pretrain", "wave", "--out-dir", str(tmp_path), "--quiet"])
    assert result.exit_code == 1
    assert "bar not met" in result.stderr and "wave" in result.stderr
    assert read_artefact(tmp_path / "wave.h5").summary["bars_met"] is False


def test_an_unknown_net_is_bad_input(runner, tmp_path):
    result = runner.invoke(app, ["pretrain", "hopfield", "--out-dir", str(tmp_path)])
    assert result.exit_code == 2
    assert "NET must be one of" in result.stderr and len(result.stderr.splitlines()) == 1
    assert not any(tmp_path.iterdir())


def test_reading_the_wrong_net_or_world_is_one_clear_error(pretrained):
    folder, _ = pretrained
    with pytest.raises(ArtefactError, match="holds the 'wave' net, expected the 'timing' net"):
        read_weights(folder / "wave.h5", "timing")
    with pytest.raises(ArtefactError, match="another world config .*n_joints"):
        read_weights(folder / "position.h5", "position", WorldConfig(n_joints=12))


def test_pretrain_help_has_an_example(runner):
    result = runner.invoke(app, ["pretrain", "--help"])
    assert result.exit_code == 0 and "anc pretrain all --seed 0" in result.stdout
