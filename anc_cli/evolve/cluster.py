"""Games on a Dask ``distributed`` cluster: the evaluator behind ``anc evolve --scheduler``.

:class:`ClusterEvaluator` has the interface of :class:`anc_cli.evolve.driver.Evaluator`, so
:func:`anc_cli.evolve.driver.run` drives it unchanged: one task per (candidate, partner),
results gathered in submission order, so a run's result does not depend on the cluster (the
same bits as ``--workers 1``, given the same builds of Python, numpy and pymunk).

The problem (traces, nets, configs: small arrays) travels once per worker, as a worker plugin
(:class:`ProblemPlugin`): the scheduler hands it to every worker, also to one that joins or is
restarted mid-run, so workers need no shared filesystem and tasks carry genes and indices only.
A worker that dies mid-game has its task rescheduled elsewhere by the scheduler (a game is a
pure function of its inputs: the result is the same). A scheduler that goes away cancels every
future; :class:`ClusterLost` says so, and the run's last checkpoint stays as it was.

Games guessed ahead from a parent that is then replaced are cancelled: a game not yet started
is dropped, one already playing runs to its end on its worker and is thrown away.
"""

from __future__ import annotations

import json
import logging
import socket
import ssl
import uuid
from concurrent.futures import CancelledError
from pathlib import Path
from urllib.parse import urlsplit

from distributed import Client, KilledWorker, get_worker
from distributed.diagnostics.plugin import WorkerPlugin
from distributed.security import Security

from anc_cli.builds import builds, mismatches
from anc_cli.evolve.climber import Candidate
from anc_cli.evolve.driver import (
    NO_TLS,
    ClusterError,
    ClusterLost,
    Running,
    TlsError,
    TlsFiles,
)
from anc_cli.evolve.fitness import Evaluation, Problem
from anc_cli.evolve.race import GameCeiling, Race
from anc_cli.evolve.worker import play_candidate

CONNECT_TIMEOUT_S = 10.0  # for the scheduler to answer
HANDSHAKE_TIMEOUT_S = 5.0  # for a TLS scheduler to take or refuse this client's certificate
WORKERS_TIMEOUT_S = 60.0  # for a first worker to join it
SCHEMES = ("tcp://", "tls://", "ucx://", "inproc://", "ws://", "wss://")


def is_address(scheduler: str) -> bool:
    """Whether ``scheduler`` is a scheduler's address (else it must be a scheduler file)."""
    return scheduler.startswith(SCHEMES)


