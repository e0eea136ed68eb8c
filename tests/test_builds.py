"""Every artefact records the builds its bits depend on; ``anc info`` and ``anc replay`` say
when an artefact was made on other builds than this process's."""

from __future__ import annotations

import json

import h5py

from anc_cli.builds import builds, mismatches
from anc_cli.cli import app
from anc_cli.store.format import read_artefact
from tests.test_evolve import evolve_args


def test_builds_name_python_the_machine_and_the_packages():
    found = builds()
    assert set(found) == {"python", "machine", "numpy", "scipy", "pymunk", "h5py"}
    assert mismatches(found) == [] and mismatches({}) == []
    assert mismatches(dict(found, numpy="0.0.1")) == [f"numpy 0.0.1 != {found['numpy']}"]


def test_info_and_replay_warn_of_an_artefact_made_on_other_builds(runner, short_trace,
                                                                   tmp_path):
    out = tmp_path / "e.h5"
    result = runner.invoke(app, evolve_args(short_trace, out, "--evaluations", "2",
                                            "--workers", "1"))
    assert result.exit_code == 0, result.output
    assert read_artefact(out).builds == builds()
    info = runner.invoke(app, ["info", str(out), "--json"])
    assert json.loads(info.stdout)["build_mismatches"] == [] and info.stderr == ""
    with h5py.File(out, "r+") as fh:  # as if written on another machine
        fh.attrs["builds"] = json.dumps(dict(builds(), pymunk="6.0.0"))
    info = runner.invoke(app, ["info", str(out), "--json"])
    assert info.exit_code == 0
    assert json.loads(info.stdout)["build_mismatches"] == [f"pymunk 6.0.0 != "
                                                           f"{builds()['pymunk']}"]
    assert "warning" in info.stderr and "other builds" in info.stderr
    replay = runner.invoke(app, ["replay", str(out), "--json"])
    assert replay.exit_code == 0 and "evolved on other builds" in replay.stderr
