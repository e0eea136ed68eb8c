"""Evolution: the hill climber, what an evaluation plays and scores, and the run loop.

Holds the climber (``climber``: its config, mutations, ask/tell and state, the stop rule), the
fitness (``fitness``: the problem and one evaluation) and the driver (``driver``: in-process or
process-pool evaluators and the run loop with look-ahead). No file I/O: a run is checkpointed
by the stage that drives it (:mod:`anc_cli.stages.evolve`).

May import: the leaves, :mod:`anc_cli.sim` and :mod:`anc_cli.brain`.
"""
