"""A real Dask cluster for the tests: ``dask scheduler`` and ``dask worker`` processes, each
its own process, on 127.0.0.1 only (a scheduler accepts whoever reaches its port)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

DASK = Path(sys.executable).parent / "dask"


class Cluster:
    """A scheduler and ``workers`` single-threaded workers (each under a nanny, which starts
    a killed worker again), started in ``folder``; :meth:`stop` ends them all."""

    def __init__(self, folder: Path, workers: int = 2, tls: list[str] | None = None) -> None:
        """``tls``: ``dask``'s TLS options (``--tls-ca-file CA --tls-cert C --tls-key K``),
        for a cluster that speaks only TLS."""
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        self.scheduler_file = folder / "scheduler.json"
        self.processes: list[subprocess.Popen] = []
        self.tls = tls or []
        protocol = ["--protocol", "tls"] if tls else []
        self.scheduler = self._start("scheduler", "--host", "127.0.0.1", "--port", "0",
                                     "--dashboard-address", "127.0.0.1:0", *protocol, *self.tls)
        self._wait(lambda: self.scheduler_file.exists(), "the scheduler file")
        for k in range(workers):
            self._start(f"worker-{k}", "--nthreads", "1", "--host", "127.0.0.1",
                        "--dashboard-address", "127.0.0.1:0", "--death-timeout", "30",
                        *self.tls)
        self._wait(lambda: self.worker_count() >= workers, f"{workers} workers")

    @property
    def address(self) -> str:
        return json.loads(self.scheduler_file.read_text())["address"]

    def _start(self, name: str, *options: str) -> subprocess.Popen:
        role = "scheduler" if name == "scheduler" else "worker"
        log = open(self.folder / f"{name}.log", "w")  # closed when the process ends
        process = subprocess.Popen(
            [str(DASK), role, "--scheduler-file", str(self.scheduler_file), *options],
            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.processes.append(process)
        return process

    def _wait(self, ready, what: str, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not ready():
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"the test cluster never had {what}")
            time.sleep(0.1)

    def worker_count(self) -> int:
        from distributed import Client

        with Client(scheduler_file=str(self.scheduler_file), timeout=10,
                    security=self.security()) as client:
            return len(client.scheduler_info(n_workers=-1)["workers"])

    def security(self):
        """The client's side of the cluster's TLS (None for a plain cluster)."""
        if not self.tls:
            return None
        from distributed.security import Security

        files = dict(zip(self.tls[::2], self.tls[1::2], strict=True))
        return Security(tls_ca_file=files["--tls-ca-file"], tls_client_cert=files["--tls-cert"],
                        tls_client_key=files["--tls-key"], require_encryption=True)

    def worker_pids(self) -> list[int]:
        """The worker processes' (not their nannies') ids."""
        from distributed import Client

        with Client(scheduler_file=str(self.scheduler_file), timeout=10) as client:
            return sorted(client.run(os.getpid).values())

    def kill_scheduler(self) -> None:
        os.killpg(self.scheduler.pid, signal.SIGKILL)
        self.scheduler.wait()

    def stop(self) -> None:
        for process in self.processes:
            if process.poll() is None:
                try:
                    os.killpg(process.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            process.wait()
