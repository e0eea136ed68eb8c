"""Figures of a replayed episode: how much the robot waved and which behaviours ran.

Pure functions of trajectory arrays (the datasets
:class:`anc_cli.stages.replay.TrajectoryRecorder` makes), so the replay command and the report
compute them the same way.
"""

from __future__ import annotations

import numpy as np

from anc_cli.brain.controller import INTRINSIC, MODULES, STIMULUS, WAVE
from anc_cli.sim.game import wave_activity


def behaviour_figures(arrays: dict[str, np.ndarray], release_tick: int | None) -> dict:
    """Wave activity and 5-flop state shares after the release, and the intrinsic share.

    ``wave_activity``: mean |u - 0.5| over joints and ticks (0: straight; 0.25 for the bump).
    ``state_shares``: share of ticks in each latched 5-flop state (1-based names).
    ``intrinsic_share``: the n-flops' and timing generator's activity over theirs plus the
    presence and position nets' (the wave generator, a motor stage, counts in neither).
    """
    start = release_tick or 0
    outputs = arrays["robot/outputs"][start:]
    figures = {"wave_activity": wave_activity(outputs)}
    if "controller/behaviour" not in arrays:
        return figures
    behaviour = arrays["controller/behaviour"][start:]
    figures["state_shares"] = {f"state{k + 1}": float(np.mean(behaviour == k)) for k in range(5)}
    figures["wave_share"] = float(np.mean(behaviour == WAVE)) if len(behaviour) else 0.0
    totals = {m: float(np.sum(arrays[f"controller/activity/{m}"])) for m in MODULES}
    intrinsic = sum(totals[m] for m in INTRINSIC)
    both = intrinsic + sum(totals[m] for m in STIMULUS)
    figures["intrinsic_share"] = intrinsic / both if both else 0.0
    return figures
