"""Robot configuration: frozen dataclasses (SI units), TOML loading, validation and presets.

A `RobotConfig` describes one piecewise-constant-strain rod (geometry, material, strain
modes, quadrature), its base pose, the environment (gravity, fluid), point loads and
actuators. Configurations are immutable and hashable; `config_from_dict` / `load_config`
build them from the TOML schema of docs/configuration.md, and every invalid input raises a
`ConfigError` whose one-line message names the offending key and what was expected.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .bases import REGISTRY as BASIS_REGISTRY
from .bases import strain_basis as make_strain_basis
from .config_bodies import (
    ROD_PARENT,
    JointConfig,
    RigidBodyConfig,
    RodBodyConfig,
    bodies_from_tables,
    check_topology,
    place_joints,
)
from .config_constraints import ConstraintConfig, check_constraints, constraints_from_tables
from .config_motors import motor_joint
from .config_tendons import ViaPointConfig, check_via, via_points
from .config_values import (
    _LENGTH_RTOL,
    _array_of_tables,
    _as_list,
    _choice,
    _fail,
    _integer,
    _is_number,
    _kind,
    _name,
    _nonnegative,
    _number,
    _number_rows,
    _positive,
    _rotation,
    _set,
    _table,
    _vector3,
    _within_length,
)
from .errors import ConfigError, UsageError

__all__ = [
    "STRAIN_NAMES",
    "PLANAR_MODES",
    "ConfigError",
    "RodConfig",
    "BaseConfig",
    "EnvironmentConfig",
    "LoadConfig",
    "ActuatorConfig",
    "ViaPointConfig",
    "TENSION_KINDS",
    "ObstacleConfig",
    "OBSTACLE_KINDS",
    "RobotConfig",
    "octopus_arm",
    "config_from_dict",
    "load_config",
    "config_hash",
    "MAX_SECTIONS",
    "MAX_QUADRATURE_POINTS",
]

STRAIN_NAMES: tuple[str, ...] = ("kx", "ky", "kz", "ex", "ey", "ez")
"""Names of the strain components, index 0..5 of a strain 6-vector (angular first)."""

PLANAR_MODES: tuple[str, ...] = ("kz", "ex", "ey")
"""Strain modes of planar motion in the local x-y plane."""

QUADRATURES: tuple[str, ...] = ("gauss", "uniform")
LOAD_KINDS: tuple[str, ...] = ("tip_wrench", "point_wrench")
LOAD_FRAMES: tuple[str, ...] = ("base", "world", "body")
ACTUATOR_KINDS: tuple[str, ...] = ("generalized", "cable", "chamber", "tendon", "joint")
#: The actuators whose input is a tension T ≥ 0 (N): they pull, they cannot push.
TENSION_KINDS: tuple[str, ...] = ("cable", "tendon")
OBSTACLE_KINDS: tuple[str, ...] = ("plane", "sphere", "capsule")

MAX_SECTIONS = 1000
"""Most constant-strain sections a configuration may have (the build cost grows with n²)."""

MAX_QUADRATURE_POINTS = 200
"""Most quadrature points per section."""


_TOP_KEYS = (
    "name",
    "rod",
    "base",
    "environment",
    "loads",
    "actuators",
    "obstacles",
    "bodies",
    "joints",
    "constraints",
)
_ROD_KEYS = (
    "sections",
    "length",
    "section_lengths",
    "radius",
    "youngs_modulus",
    "poisson_ratio",
    "density",
    "shear_viscosity",
    "strain_modes",
    "quadrature",
    "quadrature_points",
    "cross_section",
    "inner_radius",
    "width",
    "height",
    "semi_axes",
    "shear_factor",
    "rest_strain",
    "segments",
    "strain_basis",
    "shear_modulus",
    "damping",
    "rayleigh",
)
_BASE_KEYS = ("rotation", "position")
_ENV_KEYS = (
    "gravity",
    "fluid_density",
    "drag_coefficient",
    "axial_drag_coefficient",
    "added_mass",
)
_LOAD_KEYS = {
    "tip_wrench": ("kind", "force", "moment", "frame", "rod"),
    "point_wrench": ("kind", "at", "force", "moment", "frame", "rod"),
}
_ACTUATOR_KEYS = {
    "generalized": ("kind", "until", "min", "max"),
    "cable": ("kind", "offset", "until", "min", "max", "routing", "rod"),
    "chamber": ("kind", "offset", "until", "area", "min", "max", "rod"),
    "tendon": ("kind", "via", "min", "max"),
    "joint": ("kind", "joint", "min", "max"),
}
_CONTACT_KEYS = ("kind", "friction", "stiffness", "damping", "smoothing")
_OBSTACLE_KEYS = {
    "plane": (*_CONTACT_KEYS, "point", "normal"),
    "sphere": (*_CONTACT_KEYS, "center", "radius"),
    "capsule": (*_CONTACT_KEYS, "a", "b", "radius"),
}


# ----------------------------------------------------------------------------- value checks


def _section_lengths(value: Any, path: str) -> tuple[float, ...]:
    items = _as_list(value)
    if items is None or not items:
        raise _fail(path, "a non-empty list of positive numbers (m)", value)
    if len(items) > MAX_SECTIONS:
        raise ConfigError(f"{path}: expected at most {MAX_SECTIONS} sections, got {len(items)}")
    return tuple(_positive(v, f"{path}[{i}]", "m") for i, v in enumerate(items))


def _strain_modes(value: Any, path: str) -> tuple[str, ...]:
    """Strain modes as a canonical (STRAIN_NAMES-ordered) tuple."""
    expected = f"'all', 'planar' or a list of names from ({', '.join(STRAIN_NAMES)})"
    if isinstance(value, str):
        if value == "all":
            return STRAIN_NAMES
        if value == "planar":
            return PLANAR_MODES
        raise _fail(path, expected, value)
    items = _as_list(value)
    if items is None:
        raise _fail(path, expected, value)
    if not items:
        raise _fail(path, "a non-empty list of strain modes", value)
    seen: set[str] = set()
    for i, mode in enumerate(items):
        _choice(mode, f"{path}[{i}]", STRAIN_NAMES)
        if mode in seen:
            raise ConfigError(f"{path}: expected distinct strain modes, got {mode!r} twice")
        seen.add(mode)
    return tuple(m for m in STRAIN_NAMES if m in seen)


# ----------------------------------------------------------------------------- dataclasses


CROSS_SECTIONS: tuple[str, ...] = ("circle", "rectangle", "ellipse")
SHEAR_FACTORS: tuple[str, ...] = ("unit", "cowper")
REST_STRAIN: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
"""Default rest strain ξ* (straight, unstretched), in `STRAIN_NAMES` order."""

#: Keys a ``[[rod.segments]]`` table may hold besides ``length``/``sections``/
#: ``section_lengths`` (defaults: the ``[rod]`` values).
_SEGMENT_ROD_KEYS = (
    "cross_section",
    "radius",
    "inner_radius",
    "width",
    "height",
    "semi_axes",
    "shear_factor",
    "youngs_modulus",
    "poisson_ratio",
    "density",
    "shear_viscosity",
    "rest_strain",
    "damping",
)
_SEGMENT_KEYS = ("length", "sections", "section_lengths", "shear_modulus", *_SEGMENT_ROD_KEYS)

Pair = tuple[float, float]


def _taper(value: Any, path: str, unit: str, nonnegative: bool = False) -> Pair:
    """A number (uniform) or [base, tip] (linear taper) as (base, tip)."""
    what = "non-negative" if nonnegative else "positive"
    expected = f"a {what} number or [base, tip] ({unit})"
    items = _as_list(value)
    if items is None:
        items = [value, value]
    if len(items) != 2:
        raise _fail(path, expected, value)
    out = []
    for i, v in enumerate(items):
        x = _number(v, f"{path}[{i}]" if _as_list(value) is not None else path, expected)
        if x < 0.0 or (x == 0.0 and not nonnegative):
            raise _fail(path, expected, value)
        out.append(x)
    return (out[0], out[1])


def _semi_axes(value: Any, path: str) -> tuple[Pair, Pair]:
    """[a_y, a_z] (uniform) or [[a_y, a_z] at the base, [a_y, a_z] at the tip]."""
    expected = "[a_y, a_z] or [[a_y, a_z], [a_y, a_z]] of positive numbers (m)"
    items = _as_list(value)
    if items is None or len(items) != 2:
        raise _fail(path, expected, value)
    if all(_as_list(v) is None for v in items):
        items = [items, items]
    ends = []
    for v in items:
        pair = _as_list(v)
        if pair is None or len(pair) != 2:
            raise _fail(path, expected, value)
        xs = tuple(_number(x, path, expected) for x in pair)
        if min(xs) <= 0.0:
            raise _fail(path, expected, value)
        ends.append((xs[0], xs[1]))
    return (ends[0], ends[1])


def _strain6(value: Any, path: str) -> tuple[float, ...]:
    items = _as_list(value)
    if items is None or len(items) != 6:
        raise _fail(path, "6 numbers [kx, ky, kz, ex, ey, ez] (1/m, 1)", value)
    return tuple(_number(v, f"{path}[{i}]") for i, v in enumerate(items))


def _rest_strain(value: Any, path: str, sections: int | None) -> tuple[tuple[float, ...], ...]:
    """[kx, ky, kz, ex, ey, ez] (every section) or one such list per section."""
    items = _as_list(value)
    if items is not None and items and all(_as_list(v) is not None for v in items):
        if sections is not None and len(items) not in (1, sections):
            raise ConfigError(
                f"{path}: expected one rest strain per section ({sections}), got {len(items)}"
            )
        return tuple(_strain6(v, f"{path}[{i}]") for i, v in enumerate(items))
    return (_strain6(value, path),)


# --- parameters as peers give them (issue 25): G instead of ν, generalized and Rayleigh damping

NO_DAMPING: tuple[float, ...] = (0.0,) * 6
"""Default generalized damping d per unit length (none), in `STRAIN_NAMES` order."""
_DAMPING = "6 non-negative numbers [d_kx, d_ky, d_kz, d_ex, d_ey, d_ez] (N m^2 s, N s)"
_POISSON = "a number in (-1, 0.5]"


def _poisson(value: Any, path: str) -> float:
    """ν ∈ (−1, 0.5] (0.5: incompressible, G = E/3)."""
    nu = _number(value, path, _POISSON)
    if not -1.0 < nu <= 0.5:
        raise _fail(path, _POISSON, value)
    return nu


def _poisson_of(values: Mapping[str, Any], path: str) -> float:
    """ν of a table: the given ``poisson_ratio`` ∈ (−1, 0.5], or E/(2G) − 1 of a given shear
    modulus G > 0 (``given_shear_modulus``; any G: a peer's E/3 rounded down is ν > 0.5)."""
    G = values.get("given_shear_modulus")
    if G is None:
        return _poisson(values["poisson_ratio"], f"{path}.poisson_ratio")
    E = _positive(values["youngs_modulus"], f"{path}.youngs_modulus", "Pa")
    G = _positive(G, f"{path}.shear_modulus", "Pa")
    return (E - 2.0 * G) / (2.0 * G) + 0.0


def _damping(value: Any, path: str, sections: int | None) -> tuple[tuple[float, ...], ...]:
    """d = [d_kx, …, d_ez] (every section) or one such list per section, each d_c ≥ 0."""
    items = _as_list(value)
    per_section = items is not None and items and all(_as_list(v) is not None for v in items)
    rows = items if per_section and items is not None else [value]
    if per_section and sections is not None and len(rows) not in (1, sections):
        raise ConfigError(f"{path}: expected one damping per section ({sections}), got {len(rows)}")
    out = []
    for i, row in enumerate(rows):
        where = f"{path}[{i}]" if per_section else path
        entries = _as_list(row)
        if entries is None or len(entries) != 6:
            raise _fail(where, _DAMPING, row)
        out.append(
            tuple(_nonnegative(v, f"{where}[{c}]", "N m^2 s or N s") for c, v in enumerate(entries))
        )
    return tuple(out)


def _rayleigh(value: Any, path: str) -> tuple[float, float]:
    """{ alpha = α (1/s), beta = β (s) } of the Rayleigh damping α M(q) + β K, both ≥ 0."""
    if isinstance(value, Mapping):
        tbl = _table(value, path, ("alpha", "beta"))
        pair = (tbl.get("alpha", 0.0), tbl.get("beta", 0.0))
    else:
        items = _as_list(value)
        if items is None or len(items) != 2:
            raise _fail(path, "a table { alpha = 1/s, beta = s } of non-negative numbers", value)
        pair = (items[0], items[1])
    alpha = _nonnegative(pair[0], f"{path}.alpha", "1/s")
    beta = _nonnegative(pair[1], f"{path}.beta", "s")
    return (alpha, beta)


#: The registered strain bases (:data:`pcs_sym.bases.REGISTRY`).
STRAIN_BASES: tuple[str, ...] = tuple(BASIS_REGISTRY)


def _strain_basis(value: Any, path: str) -> tuple[str, int]:
    """ "constant", or { kind = "legendre" | "chebyshev" | "monomial", degree = p }."""
    if isinstance(value, str):
        if value != "constant":
            raise _fail(path, "'constant' or a table { kind = ..., degree = p }", value)
        return ("constant", 0)
    if isinstance(value, Mapping):
        tbl = _table(value, path, ("kind", "degree"))
        if "kind" not in tbl:
            raise ConfigError(f"{path}.kind: missing (expected one of {', '.join(STRAIN_BASES)})")
        kind = _choice(tbl["kind"], f"{path}.kind", STRAIN_BASES)
        if "degree" not in tbl and kind != "constant":
            raise ConfigError(f"{path}.degree: missing (a {kind} basis needs its degree p >= 0)")
        degree = _integer(tbl.get("degree", 0), f"{path}.degree", 0)
    else:
        items = _as_list(value)
        if items is None or len(items) != 2:
            raise _fail(path, "'constant' or a table { kind = ..., degree = p }", value)
        kind = _choice(items[0], f"{path}.kind", STRAIN_BASES)
        degree = _integer(items[1], f"{path}.degree", 0)
    try:
        make_strain_basis(kind, degree)
    except ConfigError as exc:
        raise ConfigError(f"{path}.{str(exc).split('.', 1)[1]}") from None
    return (kind, degree)


def _check_shape(seg: Any, path: str) -> None:
    """The geometry keys the cross section needs, and inner radius below the outer one."""
    kind = seg.cross_section
    need = {"rectangle": ("width", "height"), "ellipse": ("semi_axes",)}.get(kind, ())
    for key in need:
        if getattr(seg, key) is None:
            raise ConfigError(f"{path}.{key}: missing (a {kind} cross section needs it)")
    if kind == "circle":
        for end, (r, ri) in enumerate(zip(seg.radius, seg.inner_radius, strict=True)):
            if ri >= r:
                where = ("base", "tip")[end]
                raise ConfigError(
                    f"{path}.inner_radius: expected a number below radius ({r!r} m) at the "
                    f"{where}, got {ri!r}"
                )
    elif any(v != 0.0 for v in seg.inner_radius):
        raise ConfigError(f"{path}.inner_radius: only a circle cross section can be hollow")


def _segment_defaults(rod: Mapping[str, Any]) -> dict[str, Any]:
    """The rod-level values (RodConfig fields) every segment starts from (raw, as in TOML)."""
    radius = rod["radius"]
    tip = radius if rod["radius_tip"] is None else rod["radius_tip"]
    keys: tuple[str, ...] = ("cross_section", "inner_radius", "width", "height", "semi_axes")
    keys += ("shear_factor", "youngs_modulus", "poisson_ratio", "density", "shear_viscosity")
    out = {k: rod[k] for k in (*keys, "rest_strain", "damping", "given_shear_modulus")}
    out["radius"] = (radius, tip)
    out["section_lengths"] = rod["section_lengths"]
    return out


@dataclass(frozen=True)
class SegmentConfig:
    """One segment of the rod: its sections, cross section (tapered linearly), material
    and rest strain. Every pair is (base, tip) of the segment.

    Attributes
    ----------
    section_lengths : tuple of float
        Lengths of the segment's sections (m).
    cross_section : str
        "circle" (``radius``, ``inner_radius``), "rectangle" (``width`` along body z,
        ``height`` along body y) or "ellipse" (``semi_axes`` (a_y, a_z)).
    rest_strain : tuple of 6-tuples
        ξ* of every section (one entry per section).
    damping : tuple of 6-tuples
        Generalized damping d per unit length of every section (one entry per section).
    """

    section_lengths: tuple[float, ...]
    cross_section: str
    radius: Pair
    inner_radius: Pair
    width: Pair | None
    height: Pair | None
    semi_axes: tuple[Pair, Pair] | None
    shear_factor: str
    youngs_modulus: float
    poisson_ratio: float
    density: float
    shear_viscosity: float
    rest_strain: tuple[tuple[float, ...], ...]
    damping: tuple[tuple[float, ...], ...] = (NO_DAMPING,)
    given_shear_modulus: float | None = None

    @property
    def length(self) -> float:
        return math.fsum(self.section_lengths)

    def describe(self) -> str:
        """One line: length, sections, shape (base → tip), E and ρ."""

        def pair(p: Any) -> str:
            return f"{p[0]:g}" if p[0] == p[1] else f"{p[0]:g}→{p[1]:g}"

        if self.cross_section == "rectangle":
            shape = f"rectangle w {pair(self.width)} m, h {pair(self.height)} m"
        elif self.cross_section == "ellipse":
            assert self.semi_axes is not None
            (ay0, az0), (ay1, az1) = self.semi_axes
            shape = f"ellipse a_y {pair((ay0, ay1))} m, a_z {pair((az0, az1))} m"
        else:
            shape = f"circle r {pair(self.radius)} m"
            if self.inner_radius != (0.0, 0.0):
                shape += f", inner {pair(self.inner_radius)} m"
        return (
            f"{self.length:g} m in {len(self.section_lengths)} sections: {shape}; "
            f"E {self.youngs_modulus:g} Pa, rho {self.density:g} kg/m^3"
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"section_lengths": list(self.section_lengths)}
        out["cross_section"] = self.cross_section
        for key in ("radius", "inner_radius", "width", "height"):
            pair = getattr(self, key)
            if pair is not None and (key != "radius" or self.cross_section == "circle"):
                out[key] = list(pair)
        if self.semi_axes is not None:
            out["semi_axes"] = [list(p) for p in self.semi_axes]
        for key in ("shear_factor", "youngs_modulus", "poisson_ratio", "density"):
            out[key] = getattr(self, key)
        out["shear_viscosity"] = self.shear_viscosity
        out["rest_strain"] = [list(x) for x in self.rest_strain]
        if any(any(d) for d in self.damping):  # only when given: keeps older hashes
            out["damping"] = [list(d) for d in self.damping]
        if self.given_shear_modulus is not None:
            del out["poisson_ratio"]
            out["shear_modulus"] = self.given_shear_modulus
        return out


def _segment(values: Mapping[str, Any], path: str) -> SegmentConfig:
    """A validated SegmentConfig from raw values (every key present)."""
    lengths = _section_lengths(values["section_lengths"], f"{path}.section_lengths")
    nu = _poisson_of(values, path)

    def opt(key: str) -> Pair | None:
        v = values.get(key)
        return None if v is None else _taper(v, f"{path}.{key}", "m")

    rest = _rest_strain(values["rest_strain"], f"{path}.rest_strain", len(lengths))
    if len(rest) == 1:
        rest = rest * len(lengths)
    damping = _damping(values.get("damping", NO_DAMPING), f"{path}.damping", len(lengths))
    if len(damping) == 1:
        damping = damping * len(lengths)
    semi = values.get("semi_axes")
    seg = SegmentConfig(
        section_lengths=lengths,
        cross_section=_choice(values["cross_section"], f"{path}.cross_section", CROSS_SECTIONS),
        radius=_taper(values["radius"], f"{path}.radius", "m"),
        inner_radius=_taper(values["inner_radius"], f"{path}.inner_radius", "m", True),
        width=opt("width"),
        height=opt("height"),
        semi_axes=None if semi is None else _semi_axes(semi, f"{path}.semi_axes"),
        shear_factor=_choice(values["shear_factor"], f"{path}.shear_factor", SHEAR_FACTORS),
        youngs_modulus=_positive(values["youngs_modulus"], f"{path}.youngs_modulus", "Pa"),
        poisson_ratio=nu,
        density=_positive(values["density"], f"{path}.density", "kg/m^3"),
        shear_viscosity=_nonnegative(values["shear_viscosity"], f"{path}.shear_viscosity", "Pa s"),
        rest_strain=rest,
        damping=damping,
        given_shear_modulus=None
        if values.get("given_shear_modulus") is None
        else _positive(values["given_shear_modulus"], f"{path}.shear_modulus", "Pa"),
    )
    _check_shape(seg, path)
    if seg.shear_factor == "cowper" and seg.cross_section == "ellipse":
        raise ConfigError(f"{path}.shear_factor: 'cowper' is not available for an ellipse")
    return seg


@dataclass(frozen=True)
class RodConfig:
    """Geometry, material, strain modes and quadrature of the rod.

    Attributes
    ----------
    section_lengths : tuple of float
        Length of each constant-strain section (m), each > 0.
    radius : float
        Radius of the circular cross-section (m).
    youngs_modulus : float
        Young's modulus E (Pa).
    poisson_ratio : float
        Poisson ratio, in (-1, 0.5] (``shear_modulus`` G on input sets it to E/(2G) - 1).
    density : float
        Mass density (kg/m^3).
    shear_viscosity : float
        Shear viscosity mu of the Kelvin-Voigt damping (Pa s).
    strain_modes : tuple of str
        Active strain modes, in `STRAIN_NAMES` order ("all"/"planar" accepted on input).
    quadrature : str
        "gauss" (Gauss-Legendre) or "uniform" (equally spaced points per section).
    quadrature_points : int
        Points per section (>= 1 for gauss, >= 2 for uniform).
    damping : tuple of 6-tuples
        Generalized damping d per unit length (one for every section, or one per section).
    rayleigh : (float, float)
        (alpha, beta) of the Rayleigh damping alpha M(q) + beta K.
    given_shear_modulus : float or None
        G when given (``shear_modulus``) instead of nu; then nu = E/(2G) - 1.
    """

    section_lengths: tuple[float, ...]
    radius: float
    youngs_modulus: float
    poisson_ratio: float
    density: float
    shear_viscosity: float
    strain_modes: tuple[str, ...]
    quadrature: str
    quadrature_points: int
    cross_section: str = "circle"
    radius_tip: float | None = None
    inner_radius: Any = (0.0, 0.0)
    width: Any = None
    height: Any = None
    semi_axes: Any = None
    shear_factor: str = "unit"
    rest_strain: Any = (REST_STRAIN,)
    segments: tuple[SegmentConfig, ...] = ()
    strain_basis: Any = ("constant", 0)
    damping: Any = (NO_DAMPING,)
    rayleigh: Any = (0.0, 0.0)
    given_shear_modulus: Any = None

    def __post_init__(self) -> None:
        p = "rod"
        keys = ("poisson_ratio", "youngs_modulus", "given_shear_modulus")
        nu = _poisson_of({k: getattr(self, k) for k in keys}, p)
        quadrature = _choice(self.quadrature, f"{p}.quadrature", QUADRATURES)
        minimum = 2 if quadrature == "uniform" else 1
        points = _integer(
            self.quadrature_points,
            f"{p}.quadrature_points",
            minimum,
            f" for {quadrature}",
            MAX_QUADRATURE_POINTS,
        )
        _set(
            self,
            section_lengths=_section_lengths(self.section_lengths, f"{p}.section_lengths"),
            radius=_positive(self.radius, f"{p}.radius", "m"),
            youngs_modulus=_positive(self.youngs_modulus, f"{p}.youngs_modulus", "Pa"),
            poisson_ratio=nu,
            density=_positive(self.density, f"{p}.density", "kg/m^3"),
            shear_viscosity=_nonnegative(self.shear_viscosity, f"{p}.shear_viscosity", "Pa s"),
            strain_modes=_strain_modes(self.strain_modes, f"{p}.strain_modes"),
            quadrature=quadrature,
            quadrature_points=points,
        )
        self._check_representable()
        self._validate_shape()

    def _check_representable(self) -> None:
        """The section quantities the model is built from must be normal, finite doubles.

        A radius of 1e-200 m underflows π r⁴ to 0 (a singular stiffness), E = 1e300 Pa with
        r = 1e5 m overflows E·A: both are refused here rather than failing inside a solver.
        """
        r, E, rho, mu = self.radius, self.youngs_modulus, self.density, self.shear_viscosity
        G = E / (2.0 * (1.0 + self.poisson_ratio))

        def value(f: Any) -> float:
            try:
                return float(f())
            except OverflowError:
                return math.inf

        A = value(lambda: math.pi * r * r)
        I = value(lambda: math.pi * r**4 / 4.0)  # noqa: E741 (the second moment of area)
        checks = [
            ("rod.radius", "the area π r²", A, True),
            ("rod.radius", "the second moment of area π r⁴/4", I, True),
            ("rod.youngs_modulus", "E·A", value(lambda: E * A), True),
            ("rod.youngs_modulus", "E·I", value(lambda: E * I), True),
            ("rod.youngs_modulus", "G·2I", value(lambda: G * (2.0 * I)), True),
            ("rod.density", "ρ·A", value(lambda: rho * A), True),
            ("rod.density", "ρ·2I", value(lambda: rho * (2.0 * I)), True),
            ("rod.density", "the mass ρ·A·L", value(lambda: rho * A * self.length), True),
            ("rod.shear_viscosity", "μ·A", value(lambda: mu * A), False),
            ("rod.shear_viscosity", "μ·2I", value(lambda: mu * (2.0 * I)), False),
        ]
        for key, what, x, positive in checks:
            if not math.isfinite(x) or (positive and x < sys.float_info.min):
                raise ConfigError(
                    f"{key}: {what} = {x:g} is outside the range of doubles "
                    f"(radius {r:g} m, E {E:g} Pa, density {rho:g} kg/m^3); "
                    "use SI values of physical size"
                )

    def _validate_shape(self) -> None:
        """The cross-section, taper, rest-strain and segment fields (issue 12)."""
        p = "rod"
        tip = self.radius_tip
        segments = tuple(self.segments)
        _set(
            self,
            cross_section=_choice(self.cross_section, f"{p}.cross_section", CROSS_SECTIONS),
            radius_tip=None if tip is None else _positive(tip, f"{p}.radius[1]", "m"),
            inner_radius=_taper(self.inner_radius, f"{p}.inner_radius", "m", True),
            width=None if self.width is None else _taper(self.width, f"{p}.width", "m"),
            height=None if self.height is None else _taper(self.height, f"{p}.height", "m"),
            semi_axes=None
            if self.semi_axes is None
            else _semi_axes(self.semi_axes, f"{p}.semi_axes"),
            shear_factor=_choice(self.shear_factor, f"{p}.shear_factor", SHEAR_FACTORS),
            rest_strain=_rest_strain(
                self.rest_strain, f"{p}.rest_strain", None if segments else self.sections
            ),
            segments=segments,
            strain_basis=_strain_basis(self.strain_basis, f"{p}.strain_basis"),
            damping=_damping(self.damping, f"{p}.damping", None if segments else self.sections),
            given_shear_modulus=None
            if self.given_shear_modulus is None
            else _positive(self.given_shear_modulus, f"{p}.shear_modulus", "Pa"),
            rayleigh=_rayleigh(self.rayleigh, f"{p}.rayleigh"),
        )
        self._follow_basis()
        if not segments:
            _ = self.segment_configs  # validates the implied segment
            return
        for i, seg in enumerate(segments):
            if not isinstance(seg, SegmentConfig):
                raise _fail(f"{p}.segments[{i}]", "a SegmentConfig", seg)
        joined = tuple(x for seg in segments for x in seg.section_lengths)
        if joined != self.section_lengths:
            raise ConfigError(
                f"{p}.section_lengths: expected the segments' sections {list(joined)!r}, "
                f"got {list(self.section_lengths)!r}"
            )

    def _follow_basis(self) -> None:
        """The quadrature follows the basis: at least the points it needs for M and K to be
        exact at q = 0 (:attr:`pcs_sym.bases.StrainBasis.quadrature_points`, p + 2)."""
        need = make_strain_basis(*self.strain_basis).quadrature_points
        if need > MAX_QUADRATURE_POINTS:
            raise ConfigError(
                f"rod.strain_basis.degree: expected at most {MAX_QUADRATURE_POINTS - 2} (degree "
                f"{self.strain_basis[1]} needs {need} quadrature points per section)"
            )
        if self.quadrature_points < need:
            _set(self, quadrature_points=need)

    @property
    def segment_configs(self) -> tuple[SegmentConfig, ...]:
        """The segments from the base (one segment of the rod-level values if none given)."""
        if self.segments:
            return tuple(self.segments)
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return (_segment(_segment_defaults(fields), "rod"),)

    @property
    def basis_label(self) -> str:
        """The strain basis of every section ("constant": PCS)."""
        kind, degree = self.strain_basis
        return "constant" if kind == "constant" else f"{kind} (degree {degree})"

    @property
    def is_uniform(self) -> bool:
        """A straight solid circular rod of one material (the pre-issue-12 rods)."""
        return not self.segments and not self._shape_dict()

    def _shape_dict(self) -> dict[str, Any]:
        """The issue-12 keys whose values differ from the defaults (for ``to_dict``)."""
        out: dict[str, Any] = {}
        if self.cross_section != "circle":
            out["cross_section"] = self.cross_section
        if self.radius_tip is not None:
            out["radius"] = [self.radius, self.radius_tip]
        if tuple(self.inner_radius) != (0.0, 0.0):
            out["inner_radius"] = list(self.inner_radius)
        for key in ("width", "height"):
            if getattr(self, key) is not None:
                out[key] = list(getattr(self, key))
        if self.semi_axes is not None:
            out["semi_axes"] = [list(x) for x in self.semi_axes]
        if self.shear_factor != "unit":
            out["shear_factor"] = self.shear_factor
        if tuple(self.rest_strain) != (REST_STRAIN,):
            out["rest_strain"] = [list(x) for x in self.rest_strain]
        if self.strain_basis != ("constant", 0):
            out["strain_basis"] = {"kind": self.strain_basis[0], "degree": self.strain_basis[1]}
        if tuple(self.damping) != (NO_DAMPING,):  # issue 25: only when given (older hashes)
            out["damping"] = [list(x) for x in self.damping]
        if tuple(self.rayleigh) != (0.0, 0.0):
            out["rayleigh"] = {"alpha": self.rayleigh[0], "beta": self.rayleigh[1]}
        return out

    @property
    def sections(self) -> int:
        """Number of constant-strain sections."""
        return len(self.section_lengths)

    @property
    def length(self) -> float:
        """Total rod length (m)."""
        return math.fsum(self.section_lengths)

    @property
    def area(self) -> float:
        """Cross-section area pi r^2 (m^2)."""
        return math.pi * self.radius**2

    @property
    def Iy(self) -> float:
        """Second moment of area about the local y axis, pi r^4 / 4 (m^4)."""
        return math.pi * self.radius**4 / 4.0

    @property
    def Iz(self) -> float:
        """Second moment of area about the local z axis, pi r^4 / 4 (m^4)."""
        return math.pi * self.radius**4 / 4.0

    @property
    def Ix(self) -> float:
        """Polar moment of area Iy + Iz (m^4)."""
        return self.Iy + self.Iz

    @property
    def shear_modulus(self) -> float:
        """Shear modulus G = E / (2 (1 + nu)) (Pa)."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def mass(self) -> float:
        """Total mass density * area * length (kg)."""
        return self.density * self.area * self.length

    @property
    def mode_indices(self) -> tuple[int, ...]:
        """Indices of `strain_modes` into `STRAIN_NAMES`."""
        return tuple(STRAIN_NAMES.index(m) for m in self.strain_modes)


@dataclass(frozen=True)
class BaseConfig:
    """Pose g_r of the rod base in the world frame.

    Attributes
    ----------
    rotation : tuple of 3 tuples of 3 floats
        Proper rotation matrix (rows), base frame to world frame.
    position : tuple of 3 floats
        Base position in the world frame (m).
    """

    rotation: tuple[tuple[float, float, float], ...]
    position: tuple[float, float, float]

    def __post_init__(self) -> None:
        _set(
            self,
            rotation=_rotation(self.rotation, "base.rotation"),
            position=_vector3(self.position, "base.position", "m"),
        )


@dataclass(frozen=True)
class EnvironmentConfig:
    """Gravity and surrounding fluid.

    Attributes
    ----------
    gravity : tuple of 3 floats
        Gravitational acceleration in the world frame (m/s^2).
    fluid_density : float
        Density of the surrounding fluid (kg/m^3); 0 in air, 997 under water.
    drag_coefficient : float
        Normal (cross-flow) quadratic drag coefficient.
    axial_drag_coefficient : float
        Axial quadratic drag coefficient.
    added_mass : bool
        Whether to add the fluid's added mass to the inertia.
    """

    gravity: tuple[float, float, float]
    fluid_density: float
    drag_coefficient: float
    axial_drag_coefficient: float = 0.0
    added_mass: bool = False

    def __post_init__(self) -> None:
        p = "environment"
        if not isinstance(self.added_mass, (bool, np.bool_)):
            raise _fail(f"{p}.added_mass", "true or false", self.added_mass)
        _set(
            self,
            gravity=_vector3(self.gravity, f"{p}.gravity", "m/s^2"),
            fluid_density=_nonnegative(self.fluid_density, f"{p}.fluid_density", "kg/m^3"),
            drag_coefficient=_nonnegative(
                self.drag_coefficient, f"{p}.drag_coefficient", "dimensionless"
            ),
            axial_drag_coefficient=_nonnegative(
                self.axial_drag_coefficient, f"{p}.axial_drag_coefficient", "dimensionless"
            ),
            added_mass=bool(self.added_mass),
        )


def _load_fields(
    kind: Any, at: Any, force: Any, moment: Any, frame: Any, path: str
) -> dict[str, Any]:
    return {
        "kind": _choice(kind, f"{path}.kind", LOAD_KINDS),
        "at": _positive(at, f"{path}.at", "m along the rod"),
        "force": _vector3(force, f"{path}.force", "N"),
        "moment": _vector3(moment, f"{path}.moment", "N m"),
        "frame": _choice(frame, f"{path}.frame", LOAD_FRAMES),
    }


@dataclass(frozen=True)
class LoadConfig:
    """A constant wrench applied at one point of the rod.

    Attributes
    ----------
    kind : str
        "tip_wrench" (at the tip; `at` is set to the rod length) or "point_wrench".
    at : float
        Arc length of the application point (m), 0 < at <= length.
    force : tuple of 3 floats
        Force (N).
    moment : tuple of 3 floats
        Moment (N m).
    frame : str
        Frame of force and moment: "base", "world" (dead loads) or "body" (follower load).
    rod : str
        The rod it acts on: ``"rod"`` (the ``[rod]``) or a rod body's name (``at`` is then
        that rod's arc length, a tip wrench at that rod's tip).
    """

    kind: str
    at: float
    force: tuple[float, float, float]
    moment: tuple[float, float, float]
    frame: str
    rod: str = "rod"

    def __post_init__(self) -> None:
        _set(self, **_load_fields(self.kind, self.at, self.force, self.moment, self.frame, "load"))
        _set(self, rod=_name(self.rod, "load.rod"))


def _bound(value: Any, path: str, unit: str) -> float:
    """A real number or ±inf (TOML ``inf``), as a float."""
    if not _is_number(value) or math.isnan(float(value)):
        raise _fail(path, f"a number or inf ({unit})", value)
    return float(value) + 0.0


def _actuator_bounds(kind: str, lo: Any, hi: Any, path: str) -> tuple[float, float]:
    """(min, max) of one actuator input: N for cables, Pa for chambers, N or N·m generalized.

    Cables and tendons pull only: their default and smallest allowed ``min`` is 0.
    """
    unit = {"chamber": "Pa", "generalized": "N or N·m", "joint": "N m or N"}.get(kind, "N")
    pulls = kind in TENSION_KINDS
    low = _bound((0.0 if pulls else -math.inf) if lo is None else lo, f"{path}.min", unit)
    high = _bound(math.inf if hi is None else hi, f"{path}.max", unit)
    if pulls and low < 0.0:
        raise _fail(f"{path}.min", f"a non-negative tension (N; a {kind} cannot push)", lo)
    if not low < high:
        raise _fail(f"{path}.max", f"a number above min = {low!r} ({unit})", hi)
    return low, high


def _actuator_fields(
    kind: Any,
    offset: Any,
    until: Any,
    area: Any,
    path: str,
    lo: Any = None,
    hi: Any = None,
) -> dict[str, Any]:
    kind = _choice(kind, f"{path}.kind", ACTUATOR_KINDS)
    low, high = _actuator_bounds(kind, lo, hi, path)
    off = _vector3(offset, f"{path}.offset", "m")
    if kind in ("generalized", "tendon", "joint"):  # a tendon's via points place it
        if off != (0.0, 0.0, 0.0):
            raise _fail(f"{path}.offset", f"(0, 0, 0) for a {kind} actuator", offset)
    elif off[0] != 0.0 or off == (0.0, 0.0, 0.0):
        raise _fail(
            f"{path}.offset",
            f"a non-zero offset in the cross-section (x = 0) for a {kind} actuator",
            offset,
        )
    if kind == "chamber":
        a = _positive(area, f"{path}.area", "m^2")
    else:
        a = _number(area, f"{path}.area")
        if a != 0.0:
            raise _fail(f"{path}.area", f"0 for a {kind} actuator", area)
    return {
        "kind": kind,
        "offset": off,
        "until": _positive(until, f"{path}.until", "m along the rod"),
        "area": a,
        "min": low,
        "max": high,
    }


@dataclass(frozen=True)
class ActuatorConfig:
    """One actuator input.

    Attributes
    ----------
    kind : str
        "generalized" (u are generalized forces, B = I), "cable", "chamber", "tendon" or
        "joint" (a motor on a joint with a degree of freedom).
    offset : tuple of 3 floats
        Cable/chamber location in the cross-section, body frame (m); x = 0, non-zero.
        (0, 0, 0) for generalized.
    until : float
        Arc length up to which the cable/chamber runs (m), 0 < until <= length.
    area : float
        Chamber cross-section area (m^2), > 0 for chambers, 0 otherwise.
    min, max : float
        Bounds of the input (N for cables, Pa for chambers, N or N·m for generalized
        forces; ±inf for none), used by inverse statics, the workspace and the OCP.
        ``None`` takes the default: cables [0, inf), the others (-inf, inf).
    routing : tuple of (X, d_y, d_z)
        A cable's offset along the rod (issue 25): points from X = 0 to X = until, the
        offset (0, d_y, d_z) linear between them; () for a constant ``offset``.
    via : tuple of :class:`~pcs_sym.config_tendons.ViaPointConfig`
        A tendon's guides, the last its anchor (≥ 2; straight between them); () otherwise.
        A tendon's ``until`` is the rod length (set by :class:`RobotConfig`).
    rod : str
        The rod a cable or chamber (constant offset) runs along, from its start: ``"rod"``
        (the ``[rod]``) or a rod body's name (``until`` is then on that rod).
    joint : str
        A joint motor's joint, named by its child body (:mod:`pcs_sym.config_motors`);
        "" otherwise. Its ``until`` is the rod length (set by :class:`RobotConfig`).
    """

    kind: str
    offset: tuple[float, float, float]
    until: float
    area: float = 0.0
    min: float | None = None
    max: float | None = None
    routing: Any = ()
    via: Any = ()
    rod: str = "rod"
    joint: str = ""

    def __post_init__(self) -> None:
        fields = _actuator_fields(
            self.kind, self.offset, self.until, self.area, "actuator", self.min, self.max
        )
        _set(self, **fields, rod=_name(self.rod, "actuator.rod"))
        if self.rod != "rod" and self.kind not in ("cable", "chamber"):
            raise ConfigError(
                f"actuator.rod: only a cable or chamber runs along a rod body (expected "
                f'"rod" for a {self.kind}; a tendon names its rod in each via point), '
                f"got {self.rod!r}"
            )
        if self.routing:
            routing = _routing(self.routing, "actuator.routing")
            if self.kind != "cable" or routing[-1][0] != self.until:
                raise ConfigError(
                    f"actuator.routing: expected a cable whose routing ends at until "
                    f"({self.until!r} m), got a {self.kind} ending at {routing[-1][0]!r} m"
                )
            _set(self, routing=routing)
        via = _as_list(self.via)
        if via is None or any(not isinstance(p, ViaPointConfig) for p in via):
            raise _fail("actuator.via", "a sequence of ViaPointConfig", self.via)
        if (self.kind == "tendon") != bool(via):
            raise ConfigError(
                f"actuator.via: expected via points for a tendon and only for a tendon, "
                f"got {len(via)} for a {self.kind}"
            )
        _set(self, via=tuple(via))
        if (self.kind == "joint") != (self.joint != ""):
            raise ConfigError(
                f"actuator.joint: expected the child body of the joint for a joint motor and "
                f'only for it, got {self.joint!r} for a "{self.kind}" actuator'
            )
        if self.joint:
            _set(self, joint=_name(self.joint, "actuator.joint"))
            if self.rod != "rod":
                raise ConfigError(f"actuator.rod: not used by a joint motor, got {self.rod!r}")

    @property
    def bounds(self) -> tuple[float, float]:
        """(min, max) of this actuator's input(s)."""
        assert self.min is not None and self.max is not None  # set in __post_init__
        return float(self.min), float(self.max)


