"""The environment is the locked one: every package ``constraints.txt`` pins is installed at
its pinned version (what ``make install`` installs, hash-checked, and what the goldens were
made with); and the lock is what ``make lock``'s script writes from pip's report."""

from __future__ import annotations

import importlib.util
import re
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).parent.parent
LOCK = ROOT / "constraints.txt"
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s]+) --hash=sha256:[0-9a-f]{64}$")


def pins() -> dict[str, str]:
    found = {}
    for line in LOCK.read_text().splitlines():
        if line and not line.startswith("#"):
            name, version = PIN.match(line).groups()
            found[name] = version
    return found


def test_every_locked_package_is_installed_at_its_version():
    locked = pins()
    assert {"numpy", "scipy", "pymunk", "h5py"} <= set(locked)
    installed = {name: metadata.version(name) for name in locked}
    assert installed == locked, {n: (installed[n], v) for n, v in locked.items()
                                 if installed[n] != v}


def test_the_lock_pins_exact_versions_each_with_its_files_hash():
    """Every line is ``name==version --hash=sha256:HEX`` (pip's hash-checking mode needs a
    hash for every package, and an exact pin)."""
    text = [ln for ln in LOCK.read_text().splitlines() if ln and not ln.startswith("#")]
    assert text and all(PIN.match(ln) for ln in text), [ln for ln in text if not PIN.match(ln)]


def test_the_lock_script_writes_pins_and_hashes_from_pips_report(tmp_path):
    """scripts/lock.py on a report of two packages: the header's comments, then each package
    by name, case aside, with its sha256."""
    spec = importlib.util.spec_from_file_location("lock", ROOT / "scripts" / "lock.py")
    lock = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(lock)

    def item(name, version, digest):
        return {"metadata": {"name": name, "version": version},
                "download_info": {"url": "https://x/y.whl", "archive_info": {
                    "hash": f"sha256={digest}", "hashes": {"sha256": digest}}}}

    report = {"install": [item("numpy", "2.0.1", "b" * 64), item("Jinja2", "3.1", "a" * 64)]}
    assert lock.lock_lines(report) == [f"Jinja2==3.1 --hash=sha256:{'a' * 64}",
                                       f"numpy==2.0.1 --hash=sha256:{'b' * 64}"]
    assert all(PIN.match(line) for line in lock.lock_lines(report))
