"""Rigid bodies on the rod by fixed joints: the ``[[bodies]]`` and ``[[joints]]`` tables.

A rigid body (``kind = "rigid"``) has a ``mass``, its centre of mass ``com`` (m, body frame,
from the body's origin) and ``inertia`` (3 × 3, kg m², about the centre of mass, body
axes; symmetric positive definite), and an optional rendering ``shape``. A fixed joint
puts the body's frame at its parent's frame: on the rod (``parent = "rod"``, the
``[rod]`` table) at arc length ``at`` (the tip by default), on another rigid body at
that body's frame; ``position`` (m) and ``rotation`` (3 × 3) are the pose offset of the
child frame in the parent frame, g_PC = (rotation, position). Fixed joints compose, so a
tree of rigid bodies on the rod is one lumped spatial inertia at each root's arc length
(docs/bodies.md). Joints with degrees of freedom and rods as bodies are refused (not supported
yet); closed chains are :mod:`pcs_sym.config_constraints`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import config_values as values
from .errors import ConfigError

__all__ = [
    "RigidBodyConfig",
    "JointConfig",
    "ROD_PARENT",
    "SHAPE_KINDS",
    "bodies_from_tables",
    "check_topology",
    "root_placements",
]

#: The name of the one ``[rod]`` as a joint parent.
ROD_PARENT = "rod"
#: Rendering shapes of a rigid body (centred at its centre of mass, body axes).
SHAPE_KINDS: tuple[str, ...] = ("sphere", "box")
BODY_KINDS: tuple[str, ...] = ("rigid", "rod")
JOINT_KINDS: tuple[str, ...] = ("fixed", "revolute", "prismatic", "universal", "spherical")
_BODY_KEYS = ("name", "kind", "mass", "com", "inertia", "shape")
_JOINT_KEYS = ("parent", "child", "kind", "at", "position", "rotation")
_SHAPE_KEYS = {"sphere": ("kind", "radius"), "box": ("kind", "size")}
_IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_SYMMETRY_RTOL = 1e-12


def _matrix3(value: Any, path: str, unit: str) -> tuple[tuple[float, float, float], ...]:
    rows = values._as_list(value)
    if rows is None or len(rows) != 3:
        raise values._fail(path, f"a 3x3 matrix ({unit}; 3 rows of 3 numbers)", value)
    matrix = values._number_rows(rows, path, 3, "a row of 3 numbers")
    return tuple(matrix)  # type: ignore[arg-type]


def _inertia(value: Any, path: str) -> tuple[tuple[float, float, float], ...]:
    """A symmetric positive definite 3 × 3 inertia (kg m²)."""
    matrix = _matrix3(value, path, "kg m^2")
    a = np.array(matrix)
    scale = float(np.max(np.abs(a))) or 1.0
    if np.max(np.abs(a - a.T)) > _SYMMETRY_RTOL * scale:
        raise ConfigError(f"{path}: expected a symmetric 3x3 inertia (kg m^2), got {a.tolist()}")
    if float(np.min(np.linalg.eigvalsh(a))) <= 0.0:
        raise ConfigError(
            f"{path}: expected a positive definite inertia (kg m^2; eigenvalues > 0), "
            f"got eigenvalues {np.linalg.eigvalsh(a).tolist()}"
        )
    J = np.linalg.eigvalsh(a)  # principal moments: each at most the sum of the other two
    if J[2] > (J[0] + J[1]) * (1.0 + _SYMMETRY_RTOL):
        raise ConfigError(
            f"{path}: expected the inertia of a body (principal moments with "
            f"J3 <= J1 + J2), got principal moments {J.tolist()}"
        )
    return matrix


def _shape(value: Any, path: str) -> tuple[tuple[str, Any], ...]:
    """``{kind = "sphere", radius = r}`` or ``{kind = "box", size = [a, b, c]}`` (m)."""
    if not isinstance(value, Mapping):
        raise values._fail(path, 'a table such as {kind = "sphere", radius = 0.02}', value)
    kind = values._kind(value, path, SHAPE_KINDS)
    values._table(value, path, _SHAPE_KEYS[kind])
    if kind == "sphere":
        if "radius" not in value:
            raise ConfigError(f"{path}.radius: missing (a sphere needs radius, m)")
        return (
            ("kind", kind),
            ("radius", values._positive(value["radius"], f"{path}.radius", "m")),
        )
    if "size" not in value:
        raise ConfigError(f"{path}.size: missing (a box needs size = [x, y, z], m)")
    size = values._vector3(value["size"], f"{path}.size", "m")
    if min(size) <= 0.0:
        raise values._fail(f"{path}.size", "3 positive numbers (m)", value["size"])
    return (("kind", kind), ("size", size))


@dataclass(frozen=True)
class RigidBodyConfig:
    """A rigid body: ``mass`` (kg), ``com`` (m, body frame), ``inertia`` about the centre
    of mass (kg m², body axes), an optional rendering ``shape`` (key–value pairs)."""

    name: str
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]
    shape: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:  # also for bodies built in Python, not from TOML
        path = f"bodies[{self.name!r}]"
        if self.name in (ROD_PARENT, "world"):
            raise values._fail(
                f"{path}.name", f'a name other than "{ROD_PARENT}" and "world"', self.name
            )
        values._set(
            self,
            name=values._name(self.name, f"{path}.name"),
            mass=values._positive(self.mass, f"{path}.mass", "kg"),
            com=values._vector3(self.com, f"{path}.com", "m"),
            inertia=_inertia(self.inertia, f"{path}.inertia"),
            shape=tuple(self.shape),
        )

    @property
    def shape_dict(self) -> dict[str, Any]:
        return dict(self.shape)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "name": self.name,
            "kind": "rigid",
            "mass": self.mass,
            "com": list(self.com),
            "inertia": [list(r) for r in self.inertia],
        }
        if self.shape:
            out["shape"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.shape}
        return out


@dataclass(frozen=True)
class JointConfig:
    """A fixed joint: ``child``'s frame is ``parent``'s frame (at arc length ``at`` on the
    rod; None on a rigid parent) times the offset (``rotation``, ``position``)."""

    parent: str
    child: str
    at: float | None
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[tuple[float, float, float], ...] = _IDENTITY

    def __post_init__(self) -> None:  # also for joints built in Python, not from TOML
        path = f"joints[{self.child!r}]"
        values._set(
            self,
            parent=values._name(self.parent, f"{path}.parent"),
            child=values._name(self.child, f"{path}.child"),
            position=values._vector3(self.position, f"{path}.position", "m"),
            rotation=values._rotation(self.rotation, f"{path}.rotation"),
        )

    @property
    def offset(self) -> np.ndarray:
        """g_PC (4 × 4): the child frame in the parent frame."""
        return values._pose(self.rotation, self.position)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"parent": self.parent, "child": self.child, "kind": "fixed"}
        return {**out, **values._placement(self.at, self.position, self.rotation)}


def _body(entry: Mapping[str, Any], path: str) -> RigidBodyConfig:
    values._table(entry, path, _BODY_KEYS)
    kind = values._kind(entry, path, BODY_KINDS)
    if kind == "rod":
        raise ConfigError(
            f'{path}.kind: "rod" bodies are not supported yet (expected "rigid"; the one rod '
            "is the [rod] table)"
        )
    for key in ("name", "mass", "inertia"):
        if key not in entry:
            raise ConfigError(f"{path}.{key}: missing (a rigid body needs name, mass, inertia)")
    name = values._name(entry["name"], f"{path}.name")
    if name in (ROD_PARENT, "world"):
        raise values._fail(f"{path}.name", f'a name other than "{ROD_PARENT}" and "world"', name)
    shape = _shape(entry["shape"], f"{path}.shape") if "shape" in entry else ()
    return RigidBodyConfig(
        name=name,
        mass=values._positive(entry["mass"], f"{path}.mass", "kg"),
        com=values._vector3(entry.get("com", [0.0, 0.0, 0.0]), f"{path}.com", "m"),
        inertia=_inertia(entry["inertia"], f"{path}.inertia"),
        shape=shape,
    )


def _joint(entry: Mapping[str, Any], path: str, length: float) -> JointConfig:
    values._table(entry, path, _JOINT_KEYS)
    kind = values._kind(entry, path, JOINT_KINDS)
    if kind != "fixed":
        raise ConfigError(f'{path}.kind: "{kind}" joints are not supported yet (expected "fixed")')
    for key in ("parent", "child"):
        if key not in entry:
            raise ConfigError(f"{path}.{key}: missing (a joint needs parent and child)")
    parent = values._name(entry["parent"], f"{path}.parent")
    child = values._name(entry["child"], f"{path}.child")
    if parent == "world":
        raise ConfigError(
            f'{path}.parent: "world" parents are not supported yet (expected "{ROD_PARENT}" '
            "or a rigid body's name)"
        )
    at: float | None = None
    if parent == ROD_PARENT:
        raw = entry.get("at", length)
        at = values._within_length(
            values._number(raw, f"{path}.at", "a number (m along the rod)"),
            length,
            f"{path}.at",
            "a number",
        )
    elif "at" in entry:
        raise ConfigError(f"{path}.at: only for a joint on the rod (parent = {parent!r} is rigid)")
    return JointConfig(
        parent=parent,
        child=child,
        at=at,
        position=values._vector3(entry.get("position", [0.0, 0.0, 0.0]), f"{path}.position", "m"),
        rotation=values._rotation(entry.get("rotation", _IDENTITY), f"{path}.rotation"),
    )


def bodies_from_tables(
    data: Mapping[str, Any], length: float
) -> tuple[tuple[RigidBodyConfig, ...], tuple[JointConfig, ...]]:
    """The ``[[bodies]]`` and ``[[joints]]`` of a configuration dict, validated."""
    bodies = tuple(
        _body(e, f"bodies[{i}]")
        for i, e in enumerate(values._array_of_tables(data.get("bodies", []), "bodies"))
    )
    joints = tuple(
        _joint(e, f"joints[{i}]", length)
        for i, e in enumerate(values._array_of_tables(data.get("joints", []), "joints"))
    )
    check_topology(bodies, joints)
    return bodies, joints


def check_topology(bodies: tuple[RigidBodyConfig, ...], joints: tuple[JointConfig, ...]) -> None:
    """Unique names; every body the child of exactly one joint; parents exist; a tree."""
    names = [b.name for b in bodies]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise ConfigError(f"bodies[{i}].name: expected a unique name, got {name!r} twice")
    parent_of: dict[str, str] = {}
    for i, jt in enumerate(joints):
        if jt.child not in names:
            raise ConfigError(
                f"joints[{i}].child: expected a body name ({', '.join(names) or 'none given'}), "
                f"got {jt.child!r}"
            )
        if jt.parent != ROD_PARENT and jt.parent not in names:
            have = ", ".join([ROD_PARENT, *names])
            raise ConfigError(f"joints[{i}].parent: expected one of {have}, got {jt.parent!r}")
        if jt.child in parent_of:
            raise ConfigError(f"joints[{i}].child: {jt.child!r} already has a parent joint")
        parent_of[jt.child] = jt.parent
    for i, name in enumerate(names):
        if name not in parent_of:
            raise ConfigError(
                f"bodies[{i}]: {name!r} is attached by no joint (expected a [[joints]] entry "
                f'with child = "{name}")'
            )
        seen, node = {name}, parent_of[name]
        while node != ROD_PARENT:
            if node in seen:
                raise ConfigError(
                    f"joints: the bodies around {name!r} form a loop (expected a tree)"
                )
            seen.add(node)
            node = parent_of[node]


def root_placements(
    bodies: tuple[RigidBodyConfig, ...], joints: tuple[JointConfig, ...]
) -> list[tuple[RigidBodyConfig, float, np.ndarray]]:
    """Each body with its rod arc length X and its frame in the rod's frame at X
    (g_XB = g_XJ1 g_J1J2 ⋯: the fixed joints from its root on the rod, composed)."""
    joint_of = {jt.child: jt for jt in joints}
    out = []
    for body in bodies:
        g = np.eye(4)
        node = body.name
        while True:
            jt = joint_of[node]
            g = jt.offset @ g
            if jt.parent == ROD_PARENT:
                assert jt.at is not None
                out.append((body, float(jt.at), g))
                break
            node = jt.parent
    return out