@dataclass(frozen=True)
class ObstacleConfig:
    """A rigid obstacle in the world frame that the rod's surface touches.

    Attributes
    ----------
    kind : str
        "plane" (``point``, unit ``normal`` pointing to the free side), "sphere"
        (``center``, ``radius``) or "capsule" (segment ``a``–``b``, ``radius``).
    friction : float
        Coulomb coefficient μ ≥ 0 (regularized; 0: frictionless).
    stiffness : float or None
        Penalty stiffness k per unit length of rod (N/m²; the tip's end cap counts as a
        length of its half-thickness); None: F / (0.005 t²) along the rod
        (:func:`pcs_sym.contact.default_stiffness`, penetration ≤ 1 % of the local
        half-thickness t).
    damping : float
        Hunt–Crossley coefficient c ≥ 0 (s/m): f_n = k s(δ) max(0, 1 + c δ̇).
    smoothing : float
        ε of the C¹ penalty, as a fraction of the local half-thickness (0 < ε ≤ 1).
    """

    kind: str
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    a: tuple[float, float, float] = (0.0, 0.0, 0.0)
    b: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    friction: float = 0.0
    stiffness: float | None = None
    damping: float = 1.0
    smoothing: float = 1e-3

    def __post_init__(self) -> None:
        path = "obstacle"
        kind = _choice(self.kind, f"{path}.kind", OBSTACLE_KINDS)
        values: dict[str, Any] = {"kind": kind}
        for key in ("point", "normal", "center", "a", "b"):
            values[key] = _vector3(getattr(self, key), f"{path}.{key}", "m")
        if kind == "plane":
            nrm = math.sqrt(sum(c * c for c in values["normal"]))
            if nrm == 0.0:
                raise _fail(f"{path}.normal", "a non-zero vector", self.normal)
            values["normal"] = tuple(c / nrm + 0.0 for c in values["normal"])
            values["radius"] = _number(self.radius, f"{path}.radius")
        else:
            values["radius"] = _positive(self.radius, f"{path}.radius", "m")
        if kind == "capsule" and values["a"] == values["b"]:
            raise _fail(f"{path}.b", "a point different from a (use a sphere)", self.b)
        values["friction"] = _nonnegative(self.friction, f"{path}.friction", "μ")
        if self.stiffness is not None:
            values["stiffness"] = _positive(self.stiffness, f"{path}.stiffness", "N/m²")
        values["damping"] = _nonnegative(self.damping, f"{path}.damping", "s/m")
        eps = _positive(self.smoothing, f"{path}.smoothing", "fraction of the half-thickness")
        if eps > 1.0:
            raise _fail(
                f"{path}.smoothing", "a fraction of the half-thickness in (0, 1]", self.smoothing
            )
        values["smoothing"] = eps
        _set(self, **values)

    def to_dict(self) -> dict[str, Any]:
        """The TOML table of this obstacle (only the keys its kind uses)."""
        keys = {"plane": ("point", "normal"), "sphere": ("center", "radius")}.get(
            self.kind, ("a", "b", "radius")
        )
        entry: dict[str, Any] = {"kind": self.kind}
        for key in keys:
            value = getattr(self, key)
            entry[key] = list(value) if isinstance(value, tuple) else value
        entry.update(friction=self.friction, damping=self.damping, smoothing=self.smoothing)
        if self.stiffness is not None:
            entry["stiffness"] = self.stiffness
        return entry


