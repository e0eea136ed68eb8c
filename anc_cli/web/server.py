"""Starting ``anc serve``: every check before the server starts (one line each, bad input),
then uvicorn on a socket bound here, so the port is known (and free) before the first page.

127.0.0.1 by default. Any other address needs a token: ``--token``, or one made here and put
in the printed URL (as Jupyter does).
"""

from __future__ import annotations

import ipaddress
import os
import secrets
import signal
import socket
import time
from collections.abc import Callable
from pathlib import Path

from anc_cli.atomic import unwritable
from anc_cli.sim.baselines import BASELINES
from anc_cli.store.format import ArtefactError, read_header
from anc_cli.store.study import open_record, read_study
from anc_cli.web.app import SETTINGS_ENV, ServeSettings, make_app, settings_to_json
from anc_cli.web.session import Partner, partners_in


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
        return Partner(f"baseline:{baseline}", f"{baseline} (baseline)", None, baseline)
    if controller is not None:
        if read_header(controller)["anc_kind"] != "evolution":
            raise ArtefactError(controller, "is not an evolution artefact (--controller)")
        return Partner(f"robot:{controller.stem}", controller.stem, controller)
    return None


def prepare(out_dir: Path, robots: Path | None, fixed: Partner | None, token: str | None,
            host: str, seconds: float, instruction: str,
            study_file: Path | None = None) -> ServeSettings:
    """The server's settings, every input checked (ServeError or ArtefactError, one line).
    With ``study_file``, its study (its games' length) and its record in ``out_dir``."""
    if (problem := unwritable(out_dir, folder=True)) is not None:
        raise ServeError(f"--out-dir {out_dir}: {problem}")
    study = None if study_file is None else read_study(study_file)
    if robots is not None and not robots.is_dir():
        raise ServeError(f"--robots {robots}: not a folder")
    if token is None and not is_loopback(host):
        token = secrets.token_urlsafe(24)
    out_dir.mkdir(parents=True, exist_ok=True)
    if study is not None:
        open_record(out_dir, study)
        seconds = study.seconds
    return ServeSettings(out_dir=out_dir, partners=partners_in(robots), fixed=fixed,
                         seconds=seconds, instruction=instruction, token=token,
                         robots=robots, study_file=study_file, study=study)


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


def serve(settings: ServeSettings, sock: socket.socket, ready: Callable[[str], None],
          host: str, workers: int = 1) -> None:
    """Serve until SIGINT or SIGTERM (uvicorn's graceful stop: a game under way is saved,
    marked unfinished), then raise the signal again for the caller's handler; ``ready(url)``
    once listening. With ``workers`` > 1, that many processes accept the connections (a game
    is played in its connection's process: 60 ticks a second for each player, where one
    process holds about 15 players on this machine; bench/serve.py)."""
    import uvicorn

    options = {"log_level": "warning", "ws": "websockets-sansio", "lifespan": "off",
               "access_log": False}
    ready(url_of(sock, host, settings.token))
    if workers <= 1:
        uvicorn.Server(uvicorn.Config(make_app(settings), **options)).run(sockets=[sock])
        return
    os.environ[SETTINGS_ENV] = settings_to_json(settings)
    config = uvicorn.Config("anc_cli.web.app:app_from_environment", factory=True,
                            workers=workers, **options)
    _supervised(config, sock)


def _supervised(config, sock: socket.socket) -> None:
    """uvicorn's worker processes, each on a socket of its own at ``sock``'s address (the
    kernel spreads the connections over them: one shared socket let one process take nearly
    all); the signal that stopped them is raised again."""
    from uvicorn.supervisors.multiprocess import Process

    host, port = sock.getsockname()[:2]
    sockets = [sock, *(bound(host, port) for _ in range(config.workers - 1))]
    stops = (signal.SIGINT, signal.SIGTERM)
    previous = {sig: signal.getsignal(sig) for sig in stops}
    stopped: list[int] = []
    for sig in stops:
        signal.signal(sig, lambda number, frame: stopped.append(number))
    processes = [Process(config, [one]) for one in sockets]
    try:
        for process in processes:
            process.start()
        while not stopped and all(process.process.is_alive() for process in processes):
            time.sleep(0.2)
    finally:
        for process in processes:
            process.terminate()  # SIGTERM: each stops gracefully, saving a game under way
        for process in processes:
            process.join()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if stopped:
        signal.raise_signal(stopped[0])
