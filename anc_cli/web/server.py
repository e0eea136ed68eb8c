"""Starting ``anc serve``: every check before the server starts (one line each, bad input),
then uvicorn on a socket bound here, so the port is known (and free) before the first page.

127.0.0.1 by default. Any other address needs a token: ``--token``, or one made here and put
in the printed URL (as Jupyter does).
"""

from __future__ import annotations

import ipaddress
import multiprocessing
import os
import secrets
import shutil
import signal
import socket
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from anc_cli.atomic import unwritable
from anc_cli.evolve.driver import NO_TLS, TlsFiles
from anc_cli.learn.learner import Learner
from anc_cli.sim.baselines import BASELINES
from anc_cli.store.study import open_record, read_study
from anc_cli.web.app import make_app
from anc_cli.web.partners import Partner, baseline_partner, partners_in, robot_partner
from anc_cli.web.runtime import participant_secret, study_partners
from anc_cli.web.settings import ServeSettings, settings_from_file, settings_to_json


@dataclass(frozen=True)
class LearnOptions:
    """``anc serve --learn``'s: local workers (or a scheduler, with its TLS files), the
    games a job learns from, its budget (None: the live preset's) and the server's seed."""

    workers: int = 2
    scheduler: str | None = None
    tls: TlsFiles = NO_TLS
    window: int = 4
    evaluations: int | None = None
    seed: int = 0


class ServeError(ValueError):
    """``anc serve`` cannot start as asked (one line; nothing was started)."""


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def fixed_partner(controller: Path | None, baseline: str | None) -> Partner | None:
    """The partner ``--controller`` or ``--baseline`` fixes for every game (None: chosen on
    the page)."""
    if controller is not None and baseline is not None:
        raise ServeError("give --controller or --baseline, not both")
    if baseline is not None:
        if baseline not in BASELINES:
            raise ServeError(f"--baseline must be one of {', '.join(BASELINES)}, got "
                             f"'{baseline}'")
        return baseline_partner(baseline)
    if controller is not None:  # loaded now: a robot that cannot play is refused at once
        return robot_partner(controller)
    return None


def default_max_games() -> int:
    """Games at once by default: 10 a core (bench/serve.py: 20 players on this project's
    2-core machine keep a tick interval p99 under 20 ms)."""
    return 10 * (os.cpu_count() or 1)


def prepare(out_dir: Path, robots: Path | None, fixed: Partner | None, token: str | None,
            host: str, seconds: float, instruction: str,
            study_file: Path | None = None, max_games: int | None = None) -> ServeSettings:
    """The server's settings, every input checked (ServeError or ArtefactError, one line),
    every robot offered loaded. With ``study_file``, its study (its games' length, its
    conditions' robots) and its record in ``out_dir``."""
    if (problem := unwritable(out_dir, folder=True)) is not None:
        raise ServeError(f"--out-dir {out_dir}: {problem}")
    study = None if study_file is None else read_study(study_file)
    if robots is not None and not robots.is_dir():
        raise ServeError(f"--robots {robots}: not a folder")
    if token is None and not is_loopback(host):
        token = secrets.token_urlsafe(24)
    offered = partners_in(robots)
    in_study = {} if study is None else study_partners(study)
    out_dir.mkdir(parents=True, exist_ok=True)
    if study is not None:
        open_record(out_dir, study)
        seconds = study.seconds
    return ServeSettings(out_dir=out_dir, partners=offered, fixed=fixed,
                         seconds=seconds, instruction=instruction, token=token,
                         robots=robots, study_file=study_file, study=study,
                         study_partners=in_study, secret=participant_secret(out_dir),
                         max_games=max_games or default_max_games())


