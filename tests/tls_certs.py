"""Certificates for a TLS test cluster, made with the ``openssl`` command: a CA, and one
certificate it signs (for 127.0.0.1) that the scheduler, the workers and the client share, as
Dask's own TLS tests do; and a second CA with its own certificate, which the cluster refuses."""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

OPENSSL = shutil.which("openssl")


@dataclass(frozen=True)
class Certificates:
    ca: Path
    cert: Path
    key: Path

    def options(self) -> list[str]:
        """As ``dask scheduler``, ``dask worker`` and ``anc evolve`` take them."""
        return ["--tls-ca-file", str(self.ca), "--tls-cert", str(self.cert),
                "--tls-key", str(self.key)]


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run([OPENSSL, *args], cwd=cwd, check=True, capture_output=True)


def make_certificates(folder: Path, name: str = "cluster") -> Certificates:
    """A CA ``name`` and a certificate it signs for 127.0.0.1, in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    ca, ca_key = f"{name}-ca.pem", f"{name}-ca.key"
    key, request, cert = f"{name}.key", f"{name}.csr", f"{name}.pem"
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj",
             f"/CN={name} test CA", "-keyout", ca_key, "-out", ca, cwd=folder)
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=127.0.0.1",
             "-keyout", key, "-out", request, cwd=folder)
    (folder / f"{name}.ext").write_text("subjectAltName = IP:127.0.0.1\n")
    _openssl("x509", "-req", "-in", request, "-CA", ca, "-CAkey", ca_key, "-CAcreateserial",
             "-days", "2", "-extfile", f"{name}.ext", "-out", cert, cwd=folder)
    return Certificates(folder / ca, folder / cert, folder / key)
