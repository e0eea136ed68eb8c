"""``anc serve``: the coconut dance in a browser, each game saved as a trace artefact."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from anc_cli.cli.app import CliError, TlsCaOption, TlsCertOption, TlsKeyOption, app


@app.command(epilog="Examples: anc serve (http://127.0.0.1:8000/, games into traces/played) ; "
             "anc serve --robots artefacts --out-dir traces/played ; anc serve --controller "
             "artefacts/evolved-low.h5 --instruction 'stay mostly passive' ; anc serve --host "
             "0.0.0.0 --port 8000 (for other machines: a token is made and printed in the URL) ; "
             "anc serve --controller artefacts/evolved-high-partners.h5 --learn (the robot "
             "learns from each player's games)")
def serve(
    ctx: typer.Context,
    host: Annotated[str, typer.Option("--host", help="The address to listen on. Any but "
                                      "127.0.0.1 needs a token (made if --token is not "
                                      "given).")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", min=0, max=65535,
                                      help="The port (0: a free one).")] = 8000,
    out_dir: Annotated[Path, typer.Option("--out-dir", help="Folder of the games played, one "
                                          "trace artefact each.")] = Path("traces/played"),
    controller: Annotated[Path | None, typer.Option(
        "--controller", help="Every game beside this evolved robot (an evolution "
        "artefact).")] = None,
    baseline: Annotated[str | None, typer.Option(
        "--baseline", help="Every game beside a reference robot: straight or wave.")] = None,
    robots: Annotated[Path | None, typer.Option(
        "--robots", help="Offer the evolved robots of this folder on the page, beside the "
        "baselines.")] = None,
    seconds: Annotated[float, typer.Option("--seconds", min=2.0, max=300.0,
                                           help="A game's length, s.")] = 20.0,
    instruction: Annotated[str, typer.Option(
        "--instruction", help="Shown before each game and kept with it, e.g. 'do most of "
        "the work'.")] = "",
    token: Annotated[str | None, typer.Option(
        "--token", help="Every request must carry ?token=T (the page keeps it).")] = None,
    study: Annotated[Path | None, typer.Option(
        "--study", help="Run a study declared in this TOML file: an intro (consent) text, "
        "conditions (an instruction and a partner each), games per condition; participants "
        "get ids and a counterbalanced order, and --out-dir holds the record (study.sqlite) "
        "and the games (anc study status, anc study export).")] = None,
    workers: Annotated[int, typer.Option(
        "--workers", min=1, max=64, help="Processes that play the games (each game in its "
        "connection's; one holds about 15 players at 60 ticks a second on a 2-core machine). "
        "Default: the cores.")] = min(8, os.cpu_count() or 1),
    learn: Annotated[bool, typer.Option(
        "--learn", help="The robot learns from each participant while they play: after each "
        "game a learning job (anc evolve --preset live) evolves their lineage's robot on "
        "their last games, on a Dask cluster, and their next game is beside the best robot "
        "found so far. Games are played in one process.")] = False,
    learn_workers: Annotated[int, typer.Option(
        "--learn-workers", min=1, max=256, help="Local Dask worker processes for the "
        "learning jobs (at a lower CPU priority than the games).")] = max(1, os.cpu_count() or 1),
    learn_window: Annotated[int, typer.Option(
        "--learn-window", min=1, max=50, help="A learning job learns from the participant's "
        "last this many finished games.")] = 4,
    learn_evaluations: Annotated[int | None, typer.Option(
        "--learn-evaluations", min=1, help="A learning job's budget in mutants (default: "
        "the live preset's).")] = None,
    seed: Annotated[int, typer.Option(
        "--seed", min=0, help="The server's seed: each learning job's seed derives from it, "
        "the participant and the job's number.")] = 0,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Run the learning jobs on this Dask scheduler (an address, or a "
        "scheduler file) instead of local workers; its workers must see --out-dir and the "
        "robots' folders at the same paths.")] = None,
    tls_ca_file: TlsCaOption = None,
    tls_cert: TlsCertOption = None,
    tls_key: TlsKeyOption = None,
    max_games: Annotated[int | None, typer.Option(
        "--max-games", min=1, max=10000, help="Pages playing at once; one beyond is told "
        "the server is full, so the games under way keep 60 ticks a second. Default: 10 a "
        "core.")] = None,
) -> None:
    """Play the coconut dance in a web browser beside a robot; each game is saved as a trace
    (producer human) that anc evolve and anc replay read.

    The server plays the game at the control rate (60 ticks a second) and the page draws it:
    left/right (or a/d) move the wall, up/down (w/s) roll its bulge, space releases the ball;
    buttons do the same on a touch screen. Each saved game records its partner, the outcome
    the page showed, the instruction, the player's id (the server's) and the round-trip times;
    anc replay of the game beside that partner gives that outcome exactly. Stop with Ctrl-C:
    a game under way is saved, marked unfinished.
    """
    from anc_cli.evolve.driver import ClusterError, TlsFiles
    from anc_cli.web.server import LearnOptions, ServeError, bound, fixed_partner, prepare
    from anc_cli.web.server import serve as run_server

    try:
        fixed = fixed_partner(controller, baseline)
        if study is not None and (fixed is not None or robots is not None or instruction):
            raise ServeError("--study sets the partners and instructions: drop --controller, "
                             "--baseline, --robots and --instruction")
        settings = prepare(out_dir, robots, fixed, token, host, seconds, instruction, study,
                           max_games)
        sock = bound(host, port)
    except ServeError as err:
        raise CliError(str(err)) from None

    def ready(url: str) -> None:
        typer.echo(f"anc serve: playing at {url} (games into {out_dir}; Ctrl-C stops)")

    if learn and workers > 1:
        if workers_given(ctx):
            sock.close()
            raise CliError("--learn plays every game in one process (it keeps the lineages): "
                           "give --workers 1")
        workers = 1
    # (a study whose conditions learn uses these too, --learn or not)
    learning = None if not (learn or study is not None) else LearnOptions(
        learn_workers, scheduler, TlsFiles(tls_ca_file, tls_cert, tls_key), learn_window,
        learn_evaluations, seed)
    try:
        run_server(settings, sock, ready, host, workers, learning)
    except ClusterError as err:
        raise CliError(f"anc serve --learn: {err}") from None


def workers_given(ctx: typer.Context) -> bool:
    return getattr(ctx.get_parameter_source("workers"), "name", "") == "COMMANDLINE"
