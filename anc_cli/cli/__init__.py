"""The command line: the typer app, its tables and progress, and the terminal views.

``app`` (the typer app: errors as one line, shared options, the entry point), ``commands``
(one function per ``anc`` command), ``partners`` (a replay against a set of traces),
``serving`` (``anc serve``: it starts :mod:`anc_cli.web`), ``render`` (rich tables and
progress bars) and ``screen`` (the world live in the terminal
through rich). typer, click and rich are imported here and
nowhere else.

May import: any package of anc_cli.
"""

from anc_cli.cli import (  # noqa: F401  (registers the commands)
    commands,
    evolving,
    serving,
    studying,
    sweeping,
)
from anc_cli.cli.app import app, main, reflow_help

reflow_help()

__all__ = ["app", "main"]
