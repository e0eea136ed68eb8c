"""``anc report``: a folder of artefacts -> report.md, index.html and PNG figures (SPEC §8).

``collect`` reads and sorts the artefacts, ``findings`` sets the paper's findings against them,
``figures`` draws, ``document`` writes, ``table`` formats cells.

May import: the leaves, :mod:`anc_cli.brain`, :mod:`anc_cli.store` and :mod:`anc_cli.stages`
(never pymunk: a report is read from artefacts, not simulated).
"""
