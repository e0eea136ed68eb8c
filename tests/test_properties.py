"""Property-based tests (hypothesis): artefacts round-trip, chromosomes ravel and unravel, and
the terminal's keys decode alike however the bytes arrive."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from anc_cli.brain.genome import GeneLayout
from anc_cli.store.format import KindSpec, read_artefact, register_kind, write_artefact
from anc_cli.view.keys import ARROWS, LETTERS, decode

register_kind(KindSpec(kind="proptest", schema=1))

NAMES = st.from_regex(r"[a-z][a-z0-9_]{0,8}(/[a-z][a-z0-9_]{0,8})?", fullmatch=True)
ARRAYS = st.one_of(
    hnp.arrays(np.float64, hnp.array_shapes(max_dims=3, max_side=5),
               elements=st.floats(allow_nan=False, allow_infinity=False, width=64)),
    hnp.arrays(np.int64, hnp.array_shapes(max_dims=2, max_side=5)),
    st.lists(st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")),
                     max_size=6), min_size=1, max_size=4).map(np.array),
)
JSONABLE = st.recursive(st.none() | st.booleans() | st.integers(-10**9, 10**9) | st.text(max_size=8)
                        | st.floats(allow_nan=False, allow_infinity=False),
                        lambda inner: st.lists(inner, max_size=3)
                        | st.dictionaries(st.text(max_size=5), inner, max_size=3), max_leaves=8)


def _disjoint(names: list[str]) -> bool:
    """No name is another's group (``a`` and ``a/b`` cannot both be datasets)."""
    tops = {n.split("/")[0] for n in names if "/" in n}
    return not tops & set(names)


@settings(max_examples=40, deadline=None)
@given(datasets=st.dictionaries(NAMES, ARRAYS, min_size=1, max_size=4).filter(
    lambda d: _disjoint(list(d))), config=st.dictionaries(st.text(max_size=5), JSONABLE,
                                                          max_size=3),
       seed=st.integers(0, 2**31 - 1))
def test_an_artefact_reads_back_what_was_written(datasets, config, seed):
    with tempfile.TemporaryDirectory() as folder:
        path = write_artefact(Path(folder) / "p.h5", "proptest", datasets, config=config,
                              seed=seed, summary={"n": len(datasets)})
        back = read_artefact(path, "proptest")
    assert back.config == config and back.seed == seed and back.summary == {"n": len(datasets)}
    assert sorted(back.datasets) == sorted(datasets)
    for name, array in datasets.items():
        stored = back.datasets[name]
        assert stored.shape == array.shape
        assert np.array_equal(stored.astype(array.dtype) if array.dtype.kind == "U" else stored,
                              array)


@settings(max_examples=60, deadline=None)
@given(n_joints=st.integers(3, 40), hidden=st.integers(1, 12), initiator=st.booleans(),
       touch=st.booleans(), data=st.data())
def test_a_chromosome_unravels_to_its_blocks_and_ravels_back(n_joints, hidden, initiator,
                                                            touch, data):
    layout = GeneLayout.for_robot(n_joints, hidden, initiator, touch)
    genes = data.draw(hnp.arrays(np.float64, layout.size,
                                 elements=st.floats(-1e6, 1e6, allow_nan=False)))
    matrices = layout.unravel(genes)
    assert [m.shape for m in matrices.values()] == [b.shape for b in layout.blocks]
    assert np.array_equal(layout.ravel(matrices), genes)
    assert GeneLayout.from_dict(layout.to_dict()) == layout
    assert len(layout.names()) == layout.size == len(set(layout.names()))


KEY_BYTES = [b"\x1b[" + k for k in ARROWS] + [b"\x1bO" + k for k in ARROWS] + list(LETTERS)


@settings(max_examples=100, deadline=None)
@given(presses=st.lists(st.sampled_from(KEY_BYTES), max_size=20),
       cuts=st.lists(st.integers(0, 200), max_size=6))
def test_keys_decode_alike_however_the_reads_split_the_bytes(presses, cuts):
    data = b"".join(presses)
    whole, rest = decode(data)
    assert rest == b"" and len(whole) == len(presses)
    keys, pending, start = [], b"", 0
    for cut in sorted({min(c, len(data)) for c in cuts}) + [len(data)]:
        got, pending = decode(pending + data[start:cut])
        keys += got
        start = cut
    assert keys == whole and pending == b""
