"""Named option sets for ``anc evolve --preset`` and ``anc sweep --preset``: the runs ``make
all`` and ``make paper`` make, so that a user need not copy a dozen options out of the Makefile.

Each preset gives values to ``anc evolve`` options (by their Python names); an option given on
the command line beside a preset overrides it. A run records its preset's name in its
artefact's config (``config["preset"]``), and the options' values, as every run does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from anc_cli.config import ControllerConfig
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.stop import StopRule

# make all's scoring and extension, shared by its runs: a win scored at the gap's exit plus
# 2 cm per bend-second saved, and the 5-flop's ball weight evolved (193 genes)
CLIMBER = {"win_height": "exit", "effort_cost": 0.02, "initiator_gene": True}
# make all's single-trace experiments on top of it (docs/sweeps.md, "A price on a win's
# time"): the bend-seconds a win saves counted at their rate, 0.15 bend-seconds more for
# each second a win takes, and the touch gene and the latch (the ball weight from 0, the
# touch step widening while the climber stalls). Over ten seeds of each trace the low robot
# lifts the ball out for 10 and the busy human's robot stands still for 9 (p = 0.00006)
SINGLE_TRACE = {**CLIMBER, "effort_basis": "rate", "effort_clock": 0.15, "touch_gene": True,
                "latch_weight": 1.0, "ball_weight": 0.0, "touch_patience": 25}
# the partner-pool robots' controller and search: the touch gene and the latch, the ball
# weight from 0, the touch and W3 steps that widen while the climber stalls, the effort gain
# of a win to 1 cm (docs/partners.md, "The plateau, and the price fitted to eight"), and a
# climb that has won none of its partners' games after 150 mutants starts again (beside 12
# partners, 4 of them games by hand, some first climbs never win one: "People among the
# training partners"); and a run that scores the most any can (every game won standing
# straight) ends there, as the busy partners' robots do long before their 400 mutants
# ("What it costs"); each generation 4 mutants of the parent, the best kept if it scores at
# least the parent's (a (1+4) climber: at 400 evaluations, as the (1+1) spends them, it
# clears the passive partners' bar for 10 seeds of 10 where (1+1) clears it for 9 and (1+1)
# without restarts for 7: "Candidates at equal budgets")
PARTNERS = {"touch_gene": True, "latch_weight": 1.0, "ball_weight": 0.0, "touch_patience": 25,
            "w3_patience": 25, "effort_resolution": 0.01, "restart_unwon": 150,
            "until_unbeatable": True, "children": 4}

# a live learning job of anc serve --learn (docs/playing.md, "Learning while they play"): the
# partner robots' controller and search from the lineage's last robot (--start), as a (1+1)
# climber, so that a job's first checkpoint (the next game's robot) comes after one mutant,
# within the next game's countdown (with four a generation it came after the countdown for
# 9 games of 10: bench/learn.py), no restarts, and a budget of about what one worker
# evaluates during a person's 20-s game (the job also stops on the game's clock)
LIVE = {"evaluations": 80, **CLIMBER, **PARTNERS, "restart_unwon": 0, "children": 1}


@dataclass(frozen=True)
class Preset:
    name: str
    about: str
    options: dict[str, Any]

    def configs(self) -> tuple[EvolveConfig, ControllerConfig, StopRule]:
        """The climber, the controller and the budget the preset's options make (every other
        setting its default): what ``anc evolve --preset NAME`` runs, for the library."""
        def given(cls) -> dict[str, Any]:
            names = {f.name for f in dataclasses.fields(cls)}
            return {k: v for k, v in self.options.items() if k in names}

        return EvolveConfig(**given(EvolveConfig)), ControllerConfig(**given(ControllerConfig)), \
            StopRule(**given(StopRule))

    def describe(self) -> str:
        """The preset's options as they are typed (``--evaluations 800 --initiator-gene``)."""
        words = []
        for name, value in self.options.items():
            flag = "--" + name.replace("_", "-")
            words.append(flag if value is True else f"{flag} {value}")
        return " ".join(words)


PRESETS = {preset.name: preset for preset in (
    Preset("low", "make all's experiment 2, on a passive human's trace (traces/low.h5): a "
           "climb that has not won after 200 mutants starts again",
           {"evaluations": 800, "restart_unwon": 200, **SINGLE_TRACE}),
    Preset("high", "make all's experiment 1, on a busy human's trace (traces/high.h5): "
           "heights to 1 cm, the parent replayed beside each mutant",
           {"evaluations": 1500, "resolution": 0.01, "compare": "mean", **SINGLE_TRACE}),
    Preset("partners", "make all's partner-pool robots (traces/low/train, traces/high/train)",
           {"evaluations": 400, **CLIMBER, **PARTNERS}),
    Preset("live", "a learning job of anc serve --learn: the partner robots' controller and "
           "search from the lineage's last robot (--start) on a person's games",
           LIVE),
    Preset("paper-low", "make paper's experiment 2: the paper's 19,000 mutations",
           {"evaluations": 19000, **SINGLE_TRACE}),
    Preset("paper-high", "make paper's experiment 1: the paper's 5,000 accepted mutations",
           {"accepted": 5000, "resolution": 0.01, "compare": "mean", **SINGLE_TRACE}),
)}


def preset_help() -> str:
    """Every preset with its options, for ``--help``."""
    return "; ".join(f"{p.name}: {p.about} ({p.describe()})" for p in PRESETS.values())


def with_preset(params: dict[str, Any], given: set[str], name: str | None) -> dict[str, Any]:
    """``params`` with preset ``name``'s values for the options not in ``given`` (those typed
    on the command line). ValueError for an unknown name."""
    if name is None:
        return params
    if name not in PRESETS:
        raise ValueError(f"--preset must be one of {', '.join(PRESETS)}, got '{name}'")
    chosen = PRESETS[name].options
    return {**params, **{key: value for key, value in chosen.items() if key not in given}}