def _obstacle_from_table(entry: Mapping[str, Any], path: str) -> ObstacleConfig:
    kind = _kind(entry, path, OBSTACLE_KINDS)
    _table(entry, path, _OBSTACLE_KEYS[kind])
    required = {"plane": ("point", "normal"), "sphere": ("center", "radius")}.get(
        kind, ("a", "b", "radius")
    )
    for key in required:
        if key not in entry:
            raise ConfigError(
                f"{path}.{key}: missing (a {kind} obstacle needs {', '.join(required)})"
            )
    try:
        return ObstacleConfig(**{k: v for k, v in entry.items()})
    except ConfigError as exc:  # re-anchor "obstacle.x" to this entry's path
        raise ConfigError(str(exc).replace("obstacle.", f"{path}.", 1)) from None


@dataclass(frozen=True)
class RobotConfig:
    """A complete robot: rod, base pose, environment, loads and actuators."""

    rod: RodConfig
    base: BaseConfig
    environment: EnvironmentConfig
    loads: tuple[LoadConfig, ...]
    actuators: tuple[ActuatorConfig, ...]
    name: str = "robot"
    obstacles: tuple[ObstacleConfig, ...] = ()
    #: rigid bodies (:class:`~pcs_sym.config_bodies.RigidBodyConfig`) and their fixed
    #: joints (:class:`~pcs_sym.config_bodies.JointConfig`), docs/bodies.md
    bodies: tuple[Any, ...] = ()
    joints: tuple[Any, ...] = ()
    #: closed chains (:class:`~pcs_sym.config_constraints.ConstraintConfig`), docs/constraints.md
    constraints: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        for key, cls in (
            ("rod", RodConfig),
            ("base", BaseConfig),
            ("environment", EnvironmentConfig),
        ):
            if not isinstance(getattr(self, key), cls):
                raise _fail(key, f"a {cls.__name__}", getattr(self, key))
        length = self.rod.length
        rod_length = {"rod": length} | {
            b.name: b.rod.length
            for b in self._items("bodies", (RigidBodyConfig, RodBodyConfig))
            if isinstance(b, RodBodyConfig)
        }
        loads = []
        for i, load in enumerate(self._items("loads", LoadConfig)):
            if load.rod not in rod_length:
                raise _fail(f"loads[{i}].rod", f"a rod ({', '.join(rod_length)})", load.rod)
            own = rod_length[load.rod]  # the arc lengths of the rod it acts on
            at = own if load.kind == "tip_wrench" else load.at
            at = _within_length(at, own, f"loads[{i}].at", "a number")
            loads.append(load if at == load.at else dataclasses.replace(load, at=at))
        actuators = []
        for i, act in enumerate(self._items("actuators", ActuatorConfig)):
            if act.rod not in rod_length:
                raise _fail(f"actuators[{i}].rod", f"a rod ({', '.join(rod_length)})", act.rod)
            # a tendon: its via points place it; a motor: its joint
            until = length if act.via or act.joint else act.until
            until = _within_length(until, rod_length[act.rod], f"actuators[{i}].until", "a number")
            if until != act.until:
                routing = _routing_until(act.routing, until) if act.routing else ()
                act = dataclasses.replace(act, until=until, routing=routing)
            actuators.append(act)
        obstacles = tuple(self._items("obstacles", ObstacleConfig))
        bodies = tuple(self._items("bodies", (RigidBodyConfig, RodBodyConfig)))
        rigid_names = [x.name for x in bodies if isinstance(x, RigidBodyConfig)]
        for i, act in enumerate(actuators):
            if act.via:  # a tendon's guides: on the rod and on bodies that exist
                check_via(act.via, rod_length, rigid_names, f"actuators[{i}].via")
        joints = tuple(self._items("joints", JointConfig))
        for i, act in enumerate(actuators):
            if act.joint:  # a motor drives a joint with a degree of freedom
                motor_joint(act.joint, joints, f"actuators[{i}].joint")
        for i, b in enumerate(bodies):
            if isinstance(b, RodBodyConfig) and not isinstance(b.rod, RodConfig):
                raise _fail(f"bodies[{i}].rod", "a RodConfig", b.rod)
        check_topology(bodies, joints)
        rods = {ROD_PARENT: self.rod} | {
            b.name: b.rod for b in bodies if isinstance(b, RodBodyConfig)
        }
        _set(self, bodies=bodies, joints=place_joints(joints, rods))
        constraints = tuple(self._items("constraints", ConstraintConfig))
        lengths = {name: float(r.length) for name, r in rods.items()}
        _set(self, constraints=check_constraints(constraints, tuple(rigid_names), lengths))
        _set(
            self,
            name=_name(self.name, "name"),
            loads=tuple(loads),
            actuators=tuple(actuators),
            obstacles=obstacles,
        )

    def _items(self, key: str, cls: type | tuple[type, ...]) -> list[Any]:
        classes = cls if isinstance(cls, tuple) else (cls,)
        what = " or ".join(c.__name__ for c in classes)
        items = _as_list(getattr(self, key))
        if items is None:
            raise _fail(key, f"a sequence of {what}", getattr(self, key))
        for i, item in enumerate(items):
            if not isinstance(item, classes):
                raise _fail(f"{key}[{i}]", f"a {what}", item)
        return items

    @property
    def rod_bodies(self) -> tuple[Any, ...]:
        """The rod bodies (:class:`~pcs_sym.config_bodies.RodBodyConfig`), in file order."""
        return tuple(b for b in self.bodies if isinstance(b, RodBodyConfig))

    def to_dict(self) -> dict[str, Any]:
        """Plain dict in the TOML schema; `config_from_dict(cfg.to_dict()) == cfg`.

        Returns
        -------
        dict
            Keys name, rod, base, environment, loads, actuators; vectors as lists.
        """
        rod, env = self.rod, self.environment
        loads = []
        for load in self.loads:
            entry: dict[str, Any] = {"kind": load.kind}
            if load.kind == "point_wrench":
                entry["at"] = load.at
            entry.update(force=list(load.force), moment=list(load.moment), frame=load.frame)
            if load.rod != "rod":  # only when given: configs without it keep their hash
                entry["rod"] = load.rod
            loads.append(entry)
        actuators = []
        for act in self.actuators:
            entry = {"kind": act.kind}
            if act.routing:  # issue 25: the points give the offset and the end
                entry["routing"] = [list(p) for p in act.routing]
            elif act.via:  # a tendon: its via points give it all
                entry["via"] = [p.to_dict() for p in act.via]
            elif act.joint:  # a motor: its joint
                entry["joint"] = act.joint
            elif act.kind != "generalized":
                entry["offset"] = list(act.offset)
            if not act.routing and not act.via and not act.joint:
                entry["until"] = act.until
            if act.kind == "chamber":
                entry["area"] = act.area
            if act.rod != "rod":  # only when given: configs without it keep their hash
                entry["rod"] = act.rod
            default = _actuator_bounds(act.kind, None, None, "actuator")
            if act.bounds != default:  # keeps the hash of bound-free configs
                entry["min"], entry["max"] = (
                    b if b is not None and math.isfinite(b) else None for b in act.bounds
                )
            actuators.append(entry)
        out: dict[str, Any] = {
            "name": self.name,
            "rod": rod_dict(rod),
            "base": {
                "rotation": [list(row) for row in self.base.rotation],
                "position": list(self.base.position),
            },
            "environment": {
                "gravity": list(env.gravity),
                "fluid_density": env.fluid_density,
                "drag_coefficient": env.drag_coefficient,
                "axial_drag_coefficient": env.axial_drag_coefficient,
                "added_mass": env.added_mass,
            },
            "loads": loads,
            "actuators": actuators,
            # only when present, so configs without obstacles keep their hash
            **({"obstacles": [ob.to_dict() for ob in self.obstacles]} if self.obstacles else {}),
        }
        if self.bodies:  # only when present, so configs without bodies keep their hash
            out["bodies"] = [
                {"name": b.name, "kind": "rod", **rod_dict(b.rod)}
                if isinstance(b, RodBodyConfig)
                else b.to_dict()
                for b in self.bodies
            ]
            out["joints"] = [jt.to_dict() for jt in self.joints]
        if self.constraints:  # only when present, so configs without them keep their hash
            out["constraints"] = [c.to_dict() for c in self.constraints]
        return out


