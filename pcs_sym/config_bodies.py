"""Bodies joined by fixed joints: the ``[[bodies]]`` and ``[[joints]]`` tables.

A rigid body (``kind = "rigid"``) has a ``mass``, its centre of mass ``com`` (m, body frame,
from the body's origin) and ``inertia`` (3 × 3, kg m², about the centre of mass, body
axes; symmetric positive definite), and an optional rendering ``shape``. A fixed joint
puts the body's frame at its parent's frame: on the rod (``parent = "rod"``, the
``[rod]`` table) at arc length ``at`` (the tip by default), on another rigid body at
that body's frame; ``position`` (m) and ``rotation`` (3 × 3) are the pose offset of the
child frame in the parent frame, g_PC = (rotation, position). Fixed joints compose, so a
tree of rigid bodies on the rod is one lumped spatial inertia at each root's arc length
(docs/bodies.md).

A rod body (``kind = "rod"``) takes every key of ``[rod]`` inline (missing keys from
``[rod]``); with the ``[rod]`` itself it forms a tree of rods: a rod joined to ``"world"``
starts at the joint's pose in the world (its base pose), a rod joined to a rod starts at
that rod's frame at ``at`` (a section end of it) times the offset. Rigid bodies may sit on
any rod, and a rod on a rigid body starts at that body's frame times the offset (on the
world the body is static: no DoF, drawn). A ``revolute`` or ``prismatic`` joint (about or
along its unit ``axis`` in the joint frame, with ``stiffness``, ``damping`` and a ``rest``
value) is one more section of the tree with one degree of freedom, a ``universal`` joint
two such sections (two revolute ``axes``, the second turned by the first), a ``spherical``
joint one with three (its rotation vector; docs/bodies.md, joints). ``limits`` = [lo, hi]
(per axis on a universal joint) bound a revolute, prismatic or universal joint by a stiff
one-sided penalty (:mod:`pcs_sym.joint_limits`); closed chains are
:mod:`pcs_sym.config_constraints`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import config_values as values
from .errors import ConfigError

__all__ = [
    "RigidBodyConfig",
    "RodBodyConfig",
    "JointConfig",
    "ROD_PARENT",
    "WORLD",
    "SHAPE_KINDS",
    "DOF_JOINT_KINDS",
    "joint_part",
    "joint_parts",
    "bodies_from_tables",
    "check_topology",
    "place_joints",
    "rod_lengths",
    "body_root",
    "root_placements",
    "static_placements",
]

#: The name of the ``[rod]`` as a joint parent.
ROD_PARENT = "rod"
#: The fixed world frame as a joint parent (a rod body's base).
WORLD = "world"
#: Rendering shapes of a rigid body (centred at its centre of mass, body axes).
SHAPE_KINDS: tuple[str, ...] = ("sphere", "box")
BODY_KINDS: tuple[str, ...] = ("rigid", "rod")
JOINT_KINDS: tuple[str, ...] = ("fixed", "revolute", "prismatic", "universal", "spherical")
_BODY_KEYS = ("name", "kind", "mass", "com", "inertia", "shape")
_JOINT_KEYS = ("parent", "child", "kind", "at", "position", "rotation")
_DOF_KEYS = ("axis", "stiffness", "damping", "rest")
_LIMIT_KEYS = ("limits", "limit_stiffness", "limit_damping")
#: The joints with degrees of freedom that are built.
DOF_JOINT_KINDS: tuple[str, ...] = ("revolute", "prismatic", "universal", "spherical")
#: The joints whose coordinates may be bounded by ``limits`` (one value per axis).
LIMITED_JOINT_KINDS: tuple[str, ...] = ("revolute", "prismatic", "universal")
#: A universal joint's default ``axes`` in its joint frame: y, then z turned by the first
#: (a child along x keeps its twist about x: a Cardan joint).
UNIVERSAL_AXES = ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
#: Hunt–Crossley damping of a limit (s/rad or s/m) unless ``limit_damping`` is given.
DEFAULT_LIMIT_DAMPING = 1.0
#: Smallest |a1 × a2| of a universal joint's axes (not parallel).
_AXES_MIN_SINE = 1e-6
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
class RodBodyConfig:
    """A rod body: its ``name`` and its rod (a :class:`~pcs_sym.config.RodConfig`; its TOML
    keys are :func:`pcs_sym.config.rod_dict`)."""

    name: str
    rod: Any

    def __post_init__(self) -> None:  # also for bodies built in Python, not from TOML
        path = f"bodies[{self.name!r}]"
        if self.name in (ROD_PARENT, WORLD):
            raise values._fail(
                f"{path}.name", f'a name other than "{ROD_PARENT}" and "world"', self.name
            )
        values._set(self, name=values._name(self.name, f"{path}.name"))


def _unit(value: Any, path: str) -> tuple[float, float, float]:
    a = np.asarray(values._vector3(value, path), dtype=float)
    if abs(float(np.linalg.norm(a)) - 1.0) > 1e-9:
        raise values._fail(path, "a unit vector (norm 1 within 1e-9)", value)
    return (float(a[0]), float(a[1]), float(a[2]))


def _axes(value: Any, path: str) -> tuple[tuple[float, float, float], ...]:
    """A universal joint's two unit, non-parallel axes (in its joint frame)."""
    rows = values._as_list(value)
    if rows is None or len(rows) != 2:
        raise values._fail(path, "2 unit axes [[ax, ay, az], [bx, by, bz]]", value)
    a1, a2 = (_unit(r, f"{path}[{i}]") for i, r in enumerate(rows))
    if float(np.linalg.norm(np.cross(a1, a2))) < _AXES_MIN_SINE:
        raise values._fail(path, "2 axes that are not parallel", value)
    return (a1, a2)


