"""The front door: a README read in minutes, a documentation site that builds offline with
``--strict`` (its API page generated from the docstrings), and prose that speaks as the
project (no first-person singular, code blocks aside). The tutorial notebook runs in
``tests/test_notebook.py``."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
PROSE = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FIRST_PERSON = re.compile(r"\b(I(?!/)|I'm|I've|I'd|I'll|me|my|mine|myself)\b")


def prose_lines(path: Path) -> list[str]:
    """The lines of ``path`` outside fenced code blocks and inline code (which may wrap)."""
    text = re.sub(r"^\s*```.*?^\s*```", "", path.read_text(encoding="utf-8"),
                  flags=re.DOTALL | re.MULTILINE)
    return re.sub(r"`[^`]*`", "", text).splitlines()


def test_the_readme_is_short_and_says_the_two_commands():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 150
    assert "make all" in text and "make test" in text
    for link in re.findall(r"\]\(((?!https?:)[^)#]+)\)", text):
        assert (ROOT / link).exists(), link


def test_the_citation_file_names_this_release_and_the_chapter():
    """CITATION.cff (GitHub's "Cite this repository") cites this version of anc and, as its
    reference, the chapter it reruns."""
    from anc_cli import __version__

    text = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert re.search(r"^cff-version: 1\.2\.0$", text, flags=re.MULTILINE)
    assert re.search(rf"^version: {re.escape(__version__)}$", text, flags=re.MULTILINE)
    assert "doi: 10.5772/intechopen.71958" in text and "family-names: Chang" in text


@pytest.mark.parametrize("path", PROSE, ids=lambda p: p.name)
def test_the_prose_speaks_as_the_project(path):
    said = [line for line in prose_lines(path) if FIRST_PERSON.search(line)]
    assert said == [], f"{path.name}: {said[:3]}"


@pytest.mark.skipif(shutil.which("mkdocs", path=str(Path(sys.executable).parent)) is None,
                    reason="no mkdocs in this environment (the dev extra)")
def test_the_site_builds_strictly_with_an_api_page_from_the_docstrings(tmp_path):
    mkdocs = Path(sys.executable).parent / "mkdocs"
    done = subprocess.run([str(mkdocs), "build", "--strict", "--quiet", "-d", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, NO_MKDOCS_2_WARNING="1"))
    assert done.returncode == 0, done.stderr
    api = (tmp_path / "api" / "index.html").read_text(encoding="utf-8")
    for name in ("load", "replay", "evolve", "bot_trace", "findings"):
        assert f'id="anc_cli.api.{name}"' in api, name  # generated from the docstrings
    assert 'id="anc_cli.evolve.presets.with_preset"' in api
    assert (tmp_path / "tutorial" / "index.html").exists()
    assert (tmp_path / "images" / "coconut-dance.png").exists()
