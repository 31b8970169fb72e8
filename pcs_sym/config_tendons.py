"""Tendons through guides: the ``via`` points of a ``kind = "tendon"`` actuator.

Each via point is a guide the tendon passes through (frictionless), or its anchor (the
last point): on a rod, ``{at = X, offset = [0, d_y, d_z]}`` (arc length X, the offset
in the section's frame at X; ``rod = "<name>"`` a rod body of a tree, X then on that rod),
or on a rigid body, ``{body = "name", point = [x, y, z]}`` (in the body's frame; a body
fixed to the world is a fixed guide). Between two guides the tendon is straight
(docs/math.md, eq. (13b)); it may run across several rods of a tree.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from . import config_values as values
from .errors import ConfigError

__all__ = ["ViaPointConfig", "via_points", "check_via"]

_ROD_KEYS = ("at", "offset", "rod")
_BODY_KEYS = ("body", "point")
_ZERO = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ViaPointConfig:
    """A tendon's guide: on a rod (``at``, m; ``offset`` (0, d_y, d_z), m, section frame;
    ``rod`` the ``[rod]`` or a rod body) or on a rigid body (``body``; ``point``, m, body
    frame). ``at`` is None on a body."""

    at: float | None = None
    offset: tuple[float, float, float] = _ZERO
    body: str | None = None
    point: tuple[float, float, float] = _ZERO
    rod: str = "rod"

    def __post_init__(self) -> None:  # also for points built in Python, not from TOML
        path = "via"
        if (self.at is None) == (self.body is None):
            raise ConfigError(
                f"{path}: expected either at (a rod point) or body (a rigid body's point), "
                f"got at = {self.at!r}, body = {self.body!r}"
            )
        offset = values._vector3(self.offset, f"{path}.offset", "m")
        point = values._vector3(self.point, f"{path}.point", "m")
        if self.body is not None:
            if offset != _ZERO:
                raise ConfigError(f"{path}.offset: not used on a body (give point)")
            if self.rod != "rod":
                raise ConfigError(f"{path}.rod: not used on a body (the body names its place)")
            values._set(self, body=values._name(self.body, f"{path}.body"), point=point)
            return
        if point != _ZERO:
            raise ConfigError(f"{path}.point: not used on the rod (give offset)")
        at = values._number(self.at, f"{path}.at", "a number (m along the rod)")
        if at < 0.0:
            raise values._fail(f"{path}.at", "an arc length >= 0 (m along the rod)", self.at)
        if offset[0] != 0.0:
            raise values._fail(f"{path}.offset", "(0, d_y, d_z) in the section (m)", offset)
        values._set(self, at=at, offset=offset, rod=values._name(self.rod, f"{path}.rod"))

    def to_dict(self) -> dict[str, Any]:
        if self.body is not None:
            return {"body": self.body, "point": list(self.point)}
        on = {"rod": self.rod} if self.rod != "rod" else {}  # configs without it keep their hash
        return {"at": self.at, "offset": list(self.offset), **on}


def _point(entry: Any, path: str, length: float) -> ViaPointConfig:
    if not isinstance(entry, Mapping):
        raise values._fail(path, "a table {at, offset} or {body, point}", entry)
    on_body = "body" in entry
    values._table(entry, path, _BODY_KEYS if on_body else _ROD_KEYS)
    if not on_body and "at" not in entry:
        raise ConfigError(f"{path}.at: missing (a rod point needs at, or give body and point)")
    try:
        via = ViaPointConfig(**entry)
    except ConfigError as exc:  # re-anchor "via.x" to this point's path
        raise ConfigError(str(exc).replace("via", path, 1)) from None
    if via.at is not None and via.rod == "rod":  # on a rod body: checked with the bodies
        _within(via.at, length, f"{path}.at")
    return via


def _within(at: float, length: float, path: str) -> None:
    if not 0.0 <= at <= length * (1.0 + values._LENGTH_RTOL):
        raise values._fail(path, f"an arc length in [0, {length!r}] (m, the rod length)", at)


def via_points(value: Any, path: str, length: float) -> tuple[ViaPointConfig, ...]:
    """The ``via`` array of a tendon: ≥ 2 points, each on the rod (within [0, L]) or a body."""
    items = values._as_list(value)
    if items is None or len(items) < 2:
        raise values._fail(
            path, "an array of at least 2 via points ({at, offset} or {body, point})", value
        )
    return tuple(_point(entry, f"{path}[{k}]", length) for k, entry in enumerate(items))


def check_via(
    via: Sequence[ViaPointConfig], lengths: Mapping[str, float], bodies: Sequence[str], path: str
) -> None:
    """The checks that need the robot: rod points on a rod that exists (``lengths``: each
    rod's length by name, ``"rod"`` first) within [0, L], bodies that exist, two consecutive
    points not the same guide, some point off the base."""
    if len(via) < 2:
        raise values._fail(path, "at least 2 via points", len(via))
    for k, p in enumerate(via):
        if p.at is not None:
            if p.rod not in lengths:
                raise values._fail(f"{path}[{k}].rod", f"a rod ({', '.join(lengths)})", p.rod)
            _within(p.at, lengths[p.rod], f"{path}[{k}].at")
        elif p.body not in bodies:
            known = ", ".join(repr(b) for b in bodies) or "none"
            raise ConfigError(
                f"{path}[{k}].body: expected one of the [[bodies]] ({known}), got {p.body!r}"
            )
    for k, (a, b) in enumerate(zip(via, via[1:], strict=False)):
        if a == b:
            raise ConfigError(
                f"{path}[{k + 1}]: expected a point other than via[{k}] (the same guide)"
            )
    if all(p.at == 0.0 and p.rod == "rod" for p in via):
        raise ConfigError(f"{path}: expected a point beyond the base (every point has at = 0)")