def _per_axis(value: Any, count: int, path: str, check: Callable[[Any, str], float]) -> Any:
    """A number (one axis), or on a universal joint a number (both axes) or 2 numbers."""
    items = values._as_list(value)
    if items is None:
        x = check(value, path)
        return x if count == 1 else (x,) * count
    if count == 1 or len(items) != count:
        expected = "a number" if count == 1 else f"a number or {count} numbers (one per axis)"
        raise values._fail(path, expected, value)
    return tuple(check(v, f"{path}[{i}]") for i, v in enumerate(items))


def _limits(value: Any, count: int, path: str) -> tuple[tuple[float, float], ...]:
    """``[lo, hi]`` (rad or m, lo < hi), on a universal joint for both axes or one per axis."""
    expected = "[lo, hi] with lo < hi (rad or m)" + (
        " or one [lo, hi] per axis" if count > 1 else ""
    )
    items = values._as_list(value)
    if items is None or not items:
        raise values._fail(path, expected, value)
    nested = all(values._as_list(x) is not None for x in items)
    if nested and len(items) != count:
        raise values._fail(path, expected, value)
    rows = items if nested else [items] * count
    out = []
    for i, row in enumerate(rows):
        where = f"{path}[{i}]" if nested else path
        pair = values._as_list(row)
        if pair is None or len(pair) != 2:
            raise values._fail(where, expected, row)
        lo, hi = (
            values._number(v, f"{where}[{j}]", "a number (rad or m)") for j, v in enumerate(pair)
        )
        if not lo < hi:
            raise values._fail(where, expected, row)
        out.append((lo, hi))
    return tuple(out)


def _limit_stiffness(value: Any, path: str) -> float:
    return values._positive(value, path, "N m/rad or N/m")


