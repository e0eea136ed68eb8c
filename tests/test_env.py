"""``anc/CoconutDance-v0``: Gymnasium's checker passes; seeded rollouts repeat; the frames are
what the views draw; and the evolved ANC driven through the env plays its replay's game to the
bit."""

from __future__ import annotations

import dataclasses
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import anc_cli  # noqa: F401  (registers the env)
from anc_cli.cli import app
from anc_cli.envs import ENV_ID
from anc_cli.sim.episode import play_trace
from anc_cli.stages.replay import evolved_robot
from tests.test_evolve import ROOT, evolve_args

LOW = str(ROOT / "traces" / "low.h5")


def rollout(env: gym.Env, seed: int, steps: int) -> tuple[list[np.ndarray], list[float]]:
    """Observations and rewards of ``steps`` ticks of commands drawn from a seeded stream."""
    observation, _ = env.reset(seed=seed)
    commands = np.random.default_rng(seed)
    observations, rewards = [observation], []
    for _ in range(steps):
        observation, reward, terminated, truncated, _ = env.step(
            commands.uniform(0, 1, env.action_space.shape).astype(np.float32))
        observations.append(observation)
        rewards.append(reward)
        if terminated or truncated:
            break
    return observations, rewards


def test_gymnasiums_checker_passes_and_the_spaces_are_documented():
    env = gym.make(ENV_ID, trace=LOW)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its advice on unbounded Boxes (joint velocities)
        check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (80,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (16,)
    assert float(env.action_space.low.min()) == 0.0 and float(env.action_space.high.max()) == 1.0
    assert env.metadata["render_fps"] == 60


def test_one_seed_and_the_same_commands_give_the_same_rollout():
    first, second = gym.make(ENV_ID, trace=LOW), gym.make(ENV_ID, trace=LOW)
    a, b = rollout(first, 3, 200), rollout(second, 3, 200)
    assert all(np.array_equal(x, y) for x, y in zip(a[0], b[0], strict=True)) and a[1] == b[1]


def test_a_set_or_a_bot_kind_picks_the_partner_from_the_seed():
    folder = gym.make(ENV_ID, trace=str(ROOT / "traces" / "low" / "train"))

    def partner(seed: int) -> bytes:
        folder.reset(seed=seed)
        return folder.unwrapped.trace.move.tobytes()

    partners = {seed: partner(seed) for seed in range(6)}
    assert len(set(partners.values())) > 1  # different partners for different seeds
    assert partner(2) == partners[2]
    bots = gym.make(ENV_ID, trace="high", bot_seconds=3.0)
    bots.reset(seed=5)
    trace = bots.unwrapped.trace
    assert trace.producer == "bot:high" and trace.ticks == 180
    bots.reset(seed=5)
    assert np.array_equal(bots.unwrapped.trace.move, trace.move)


def test_the_return_is_the_balls_rise_and_an_episode_ends_at_the_trace_or_the_game():
    env = gym.make(ENV_ID, trace=LOW)
    observations, rewards = rollout(env, 0, 100_000)
    result = env.unwrapped.result()
    assert len(rewards) == result.ticks and result.ticks <= 1200
    assert sum(rewards) == pytest.approx(result.final_height - result.release_height, abs=1e-9)
    assert all(0.0 <= o[:48].min() and o[:48].max() <= 1.0 for o in observations)


def test_the_frames_are_the_views_pictures():
    frame = gym.make(ENV_ID, trace=LOW, render_mode="rgb_array")
    frame.reset(seed=0)
    image = frame.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 3  # the floor, the chains, the ball
    text = gym.make(ENV_ID, trace=LOW, render_mode="ansi")
    text.reset(seed=0)
    picture = text.render()
    assert isinstance(picture, str) and len(picture.splitlines()) == 30
    assert any(ord(c) > 0x2800 for c in picture)  # Braille dots


def test_a_vector_of_envs_steps_in_step():
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", trace=LOW)
    observations, _ = envs.reset(seed=[1, 1])
    assert observations.shape == (2, 80) and np.array_equal(observations[0], observations[1])
    half = np.full((2, 16), 0.5, dtype=np.float32)
    observations, rewards, _, _, _ = envs.step(half)
    assert np.array_equal(observations[0], observations[1]) and rewards[0] == rewards[1]
    envs.close()


def test_the_evolved_anc_through_the_env_plays_its_replay_game_to_the_bit(runner, tmp_path):
    out = tmp_path / "evolved.h5"
    result = runner.invoke(app, evolve_args(ROOT / "traces" / "low.h5", out, "--evaluations",
                                            "6", "--workers", "1", "--seed", "1"))
    assert result.exit_code == 0, result.output
    robot = evolved_robot(out)
    env = gym.make(ENV_ID, trace=str(robot.trace_path))
    env.reset(seed=0)
    controller = robot.controller()  # the ANC as a policy: it reads the env's world
    while True:
        *_, terminated, truncated, _ = env.step(controller.act(env.unwrapped.world))
        if terminated or truncated:
            break
    through_env = env.unwrapped.result()
    replayed = play_trace(robot.problem.trace, robot.controller())
    assert dataclasses.asdict(through_env) == dataclasses.asdict(replayed)
    assert through_env.fitness == robot.stored_fitness == robot.evaluation().fitness
    assert through_env.rise != 0.0  # a game, not a held ball


def test_the_observed_joint_velocities_are_the_angles_rate_of_change():
    env = gym.make(ENV_ID, trace=LOW)
    observation, _ = env.reset(seed=0)
    bend = np.where(np.arange(16) % 2 == 0, 0.9, 0.1)  # a zigzag: every joint moves
    changes, rates = [], []
    for _ in range(30):
        before = observation
        observation, *_ = env.step(bend)
        dt = env.unwrapped.world.cfg.control_dt
        changes.append((observation[48:64] - before[48:64]) / dt)
        rates.append(0.5 * (observation[64:] + before[64:]))  # the tick's mean rate, about
    changes, rates = np.array(changes), np.array(rates)
    assert np.abs(changes).max() > 0.5  # rad/s: the joints did move
    assert np.abs(changes - rates).mean() < 0.1 * np.abs(changes).mean()