def rod_dict(rod: RodConfig) -> dict[str, Any]:
    """A rod's keys in the TOML schema (the ``[rod]`` table, or a rod body's keys)."""
    out: dict[str, Any] = {
        "section_lengths": list(rod.section_lengths),
        "radius": rod.radius,
        "youngs_modulus": rod.youngs_modulus,
        "poisson_ratio": rod.poisson_ratio,
        "density": rod.density,
        "shear_viscosity": rod.shear_viscosity,
        "strain_modes": list(rod.strain_modes),
        "quadrature": rod.quadrature,
        "quadrature_points": rod.quadrature_points,
    }
    out.update(_shape_entries(rod))  # issue-12 keys, only when not default
    if rod.given_shear_modulus is not None:  # issue 25: G given instead of ν
        del out["poisson_ratio"]
        out["shear_modulus"] = rod.given_shear_modulus
    if rod.segments:
        del out["section_lengths"]
    elif rod.cross_section != "circle":  # never read; refused on input
        del out["radius"]
    return out


# ----------------------------------------------------------------------------- building


def _octopus_preset() -> RobotConfig:
    return RobotConfig(
        rod=RodConfig(
            section_lengths=(0.2, 0.2, 0.2, 0.2),
            radius=0.1,
            youngs_modulus=110e3,
            poisson_ratio=0.45,
            density=2000.0,
            shear_viscosity=3e3,
            strain_modes=STRAIN_NAMES,
            quadrature="gauss",
            quadrature_points=5,
        ),
        base=BaseConfig(
            rotation=((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
            position=(0.0, 0.0, 0.0),
        ),
        environment=EnvironmentConfig(
            gravity=(-9.81, 0.0, 0.0),
            fluid_density=0.0,
            drag_coefficient=0.82,
            axial_drag_coefficient=0.0,
            added_mass=False,
        ),
        loads=(
            LoadConfig(
                kind="tip_wrench",
                at=0.8,
                force=(0.0, 10.0, 0.0),
                moment=(0.0, 0.0, 0.0),
                frame="base",
            ),
        ),
        actuators=(ActuatorConfig(kind="generalized", offset=(0.0, 0.0, 0.0), until=0.8),),
        name="octopus_arm",
    )


_OCTOPUS = _octopus_preset()


def _shape_entries(rod: RodConfig) -> dict[str, Any]:
    """The issue-12 keys of ``to_dict`` (only the non-default ones keep old hashes)."""
    out = rod._shape_dict()
    if rod.segments:
        out["segments"] = [seg.to_dict() for seg in rod.segments]
    return out


def _segment_lengths(tbl: Mapping[str, Any], path: str) -> tuple[float, ...]:
    """A segment's section lengths from ``section_lengths`` or ``length`` and ``sections``."""
    if "section_lengths" in tbl:
        if "length" in tbl or "sections" in tbl:
            raise ConfigError(f"{path}: give section_lengths or length and sections, not both")
        return _section_lengths(tbl["section_lengths"], f"{path}.section_lengths")
    for key in ("length", "sections"):
        if key not in tbl:
            raise ConfigError(f"{path}.{key}: missing (a segment needs length and sections)")
    n = _integer(tbl["sections"], f"{path}.sections", 1)
    return (_positive(tbl["length"], f"{path}.length", "m") / n,) * n


def _shear_modulus(values: dict[str, Any], tbl: Mapping[str, Any], path: str) -> None:
    """A table's ``shear_modulus`` G replaces ν (not both); its ``poisson_ratio`` drops an
    inherited G (a segment without either keeps the rod's G, its ν then from its own E)."""
    if "shear_modulus" in tbl and "poisson_ratio" in tbl:
        raise ConfigError(f"{path}: give shear_modulus or poisson_ratio, not both")
    if "shear_modulus" in tbl:
        values["given_shear_modulus"] = tbl["shear_modulus"]
    elif "poisson_ratio" in tbl:
        values["given_shear_modulus"] = None


def _with_segments(fields: dict[str, Any], value: Any, rod_table: Mapping[str, Any]) -> RodConfig:
    """The rod with its ``[[rod.segments]]`` (each starts from the rod-level values)."""
    clash = [k for k in ("length", "sections", "section_lengths") if k in rod_table]
    if clash:
        raise ConfigError(
            f"rod.{clash[0]}: not allowed together with rod.segments (each segment gives its "
            f"own length and sections)"
        )
    items = _array_of_tables(value, "rod.segments")
    if not items:
        raise _fail("rod.segments", "a non-empty array of tables", value)
    segments = []
    for j, entry in enumerate(items):
        path = f"rod.segments[{j}]"
        tbl = _table(entry, path, _SEGMENT_KEYS)
        values = _segment_defaults(fields)
        values.update({k: tbl[k] for k in _SEGMENT_ROD_KEYS if k in tbl})
        _shear_modulus(values, tbl, path)
        values["section_lengths"] = _segment_lengths(tbl, path)
        _refuse_unused_radius(tbl, values["cross_section"], path)
        segments.append(_segment(values, path))
    joined = tuple(x for seg in segments for x in seg.section_lengths)
    merged: dict[str, Any] = {**fields, "section_lengths": joined, "segments": tuple(segments)}
    return RodConfig(**merged)


def _rod_from_table(table: Any, base: RodConfig, path: str = "rod") -> RodConfig:
    """A rod from its table (``[rod]``, or a rod body's keys), missing keys from ``base``."""
    tbl = _table(table, path, _ROD_KEYS)
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(RodConfig)}
    sections = (
        _integer(tbl["sections"], f"{path}.sections", 1, maximum=MAX_SECTIONS)
        if "sections" in tbl
        else None
    )
    length = _positive(tbl["length"], f"{path}.length", "m") if "length" in tbl else None
    if "section_lengths" in tbl:
        lengths = _section_lengths(tbl["section_lengths"], f"{path}.section_lengths")
        total = math.fsum(lengths)
        if sections is not None and sections != len(lengths):
            raise ConfigError(
                f"{path}.sections: expected {len(lengths)} (the number of section_lengths), "
                f"got {sections}"
            )
        if length is not None and abs(length - total) > _LENGTH_RTOL * total:
            raise ConfigError(
                f"{path}.length: expected the sum of section_lengths ({total!r} m), got {length!r}"
            )
        fields["section_lengths"] = lengths
    elif sections is not None or length is not None:
        n = base.sections if sections is None else sections
        total = base.length if length is None else length
        fields["section_lengths"] = (total / n,) * n
    fields["segments"] = ()
    for key in _ROD_KEYS:
        if key in tbl and key in fields and key != "section_lengths":
            fields[key] = tbl[key]
    _shear_modulus(fields, tbl, path)
    if "radius" in tbl and _as_list(tbl["radius"]) is not None:
        r0, r1 = _taper(tbl["radius"], f"{path}.radius", "m")
        fields["radius"], fields["radius_tip"] = r0, (None if r1 == r0 else r1)
    elif "radius" in tbl:
        fields["radius_tip"] = None
    segments = tbl.get("segments")
    if segments is not None:
        return _with_segments(fields, segments, tbl)
    _refuse_unused_radius(tbl, fields["cross_section"], path)
    return RodConfig(**fields)


def _refuse_unused_radius(tbl: Mapping[str, Any], cross_section: Any, path: str) -> None:
    """A ``radius`` given for a rectangle or ellipse, which never read it: ConfigError."""
    takes = {"rectangle": "width and height", "ellipse": "semi_axes"}.get(str(cross_section))
    if "radius" in tbl and takes is not None:
        raise ConfigError(
            f"{path}.radius: not used by a {cross_section} cross section (it takes {takes}); "
            "remove it"
        )


def _fields_from_table(
    table: Any, path: str, keys: Sequence[str], base: Any, cls: type
) -> dict[str, Any]:
    tbl = _table(table, path, keys)
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(cls)}
    fields.update({k: tbl[k] for k in keys if k in tbl})
    return fields


