"""Closed chains: the ``[[constraints]]`` tables (docs/constraints.md).

A constraint ties frame A to frame B. Each frame is ``"world"``, a rod (``"rod"`` for
``[rod]``, or a rod body's name: that rod's body frame at its arc length ``at``, its tip by
default), or a rigid body's name (its frame, on whichever rod it sits), written
as that string or as a table ``{frame = …, at = …, position = […], rotation = [[…]]}`` whose
``position`` (m) and ``rotation`` are the pose offset in that frame. Kinds:

- ``weld``: A's frame equals B's frame (6 equations);
- ``pin``: A's origin on B's origin (a ball joint: 3 equations);
- ``point_on_line``: A's origin on the line through B's origin along ``axis`` (B's frame; 2);
- ``point_on_plane``: A's origin on the plane through B's origin normal to ``axis`` (1).

``alpha`` and ``beta`` (1/s) are the Baumgarte rates of the constraint's stabilized
acceleration Φ̈ + 2α Φ̇ + β² Φ = 0 (default 20 each).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import config_values as values
from .errors import ConfigError

__all__ = [
    "CONSTRAINT_KINDS",
    "CONSTRAINT_ROWS",
    "FrameRef",
    "ConstraintConfig",
    "constraints_from_tables",
    "check_constraints",
    "WORLD",
    "ROD",
    "DEFAULT_BAUMGARTE",
]

WORLD, ROD = "world", "rod"
#: Equations per kind (rows of Φ).
CONSTRAINT_ROWS: dict[str, int] = {"weld": 6, "pin": 3, "point_on_line": 2, "point_on_plane": 1}
CONSTRAINT_KINDS: tuple[str, ...] = tuple(CONSTRAINT_ROWS)
#: Default Baumgarte rates α = β (1/s): a critically damped drift correction of 50 ms.
DEFAULT_BAUMGARTE = 20.0
_KEYS = ("kind", "a", "b", "axis", "alpha", "beta")
_FRAME_KEYS = ("frame", "at", "position", "rotation")
_IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class FrameRef:
    """A named frame: ``frame`` ("world", a rod — "rod" or a rod body's name — at arc length
    ``at``, or a rigid body's name), times the offset (``rotation``, ``position``) given in
    that frame."""

    frame: str
    at: float | None = None
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[tuple[float, float, float], ...] = _IDENTITY

    @property
    def offset(self) -> np.ndarray:
        """The 4 × 4 offset of the constrained frame in the named frame."""
        return values._pose(self.rotation, self.position)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"frame": self.frame}
        return {**out, **values._placement(self.at, self.position, self.rotation)}


@dataclass(frozen=True)
class ConstraintConfig:
    """A closed-chain constraint Φ(q) = 0 between frames ``a`` and ``b`` (module docstring)."""

    kind: str
    a: FrameRef
    b: FrameRef
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    alpha: float = DEFAULT_BAUMGARTE
    beta: float = DEFAULT_BAUMGARTE

    def __post_init__(self) -> None:
        if self.kind not in CONSTRAINT_KINDS:
            raise values._fail(
                "constraints.kind", f"one of {', '.join(CONSTRAINT_KINDS)}", self.kind
            )
        axis = np.array(values._vector3(self.axis, "constraints.axis"))
        if not np.linalg.norm(axis) > 0:
            raise values._fail("constraints.axis", "a nonzero 3-vector", list(self.axis))
        values._set(
            self,
            axis=tuple(float(x) for x in axis / np.linalg.norm(axis)),
            alpha=values._nonnegative(self.alpha, "constraints.alpha", "1/s"),
            beta=values._nonnegative(self.beta, "constraints.beta", "1/s"),
        )

    @property
    def rows(self) -> int:
        return CONSTRAINT_ROWS[self.kind]

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "a": self.a.to_dict(), "b": self.b.to_dict()}
        if self.kind in ("point_on_line", "point_on_plane"):
            out["axis"] = list(self.axis)
        out["alpha"], out["beta"] = self.alpha, self.beta
        return out


def _frame(value: Any, path: str) -> FrameRef:
    if isinstance(value, str):
        return FrameRef(frame=values._name(value, path))
    if not isinstance(value, Mapping):
        raise values._fail(
            path, 'a frame: "world", "rod", a body name, or a table {frame = …, at = …}', value
        )
    values._table(value, path, _FRAME_KEYS)
    if "frame" not in value:
        raise ConfigError(f'{path}.frame: missing ("world", "rod" or a body name)')
    name = values._name(value["frame"], f"{path}.frame")
    at = None
    if "at" in value:  # a rod's frame: "rod" or a rod body (checked by check_constraints)
        if name == WORLD:
            raise ConfigError(f'{path}.at: only for a rod\'s frame (got frame = "{WORLD}")')
        at = values._number(value["at"], f"{path}.at", "a number (m along the rod)")
    return FrameRef(
        frame=name,
        at=at,
        position=values._vector3(value.get("position", [0.0, 0.0, 0.0]), f"{path}.position", "m"),
        rotation=values._rotation(value.get("rotation", _IDENTITY), f"{path}.rotation"),
    )


def _constraint(entry: Mapping[str, Any], path: str) -> ConstraintConfig:
    values._table(entry, path, _KEYS)
    kind = values._kind(entry, path, CONSTRAINT_KINDS)
    for key in ("a", "b"):
        if key not in entry:
            raise ConfigError(f"{path}.{key}: missing (a constraint ties frame a to frame b)")
    if "axis" in entry and kind not in ("point_on_line", "point_on_plane"):
        raise ConfigError(f"{path}.axis: only for point_on_line and point_on_plane")
    extra: dict[str, Any] = {}
    if "axis" in entry:
        axis = values._vector3(entry["axis"], f"{path}.axis")
        if not np.linalg.norm(axis) > 0:
            raise values._fail(f"{path}.axis", "a nonzero 3-vector", entry["axis"])
        extra["axis"] = axis
    for key in ("alpha", "beta"):
        if key in entry:
            extra[key] = values._nonnegative(entry[key], f"{path}.{key}", "1/s")
    return ConstraintConfig(
        kind=kind, a=_frame(entry["a"], f"{path}.a"), b=_frame(entry["b"], f"{path}.b"), **extra
    )


def constraints_from_tables(data: Mapping[str, Any]) -> tuple[ConstraintConfig, ...]:
    """The ``[[constraints]]`` of a configuration dict, validated entry by entry (the frames'
    names and arc lengths are checked against the robot by :func:`check_constraints`)."""
    return tuple(
        _constraint(e, f"constraints[{i}]")
        for i, e in enumerate(values._array_of_tables(data.get("constraints", []), "constraints"))
    )


def check_constraints(
    constraints: tuple[ConstraintConfig, ...],
    body_names: tuple[str, ...],
    rod_lengths: Mapping[str, float],
) -> tuple[ConstraintConfig, ...]:
    """Every frame names the world, a rod (``rod_lengths``: "rod" and the rod bodies, each
    with its length) or a rigid body; rod frames get ``at`` (the rod's tip by default) within
    that rod; a and b differ. Returns the constraints with ``at`` filled in."""
    import dataclasses

    names = (WORLD, *rod_lengths, *body_names)
    out = []
    for i, c in enumerate(constraints):
        if not isinstance(c, ConstraintConfig):
            raise values._fail(f"constraints[{i}]", "a ConstraintConfig", c)
        frames = {}
        for key in ("a", "b"):
            ref: FrameRef = getattr(c, key)
            path = f"constraints[{i}].{key}"
            if ref.frame not in names:
                raise ConfigError(
                    f"{path}.frame: expected one of {', '.join(names)}, got {ref.frame!r}"
                )
            if ref.frame in rod_lengths:
                length = float(rod_lengths[ref.frame])
                at = length if ref.at is None else ref.at
                at = values._within_length(at, length, f"{path}.at", "a number")
                ref = ref if at == ref.at else dataclasses.replace(ref, at=at)
            elif ref.at is not None:
                raise ConfigError(
                    f"{path}.at: only for a rod's frame ({', '.join(rod_lengths)}; "
                    f"got frame = {ref.frame!r})"
                )
            frames[key] = ref
        if frames["a"] == frames["b"]:
            raise ConfigError(f"constraints[{i}]: a and b are the same frame (expected two frames)")
        if frames["a"].frame == WORLD and frames["b"].frame == WORLD:
            raise ConfigError(
                f"constraints[{i}]: a and b are both the world (nothing to constrain)"
            )
        out.append(dataclasses.replace(c, a=frames["a"], b=frames["b"]))
    return tuple(out)
