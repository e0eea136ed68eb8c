"""Each pretrained net against its bar, re-measured here on data the test makes itself."""

from __future__ import annotations

import numpy as np
import pytest

from anc_cli.brain import position, presence, timing
from anc_cli.brain.contacts import ContactRecipe, sensor_centre_of_mass
from anc_cli.brain.mlp import forward
from anc_cli.brain.training import winner_take_all
from anc_cli.config import WorldConfig
from anc_cli.sim.waveform import wave_table
from anc_cli.stages.contacts import episode_contacts, posed_contacts, surface_gap
from anc_cli.store.weights import read_weights

CFG = WorldConfig()


@pytest.fixture(scope="module")
def nets(pretrained):
    folder, result = pretrained
    assert result.exit_code == 0, result.output
    return {name: read_weights(folder / f"{name}.h5", name, CFG)[0]
            for name in ("timing", "wave", "position", "presence")}


@pytest.fixture(scope="module")
def fresh_contacts():
    """Contacts from postures and games no net was trained or tested on."""
    rng = np.random.default_rng(2026)
    recipe = ContactRecipe(postures=25, episodes=2)
    return posed_contacts(CFG, recipe, rng), episode_contacts(CFG, recipe, rng)


def test_the_shift_register_itself():
    assert timing.shift(np.array([0, 0, 0, 15]), np.array([0, 1, 2, 2]), 16).tolist() == \
        [15, 0, 1, 0]


def test_timing_generator_is_the_shift_register_for_10000_random_commands(nets):
    rng = np.random.default_rng(123)
    commands = rng.integers(3, size=10_000)
    outputs = timing.run_register(nets["timing"], commands, start=5, n=16)
    exact = (5 + np.cumsum(timing.SHIFT[commands])) % 16
    assert np.array_equal(np.argmax(outputs, axis=1), exact)
    assert winner_take_all(outputs).all()


def test_timing_generator_holds_with_soft_commands(nets):
    """Commands as an n-flop gives them (winner > 0.9, the rest < 0.1) work too."""
    rng = np.random.default_rng(5)
    state, position_now = np.eye(16)[0], 0
    for command in rng.integers(3, size=2000):
        soft = rng.uniform(0.0, 0.1, size=3)
        soft[command] = rng.uniform(0.9, 1.0)
        state = timing.step(nets["timing"], state, soft)
        position_now = (position_now + timing.SHIFT[command]) % 16
        assert np.argmax(state) == position_now and winner_take_all(state)


def test_wave_generator_reproduces_the_wave_within_005(nets):
    outputs = forward(nets["wave"], np.eye(16))
    assert np.max(np.abs(outputs - wave_table(16, CFG.wave_joints))) <= 0.05
    assert nets["wave"].sizes == [16, 9, 16]


def test_contacts_are_physical(fresh_contacts):
    for contacts in fresh_contacts:
        assert len(contacts) > 100
        assert np.all(contacts.gap <= 0.002) and np.all(contacts.gap > -0.001)
        assert np.all(contacts.ball_height >= CFG.ball_radius)
        assert np.all(contacts.sensors.max(axis=1) > 0.5)
        assert np.all((contacts.sensors >= 0) & (contacts.sensors <= 1))
        com = contacts.centre_of_mass()
        assert np.all((com >= 0) & (com <= CFG.n_joints))


def test_surface_gap_of_a_straight_robot():
    poses = np.column_stack([np.zeros(16), (np.arange(16) + 0.5) * 0.1, np.zeros(16)])
    gap = surface_gap(poses, np.array([0.2, 0.85]), CFG)
    assert gap[8] == pytest.approx(0.2 - 0.1 - 0.02)
    assert sensor_centre_of_mass(np.eye(48)[[4]]) == pytest.approx([1.5])


def test_position_predictor_on_fresh_world_contacts(nets, fresh_contacts):
    for contacts in fresh_contacts:
        errors = position.joint_errors(nets["position"], contacts, 16)
        assert np.mean(errors <= 1) >= 0.95


def test_presence_detector_on_fresh_contacts_and_noise(nets, fresh_contacts):
    for contacts in fresh_contacts:
        assert np.mean(presence.present(nets["presence"], contacts.sensors)) >= 0.99
    noise = presence.white_noise(5000, presence.PresenceRecipe(), np.random.default_rng(77))
    assert np.mean(~presence.present(nets["presence"], noise)) >= 0.99
    assert not presence.present(nets["presence"], np.zeros(48))
