"""The four artefact kinds of SPEC §9 and what each schema must hold.

One place declares them so that every reader (``anc info`` above all) knows every kind; each stage
imports its own spec from here. When a kind's layout changes, add a new schema number here with
an ``upgrade`` on the old one, and keep an old file under ``tests/data/archives/``.
"""

from anc_cli.artefacts import KindSpec, register_kind

WEIGHTS = register_kind(
    KindSpec(kind="weights", schema=1, required=("train/loss",), finite=("net",))
)
"""A pretrained net: layers under ``net/`` (``W0``, ``b0``, ...), the curve ``train/loss``."""

TRACE = register_kind(
    KindSpec(kind="trace", schema=1, required=("actions/move", "actions/bend"))
)
"""A human (or bot) trace: per-tick ``actions/move`` and ``actions/bend`` in {-1, 0, +1}."""

EVOLUTION = register_kind(
    KindSpec(
        kind="evolution",
        schema=1,
        required=("best", "history/evaluation", "history/fitness"),
        finite=("best",),
    )
)
"""An evolution run: the best chromosome, the history of accepted mutations, the checkpoint."""

TRAJECTORY = register_kind(
    KindSpec(kind="trajectory", schema=1, required=("ball/position", "ball/velocity"))
)
"""A replayed episode: every tick's world and controller state."""