def _load_from_table(entry: Mapping[str, Any], path: str, length: float) -> LoadConfig:
    kind = _kind(entry, path, LOAD_KINDS)
    if kind == "tip_wrench" and "at" in entry:
        raise ConfigError(f"{path}.at: not allowed for a tip_wrench (it always acts at the tip)")
    _table(entry, path, _LOAD_KEYS[kind])
    rod = _name(entry.get("rod", "rod"), f"{path}.rod")
    if kind == "point_wrench":
        if "at" not in entry:
            raise ConfigError(f"{path}.at: missing (a point_wrench needs at, m along the rod)")
        at = _number(entry["at"], f"{path}.at", "a number (m along the rod)")
        if rod == "rod":  # on a rod body: checked with the bodies (RobotConfig)
            at = _within_length(at, length, f"{path}.at", "a number")
    else:
        at = length
    zero = (0.0, 0.0, 0.0)
    fields = _load_fields(
        kind,
        at,
        entry.get("force", zero),
        entry.get("moment", zero),
        entry.get("frame", "base"),
        path,
    )
    return LoadConfig(**fields, rod=rod)


def _routing(value: Any, path: str) -> tuple[tuple[float, float, float], ...]:
    """[[X, d_y, d_z], …]: ≥ 2 points, X from 0 strictly increasing, some offset non-zero."""
    expected = "an array of [X, d_y, d_z] points (m), X from 0 increasing"
    items = _as_list(value)
    if items is None or len(items) < 2:
        raise _fail(path, expected + ", at least 2 points", value)
    out = _number_rows(items, path, 3, "[X, d_y, d_z] (m)")
    X = [p[0] for p in out]
    if X[0] != 0.0 or any(b <= a for a, b in zip(X, X[1:], strict=False)):
        raise _fail(path, expected + " (the first X = 0)", value)
    if all(p[1] == 0.0 and p[2] == 0.0 for p in out):
        raise _fail(path, "a non-zero offset at some point", value)
    return tuple((p[0], p[1], p[2]) for p in out)


