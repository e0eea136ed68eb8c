"""The builds a result's bits depend on: Python, numpy, scipy, pymunk (chipmunk inside) and
h5py (which stores them).

The same inputs give the same bits on any number of workers and machines only when these are
the same builds; every artefact records them (:func:`builds`), and a cluster's workers or a
replayed artefact whose builds differ from this process's are named (:func:`mismatches`), so a
result that does not replay exactly says why.
"""

from __future__ import annotations

import platform
import sys
from importlib import metadata

PACKAGES = ("numpy", "scipy", "pymunk", "h5py")


def builds() -> dict[str, str]:
    """This process's builds: ``python`` (version and implementation), ``machine`` (the CPU
    architecture) and each of :data:`PACKAGES`' versions."""
    found = {"python": f"{platform.python_implementation()} {sys.version.split()[0]}",
             "machine": platform.machine()}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "absent"
    return found


def mismatches(theirs: dict[str, str], ours: dict[str, str] | None = None) -> list[str]:
    """``name theirs != ours`` for each build that differs (a name either side lacks is not
    compared: an artefact of before the builds were recorded has none)."""
    ours = builds() if ours is None else ours
    return [f"{name} {theirs[name]} != {ours[name]}" for name in sorted(theirs)
            if name in ours and theirs[name] != ours[name]]
