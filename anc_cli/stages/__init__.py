"""The stages: what each ``anc`` command does, as library calls the CLI wraps.

``pretrain`` (with ``contacts``, the world contacts the sensor nets learn from), ``evolve``
(start or resume a run, checkpoint it), ``replay`` (an evolved robot or a baseline on a trace,
every tick recorded), ``record`` (a live game: a clock and a keyboard around the tick loop),
``analysis`` (the figures of a replayed episode), ``partners`` (a robot against a set of traces)
and ``sweep`` (many runs over seeds and settings, on local processes or a Dask cluster).

May import: the leaves, :mod:`anc_cli.sim`, :mod:`anc_cli.brain`, :mod:`anc_cli.evolve`,
:mod:`anc_cli.store` and :mod:`anc_cli.view`.
"""
