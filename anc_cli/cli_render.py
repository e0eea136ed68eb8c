"""Rich renderings for the CLI (stdout tables); the library itself never imports rich."""

from __future__ import annotations

import json
from typing import Any

from rich.console import Console
from rich.table import Table

stdout = Console(highlight=False, soft_wrap=True)
stderr = Console(stderr=True, highlight=False)


def render_info(description: dict[str, Any]) -> None:
    """Print what ``anc info`` knows of one artefact: header, provenance, summary, datasets."""
    d = description
    stdout.print(f"[bold]{d['path']}[/bold]: {d['kind']} artefact, schema {d['schema']}, "
                 f"anc {d['anc_version']}, created {d['created_utc']}, seed {d['seed']}")
    if d["summary"]:
        stdout.print(_key_values("summary", d["summary"]))
    if d["inputs"]:
        table = Table(title="inputs", title_justify="left")
        for column in ("kind", "path", "sha256", "status"):
            table.add_column(column)
        for ref in d["inputs"]:
            table.add_row(ref["kind"], ref["path"], ref["sha256"][:12], ref["status"])
        stdout.print(table)
    stdout.print(_datasets(d["datasets"]))
    if d["meta"]:
        stdout.print(_key_values("meta", d["meta"]))
    stdout.print("[bold]config[/bold] " + json.dumps(d["config"], sort_keys=True))


def render_summary(summary: dict[str, Any]) -> None:
    """A command's result as a two-column table."""
    flat = {}
    for key, value in summary.items():
        if isinstance(value, dict):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    stdout.print(_key_values("result", flat))


def _key_values(title: str, values: dict[str, Any]) -> Table:
    table = Table(title=title, title_justify="left", show_header=False)
    table.add_column("key", style="bold")
    table.add_column("value")
    for key, value in values.items():
        table.add_row(key, _short(value))
    return table


def _datasets(datasets: dict[str, Any]) -> Table:
    table = Table(title="datasets", title_justify="left")
    for column in ("name", "shape", "dtype"):
        table.add_column(column)
    for name, spec in datasets.items():
        table.add_row(name, "×".join(map(str, spec["shape"])) or "scalar", spec["dtype"])
    return table


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    text = json.dumps(value) if not isinstance(value, str) else value
    return text if len(text) <= 120 else text[:117] + "..."
