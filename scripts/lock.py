"""Write the lock (``constraints.txt``) from pip's installation report: every package at its
exact version with the sha256 of the file pip chose for this machine (``make lock``).

    python scripts/lock.py REPORT.json HEADER_FILE > constraints.txt

REPORT.json is ``pip install --dry-run --ignore-installed --no-deps -r PINS --report
REPORT.json`` of the pinned versions; the lock keeps HEADER_FILE's comment lines on top. With
the hashes ``make install`` runs pip in hash-checking mode (``--require-hashes``): a file that
is not the one locked (another build of the same version, a tampered mirror) is refused.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def lock_lines(report: dict) -> list[str]:
    """``name==version --hash=sha256:HEX`` for each package pip would install, by name."""
    lines = []
    for item in report["install"]:
        meta, hashes = item["metadata"], item["download_info"]["archive_info"]["hashes"]
        lines.append(f"{meta['name']}=={meta['version']} --hash=sha256:{hashes['sha256']}")
    return sorted(lines, key=str.lower)


def main(report_path: str, header_path: str) -> None:
    header = [line for line in Path(header_path).read_text().splitlines()
              if line.startswith("#")]
    report = json.loads(Path(report_path).read_text())
    sys.stdout.write("\n".join([*header, *lock_lines(report)]) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:])