@dataclass(frozen=True)
class JointConfig:
    """A joint: the joint frame J is ``parent``'s frame (at arc length ``at`` on a rod;
    None on a rigid parent or the world) times the offset (``rotation``, ``position``).
    ``fixed``: ``child``'s frame is J. ``revolute``/``prismatic``: ``child``'s frame is
    J exp(θ â) (rad) or J translated by d a (m), a the unit ``axis`` in J; ``stiffness``
    (N m/rad or N/m) and ``damping`` (N m s/rad or N s/m) act on θ − ``rest``.
    ``universal``: J exp(θ₁ â₁) exp(θ₂ â₂), a₁, a₂ the unit ``axes`` in J (stiffness,
    damping, rest: 2-tuples, one per axis). ``spherical``: J exp(ψ̂), ψ the rotation
    vector (no axis, no rest). ``limits``: (lo, hi) per axis (empty: none), with the
    penalty's ``limit_stiffness`` (None: :func:`pcs_sym.joint_limits.default_limit_stiffness`)
    and Hunt–Crossley ``limit_damping`` (s/rad or s/m) per axis."""

    parent: str
    child: str
    at: float | None
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[tuple[float, float, float], ...] = _IDENTITY
    kind: str = "fixed"
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    stiffness: Any = 0.0
    damping: Any = 0.0
    rest: Any = 0.0
    axes: tuple[tuple[float, float, float], ...] = UNIVERSAL_AXES
    limits: tuple[tuple[float, float], ...] = ()
    limit_stiffness: Any = None
    limit_damping: Any = DEFAULT_LIMIT_DAMPING

    def __post_init__(self) -> None:  # also for joints built in Python, not from TOML
        path = f"joints[{self.child!r}]"
        if self.kind not in ("fixed", *DOF_JOINT_KINDS):
            raise ConfigError(
                f'{path}.kind: expected "fixed", "revolute", "prismatic", "universal" or '
                f'"spherical", got {self.kind!r}'
            )
        count = self.axis_count
        if self.limits and self.kind not in LIMITED_JOINT_KINDS:
            raise ConfigError(
                f"{path}.limits: a {self.kind} joint has no limits (expected limits only on a "
                f"revolute, prismatic or universal joint)"
            )
        limits = _limits(self.limits, count, f"{path}.limits") if self.limits else ()
        nonneg = lambda unit: lambda v, p: values._nonnegative(v, p, unit)  # noqa: E731
        values._set(
            self,
            parent=values._name(self.parent, f"{path}.parent"),
            child=values._name(self.child, f"{path}.child"),
            position=values._vector3(self.position, f"{path}.position", "m"),
            rotation=values._rotation(self.rotation, f"{path}.rotation"),
            axis=_unit(self.axis, f"{path}.axis"),
            axes=_axes(self.axes, f"{path}.axes") if self.kind == "universal" else UNIVERSAL_AXES,
            stiffness=_per_axis(
                self.stiffness, count, f"{path}.stiffness", nonneg("N m/rad or N/m")
            ),
            damping=_per_axis(self.damping, count, f"{path}.damping", nonneg("N m s/rad or N s/m")),
            rest=_per_axis(
                self.rest,
                count,
                f"{path}.rest",
                lambda v, p: values._number(v, p, "a number (rad or m)"),
            ),
            limits=limits,
            limit_stiffness=None
            if self.limit_stiffness is None
            else _per_axis(
                self.limit_stiffness, count, f"{path}.limit_stiffness", _limit_stiffness
            ),
            limit_damping=_per_axis(
                self.limit_damping, count, f"{path}.limit_damping", nonneg("s/rad or s/m")
            ),
        )

    @property
    def dof(self) -> bool:
        """A joint with a degree of freedom (revolute, prismatic, universal, spherical)."""
        return self.kind != "fixed"

    @property
    def axis_count(self) -> int:
        """The joint's sections: 2 on a universal joint (one per axis), 1 otherwise."""
        return 2 if self.kind == "universal" else 1

    def per_axis(self, key: str) -> tuple[Any, ...]:
        """``stiffness``, ``damping``, ``rest``, ``limits``, ``limit_stiffness`` or
        ``limit_damping`` with one entry per axis (``limits``: None on an unlimited joint)."""
        value = getattr(self, key)
        if key == "limits":
            return tuple(value) if value else (None,) * self.axis_count
        if self.axis_count > 1 and value is not None:
            return tuple(value)
        return (value,) * self.axis_count

    @property
    def axis_frame(self) -> np.ndarray:
        """R_a (3 × 3, proper): a rotation with R_a e_z = ``axis`` (the joint's section
        turns about or moves along its own z axis, R_aᵀ â R_a = ê_z); 1 if spherical
        (a universal joint's first axis: :meth:`axis_frame_of`)."""
        return self.axis_frame_of(0)

    def axis_frame_of(self, k: int) -> np.ndarray:
        """R_a of axis k (0, or 1 on a universal joint: its ``axes[k]``)."""
        if self.kind == "spherical":
            return np.eye(3)
        a = np.asarray(self.axes[k] if self.kind == "universal" else self.axis, dtype=float)
        e = np.eye(3)[int(np.argmin(np.abs(a)))]
        x = np.cross(e, a)
        x /= np.linalg.norm(x)
        return np.column_stack([x, np.cross(a, x), a])

    @property
    def offset(self) -> np.ndarray:
        """g_PC (4 × 4): the child frame in the parent frame."""
        return values._pose(self.rotation, self.position)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"parent": self.parent, "child": self.child, "kind": self.kind}
        listed = lambda v: list(v) if isinstance(v, tuple) else v  # noqa: E731
        if self.kind == "universal":
            out["axes"] = [list(a) for a in self.axes]
        elif self.dof:  # a fixed joint's keys (and so its hash) stay those of before
            out["axis"] = list(self.axis)
        if self.dof:
            out.update(stiffness=listed(self.stiffness), damping=listed(self.damping))
            out["rest"] = listed(self.rest)
        if self.limits:  # only when set, so joints without limits keep their hash
            pairs = [list(p) for p in self.limits]
            out["limits"] = pairs if self.axis_count > 1 else pairs[0]
            if self.limit_stiffness is not None:
                out["limit_stiffness"] = listed(self.limit_stiffness)
            out["limit_damping"] = listed(self.limit_damping)
        return {**out, **values._placement(self.at, self.position, self.rotation)}


