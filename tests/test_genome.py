"""The 192-gene layout (and the optional initiator gene): names, ravel/unravel, the initial
chromosome."""

from __future__ import annotations

import numpy as np
import pytest

from anc_cli.brain.genome import INITIATOR, GeneLayout, initial_chromosome


def test_the_layout_has_192_named_genes():
    layout = GeneLayout.for_robot()
    assert layout.size == 192 == 16 * 3 + 16 * 9
    names = layout.names()
    assert len(names) == len(set(names)) == 192
    assert names[0] == "w3[0,0]" and names[47] == "w3[15,2]" and names[48] == "wave_w0[0,0]"


def test_ravel_and_unravel_are_inverse():
    layout = GeneLayout.for_robot()
    genes = np.random.default_rng(0).normal(size=192)
    blocks = layout.unravel(genes)
    assert blocks["w3"].shape == (16, 3) and blocks["wave_w0"].shape == (16, 9)
    assert blocks["w3"][1, 0] == genes[3]
    assert np.array_equal(layout.ravel(blocks), genes)
    with pytest.raises(ValueError, match="192 genes"):
        layout.unravel(genes[:-1])


def test_other_body_lengths_have_their_own_layout():
    assert GeneLayout.for_robot(12).size == 12 * 3 + 12 * 9


def test_initial_chromosome_follows_spec():
    layout = GeneLayout.for_robot()
    wave_w0 = np.random.default_rng(1).normal(size=(16, 9))
    genes = initial_chromosome(layout, wave_w0, np.random.default_rng(2))
    blocks = layout.unravel(genes)
    assert np.all(np.abs(blocks["w3"]) <= 0.5) and blocks["w3"].std() > 0.2
    assert np.array_equal(blocks["wave_w0"], wave_w0)


def test_the_initiator_gene_is_a_193rd_gene_at_the_end():
    layout = GeneLayout.for_robot(initiator_gene=True)
    assert layout.size == 193 and layout.names()[-1] == "flop5_ball[0,0]"
    assert layout.has(INITIATOR) and not GeneLayout.for_robot().has(INITIATOR)
    assert layout.to_dict()["size"] == 193


def test_the_initiator_gene_starts_at_the_fixed_weight_and_changes_no_other_gene():
    wave_w0 = np.random.default_rng(1).normal(size=(16, 9))
    spec = initial_chromosome(GeneLayout.for_robot(), wave_w0, np.random.default_rng(2))
    extended = initial_chromosome(GeneLayout.for_robot(initiator_gene=True), wave_w0,
                                  np.random.default_rng(2), ball_weight=0.2)
    assert np.array_equal(extended[:192], spec) and extended[192] == 0.2
    with pytest.raises(ValueError, match="ball_weight"):
        initial_chromosome(GeneLayout.for_robot(initiator_gene=True), wave_w0,
                           np.random.default_rng(2))


def test_the_touch_gene_comes_before_the_initiator_which_stays_last():
    from anc_cli.brain.genome import TOUCH

    layout = GeneLayout.for_robot(initiator_gene=True, touch_gene=True)
    assert layout.size == 194 and layout.names()[-2:] == ["flop5_touch[0,0]", "flop5_ball[0,0]"]
    assert GeneLayout.from_dict(layout.to_dict()) == layout and layout.has(TOUCH)
    wave_w0 = np.random.default_rng(1).normal(size=(16, 9))
    genes = initial_chromosome(layout, wave_w0, np.random.default_rng(2), ball_weight=0.2,
                               touch_threshold=3.65)
    spec = initial_chromosome(GeneLayout.for_robot(), wave_w0, np.random.default_rng(2))
    assert np.array_equal(genes[:192], spec) and list(genes[192:]) == [3.65, 0.2]
    with pytest.raises(ValueError, match="threshold"):
        initial_chromosome(GeneLayout.for_robot(touch_gene=True), wave_w0,
                           np.random.default_rng(2))
    bad = {"blocks": [{"name": "w3", "shape": [16, 3]}, {"name": "wave_w0", "shape": [16, 9]},
                      {"name": "flop5_ball", "shape": [1, 1]},
                      {"name": "flop5_touch", "shape": [1, 1]}]}
    with pytest.raises(ValueError, match="optional"):
        GeneLayout.from_dict(bad)