def _routed_cable(entry: Mapping[str, Any], path: str, length: float) -> ActuatorConfig:
    """A cable given by ``routing`` (its end is the last point; no offset, no until)."""
    for key in ("offset", "until"):
        if key in entry:
            raise ConfigError(f"{path}.{key}: not used with routing (the points give it)")
    routing = _routing(entry["routing"], f"{path}.routing")
    rod = _name(entry.get("rod", "rod"), f"{path}.rod")
    until = routing[-1][0]
    if rod == "rod":  # on a rod body: checked with the bodies (RobotConfig)
        until = _within_length(until, length, f"{path}.routing[-1][0]", "an end X")
    routing = _routing_until(routing, until)
    first = next(p for p in routing if p[1] != 0.0 or p[2] != 0.0)
    fields = _actuator_fields(
        "cable", (0.0, first[1], first[2]), until, 0.0, path, entry.get("min"), entry.get("max")
    )
    return ActuatorConfig(**fields, routing=routing, rod=rod)


def _routing_until(routing: Any, until: float) -> Any:
    """``routing`` with its last X set to ``until`` (a round-off clamp to the rod's tip)."""
    if until == routing[-1][0]:
        return routing
    return (*routing[:-1], (until, routing[-1][1], routing[-1][2]))


def _tendon(entry: Mapping[str, Any], path: str, length: float) -> ActuatorConfig:
    """A tendon through the guides ``via`` (its until is the rod length, unused)."""
    if "via" not in entry:
        raise ConfigError(f"{path}.via: missing (a tendon needs at least 2 via points)")
    via = via_points(entry["via"], f"{path}.via", length)
    fields = _actuator_fields(
        "tendon", (0.0, 0.0, 0.0), length, 0.0, path, entry.get("min"), entry.get("max")
    )
    return ActuatorConfig(**fields, via=via)