def joint_part(child: str, axis: int | None = None) -> str:
    """The name of the section of the joint with a degree of freedom above ``child``
    (``axis`` k of a universal joint: ``joint:<child>.<k + 1>``, one section per axis)."""
    return f"joint:{child}" if axis is None else f"joint:{child}.{axis + 1}"


def joint_parts(jt: JointConfig) -> tuple[str, ...]:
    """The names of the sections of joint ``jt`` (a universal joint: one per axis, in order;
    the child rides on the last)."""
    if jt.axis_count == 1:
        return (joint_part(jt.child),)
    return tuple(joint_part(jt.child, k) for k in range(jt.axis_count))


#: Parses a rod body's keys (its table without ``name`` and ``kind``) at a path.
RodParser = Callable[[Mapping[str, Any], str], Any]


def _body(
    entry: Mapping[str, Any], path: str, rod_parser: RodParser | None, rod_keys: tuple[str, ...]
) -> RigidBodyConfig | RodBodyConfig:
    kind = values._kind(entry, path, BODY_KINDS)
    if kind == "rod":
        if rod_parser is None:
            raise ConfigError(f'{path}.kind: "rod" bodies need a configuration with a [rod]')
        values._table(entry, path, ("name", "kind", *rod_keys))
        if "name" not in entry:
            raise ConfigError(f"{path}.name: missing (a rod body needs a name)")
        name = values._name(entry["name"], f"{path}.name")
        rod = rod_parser({k: v for k, v in entry.items() if k not in ("name", "kind")}, path)
        return RodBodyConfig(name=name, rod=rod)
    values._table(entry, path, _BODY_KEYS)
    for key in ("name", "mass", "inertia"):
        if key not in entry:
            raise ConfigError(f"{path}.{key}: missing (a rigid body needs name, mass, inertia)")
    name = values._name(entry["name"], f"{path}.name")
    if name in (ROD_PARENT, WORLD):
        raise values._fail(f"{path}.name", f'a name other than "{ROD_PARENT}" and "world"', name)
    shape = _shape(entry["shape"], f"{path}.shape") if "shape" in entry else ()
    return RigidBodyConfig(
        name=name,
        mass=values._positive(entry["mass"], f"{path}.mass", "kg"),
        com=values._vector3(entry.get("com", [0.0, 0.0, 0.0]), f"{path}.com", "m"),
        inertia=_inertia(entry["inertia"], f"{path}.inertia"),
        shape=shape,
    )


