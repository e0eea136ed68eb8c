"""The coconut dance's rules (SPEC §2), apart from the bodies.

Won: the released ball's lowest point rises above the top of the robot (out of reach): the
highest point of its segment axes, its top joint end (n_joints * segment_length when straight).
Lost: the released ball touches the floor (the coconut is dropped). Either ends the episode.
Fitness (SPEC §6): the ball's rise over the episode, h_final - h_release, if positive, else 0.
"""

from __future__ import annotations

from anc_cli.config import WorldConfig

WON, LOST = "won", "lost"
FLOOR_CONTACT = 0.002  # m: a ball whose lowest point is this close to the floor touches it


def outcome(ball_y: float, robot_top: float, cfg: WorldConfig) -> str | None:
    """``won``, ``lost`` or None (play on) for a released ball centred at height ``ball_y`` (m)
    beside a robot whose top is at ``robot_top`` (m)."""
    lowest = ball_y - cfg.ball_radius
    if lowest > robot_top:
        return WON
    if lowest < FLOOR_CONTACT:
        return LOST
    return None


def exit_height(cfg: WorldConfig) -> float:
    """The gap's exit, m: a ball centred above it is out of the straight robot's reach (its
    top, ``robot_height``, plus the radius). No game still in play has its ball's
    centre above it; a won one has, by up to one tick of flight (the game is judged once a
    tick)."""
    return cfg.robot_height + cfg.ball_radius


def fitness(release_height: float, final_height: float) -> float:
    """The paper's fitness: the ball's rise, m, floored at 0."""
    return max(0.0, final_height - release_height)
