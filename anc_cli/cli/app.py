"""The ``anc`` app: its error handling, shared options and entry point (SPEC §10).

The commands are in :mod:`anc_cli.cli.commands`; :mod:`anc_cli.cli` registers them.

Exit status: 0 success, 1 a failed run (for example a bar not met, a Dask cluster that cannot
be reached or goes away, or a file that cannot be written: a full disk), 2 bad input (an
artefact problem, an impossible option, an output another process is writing), 130 interrupted
(Ctrl-C), 143 terminated (SIGTERM). Errors are one line on stderr, no traceback; warnings too,
and go on.
"""

from __future__ import annotations

import inspect
import json
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from anc_cli import __version__, numerics
from anc_cli.atomic import InUse, WriteError, unwritable
from anc_cli.brain import mlp, nflop
from anc_cli.cli.render import render_summary
from anc_cli.config import WorldConfig
from anc_cli.evolve.driver import ClusterError, TlsError
from anc_cli.sim import bodies, sensors
from anc_cli.store.format import ArtefactError
from anc_cli.store.world import WorldError, world_from

INTERRUPTED = 130
TERMINATED = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the main thread is, so that it stops as Ctrl-C does: a long run
    keeps its last checkpoint, temporary files are removed, nothing is replaced."""


_SIGNALLED: list[int] = []  # SIGTERM, once received (typer turns the exception into an Abort)


def _terminated(signum, frame) -> None:
    _SIGNALLED.append(signum)
    raise Terminated


class CliError(Exception):
    """Bad input found by a command (not an artefact): one line, exit 2."""


class AncGroup(TyperGroup):
    """Maps every expected failure to one line on stderr and an exit status."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True, **extra: Any) -> Any:
        _set_panels(self)
        code = self._run(args, prog_name or "anc", complete_var, extra)
        if standalone_mode:
            sys.exit(code)
        return code

    def _run(self, args, prog_name, complete_var, extra) -> int:
        try:
            result = super().main(args=args, prog_name=prog_name, complete_var=complete_var,
                                  standalone_mode=False, **extra)
        except typer.Exit as stop:
            return stop.exit_code
        except typer.TyperException as err:  # click's usage errors (typer's public base)
            if type(err).__name__ == "NoArgsIsHelpError":  # help was printed when it was made
                return 0  # (typer's own test, by name: the class is not public)
            return _fail(f"{_command_name(err)}{err.format_message()}")
        except (ArtefactError, CliError, WorldError, InUse, TlsError) as err:
            return _fail(str(err))
        except (ClusterError, WriteError) as err:  # a cluster lost, a full disk: a failed run
            return _fail(str(err), 1)
        except (KeyboardInterrupt, typer.Abort):
            return _stopped()
        if result == INTERRUPTED:  # typer turns Ctrl-C into a silent exit status 130
            return _stopped()
        return result if isinstance(result, int) else 0


def _stopped() -> int:
    """Ctrl-C's line and status, or SIGTERM's."""
    if _SIGNALLED:
        return _fail("terminated (SIGTERM)", TERMINATED)
    return _fail("interrupted", INTERRUPTED)


def _command_name(err: Any) -> str:
    ctx = getattr(err, "ctx", None)
    return f"{ctx.command_path}: " if ctx is not None and ctx.command_path != "anc" else ""


def _fail(message: str, code: int = 2) -> int:
    typer.echo(f"anc: error: {' '.join(message.split())}", err=True)
    return code