def _joint_motor(entry: Mapping[str, Any], path: str, length: float) -> ActuatorConfig:
    """A motor on the joint whose child is ``joint`` (checked with the joints, RobotConfig)."""
    if "joint" not in entry:
        raise ConfigError(f"{path}.joint: missing (a joint motor names its joint's child body)")
    fields = _actuator_fields(
        "joint", (0.0, 0.0, 0.0), length, 0.0, path, entry.get("min"), entry.get("max")
    )
    return ActuatorConfig(**fields, joint=_name(entry["joint"], f"{path}.joint"))


def _actuator_from_table(entry: Mapping[str, Any], path: str, length: float) -> ActuatorConfig:
    kind = _kind(entry, path, ACTUATOR_KINDS)
    if kind == "joint":
        _table(entry, path, _ACTUATOR_KEYS[kind])
        return _joint_motor(entry, path, length)
    if kind == "tendon":
        _table(entry, path, _ACTUATOR_KEYS[kind])
        return _tendon(entry, path, length)
    if kind == "cable" and "routing" in entry:
        _table(entry, path, _ACTUATOR_KEYS[kind])
        return _routed_cable(entry, path, length)
    for key in ("offset", "area"):
        if key in entry and key not in _ACTUATOR_KEYS[kind]:
            raise ConfigError(f"{path}.{key}: not used by a {kind} actuator")
    _table(entry, path, _ACTUATOR_KEYS[kind])
    if kind != "generalized" and "offset" not in entry:
        raise ConfigError(
            f"{path}.offset: missing (a {kind} actuator needs a non-zero offset with x = 0, m)"
        )
    if kind == "chamber" and "area" not in entry:
        raise ConfigError(f"{path}.area: missing (a chamber actuator needs a positive area, m^2)")
    rod = _name(entry.get("rod", "rod"), f"{path}.rod")
    until = length
    if rod != "rod" and "until" not in entry:
        raise ConfigError(f"{path}.until: missing (a {kind} on a rod body needs until, m on it)")
    if "until" in entry:
        value = _number(entry["until"], f"{path}.until", "a number (m along the rod)")
        if rod == "rod":  # on a rod body: checked with the bodies (RobotConfig)
            value = _within_length(value, length, f"{path}.until", "a number")
        until = value
    fields = _actuator_fields(
        kind,
        entry.get("offset", (0.0, 0.0, 0.0)),
        until,
        entry.get("area", 0.0),
        path,
        entry.get("min"),
        entry.get("max"),
    )
    return ActuatorConfig(**fields, rod=rod)