def _joint(entry: Mapping[str, Any], path: str) -> JointConfig:
    kind = values._kind(entry, path, JOINT_KINDS)
    dof_keys = (*_DOF_KEYS, "axes", *_LIMIT_KEYS) if kind != "fixed" else ()
    values._table(entry, path, _JOINT_KEYS + dof_keys)
    refused = {
        "spherical": {
            "axis": "it turns about every axis of the joint frame",
            "rest": "it turns about every axis of the joint frame",
            "limits": "a bound on a rotation vector is no joint stop",
        },
        "universal": {"axis": "it has two: axes = [[ax, ay, az], [bx, by, bz]]"},
    }.get(kind, {})
    refused.update({"axes": "only a universal joint has two axes"} if kind != "universal" else {})
    for key, why in refused.items():
        if key in entry:
            raise ConfigError(f"{path}.{key}: a {kind} joint has no {key} (expected none; {why})")
    for key in ("limit_stiffness", "limit_damping"):
        if key in entry and "limits" not in entry:
            raise ConfigError(f"{path}.{key}: only with limits (expected limits = [lo, hi] too)")
    if "limits" in entry:
        _limits(entry["limits"], 2 if kind == "universal" else 1, f"{path}.limits")
    for key in ("parent", "child"):
        if key not in entry:
            raise ConfigError(f"{path}.{key}: missing (a joint needs parent and child)")
    at = None
    if "at" in entry:
        at = values._number(entry["at"], f"{path}.at", "a number (m along the rod)")
    return JointConfig(
        parent=values._name(entry["parent"], f"{path}.parent"),
        child=values._name(entry["child"], f"{path}.child"),
        at=at,
        position=values._vector3(entry.get("position", [0.0, 0.0, 0.0]), f"{path}.position", "m"),
        rotation=values._rotation(entry.get("rotation", _IDENTITY), f"{path}.rotation"),
        kind=kind,
        axis=values._vector3(entry.get("axis", [0.0, 0.0, 1.0]), f"{path}.axis"),
        stiffness=entry.get("stiffness", 0.0),
        damping=entry.get("damping", 0.0),
        rest=entry.get("rest", 0.0),
        axes=entry.get("axes", UNIVERSAL_AXES),
        limits=entry.get("limits", ()),
        limit_stiffness=entry.get("limit_stiffness"),
        limit_damping=entry.get("limit_damping", DEFAULT_LIMIT_DAMPING),
    )


def bodies_from_tables(
    data: Mapping[str, Any], rod_parser: RodParser | None = None, rod_keys: tuple[str, ...] = ()
) -> tuple[tuple[RigidBodyConfig | RodBodyConfig, ...], tuple[JointConfig, ...]]:
    """The ``[[bodies]]`` and ``[[joints]]`` of a configuration dict, parsed (the
    :class:`~pcs_sym.config.RobotConfig` checks the tree and places the joints); a rod
    body's keys (``rod_keys``, those of ``[rod]``) are parsed by ``rod_parser``."""
    bodies = tuple(
        _body(e, f"bodies[{i}]", rod_parser, rod_keys)
        for i, e in enumerate(values._array_of_tables(data.get("bodies", []), "bodies"))
    )
    joints = tuple(
        _joint(e, f"joints[{i}]")
        for i, e in enumerate(values._array_of_tables(data.get("joints", []), "joints"))
    )
    return bodies, joints


def rod_lengths(
    rod_length: float, bodies: tuple[RigidBodyConfig | RodBodyConfig, ...]
) -> dict[str, float]:
    """The length of every rod by name: the ``[rod]`` (``"rod"``) and the rod bodies."""
    out = {ROD_PARENT: float(rod_length)}
    out.update({b.name: float(b.rod.length) for b in bodies if isinstance(b, RodBodyConfig)})
    return out


def check_topology(
    bodies: tuple[RigidBodyConfig | RodBodyConfig, ...], joints: tuple[JointConfig, ...]
) -> None:
    """Unique names; every body the child of exactly one joint; parents exist; a tree
    rooted at the ``[rod]`` or the world (a rigid body on the world is static; a rod
    may sit on a rigid body)."""
    names = [b.name for b in bodies]
    rods = {ROD_PARENT} | {b.name for b in bodies if isinstance(b, RodBodyConfig)}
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
        if jt.parent not in (ROD_PARENT, WORLD) and jt.parent not in names:
            have = ", ".join([ROD_PARENT, WORLD, *names])
            raise ConfigError(f"joints[{i}].parent: expected one of {have}, got {jt.parent!r}")
        if jt.child in parent_of:
            raise ConfigError(f"joints[{i}].child: {jt.child!r} already has a parent joint")
        if jt.at is not None and jt.parent not in rods:
            raise ConfigError(
                f"joints[{i}].at: only for a joint on a rod (parent = {jt.parent!r} is not a rod)"
            )
        parent_of[jt.child] = jt.parent
    for i, name in enumerate(names):
        if name not in parent_of:
            raise ConfigError(
                f"bodies[{i}]: {name!r} is attached by no joint (expected a [[joints]] entry "
                f'with child = "{name}")'
            )
        seen, node = {name}, parent_of[name]
        while node not in (ROD_PARENT, WORLD):
            if node in seen:
                raise ConfigError(
                    f"joints: the bodies around {name!r} form a loop (expected a tree)"
                )
            if node in rods:
                break  # a body's root: the rod it sits on
            seen.add(node)
            node = parent_of[node]