app = typer.Typer(
    cls=AncGroup,
    name="anc",
    help="Reproduce and extend O. Chang's coconut-dance robot: an autonomous neural controller "
    "(n-flops, timing, wave, position and presence nets) evolved against a human trace.",
    epilog="Pipeline: anc pretrain all -> anc evolve -> anc replay -> anc report. "
    "Every stage reads and writes HDF5 artefacts; 'anc info FILE' says what one holds.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# ------------------------------------------------------------------------- shared options
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object to stdout.")]
QuietOption = Annotated[bool, typer.Option("--quiet", "-q", help="No progress, no summary.")]
SeedOption = Annotated[int, typer.Option("--seed", min=0, help="Seed of every random draw.")]
WorldOption = Annotated[Path | None, typer.Option(
    "--world", help="A TOML file of world settings (any WorldConfig field: n_joints, masses, "
    "friction, sensor_range, ...); default: the shipped world.")]
TlsCaOption = Annotated[Path | None, typer.Option(
    "--tls-ca-file", help="With a tls:// --scheduler: the cluster's CA certificate (PEM), as "
    "dask worker takes it.")]
TlsCertOption = Annotated[Path | None, typer.Option(
    "--tls-cert", help="With a tls:// --scheduler: this client's certificate (PEM), signed "
    "by that CA.")]
TlsKeyOption = Annotated[Path | None, typer.Option(
    "--tls-key", help="With a tls:// --scheduler: that certificate's private key (PEM).")]
SetOption = Annotated[list[str] | None, typer.Option(
    "--set", help="A world setting over --world, KEY=VALUE (n_joints=12); give it again for "
    "more.")]


def writable(path: Path | None, option: str, folder: bool = False) -> None:
    """CliError, one line, when ``option``'s ``path`` cannot be written: before any work."""
    if path is not None and (problem := unwritable(path, folder)) is not None:
        raise CliError(f"{option} {path}: {problem}")


def warn(warnings: list[str]) -> None:
    """Each warning, a line on stderr (the command goes on)."""
    for warning in warnings:
        typer.echo(f"anc: warning: {warning}", err=True)


def cores_warning(workers: int) -> list[str]:
    """A warning when ``--workers`` asks for more processes than the machine has cores."""
    cores = os.cpu_count() or 1
    if workers <= cores:
        return []
    return [f"--workers {workers} is more than this machine's {cores} cores: the processes "
            f"share them (the result is the same, each game slower)"]


def world_of(world: Path | None, settings: list[str] | None) -> WorldConfig:
    """The world ``--world`` and ``--set`` describe (WorldError, one line, if impossible)."""
    return world_from(world, settings or [])


def kernels() -> dict[str, str]:
    """Where each loop with a C twin runs, "C" or "Python" (the same bits either way)."""
    return {"n-flops": nflop.KERNEL, "nets": mlp.KERNEL, "sensors": sensors.KERNEL,
            "physics calls": bodies.KERNEL, "products": numerics.KERNEL}


def _version(value: bool) -> None:
    if value:
        places = kernels()
        said = [f"in {where}: " + ", ".join(name for name in places if places[name] == where)
                for where in ("C", "Python") if where in places.values()]
        typer.echo(f"anc {__version__} ({'; '.join(said)})")
        raise typer.Exit(0)


@app.callback()
def root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Reproduce and extend O. Chang's coconut-dance robot."""


def report_result(summary: dict[str, Any], as_json: bool, quiet: bool) -> None:
    """A command's result: one JSON object with --json, else a table unless --quiet."""
    if as_json:
        typer.echo(json.dumps(summary, sort_keys=True))
    elif not quiet:
        render_summary(summary)


HELP_PANELS: dict[str, dict[str, str]] = {}  # command -> flag -> its --help panel


def in_panels(command: str, panels: dict[str, tuple[str, ...]]) -> None:
    """Group ``command``'s options in ``--help`` panels, named by their flags (set on the
    built command when the app runs: :meth:`AncGroup.main`)."""
    HELP_PANELS[command] = {flag: panel for panel, flags in panels.items() for flag in flags}


def _set_panels(group: TyperGroup) -> None:
    for name, where in HELP_PANELS.items():
        command = group.commands.get(name)
        for param in getattr(command, "params", ()):
            panel = next((where[flag] for flag in param.opts if flag in where), None)
            if panel is not None:
                param.rich_help_panel = panel


def reflow_help() -> None:
    """Each command's help from its docstring, paragraphs joined into single lines (the
    terminal wraps them; the docstring's own line breaks would show)."""
    groups = [group.typer_instance for group in app.registered_groups]
    for command in [*app.registered_commands,
                    *(c for group in groups for c in group.registered_commands)]:
        if command.help is None and command.callback is not None:
            text = inspect.cleandoc(command.callback.__doc__ or "")
            command.help = "\n\n".join(" ".join(p.split()) for p in text.split("\n\n"))



def main() -> None:
    """Console-script entry point (SIGTERM stops a command as Ctrl-C does)."""
    signal.signal(signal.SIGTERM, _terminated)
    app()
