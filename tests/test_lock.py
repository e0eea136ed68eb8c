"""The environment is the locked one: every package ``constraints.txt`` pins is installed at
its pinned version (what ``make install`` installs, and what the goldens were made with)."""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

LOCK = Path(__file__).parent.parent / "constraints.txt"


def pins() -> dict[str, str]:
    found = {}
    for line in LOCK.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            found[name] = version
    return found


def test_every_locked_package_is_installed_at_its_version():
    locked = pins()
    assert {"numpy", "scipy", "pymunk", "h5py"} <= set(locked)
    installed = {name: metadata.version(name) for name in locked}
    assert installed == locked, {n: (installed[n], v) for n, v in locked.items()
                                 if installed[n] != v}


def test_the_lock_pins_exact_versions_only():
    text = [ln for ln in LOCK.read_text().splitlines() if ln and not ln.startswith("#")]
    assert text and all("==" in ln and ">" not in ln and "<" not in ln for ln in text)