def bound(host: str, port: int) -> socket.socket:
    """A listening socket at ``host:port`` (0: a free port); ServeError when it cannot be."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    # IPPROTO_TCP named: asyncio sets TCP_NODELAY only on sockets that say they are TCP, and
    # without it a frame waits for the ACK of the last one: 40 ms stalls once the page sends
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # (the connections inherit it)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # (a port in use still refuses)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)  # (a worker's own socket each)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        raise ServeError(f"--host {host} --port {port}: {err.strerror or err}") from None
    sock.listen(128)
    return sock


def url_of(sock: socket.socket, host: str, token: str | None) -> str:
    port = sock.getsockname()[1]
    where = f"[{host}]" if ":" in host else host
    return f"http://{where}:{port}/" + (f"?token={token}" if token else "")


def learner_for(options: LearnOptions, out_dir: Path, seconds: float) -> Learner:
    """The lineages of ``out_dir`` and their jobs' cluster (ClusterError, one line, when
    the scheduler cannot be reached); a job runs about a game of ``seconds`` long."""
    from anc_cli.evolve.jobs import JobCluster

    cluster = JobCluster(options.workers, options.scheduler, options.tls,
                         modules=("anc_cli.stages.learning",))
    return Learner(cluster, out_dir, options.seed, options.window, options.evaluations,
                   seconds=seconds)


def learns(settings: ServeSettings, learning: LearnOptions | None) -> bool:
    """Whether the server keeps lineages: a study's if one of its conditions learns, else
    whether --learn was given (``learning``)."""
    if settings.study is not None:
        return any(condition.learn for condition in settings.study.conditions)
    return learning is not None


def serve(settings: ServeSettings, sock: socket.socket, ready: Callable[[str], None],
          host: str, workers: int = 1, learning: LearnOptions | None = None) -> None:
    """Serve until SIGINT or SIGTERM (uvicorn's graceful stop: a game under way is saved,
    marked unfinished), then raise the signal again for the caller's handler; ``ready(url)``
    once listening. With ``workers`` > 1, that many processes accept the connections (a game
    is played in its connection's process: 60 ticks a second for each player, where one
    process holds about 15 players on this machine; bench/serve.py)."""
    import uvicorn

    options = {"log_level": "warning", "ws": "websockets-sansio", "lifespan": "off",
               "access_log": False}
    settings.runtime_dir = Path(tempfile.mkdtemp(prefix="anc-serve-"))  # (mode 0700)
    if learns(settings, learning):  # the cluster first: a scheduler that cannot be reached
        # stops the start
        settings.learner = learner_for(learning or LearnOptions(), settings.out_dir,
                                       settings.seconds)
        workers = 1
    ready(url_of(sock, host, settings.token))
    try:
        if workers <= 1:
            uvicorn.Server(uvicorn.Config(make_app(settings), **options)).run(sockets=[sock])
        else:
            _supervised(settings, options, sock, workers)
    finally:
        shutil.rmtree(settings.runtime_dir, ignore_errors=True)
        if settings.learner is not None:
            settings.learner.close()


def write_settings(settings: ServeSettings) -> Path:
    """The settings for the worker processes, in a file only this user can read (mode
    0600, in the server's own 0700 folder): the token and the participants' secret never
    pass through the environment."""
    fd, name = tempfile.mkstemp(prefix="settings-", suffix=".json", dir=settings.runtime_dir)
    with os.fdopen(fd, "w") as fh:
        fh.write(settings_to_json(settings))
    return Path(name)


def _worker(settings_file: str, options: dict, sock: socket.socket) -> None:
    """One worker process: the app from the settings file, uvicorn on its socket (uvicorn's
    public ``Server.run``; its own SIGINT/SIGTERM handling stops it gracefully, saving a game
    under way). It dies with the server, however the server dies."""
    import uvicorn

    from anc_cli.evolve.worker import die_with

    die_with(os.getppid(), default_sigterm=False)
    app = make_app(settings_from_file(Path(settings_file)))
    uvicorn.Server(uvicorn.Config(app, **options)).run(sockets=[sock])


def _supervised(settings: ServeSettings, options: dict, sock: socket.socket,
                workers: int) -> None:
    """``workers`` processes (multiprocessing's spawn: a fresh interpreter each), each on a
    socket of its own at ``sock``'s address (the kernel spreads the connections over them:
    one shared socket let one process take nearly all); the signal that stopped them is
    raised again."""
    host, port = sock.getsockname()[:2]
    sockets = [sock, *(bound(host, port) for _ in range(workers - 1))]
    settings_file = write_settings(settings)
    stops = (signal.SIGINT, signal.SIGTERM)
    previous = {sig: signal.getsignal(sig) for sig in stops}
    stopped: list[int] = []
    for sig in stops:
        signal.signal(sig, lambda number, frame: stopped.append(number))
    spawn = multiprocessing.get_context("spawn")
    processes = [spawn.Process(target=_worker, args=(str(settings_file), options, one),
                               name=f"anc-serve-{k}") for k, one in enumerate(sockets)]
    try:
        for process in processes:
            process.start()
        while not stopped and all(process.is_alive() for process in processes):
            time.sleep(0.2)
    finally:
        for process in processes:
            process.terminate()  # SIGTERM: each stops gracefully, saving a game under way
        for process in processes:
            process.join()
        settings_file.unlink(missing_ok=True)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if stopped:
        signal.raise_signal(stopped[0])
