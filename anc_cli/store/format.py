"""Versioned, self-describing HDF5 artefacts (SPEC §9).

Every artefact's root carries the attributes ``anc_kind``, ``anc_schema``, ``anc_version``,
``created_utc``, ``config`` (JSON), ``seed``, ``inputs`` (JSON list of ``{kind, path, sha256}``),
plus ``meta``, ``summary`` (JSON: the kind's small metadata, its headline figures) and
``builds`` (JSON: :mod:`anc_cli.builds`, the Python, numpy, scipy and pymunk that wrote it;
older artefacts have none). Arrays are datasets, named by their path (``"history/fitness"``).

Each kind's module in this package declares its (kind, schema) once with :func:`register_kind`
(importing :mod:`anc_cli.store` registers them all); reading dispatches on (kind, schema), and
an older schema is converted by the upgrade registered for it. To change a kind's layout, add a
new schema number in its module with an ``upgrade`` on the old one, and archive a file of the
old schema under ``tests/data/archives/``. Every problem
with a file -- missing, a directory, empty, not HDF5, truncated, not an anc artefact, an unknown
kind, a newer schema, a missing dataset, non-finite values -- raises :class:`ArtefactError`,
whose text is one line naming the file and the problem.

Writes are atomic: the file is made in memory, written under a temporary name beside the target
and renamed over it once complete: an interrupted write never leaves a half-written artefact, nor
loses the last, and a write that fails is one :class:`anc_cli.atomic.WriteError`.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from anc_cli import __version__
from anc_cli.atomic import write_bytes
from anc_cli.builds import builds

ROOT_ATTRS = ("anc_kind", "anc_schema", "anc_version", "created_utc", "config", "seed", "inputs")


class ArtefactError(Exception):
    """A problem with one artefact file; ``str(error)`` is one line: ``PATH: problem``."""

    def __init__(self, path: os.PathLike | str, problem: str) -> None:
        self.path = Path(path)
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{self.path}: {self.problem}")

    def __reduce__(self):  # raised in a worker process, it reaches the parent whole
        return type(self), (self.path, self.problem)


@dataclass(frozen=True)
class KindSpec:
    """What one (kind, schema) pair must hold.

    ``required``: dataset paths every file of this kind and schema holds.
    ``finite``: dataset path prefixes whose values must all be finite (no NaN or inf).
    ``upgrade``: for an old schema, its artefact to the next schema's (chained to the newest).
    ``same_length``: groups of datasets (those present) whose lengths must agree.
    """

    kind: str
    schema: int
    required: tuple[str, ...] = ()
    finite: tuple[str, ...] = ()
    upgrade: Callable[[Artefact], Artefact] | None = None
    same_length: tuple[tuple[str, ...], ...] = ()  # groups of datasets of one first dimension


_REGISTRY: dict[tuple[str, int], KindSpec] = {}


def register_kind(spec: KindSpec) -> KindSpec:
    """Declare a (kind, schema); re-registering the same pair replaces it. Returns ``spec``."""
    _REGISTRY[(spec.kind, spec.schema)] = spec
    return spec


def known_kinds() -> list[str]:
    """The registered kind names, sorted."""
    return sorted({kind for kind, _ in _REGISTRY})


def current_schema(kind: str) -> int:
    """The newest schema registered for ``kind`` (the one this version writes)."""
    if not (schemas := [schema for k, schema in _REGISTRY if k == kind]):
        raise KeyError(f"unknown artefact kind {kind!r}")
    return max(schemas)


@dataclass(frozen=True)
class InputRef:
    """One artefact another was made from: its kind, path as given, and the sha256 of its bytes."""

    kind: str
    path: str
    sha256: str

    def to_dict(self) -> dict[str, str]:
        return {"kind": self.kind, "path": self.path, "sha256": self.sha256}


@dataclass
class Artefact:
    """An artefact in memory: root attributes and every dataset as a numpy array."""

    path: Path
    kind: str
    schema: int
    anc_version: str
    created_utc: str
    config: dict[str, Any]
    seed: int
    inputs: list[InputRef]
    meta: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    datasets: dict[str, np.ndarray] = field(default_factory=dict)
    builds: dict[str, str] = field(default_factory=dict)  # what wrote it (older artefacts: none)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.datasets[name]
        except KeyError:
            raise ArtefactError(self.path, f"missing dataset '{name}'") from None

    def __contains__(self, name: str) -> bool:
        return name in self.datasets

    def group(self, prefix: str) -> dict[str, np.ndarray]:
        """The datasets under ``prefix/``, keyed by the rest of their name."""
        head = prefix.rstrip("/") + "/"
        return {k[len(head):]: v for k, v in self.datasets.items() if k.startswith(head)}


# ---------------------------------------------------------------------------------------------
# writing


def sha256_file(path: os.PathLike | str) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def input_ref(path: os.PathLike | str) -> InputRef:
    """Provenance of an input artefact (validated by reading its header)."""
    kind = read_header(path)["anc_kind"]
    return InputRef(kind=kind, path=str(path), sha256=sha256_file(path))


def utc_now() -> str:
    """The current time, ISO 8601 in UTC to the second."""
    return datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def write_artefact(
    path: os.PathLike | str,
    kind: str,
    datasets: Mapping[str, Any],
    *,
    config: Mapping[str, Any],
    seed: int,
    inputs: Iterable[InputRef] = (),
    meta: Mapping[str, Any] | None = None,
    summary: Mapping[str, Any] | None = None,
) -> Path:
    """Write an artefact of ``kind`` (current schema) atomically to ``path``; returns the path.
    ``datasets`` maps dataset paths to array-likes. ``ValueError`` when a dataset the kind
    requires is missing (a programming error, not bad input)."""
    path = Path(path)
    spec = _REGISTRY[(kind, current_schema(kind))]
    missing = [name for name in spec.required if name not in datasets]
    if missing:
        raise ValueError(f"{kind} artefact lacks required datasets {missing}")
    # made in memory, written by Python's I/O: a full disk is one OSError (HDF5 writing to
    # the disk kept a half-closed file, and crashed on it at exit with SIGSEGV)
    with h5py.File(path.name, "w", driver="core", backing_store=False) as fh:
        _write_root(fh, kind, spec.schema, config, seed, inputs, meta, summary)
        for name, value in datasets.items():
            fh.create_dataset(name, data=_as_array(value), track_times=False)
        fh.flush()
        image = fh.id.get_file_image()
    return write_bytes(path, image)


def _write_root(fh, kind, schema, config, seed, inputs, meta, summary) -> None:
    attrs = fh.attrs
    attrs["anc_kind"] = kind
    attrs["anc_schema"] = int(schema)
    attrs["anc_version"] = __version__
    attrs["created_utc"] = utc_now()
    attrs["config"] = _dumps(config)
    attrs["seed"] = int(seed)
    attrs["inputs"] = _dumps([ref.to_dict() for ref in inputs])
    attrs["meta"] = _dumps(meta or {})
    attrs["summary"] = _dumps(summary or {})
    attrs["builds"] = _dumps(builds())  # the bits depend on them (anc_cli.builds)


def _dumps(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, allow_nan=False)


def _as_array(value: Any) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.kind == "U":
        return array.astype(h5py.string_dtype())
    return array


# ---------------------------------------------------------------------------------------------
# reading


def read_header(path: os.PathLike | str) -> dict[str, Any]:
    """The root attributes of an artefact, decoded (no datasets read, no kind check)."""
    path = _checked_path(path)
    with _open(path) as fh:
        return _decode_header(path, fh)


def read_artefact(path: os.PathLike | str, kind: str | None = None) -> Artefact:
    """Read and validate an artefact; with ``kind``, insist on that kind.

    Raises :class:`ArtefactError` for every problem with the file.
    """
    path = _checked_path(path)
    with _open(path) as fh:
        header = _decode_header(path, fh)
        spec = _spec_for(path, header, kind)
        datasets = _guarded(path, lambda: _read_datasets(fh))
    artefact = Artefact(
        path=path,
        kind=header["anc_kind"],
        schema=header["anc_schema"],
        anc_version=header["anc_version"],
        created_utc=header["created_utc"],
        config=header["config"],
        seed=header["seed"],
        inputs=[InputRef(**ref) for ref in header["inputs"]],
        meta=header["meta"],
        summary=header["summary"],
        datasets=datasets,
        builds=header["builds"],
    )
    _validate(artefact, spec)
    return _upgraded(artefact)


def check_inputs(artefact: Artefact) -> list[tuple[InputRef, str]]:
    """Each recorded input with its status: ``ok``, ``changed`` (sha256 differs), ``missing``."""
    statuses = []
    for ref in artefact.inputs:
        where = Path(ref.path)
        if not where.is_file():
            statuses.append((ref, "missing"))
        else:
            statuses.append((ref, "ok" if sha256_file(where) == ref.sha256 else "changed"))
    return statuses


def describe(artefact: Artefact) -> dict[str, Any]:
    """A JSON-ready description: kind, schema, version, provenance, datasets and summary."""
    a = artefact
    return {
        "path": str(a.path), "kind": a.kind, "schema": a.schema, "anc_version": a.anc_version,
        "created_utc": a.created_utc, "seed": a.seed, "config": a.config,
        "inputs": [ref.to_dict() for ref in a.inputs],
        "datasets": {name: {"shape": list(array.shape), "dtype": str(array.dtype)}
                     for name, array in sorted(a.datasets.items())},
        "meta": a.meta, "summary": a.summary, "builds": a.builds,
    }


def _checked_path(path: os.PathLike | str) -> Path:
    path = Path(path)
    if not path.exists():
        raise ArtefactError(path, "no such file")
    if path.is_dir():
        raise ArtefactError(path, "is a directory, not an artefact file")
    if path.stat().st_size == 0:
        raise ArtefactError(path, "is empty (0 bytes), not an HDF5 artefact")
    if not h5py.is_hdf5(path):
        raise ArtefactError(path, "is not an HDF5 file")
    return path


def _open(path: Path) -> h5py.File:
    return _guarded(path, lambda: h5py.File(path, "r"))


def _guarded(path: Path, action: Callable[[], Any]) -> Any:
    """Run ``action``; turn the errors a damaged HDF5 file raises into an ArtefactError."""
    try:
        return action()
    except ArtefactError:
        raise
    except (OSError, KeyError, ValueError, RuntimeError, TypeError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ArtefactError(path, f"cannot be read: truncated or corrupt HDF5 ({reason})") from err


def _decode_header(path: Path, fh: h5py.File) -> dict[str, Any]:
    attrs = _guarded(path, lambda: dict(fh.attrs))
    if "anc_kind" not in attrs:
        raise ArtefactError(path, "is HDF5 but not an anc artefact (no 'anc_kind' attribute)")
    missing = [name for name in ROOT_ATTRS if name not in attrs]
    if missing:
        raise ArtefactError(path, f"lacks root attributes {', '.join(missing)}")
    header: dict[str, Any] = {
        "anc_kind": _text(attrs["anc_kind"]),
        "anc_version": _text(attrs["anc_version"]),
        "created_utc": _text(attrs["created_utc"]),
    }
    for name in ("anc_schema", "seed"):
        header[name] = _integer(path, name, attrs[name])
    for name in ("config", "inputs", "meta", "summary", "builds"):
        header[name] = _json(path, name, attrs.get(name, "{}"))
    return header


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _integer(path: Path, name: str, value: Any) -> int:
    try:
        return int(value)
    except (TypeError, ValueError):
        raise ArtefactError(path, f"root attribute '{name}' is not an integer") from None


def _json(path: Path, name: str, value: Any) -> Any:
    try:
        return json.loads(_text(value))
    except json.JSONDecodeError:
        raise ArtefactError(path, f"root attribute '{name}' is not valid JSON") from None


def _spec_for(path: Path, header: dict[str, Any], expected: str | None) -> KindSpec:
    kind, schema = header["anc_kind"], header["anc_schema"]
    if kind not in known_kinds():
        known = ", ".join(known_kinds())
        raise ArtefactError(path, f"unknown artefact kind '{kind}' (known: {known})")
    if expected is not None and kind != expected:
        raise ArtefactError(path, f"is a '{kind}' artefact, expected a '{expected}' artefact")
    newest = current_schema(kind)
    if schema > newest:
        raise ArtefactError(path, f"'{kind}' schema {schema} is newer than this anc "
                                  f"{__version__} reads (up to {newest}); you may need to "
                                  f"update anc")
    if (kind, schema) not in _REGISTRY:
        raise ArtefactError(path, f"'{kind}' schema {schema} is not readable by anc {__version__}")
    return _REGISTRY[(kind, schema)]


def _read_datasets(fh: h5py.File) -> dict[str, np.ndarray]:
    found: dict[str, np.ndarray] = {}

    def visit(name: str, obj: Any) -> None:
        if isinstance(obj, h5py.Dataset):
            found[name] = obj.asstr()[()] if h5py.check_string_dtype(obj.dtype) else obj[()]

    fh.visititems(visit)
    return {name: np.asarray(value) for name, value in found.items()}


def _validate(artefact: Artefact, spec: KindSpec) -> None:
    for name in spec.required:
        if name not in artefact.datasets:
            where = f"{spec.kind} schema {spec.schema}"
            raise ArtefactError(artefact.path, f"missing dataset '{name}' ({where})")
    for name, array in artefact.datasets.items():
        if any(name == p or name.startswith(p.rstrip("/") + "/") for p in spec.finite):
            if array.dtype.kind in "fc" and not np.isfinite(array).all():
                raise ArtefactError(artefact.path, f"dataset '{name}' holds NaN or infinite values")
    for group in spec.same_length:
        lengths = {n: len(artefact.datasets[n]) for n in group if n in artefact.datasets}
        if len(set(lengths.values())) > 1:
            told = ", ".join(f"{n} {k}" for n, k in lengths.items())
            raise ArtefactError(artefact.path, f"datasets differ in length ({told})")


def _upgraded(artefact: Artefact) -> Artefact:
    newest = current_schema(artefact.kind)
    while artefact.schema < newest:
        spec = _REGISTRY[(artefact.kind, artefact.schema)]
        if spec.upgrade is None:
            where = f"'{spec.kind}' schema {spec.schema}"
            raise ArtefactError(artefact.path, f"no upgrade from {where}")
        artefact = spec.upgrade(artefact)
        _validate(artefact, _REGISTRY[(artefact.kind, artefact.schema)])
    return artefact
