"""Indexed random streams: the one place a ``numpy.random.Generator`` is made.

Every random draw of anc comes from a stream named by a run's seed, a purpose and, where one
run draws many times, an index. A stream is
``default_rng(SeedSequence(seed, spawn_key=key))``, so it depends on nothing but its name: not
on the order in which streams are made, the number of workers, or a resume.

=====================  ==========================  ==========================================
stream                 spawn key                   what draws from it
=====================  ==========================  ==========================================
pretrain ``timing``    (1,)                        the timing net's data and initial weights
pretrain ``wave``      (2,)                        the wave net's restarts
pretrain ``position``  (3,)                        the position net's initial weights
pretrain ``presence``  (4,)                        the presence net's noise patterns, weights
pretrain ``contacts``  (5,)                        the world contacts both sensor nets share
run ``initial``        (1, 0)                      an evolution's initial W3
run ``mutation``       (2, i)                      evaluation i's mutation
run ``noise``          (3, i)                      the neuron noise of evaluation (stream) i
                       (3, i, k)                   ... in its game with partner k >= 1
run ``fresh``          (4, d)                      fresh noise draw d of ``anc replay --draws``
                       (4, d, k)                   ... with partner k >= 1
run ``cma``            (5, g)                      generation g's samples (``--strategy cma``)
bot                    none: ``default_rng(seed)``  a scripted human's habits (``--bot``)
report ``bootstrap``   (100,), seed 0              the bootstrap CIs of ``anc report`` on a sweep
learning seed          (200, participant, g)       the seed of a participant's g-th live
                                                   learning job (``anc serve --learn``)
=====================  ==========================  ==========================================

The pretraining and the run keys are spawn keys of different lengths, so no pretraining stream
is a run stream. They are the keys of the first release: changing one changes every result.
A run against several partners (traces) plays partner 0 with the first release's key, so a run
against one trace is the run it always was.
"""

from __future__ import annotations

import numpy as np

PRETRAIN_STREAMS = {"timing": 1, "wave": 2, "position": 3, "presence": 4, "contacts": 5}
RUN_STREAMS = {"initial": 1, "mutation": 2, "noise": 3, "fresh": 4, "cma": 5}
REPORT_STREAMS = {"bootstrap": 100}  # far from the pretraining keys: never one of theirs
LEARNING_KEY = 200  # a live learning job's run seed, by the server's seed and the participant


def pretrain_stream(seed: int, name: str) -> np.random.Generator:
    """The stream of one pretrained net (or of the world contacts) for a pretraining seed."""
    return _generator(seed, (PRETRAIN_STREAMS[name],))


def run_stream(seed: int, name: str, index: int = 0, partner: int = 0) -> np.random.Generator:
    """The stream ``name`` of evaluation ``index`` in an evolution run of ``seed`` (in its game
    with partner ``partner``, for the noise streams of a run against several traces)."""
    if partner < 0:
        raise ValueError(f"a partner is numbered from 0, got {partner}")
    key = (RUN_STREAMS[name], index) if partner == 0 else (RUN_STREAMS[name], index, partner)
    return _generator(seed, key)


def report_stream(name: str) -> np.random.Generator:
    """A report's stream (its statistics are of artefacts: no run's seed is theirs)."""
    return _generator(0, (REPORT_STREAMS[name],))


def learning_seed(seed: int, participant: int, generation: int) -> int:
    """The run seed (a 32-bit int) of participant ``participant``'s ``generation``-th live
    learning job on a server of ``seed``: the job is an ``anc evolve`` run of that seed."""
    sequence = np.random.SeedSequence(seed, spawn_key=(LEARNING_KEY, participant, generation))
    return int(sequence.generate_state(1)[0])


def bot_stream(seed: int) -> np.random.Generator:
    """A scripted human's stream: its seed alone (the seed of ``anc record --bot``)."""
    return np.random.default_rng(seed)


def _generator(seed: int, key: tuple[int, ...]) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))
