"""A world configured without editing code: ``--world FILE.toml`` and ``--set KEY=VALUE``,
validated; a 12-joint robot through the whole pipeline; the env in that world."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import pytest

import anc_cli  # noqa: F401  (registers the env)
from anc_cli.cli import app
from anc_cli.config import WorldConfig
from anc_cli.store.format import read_artefact
from anc_cli.store.world import WorldError, world_from
from tests.test_evolve import one_error_line


def test_a_world_file_and_settings_over_it(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text("n_joints = 12\nball_radius = 0.09\nsegment_mass = 1\n")
    world = world_from(path, ["ball_radius=0.08", "wall_joints=18"])
    assert (world.n_joints, world.ball_radius, world.wall_joints) == (12, 0.08, 18)
    assert world.segment_mass == 1.0 and isinstance(world.segment_mass, float)
    (tmp_path / "t.toml").write_text("[world]\nn_joints = 10\n")
    assert world_from(tmp_path / "t.toml").n_joints == 10
    assert world_from() == WorldConfig()


@pytest.mark.parametrize(("text", "settings", "said"), [
    ("n_joints = 12\nbogus = 1\n", [], "no world setting is called 'bogus'"),
    ("n_joints = 'twelve'\n", [], "n_joints must be a whole number"),
    ("n_joints = 12.5\n", [], "n_joints must be a whole number"),
    ("ball_mass = -0.2\n", [], "ball_mass must be above 0"),
    ("ball_friction = -1\n", [], "ball_friction must not be negative"),
    ("n_joints = 2\n", [], "n_joints must be at least 3"),
    ("n_joints = 12\n[other]\nx = 1\n", [], "a table [other]"),
    ("n_joints = = 12\n", [], "not TOML"),
    ("", ["sensor_range=0"], "sensor_range must be above 0"),
    ("", ["n_joints"], "give KEY=VALUE"),
    ("", ["wall_start_x=3.0"], "the wall must start between"),
])
def test_bad_worlds_are_one_line_naming_the_file_or_setting(tmp_path, text, settings, said):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(WorldError, match=None) as caught:
        world_from(path, settings)
    message = str(caught.value)
    assert said in message and "\n" not in message
    assert str(path) in message or any(s in message for s in settings)  # where it is


def test_the_cli_refuses_a_bad_world_with_one_line_and_writes_nothing(runner, tmp_path):
    out = tmp_path / "t.h5"
    for extra in (["--world", str(tmp_path / "none.toml")], ["--set", "ball_mass=0"]):
        line = one_error_line(runner.invoke(app, ["record", "--bot", "low", "--seconds", "2",
                                                  "--out", str(out), *extra]))
        assert "none.toml: no such file" in line or "ball_mass must be above 0" in line
    assert not out.exists()
    line = one_error_line(runner.invoke(app, ["pretrain", "wave", "--out-dir", str(tmp_path),
                                              "--set", "n_joints=x"]))
    assert "n_joints must be a whole number" in line


def test_a_12_joint_robot_runs_the_pipeline_end_to_end(runner, tmp_path):
    world = tmp_path / "worm12.toml"
    world.write_text("n_joints = 12\n")
    nets, trace = tmp_path / "nets", tmp_path / "low12.h5"

    def ok(*args: str) -> dict:
        result = runner.invoke(app, [*args, "--json"])
        assert result.exit_code == 0, result.output
        return json.loads(result.stdout)

    trained = ok("pretrain", "all", "--world", str(world), "--out-dir", str(nets), "--quiet")
    assert trained["bars_met"]
    assert read_artefact(nets / "wave.h5").config["world"]["n_joints"] == 12
    ok("record", "--bot", "low", "--seed", "1", "--seconds", "8", "--world", str(world),
       "--out", str(trace))
    info = ok("info", str(trace))
    assert info["world_differences"] == {"n_joints": 12}
    evolved = tmp_path / "evolved12.h5"
    summary = ok("evolve", "--trace", str(trace), "--weights-dir", str(nets), "--evaluations",
                 "4", "--workers", "1", "--out", str(evolved), "--quiet")
    assert summary["evaluations"] == 4
    assert read_artefact(evolved)["best"].size == 12 * 3 + 12 * 9  # W3 and the wave W0 (192 at 16)
    replay = ok("replay", str(evolved), "--out", str(tmp_path / "r.h5"), "--world", str(world))
    assert replay["stored_fitness"] == replay["fitness"]
    assert read_artefact(tmp_path / "r.h5")["robot/outputs"].shape[1] == 12
    line = one_error_line(runner.invoke(app, ["replay", str(evolved), "--set", "n_joints=16"]))
    assert "another world" in line and "n_joints" in line
    env = gym.make("anc/CoconutDance-v0", trace=str(trace))
    observation, _ = env.reset(seed=0)
    assert observation.shape == (12 * 3 + 2 * 12,) and env.action_space.shape == (12,)
    with pytest.raises(ValueError, match="another world"):
        gym.make("anc/CoconutDance-v0", trace=str(trace), world=WorldConfig())


def test_the_shipped_world_has_no_differences(runner):
    result = runner.invoke(app, ["info", str(Path(__file__).parent.parent / "traces" /
                                             "low.h5"), "--json"])
    assert json.loads(result.stdout)["world_differences"] == {}
