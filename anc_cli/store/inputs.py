"""An artefact's inputs found by their hash, not by the folder a command runs in.

An artefact records each input as the path it was given (often relative to the folder the
run was made in: ``artefacts/timing.h5``) with the sha256 of its bytes. Read from another
folder, that path names nothing, or another file. :func:`locate` looks for the input where a
user would put it and takes a file only when its bytes are the recorded ones: the recorded
path; the same relative path beside the artefact and in each folder above it (a copied
project, the artefact under ``artefacts/`` and the trace under ``traces/``); a file of the
input's name beside the artefact; then in the folders the caller adds (``--weights-dir``).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from anc_cli.store.format import ArtefactError, InputRef, sha256_file


def candidates(ref: InputRef, artefact: Path, folders: Iterable[Path] = ()) -> list[Path]:
    """Where ``ref`` (an input of ``artefact``) is looked for, in order, each place once."""
    recorded = Path(ref.path)
    places = [recorded]
    if not recorded.is_absolute():
        places += [above / recorded for above in artefact.resolve().parent.parents]
        places.insert(1, artefact.resolve().parent / recorded)
    places.append(artefact.resolve().parent / recorded.name)
    places += [Path(folder) / recorded.name for folder in folders]
    seen, unique = set(), []
    for place in places:
        key = str(place.resolve()) if place.exists() else str(place)
        if key not in seen:
            seen.add(key)
            unique.append(place)
    return unique


def locate(ref: InputRef, artefact: Path, folders: Iterable[Path] = ()) -> Path:
    """The file holding ``ref``'s bytes (its sha256), first of :func:`candidates`.

    ArtefactError (one line naming the input, its hash and where it was looked for) when none
    does."""
    folders = [Path(folder) for folder in folders]
    places = candidates(ref, artefact, folders)
    for place in places:
        if place.is_file() and sha256_file(place) == ref.sha256:
            return place
    where = ["its recorded path", f"beside {artefact} and the folders above it"]
    where += [str(folder) for folder in folders]
    raise ArtefactError(ref.path, f"input of {artefact} (sha256 {ref.sha256[:12]}) is not at "
                                  f"{', nor '.join(where)} with that hash")
