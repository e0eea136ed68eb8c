"""Live learning (``anc serve --learn``): each participant's lineage of robots, learnt from
their games while they play, by jobs on a Dask cluster.

``lineage`` keeps a participant's robots and games on disk (everything a restarted server
needs); ``learner`` is the service the web layer calls: it is handed finished games and asked
for a participant's current robot, and runs the learning jobs (:mod:`anc_cli.stages.learning`)
on :class:`anc_cli.evolve.jobs.JobCluster`. No web library here: it knows nothing of
websockets.

May import: the leaves, :mod:`anc_cli.sim`, :mod:`anc_cli.brain`, :mod:`anc_cli.evolve`,
:mod:`anc_cli.store` and :mod:`anc_cli.stages`.
"""