def config_from_dict(data: Mapping[str, Any], *, base: RobotConfig | None = None) -> RobotConfig:
    """Build and validate a configuration from a dict in the TOML schema.

    Parameters
    ----------
    data : Mapping
        Tables ``rod``, ``base``, ``environment``, arrays of tables ``loads``,
        ``actuators`` and an optional ``name``; every key is optional.
    base : RobotConfig, optional
        Where missing keys come from (default: the octopus arm). A given ``loads`` or
        ``actuators`` list replaces the base's list entirely.

    Returns
    -------
    RobotConfig

    Raises
    ------
    ConfigError
        On unknown keys, wrong types or shapes, or non-physical values.
    """
    ref = _OCTOPUS if base is None else base
    if not isinstance(ref, RobotConfig):
        raise TypeError(f"base must be a RobotConfig, got {type(ref).__name__}")
    if not isinstance(data, Mapping):
        raise _fail("config", "a table", data)
    _table(data, "", _TOP_KEYS)

    rod = _rod_from_table(data.get("rod", {}), ref.rod)
    length = rod.length
    base_cfg = BaseConfig(
        **_fields_from_table(data.get("base", {}), "base", _BASE_KEYS, ref.base, BaseConfig)
    )
    env = EnvironmentConfig(
        **_fields_from_table(
            data.get("environment", {}),
            "environment",
            _ENV_KEYS,
            ref.environment,
            EnvironmentConfig,
        )
    )

    if "loads" in data:
        loads = tuple(
            _load_from_table(entry, f"loads[{i}]", length)
            for i, entry in enumerate(_array_of_tables(data["loads"], "loads"))
        )
    else:
        loads = ref.loads  # tip wrenches follow the new tip in RobotConfig
    if "actuators" in data:
        actuators = tuple(
            _actuator_from_table(entry, f"actuators[{i}]", length)
            for i, entry in enumerate(_array_of_tables(data["actuators"], "actuators"))
        )
    else:
        # An inherited actuator that ran to the old tip runs to the new tip.
        old = ref.rod.length
        actuators = tuple(
            dataclasses.replace(a, until=length)
            if abs(a.until - old) <= _LENGTH_RTOL * old and a.until != length and not a.routing
            else a
            for a in ref.actuators
        )
    if "obstacles" in data:
        obstacles = tuple(
            _obstacle_from_table(entry, f"obstacles[{i}]")
            for i, entry in enumerate(_array_of_tables(data["obstacles"], "obstacles"))
        )
    else:
        obstacles = ref.obstacles
    if any(key in data for key in ("bodies", "joints")):
        bodies, joints = bodies_from_tables(
            data, lambda tbl, path: _rod_from_table(tbl, rod, path), _ROD_KEYS
        )
    else:
        bodies, joints = ref.bodies, ref.joints
    constraints = constraints_from_tables(data) if "constraints" in data else ref.constraints
    name = _name(data["name"], "name") if "name" in data else ref.name
    return RobotConfig(
        rod=rod,
        base=base_cfg,
        environment=env,
        loads=loads,
        actuators=actuators,
        name=name,
        obstacles=obstacles,
        bodies=bodies,
        joints=joints,
        constraints=constraints,
    )


def octopus_arm(**sections: Any) -> RobotConfig:
    """The octopus arm of Molu, Chen and Sedal, with optional overrides.

    Parameters
    ----------
    **sections
        Same keys as the TOML tables, e.g. ``rod={"sections": 2, "strain_modes": "planar"}``,
        ``environment={"gravity": [0, 0, 0]}``, ``loads=[]``, ``name="arm"``.

    Returns
    -------
    RobotConfig
        4 sections of 0.2 m, r = 0.1 m, E = 110 kPa, nu = 0.45, rho = 2000 kg/m^3,
        mu = 3 kPa s, all six strain modes, 5 Gauss points, 10 N tip load along base +y.

    Examples
    --------
    >>> import pcs_sym
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"})
    >>> cfg.rod.sections, cfg.rod.section_lengths, cfg.rod.strain_modes
    (2, (0.4, 0.4), ('kz', 'ex', 'ey'))
    >>> round(pcs_sym.octopus_arm().rod.mass, 2)  # 2000 kg/m^3 * pi (0.1 m)^2 * 0.8 m
    50.27
    """
    return config_from_dict(sections)


def load_config(path: str | os.PathLike[str]) -> RobotConfig:
    """Read and validate a TOML configuration file.

    Parameters
    ----------
    path : str or PathLike
        The TOML file; its ``name`` defaults to the file stem.

    Returns
    -------
    RobotConfig

    Raises
    ------
    ConfigError
        If the file cannot be read, is not valid TOML, or fails validation.

    Examples
    --------
    >>> import pathlib, tempfile, pcs_sym
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "arm2.toml"
    >>> _ = path.write_text('[rod]\\nsections = 2\\nlength = 0.4\\nstrain_modes = "planar"\\n')
    >>> cfg = pcs_sym.load_config(path)
    >>> cfg.name, cfg.rod.section_lengths, cfg.loads[0].at  # the tip load follows the tip
    ('arm2', (0.2, 0.2), 0.4)
    """
    if path is None or (isinstance(path, str) and not path.strip()):
        raise UsageError(f"path: expected the path of a TOML configuration file, got {path!r}")
    if not isinstance(path, (str, os.PathLike)):
        raise UsageError(
            f"path: expected the path of a TOML configuration file, got {type(path).__name__}"
        )
    file = Path(path)
    data = read_toml(file, "configuration file", ConfigError)
    if "name" not in data:
        data["name"] = file.stem
    return config_from_dict(data)


def read_toml(file: Path, what: str, error: type[Exception] = ConfigError) -> dict[str, Any]:
    """The table of a TOML file; a missing, unreadable or invalid file is one line of ``error``."""
    try:
        with file.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise error(f"{file}: {what} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{file}: invalid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{file}: invalid TOML (not UTF-8): {exc}") from None
    except OSError as exc:
        raise error(f"{file}: cannot read {what}: {exc.strerror}") from None


def config_hash(cfg: RobotConfig) -> str:
    """Stable SHA-256 hex digest of the canonical JSON of ``cfg.to_dict()``.

    Parameters
    ----------
    cfg : RobotConfig

    Returns
    -------
    str
        64 hex characters; equal configurations give equal hashes.
    """
    text = json.dumps(cfg.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
