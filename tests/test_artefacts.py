"""The artefact layer: round trip, provenance, validation of bad files, atomic writes."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from anc_cli import __version__
from anc_cli.store.format import (
    ArtefactError,
    KindSpec,
    check_inputs,
    current_schema,
    describe,
    input_ref,
    read_artefact,
    register_kind,
    sha256_file,
    write_artefact,
)
from tests.conftest import SAMPLE_DATASETS

KINDS = sorted(SAMPLE_DATASETS)


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_keeps_every_dataset_and_attribute(make_artefact, kind):
    path = make_artefact(kind)
    artefact = read_artefact(path, kind)
    assert artefact.kind == kind
    assert artefact.schema == current_schema(kind)
    assert artefact.anc_version == __version__
    assert artefact.seed == 7
    assert artefact.config == {"n_joints": 16}
    assert artefact.summary == {"figure": 1.5}
    assert artefact.created_utc.endswith("Z")
    assert set(artefact.datasets) == set(SAMPLE_DATASETS[kind])
    for name, value in SAMPLE_DATASETS[kind].items():
        np.testing.assert_array_equal(artefact[name], value)
        assert artefact[name].dtype == np.asarray(value).dtype


def test_root_attributes_follow_spec(make_artefact):
    path = make_artefact("trace")
    with h5py.File(path) as fh:
        for name in ("anc_kind", "anc_schema", "anc_version", "created_utc", "config", "seed",
                     "inputs"):
            assert name in fh.attrs
        assert json.loads(fh.attrs["config"]) == {"n_joints": 16}
        assert json.loads(fh.attrs["inputs"]) == []


def test_strings_round_trip(tmp_path):
    path = write_artefact(tmp_path / "w.h5", "weights",
                          dict(SAMPLE_DATASETS["weights"], names=np.array(["a", "bb"])),
                          config={}, seed=0)
    assert list(read_artefact(path)["names"]) == ["a", "bb"]


def test_provenance_records_and_checks_sha256(make_artefact, tmp_path):
    trace = make_artefact("trace")
    weights = make_artefact("weights")
    refs = [input_ref(trace), input_ref(weights)]
    evolved = make_artefact("evolution", inputs=refs)
    artefact = read_artefact(evolved)
    assert [ref.kind for ref in artefact.inputs] == ["trace", "weights"]
    assert artefact.inputs[0].sha256 == sha256_file(trace)
    assert [status for _, status in check_inputs(artefact)] == ["ok", "ok"]

    make_artefact("trace", seed=99)  # rewrite the trace: new bytes
    weights.unlink()
    assert [status for _, status in check_inputs(artefact)] == ["changed", "missing"]


def test_input_ref_rejects_non_artefacts(tmp_path):
    bogus = tmp_path / "x.h5"
    bogus.write_text("hello")
    with pytest.raises(ArtefactError, match="not an HDF5 file"):
        input_ref(bogus)


def test_describe_lists_datasets_with_shape_and_dtype(make_artefact):
    description = describe(read_artefact(make_artefact("evolution")))
    assert description["datasets"]["best"] == {"shape": [192], "dtype": "float64"}
    assert description["datasets"]["history/evaluation"]["shape"] == [3]
    json.dumps(description)  # JSON-ready


# ------------------------------------------------------------------------------ bad files


def _truncated(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _strip_kind(path):
    with h5py.File(path, "a") as fh:
        del fh.attrs["anc_kind"]


def _set_attr(name, value):
    def change(path):
        with h5py.File(path, "a") as fh:
            fh.attrs[name] = value

    return change


def _drop(dataset):
    def change(path):
        with h5py.File(path, "a") as fh:
            del fh[dataset]

    return change


def _nan_weight(path):
    with h5py.File(path, "a") as fh:
        fh["net/W0"][0, 0] = np.nan


BAD_FILES = {
    "not HDF5": (lambda p: p.write_text("this is not hdf5\n" * 20), "not an HDF5 file"),
    "empty": (lambda p: p.write_bytes(b""), "is empty"),
    "truncated": (_truncated, "truncated or corrupt"),
    "no anc_kind": (_strip_kind, "not an anc artefact"),
    "unknown kind": (_set_attr("anc_kind", "banana"), "unknown artefact kind 'banana'"),
    "newer schema": (_set_attr("anc_schema", 99), "newer than this anc"),
    "missing dataset": (_drop("train/loss"), "missing dataset 'train/loss'"),
    "NaN weights": (_nan_weight, "NaN"),
    "corrupt config": (_set_attr("config", "{not json"), "'config' is not valid JSON"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_file_raises_one_line_naming_the_file(make_artefact, case):
    damage, expected = BAD_FILES[case]
    path = make_artefact("weights")
    damage(path)
    with pytest.raises(ArtefactError) as caught:
        read_artefact(path)
    message = str(caught.value)
    assert expected in message
    assert message.startswith(str(path))
    assert "\n" not in message


def test_directory_and_missing_path(tmp_path):
    with pytest.raises(ArtefactError, match="is a directory"):
        read_artefact(tmp_path)
    with pytest.raises(ArtefactError, match="no such file"):
        read_artefact(tmp_path / "nothing.h5")


def test_wrong_kind_is_refused(make_artefact):
    with pytest.raises(ArtefactError, match="is a 'trace' artefact, expected a 'weights'"):
        read_artefact(make_artefact("trace"), "weights")


def test_old_schema_is_upgraded_by_its_reader(tmp_path):
    def upgrade(artefact):
        artefact.datasets["value2"] = artefact.datasets.pop("value") * 2
        artefact.schema = 2
        return artefact

    register_kind(KindSpec(kind="testkind", schema=1, required=("value",), upgrade=upgrade))
    old = write_artefact(tmp_path / "old.h5", "testkind", {"value": np.ones(2)}, config={}, seed=0)
    register_kind(KindSpec(kind="testkind", schema=2, required=("value2",)))
    artefact = read_artefact(old)
    assert artefact.schema == 2
    np.testing.assert_array_equal(artefact["value2"], [2.0, 2.0])


# ------------------------------------------------------------------------------ atomic writes


def test_interrupted_write_keeps_previous_file_and_leaves_nothing_behind(make_artefact, tmp_path):
    path = make_artefact("trace")
    before = path.read_bytes()
    broken = dict(SAMPLE_DATASETS["trace"], bad=np.array([object()], dtype=object))
    with pytest.raises(TypeError):
        write_artefact(path, "trace", broken, config={}, seed=1)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.h5"]


def test_interrupt_mid_write_keeps_previous_file(make_artefact, tmp_path, monkeypatch):
    path = make_artefact("trace")
    before = path.read_bytes()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("anc_cli.atomic._fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_artefact(path, "trace", SAMPLE_DATASETS["trace"], config={}, seed=2)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.h5"]


def test_write_refuses_to_omit_required_datasets(tmp_path):
    with pytest.raises(ValueError, match="train/loss"):
        write_artefact(tmp_path / "w.h5", "weights", {"net/W0": np.eye(2)}, config={}, seed=0)
    assert not list(tmp_path.iterdir())
