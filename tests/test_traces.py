"""Trace artefacts: round trip and validation."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from anc_cli.config import WorldConfig
from anc_cli.sim.bots import record_bot
from anc_cli.store.format import ArtefactError
from anc_cli.store.trace import read_trace, write_trace


@pytest.fixture(scope="module")
def short_trace():
    trace, _ = record_bot("high", WorldConfig(), 0, 5)
    return trace


def test_round_trip(tmp_path, short_trace):
    path = write_trace(tmp_path / "t.h5", short_trace, seed=0)
    back = read_trace(path)
    np.testing.assert_array_equal(back.move, short_trace.move)
    np.testing.assert_array_equal(back.bend, short_trace.bend)
    assert back.release_tick == short_trace.release_tick
    assert back.ball_start == short_trace.ball_start
    assert back.world == short_trace.world
    assert back.producer == "bot:high"


def _damage(path, dataset=None, values=None, config=None):
    with h5py.File(path, "a") as fh:
        if dataset is not None:
            fh[dataset][...] = values
        if config is not None:
            fh.attrs["config"] = config


@pytest.mark.parametrize("change, message", [
    ({"dataset": "actions/move", "values": 3}, "other than -1, 0, 1"),
    ({"config": '{"n_joints": 16, "warp_drive": 1}'}, "unknown WorldConfig keys: warp_drive"),
])
def test_bad_traces_are_refused(tmp_path, short_trace, change, message):
    path = write_trace(tmp_path / "t.h5", short_trace, seed=0)
    _damage(path, **change)
    with pytest.raises(ArtefactError, match=message):
        read_trace(path)
