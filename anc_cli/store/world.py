"""A world you configure without editing code: a TOML file of :class:`WorldConfig` fields and
``key=value`` settings over it (``--world FILE.toml --set n_joints=12``).

Every field may be set; anything else is refused with one line naming the file (or the
``--set``) and the problem: an unknown key, a value of the wrong type, or an impossible value
(a mass or a length that is not positive, a friction below 0, ...). A file may hold the fields
at its top level or under a ``[world]`` table::

    # worlds/short-worm.toml
    n_joints = 12
    ball_radius = 0.09
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

from anc_cli.config import WorldConfig, from_dict

POSITIVE = ("segment_length", "segment_width", "segment_mass", "armature", "alpha_deg",
            "muscle_torque_scale", "wall_speed", "foot_mass", "groove_length", "bulge_joints",
            "bulge_speed", "bulge_grow_s", "wave_joints", "ball_radius", "ball_mass",
            "release_height", "sensor_range", "arena_height", "control_dt", "collision_slop",
            "gravity")
NOT_NEGATIVE = ("foot_force", "foot_damping", "ball_friction", "chain_friction")
TYPES = {f.name: type(f.default) for f in dataclasses.fields(WorldConfig)}


class WorldError(ValueError):
    """A world file or setting that cannot be used: ``str`` is one line, naming it."""


def world_from(path: Path | None = None, settings: list[str] | tuple[str, ...] = ()
               ) -> WorldConfig:
    """The world of ``path`` (a TOML file; None: the default world) with ``settings``
    (``key=value``, a TOML value each) over it. WorldError for anything it cannot use."""
    values: dict[str, Any] = {} if path is None else _read(path)
    where = {key: str(path) for key in values}
    for setting in settings:
        key, value = _setting(setting)
        values[key], where[key] = value, f"--set {setting}"
    return checked(values, where)


def checked(values: dict[str, Any], where: dict[str, str]) -> WorldConfig:
    """A WorldConfig of ``values``, each value's origin in ``where`` (for the error)."""
    for key, value in values.items():
        if key not in TYPES:
            raise WorldError(f"{where[key]}: no world setting is called {key!r} (see "
                             f"anc info on a trace for them all)")
        values[key] = _typed(key, value, where[key])
    for key in POSITIVE:
        if key in values and not values[key] > 0:
            raise WorldError(f"{where[key]}: {key} must be above 0, got {values[key]}")
    for key in NOT_NEGATIVE:
        if key in values and values[key] < 0:
            raise WorldError(f"{where[key]}: {key} must not be negative, got {values[key]}")
    origin = ", ".join(dict.fromkeys(where.values())) or "the world"
    try:
        world = from_dict(WorldConfig, values)
    except ValueError as err:
        raise WorldError(f"{origin}: {err}") from None
    if not world.wall_min_x < world.wall_start_x <= world.wall_max_x:
        raise WorldError(f"{origin}: the wall must start between wall_min_x and wall_max_x")
    if not 0 < world.muscle_error_bias < 1:
        raise WorldError(f"{origin}: muscle_error_bias must lie strictly between 0 and 1")
    return world


def differences(world: WorldConfig) -> dict[str, Any]:
    """The fields of ``world`` that differ from the default world's, with their values."""
    default = WorldConfig()
    return {f.name: getattr(world, f.name) for f in dataclasses.fields(WorldConfig)
            if getattr(world, f.name) != getattr(default, f.name)}


def _read(path: Path) -> dict[str, Any]:
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise WorldError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise WorldError(f"{path}: cannot be read ({err})") from None
    except tomllib.TOMLDecodeError as err:
        raise WorldError(f"{path}: not TOML ({err})") from None
    if set(data) == {"world"} and isinstance(data["world"], dict):
        data = data["world"]
    tables = [key for key, value in data.items() if isinstance(value, dict)]
    if tables:
        raise WorldError(f"{path}: a table [{tables[0]}] (give the world's fields at the top "
                         f"level or under [world])")
    return data


def _setting(setting: str) -> tuple[str, Any]:
    key, equals, text = setting.partition("=")
    if not equals or not key.strip():
        raise WorldError(f"--set {setting}: give KEY=VALUE, such as n_joints=12")
    try:
        return key.strip(), tomllib.loads(f"value = {text.strip()}")["value"]
    except tomllib.TOMLDecodeError:
        return key.strip(), text.strip()  # a bare word: a string, refused by its type


def _typed(key: str, value: Any, where: str) -> Any:
    kind = TYPES[key]
    if kind is float and isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if kind is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    name = {float: "a number", int: "a whole number"}.get(kind, kind.__name__)
    raise WorldError(f"{where}: {key} must be {name}, got {value!r}")
