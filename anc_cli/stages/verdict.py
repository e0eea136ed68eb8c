"""The bar a robot is judged by: the share of its partners it wins.

``make all``'s partner robots are judged on partners they never met: each must win
:data:`PARTNER_BAR` of its held-out partners. A run whose best robot does not win that share of
its own training partners has not learnt the task it was set (a search stalled on a plateau,
or a budget too small), and says so in its summary, its last line and ``anc report``, so that
a run on another seed that never lifted the ball does not look like any other.
"""

from __future__ import annotations

PARTNER_BAR = 0.8  # the share of its partners a robot must win


def below_bar(wins: int, partners: int) -> bool:
    """Whether ``wins`` of ``partners`` is less than :data:`PARTNER_BAR` of them."""
    return partners > 0 and wins < PARTNER_BAR * partners


def training_line(wins: int, partners: int) -> str:
    """``won 12 of 12 training partners``, and ``: below the bar (80 % of them)`` when it is
    (one partner: ``won its training partner`` or ``did not win its training partner``)."""
    if partners == 1:
        said = "won its training partner" if wins else "did not win its training partner"
    else:
        said = f"won {wins} of {partners} training partners"
    if below_bar(wins, partners):
        said += ": below the bar" + (f" ({100 * PARTNER_BAR:.0f} % of them)" if partners > 1
                                     else "")
    return said
