"""``anc report``: a folder of artefacts -> report.md, index.html and PNG figures (SPEC §8).

``collect`` reads and sorts the artefacts, ``findings`` sets the paper's findings against them,
``figures`` draws, ``document`` writes, ``table`` formats cells; on a sweep's folder
(``anc sweep``), ``sweep`` gives each group's statistics over its seeds and the findings' tests
across seeds, and ``sweep_document`` writes them.

May import: the leaves, :mod:`anc_cli.brain`, :mod:`anc_cli.store` and :mod:`anc_cli.stages`
(never pymunk: a report is read from artefacts, not simulated).
"""