def connect(scheduler: str, timeout_s: float = CONNECT_TIMEOUT_S,
            tls: TlsFiles = NO_TLS) -> Client:
    """A client of the scheduler at ``scheduler`` (an address such as ``tcp://host:8786``, or
    the path of a scheduler file written by ``dask scheduler --scheduler-file``), with at
    least one worker. ClusterError, one line, when there is none to be had; TlsError when a
    ``tls://`` scheduler cannot be spoken to with ``tls`` (or Dask's own TLS config).

    The client's own logs (a lost connection's tracebacks, on stderr) are silenced: what
    fails reaches the caller as ClusterError or :class:`ClusterLost`, said once."""
    for name in ("distributed", "distributed.client"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    if not is_address(scheduler) and not Path(scheduler).is_file():
        raise ClusterError(f"{scheduler}: neither a scheduler's address (tcp://host:8786) "
                           f"nor a scheduler file")
    security = check_tls(scheduler, tls)
    try:
        if is_address(scheduler):
            client = Client(scheduler, timeout=timeout_s, set_as_default=False,
                            security=security)
        else:
            client = Client(scheduler_file=str(Path(scheduler)), timeout=timeout_s,
                            set_as_default=False, security=security)
    except (OSError, TimeoutError, ValueError) as err:
        raise ClusterError(f"no Dask scheduler answers at {scheduler} "
                           f"({_first_line(err)})") from None
    try:
        client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
    except (OSError, TimeoutError) as err:
        client.close()
        raise ClusterError(f"no Dask worker joined the scheduler at {scheduler} within "
                           f"{WORKERS_TIMEOUT_S:.0f} s ({_first_line(err)})") from None
    return client


def check_tls(scheduler: str, tls: TlsFiles) -> Security | None:
    """:func:`security_for` the scheduler at ``scheduler`` (an address or a scheduler file):
    TlsError, one line, before any work, when it cannot be spoken to."""
    address = scheduler if is_address(scheduler) else _file_address(Path(scheduler))
    return security_for(address, tls)


def security_for(address: str | None, tls: TlsFiles) -> Security | None:
    """The client's :class:`Security` for the scheduler at ``address`` (None: a plain one):
    ``tls``'s files, else Dask's config (``distributed.comm.tls.*``). For a ``tls://``
    scheduler, the certificates are loaded and shown to it in a handshake first, so that a
    missing, unreadable or refused one is one line at once (TlsError), not a timeout."""
    secure = address is not None and address.startswith("tls://")
    if tls.given() and not secure:
        raise TlsError(f"--tls-ca-file, --tls-cert and --tls-key are for a tls:// scheduler, "
                       f"not {address or 'this scheduler file'}")
    if not secure:
        return None
    security = _tls_security(tls) if tls.given() else Security()
    if not (security.tls_ca_file and security.tls_client_cert):
        raise TlsError(f"{address} is a TLS scheduler: give --tls-ca-file, --tls-cert and "
                       f"--tls-key (or Dask's config distributed.comm.tls.ca-file, "
                       f".client.cert and .client.key)")
    try:
        context = security.get_connection_args("client")["ssl_context"]
    except (OSError, ssl.SSLError) as err:
        raise TlsError(f"the TLS certificates do not load: {_ssl_reason(err)}") from None
    _handshake(address, context)
    return security


def _tls_security(tls: TlsFiles) -> Security:
    named = {"--tls-ca-file": tls.ca_file, "--tls-cert": tls.cert, "--tls-key": tls.key}
    for option, path in named.items():
        if path is None:
            raise TlsError(f"{option} is missing: a TLS client needs --tls-ca-file, "
                           f"--tls-cert and --tls-key")
        if not Path(path).is_file():
            raise TlsError(f"{option} {path}: no such file")
    return Security(tls_ca_file=str(tls.ca_file), tls_client_cert=str(tls.cert),
                    tls_client_key=str(tls.key), require_encryption=True)


def _handshake(address: str, context: ssl.SSLContext) -> None:
    """Show the scheduler this client's certificate; TlsError if either side refuses the
    other's. A scheduler that does not answer is left to the client's own timeout."""
    where = urlsplit(address)
    try:
        raw = socket.create_connection((where.hostname, where.port), HANDSHAKE_TIMEOUT_S)
    except OSError:
        return
    try:
        with context.wrap_socket(raw, server_hostname=where.hostname) as tls_socket:
            tls_socket.settimeout(HANDSHAKE_TIMEOUT_S)
            tls_socket.recv(0)  # TLS 1.3 says a refused client certificate after the hello
    except ssl.SSLError as err:
        raise TlsError(f"the TLS handshake with {address} failed: {_ssl_reason(err)} "
                       f"(a certificate not signed by the cluster's CA?)") from None
    except OSError:
        return
    finally:
        raw.close()


def _ssl_reason(err: BaseException) -> str:
    reason = getattr(err, "reason", None) or getattr(err, "strerror", None)
    detail = getattr(err, "verify_message", None)
    text = " ".join(str(part) for part in (reason, detail) if part)
    return text or _first_line(err)


def _file_address(path: Path) -> str | None:
    """The address a scheduler file names (None if it cannot be read: the client says why)."""
    try:
        return json.loads(path.read_text())["address"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def build_mismatches(client: Client) -> list[str]:
    """Each worker whose builds (:func:`anc_cli.builds.builds`) differ from this process's,
    with how: its games may then give other bits than this machine's."""
    ours = builds()
    return [f"worker {worker}: {', '.join(differ)}"
            for worker, theirs in sorted(client.run(builds).items())
            if (differ := mismatches(theirs, ours))]


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


class ProblemPlugin(WorkerPlugin):
    """A run's problem, kept by every worker of the cluster under ``name``."""

    idempotent = True  # registered again under its name (a reconnect): the worker keeps it

    def __init__(self, name: str, problem: Problem) -> None:
        self.name, self.problem = name, problem


def _problem_on_worker(name: str) -> Problem:
    return get_worker().plugins[name].problem


def play_on_worker(name: str, candidate: Candidate, partner: int) -> Evaluation:
    """A candidate's game with ``partner``, on a worker, against the problem it keeps."""
    return play_candidate(_problem_on_worker(name), candidate, partner)


class ClusterEvaluator:
    """Evaluates candidates on a Dask cluster. ``workers`` (how many generations are guessed
    ahead; never what a game gives) is the cluster's threads when the run starts, or the
    share given (runs sharing a cluster)."""

    def __init__(self, problem: Problem, client: Client, workers: int | None = None) -> None:
        self.problem, self.client = problem, client
        self.name = f"anc-problem-{uuid.uuid4().hex}"  # one run's problem among others'
        client.register_plugin(ProblemPlugin(self.name, problem), name=self.name)
        self.workers = workers or max(1, sum(client.nthreads().values()))
        self.discarded = 0  # generations guessed ahead, thrown away at an acceptance
        self.skipped = 0  # (no racing on a cluster: every game is played)
        self.followed = 0  # (nor following: every mutant plays its game)

    def supersede(self, version: int) -> None:
        """Nothing to tell the workers: the driver cancels the abandoned generations."""

    def race_within_games(self, ceiling: GameCeiling | None) -> None:
        """Nothing to tell the workers: a cluster plays every game to its end."""

    def submit(self, candidates: list[Candidate]) -> ClusterRunning:
        partners = range(self.problem.partners)
        futures = [self.client.submit(play_on_worker, self.name, c, k, pure=False,
                                      key=f"anc-game-{c.index}-{k}-{uuid.uuid4().hex}")
                   for c in candidates for k in partners]
        return ClusterRunning(self.problem, candidates, futures)

    def map(self, candidates: list[Candidate]) -> list[Evaluation]:
        return self.submit(candidates).results()

    def close(self) -> None:
        """Forget the problem on the workers (the client stays its owner's to close)."""
        if self.client.status == "running":
            try:
                self.client.unregister_worker_plugin(self.name)
            except (OSError, ValueError, KeyError, TimeoutError):
                pass  # a worker that never had it, or a cluster going down: nothing to forget

    def __enter__(self) -> ClusterEvaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class ClusterRunning(Running):
    """One generation's games on the cluster: :class:`Running`, its futures Dask's. Every game
    is played to its end (no racing: the run is the same, a raced-out mutant's games cost
    the cluster's workers their time only)."""

    def _games(self, race: Race | None = None) -> list[Evaluation]:
        try:
            return [future.result() for future in self.futures]
        except CancelledError as err:  # every future is cancelled when the scheduler goes
            raise ClusterLost(f"lost the Dask scheduler ({_first_line(err)})") from None
        except KilledWorker as err:  # a game that killed every worker it was given to
            raise ClusterError(f"a game's workers all died ({_first_line(err)})") from None