def place_joints(
    joints: tuple[JointConfig, ...], rods: Mapping[str, Any]
) -> tuple[JointConfig, ...]:
    """The joints with ``at`` on a rod parent filled in (its tip unless given) and checked
    (within the rod; for a rod child, at one of the parent's section ends). ``rods``: the
    :class:`~pcs_sym.config.RodConfig` of every rod by name (``"rod"`` and the rod bodies)."""
    import dataclasses

    joint_of = {jt.child: jt for jt in joints}
    carries_rod = set()  # the bodies from which a rod starts (a rod, or rigid bodies under one)
    for name in rods:
        node = name
        while node in joint_of:
            carries_rod.add(node)
            node = joint_of[node].parent
            if node in rods:
                break
    placed = []
    for i, jt in enumerate(joints):
        if jt.parent in rods:  # on a rod: at its tip unless given (like tip loads)
            length = float(rods[jt.parent].length)
            at = length if jt.at is None else jt.at
            at = values._within_length(at, length, f"joints[{i}].at", "a number")
            if jt.child in carries_rod or jt.dof:
                ends = np.cumsum(rods[jt.parent].section_lengths)
                k = int(np.argmin(np.abs(ends - at)))
                if abs(ends[k] - at) > 1e-12 * length:
                    raise ConfigError(
                        f"joints[{i}].at: a rod (or a body carrying one) or a joint with a "
                        f"degree of freedom starts at a section end of its parent rod "
                        f"(expected one of {[float(x) for x in ends]} m on {jt.parent!r}), "
                        f"got {at!r}"
                    )
                at = float(ends[k])
            jt = jt if at == jt.at else dataclasses.replace(jt, at=at)
        placed.append(jt)
    return tuple(placed)


def body_root(
    name: str, bodies: tuple[RigidBodyConfig | RodBodyConfig, ...], joints: tuple[JointConfig, ...]
) -> tuple[str, float | None, np.ndarray]:
    """(root, X, g): the rod (``"rod"`` or a rod body's name), ``"world"`` or the section of a
    joint with a degree of freedom (:func:`joint_part`) at the root of body ``name``'s chain
    of fixed joints, the arc length X on that rod (None on the world)
    and the body's frame in the root's frame (the rod's at X, or the world's):
    g = g_PJ1 g_J1J2 ⋯, the joints' offsets through the rigid bodies between, composed."""
    joint_of = {jt.child: jt for jt in joints}
    rods = {ROD_PARENT} | {b.name for b in bodies if isinstance(b, RodBodyConfig)}
    g = np.eye(4)
    node = name
    while True:
        jt = joint_of[node]
        if jt.dof:  # the frame at the end of the joint's section, J exp(ξ q)
            return joint_parts(jt)[-1], None, g
        g = jt.offset @ g
        if jt.parent in rods or jt.parent == WORLD:
            return jt.parent, None if jt.at is None else float(jt.at), g
        node = jt.parent


def root_placements(
    bodies: tuple[RigidBodyConfig | RodBodyConfig, ...], joints: tuple[JointConfig, ...]
) -> list[tuple[RigidBodyConfig, str, float | None, np.ndarray]]:
    """Each rigid body with its root, arc length X on it and its frame in the root's frame
    at X (g_XB = g_XJ1 g_J1J2 ⋯: the fixed joints from its root, composed). The root is a
    rod (``"rod"`` or a rod body's name) or the section of the nearest joint with a degree
    of freedom below it (:func:`joint_part`, X None: the frame J exp(ξ q) at its end); the
    static bodies (root ``"world"``) are :func:`static_placements`."""
    out: list[tuple[RigidBodyConfig, str, float | None, np.ndarray]] = []
    for body in bodies:
        if isinstance(body, RigidBodyConfig):
            root, X, g = body_root(body.name, bodies, joints)
            if root != WORLD:
                out.append((body, root, X, g))
    return out


def static_placements(
    bodies: tuple[RigidBodyConfig | RodBodyConfig, ...], joints: tuple[JointConfig, ...]
) -> list[tuple[RigidBodyConfig, np.ndarray]]:
    """Each rigid body fixed (through fixed joints) to the world, with its world pose g_WB:
    a static body (no DoF; drawn, and a base for rods)."""
    out = []
    for body in bodies:
        if isinstance(body, RigidBodyConfig):
            root, _, g = body_root(body.name, bodies, joints)
            if root == WORLD:
                out.append((body, g))
    return out
