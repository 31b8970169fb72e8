"""The resolved model: every number the algorithms need, built once from a RobotConfig.

Pinocchio's split: :class:`Model` is immutable data (geometry, material, loads,
actuators, base, environment, the Θ layout); the algorithms of :mod:`pcs_sym.algorithms`
read it (and only it) and the SX/MX/numeric arguments they are given. Nothing below this
module reads :class:`~pcs_sym.config.RobotConfig`.

Data are stored per quadrature point from the start (abscissa X, weight w, section,
local abscissa s, the cross-section matrices 𝕄, 𝕄_f, Σ, Υ, the weight per length, the
drag coefficients, the rest strain ξ0 and the strain-basis values B), and per section
(length ℓ_i, start, the DoF slice of q). The cross-section matrices (docs/math.md):

    𝕄 = ρ diag(Ix, Iy, Iz, A, A, A),    𝕄_f = ρ_f diag(0, Iy, Iz, 0, A, A) (added mass),
    Σ = diag(G Ix, E Iy, E Iz, E A, G A, G A),    Υ = μ diag(Ix, 3Iy, 3Iz, 3A, A, A).

Θ (paper, Property 4), per section i (``s{i}.``): diag 𝕄_a = 𝕄 + 𝕄_f (6), diag Σ (6),
diag Υ (6), the buoyant weight per length w = (ρ − ρ_f) A; then C_d, C_ax.
:meth:`Model.parameters` turns a Θ (numbers or SX) into the per-section values the
algorithms use, so the same algorithms give the dynamics and, differentiated in Θ,
their regressor.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import geometry
from .bases import StrainBasis, mode_selection, strain_basis
from .config import STRAIN_NAMES, ObstacleConfig, RobotConfig, SegmentConfig
from .config_bodies import joint_part
from .contact import contact_points, default_stiffness
from .errors import ConfigError, UsageError
from .joint_limits import JointLimit

__all__ = [
    "XI0",
    "StrainLayout",
    "strain_layout",
    "ThetaLayout",
    "Parameters",
    "PointLoad",
    "Actuator",
    "RigidBody",
    "BODY_PARAMETERS",
    "Model",
    "resolve",
    "quadrature_rule",
    "cross_section_matrices",
]

#: Reference strain: straight, unstretched, along local x.
XI0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])


def _frozen_int(a: Any) -> np.ndarray:
    out = np.array(a, dtype=int)
    out.setflags(write=False)
    return out


def _frozen(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class StrainLayout:
    """Where each strain coordinate sits in q: sections × selected modes × basis functions.

    ``basis`` is the section's :class:`~pcs_sym.bases.StrainBasis` (the same in every
    section), ``modes`` the selected strain components (indices into ξ, 0 = kx … 5 = ez),
    ``B[i]`` their 6 × m selection of columns of I6, ``slices[i]`` the slice of q holding
    q_i and ``names`` the coordinate names ("s1.kz", or "s1.kz.0", "s1.kz.1", …). Every
    user of q's layout (references, controllers' targets, plots, reports) asks
    :meth:`index` or :meth:`columns`, never does index arithmetic of its own.
    """

    B: tuple[np.ndarray, ...]
    slices: tuple[slice, ...]
    names: tuple[str, ...]
    basis: StrainBasis
    modes: tuple[int, ...]
    #: per section, its modes where they differ (joints with one mode); empty: ``modes``
    section_modes: tuple[tuple[int, ...], ...] = ()

    def modes_of(self, section: int) -> tuple[int, ...]:
        """The strain modes of ``section``."""
        return self.section_modes[section] if self.section_modes else self.modes

    @property
    def kind(self) -> str:
        return self.basis.kind

    @property
    def degree(self) -> int:
        return self.basis.degree

    @property
    def polynomial(self) -> StrainBasis:
        """The basis Φ(s) of every section (:mod:`pcs_sym.bases`)."""
        return self.basis

    @property
    def variable(self) -> bool:
        """A variable-strain (GVS) basis: strain not constant on a section."""
        return self.basis.variable

    @property
    def n(self) -> int:
        return self.slices[-1].stop if self.slices else 0

    @property
    def sections(self) -> int:
        return len(self.slices)

    def _mode_position(self, mode: int | str, section: int | None = None) -> int:
        modes = self.modes if section is None else self.modes_of(section)
        j = STRAIN_NAMES.index(mode) if isinstance(mode, str) else int(mode)
        if j not in modes:
            have = ", ".join(STRAIN_NAMES[m] for m in modes)
            raise UsageError(
                f"strain mode: expected one of the model's modes ({have}), got "
                f"{STRAIN_NAMES[j] if 0 <= j < 6 else mode!r}"
            )
        return modes.index(j)

    def index(self, section: int, mode: int | str, k: int = 0) -> int:
        """Position in q of coefficient k of strain ``mode`` ("ey" or 4) in ``section``."""
        if not 0 <= section < self.sections:
            raise UsageError(f"section: expected 0..{self.sections - 1}, got {section}")
        if self.section_modes and self.section_modes[section] != self.modes:
            return self.slices[section].start + self._mode_position(mode, section)
        return self.slices[section].start + self.basis.index(self._mode_position(mode), k)

    def columns(self, mode: int | str, k: int = 0) -> list[int]:
        """:meth:`index` of ``mode``, coefficient k, in every section with the rod's modes
        (base to tip; a joint's section has its own)."""
        return [
            self.index(i, mode, k) for i in range(self.sections) if self.modes_of(i) == self.modes
        ]

    @property
    def coordinate_modes(self) -> tuple[str, ...]:
        """The strain mode ("kz", "ey", …) of each coordinate of q, in q order."""
        out = [""] * self.n
        for i in range(self.sections):
            if self.modes_of(i) != self.modes:
                for j in self.modes_of(i):
                    out[self.index(i, j)] = STRAIN_NAMES[j]
                continue
            for j in self.modes:
                for k in range(self.basis.size):
                    out[self.index(i, j, k)] = STRAIN_NAMES[j]
        return tuple(out)

    def section_means(self, q: Any, mode: int | str) -> np.ndarray:
        """The section-mean deviation of strain ``mode``, ∫₀¹ φ ds · q_{i,mode}, of q (…, n):
        an array (…, sections); the coordinate itself for PCS."""
        q = np.asarray(q, dtype=float)
        w = self.basis.means
        cols = [
            sum(w[k] * q[..., self.index(i, mode, k)] for k in range(self.basis.size))
            for i in range(self.sections)
        ]
        return np.stack(cols, axis=-1)

    def constant_strain(self, mode: int | str, value: float) -> np.ndarray:
        """q (length n) whose strain ``mode`` equals ``value`` along the whole rod."""
        q = np.zeros(self.n)
        c = self.basis.constant(value)
        for i in range(self.sections):
            for k, ck in enumerate(c):
                q[self.index(i, mode, k)] = ck
        return q


def strain_layout(
    modes: tuple[int, ...],
    sections: int,
    basis: StrainBasis,
    joints: dict[int, tuple[str, tuple[int, ...]]] | None = None,
) -> StrainLayout:
    """The same strain modes (indices into ξ) and basis in every section, in canonical order.

    A basis of degree p gives each mode p + 1 coordinates, mode-major ("s1.kz.0",
    "s1.kz.1", …; docs/rods.md). ``joints``: section → (name, modes) of the joints' sections,
    one coordinate per mode ("joint:<child>.kz": a turn, ".ez": a slide, ".kx", ".ky",
    ".kz": a spherical joint's rotation vector).
    """
    idx = list(modes)
    B_i = mode_selection(idx)
    B_i.setflags(write=False)
    local = basis.names([STRAIN_NAMES[j] for j in idx])
    d = basis.dof(len(idx))
    if not joints:
        names = tuple(f"s{i + 1}.{name}" for i in range(sections) for name in local)
        slices = tuple(slice(i * d, (i + 1) * d) for i in range(sections))
        return StrainLayout(tuple(B_i for _ in range(sections)), slices, names, basis, tuple(idx))
    Bs: list[np.ndarray] = []
    sl: list[slice] = []
    nm: list[str] = []
    per: list[tuple[int, ...]] = []
    start = 0
    for i in range(sections):
        if i in joints:
            name, jmodes = joints[i]
            B_j = mode_selection(list(jmodes))
            B_j.setflags(write=False)
            Bs.append(B_j)
            sl.append(slice(start, start + len(jmodes)))
            nm += [f"{name}.{STRAIN_NAMES[j]}" for j in jmodes]
            per.append(tuple(jmodes))
            start += len(jmodes)
            continue
        Bs.append(B_i)
        sl.append(slice(start, start + d))
        nm += [f"s{i + 1}.{name}" for name in local]
        per.append(tuple(idx))
        start += d
    return StrainLayout(tuple(Bs), tuple(sl), tuple(nm), basis, tuple(idx), tuple(per))


def quadrature_rule(kind: str, points: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes in [0, 1] and weights summing to 1 for one section.

    ``gauss``: Gauss–Legendre; ``uniform``: the trapezoid rule on ``points``
    equally spaced nodes including both ends (the paper's microsolids).
    """
    if kind == "gauss":
        x, w = np.polynomial.legendre.leggauss(points)
        return 0.5 * (x + 1.0), 0.5 * w
    if kind == "uniform":
        x = np.linspace(0.0, 1.0, points)
        w = np.full(points, 1.0 / (points - 1))
        w[[0, -1]] *= 0.5
        return x, w
    raise ValueError(f"quadrature: expected 'gauss' or 'uniform', got {kind!r}")


def cross_section_matrices(cfg: RobotConfig) -> dict[str, np.ndarray]:
    """𝕄 (screw inertia per length), 𝕄_f (added mass), Σ (stiffness), Υ (viscosity).

    𝕄 = ρ diag(Ix, Iy, Iz, A, A, A); Σ = diag(G Ix, E Iy, E Iz, E A, G A, G A);
    Υ = μ diag(Ix, 3Iy, 3Iz, 3A, A, A) (docs/math.md); 𝕄_f = ρ_f diag(0, Iy, Iz, 0, A, A)
    (potential-flow added mass of a cylinder moving sideways, coefficient 1),
    zero unless ``environment.added_mass``.
    """
    rod, env = cfg.rod, cfg.environment
    A, Ix, Iy, Iz = rod.area, rod.Ix, rod.Iy, rod.Iz
    E, G, mu = rod.youngs_modulus, rod.shear_modulus, rod.shear_viscosity
    inertia = rod.density * np.diag([Ix, Iy, Iz, A, A, A])
    added = np.zeros((6, 6))
    if env.added_mass:
        added = env.fluid_density * np.diag([0.0, Iy, Iz, 0.0, A, A])
    stiffness = np.diag([G * Ix, E * Iy, E * Iz, E * A, G * A, G * A])
    viscosity = mu * np.diag([Ix, 3 * Iy, 3 * Iz, 3 * A, A, A])
    return {"inertia": inertia, "added": added, "stiffness": stiffness, "viscosity": viscosity}


_INERTIA_NAMES = ("rho_Ix", "rho_Iy", "rho_Iz", "rho_A_x", "rho_A_y", "rho_A_z")
_STIFFNESS_NAMES = ("G_Ix", "E_Iy", "E_Iz", "E_A", "G_A_y", "G_A_z")
_VISCOSITY_NAMES = ("mu_Ix", "mu_3Iy", "mu_3Iz", "mu_3A", "mu_A_y", "mu_A_z")

#: Θ blocks of one section, in order, with their sizes.
THETA_BLOCKS = (("inertia", 6), ("stiffness", 6), ("viscosity", 6), ("weight", 1))
#: Parameter kinds of Θ per section (docs/math.md).
THETA_KINDS = tuple(name for name, _ in THETA_BLOCKS)


@dataclass(frozen=True)
class Parameters:
    """Θ split into the per-section values the algorithms use (numbers or SX entries).

    ``inertia[i]`` diag 𝕄_a (6), ``stiffness[i]`` diag Σ (6), ``viscosity[i]`` diag Υ
    (6), ``weight[i]`` w (1) of section i; ``C_d``, ``C_ax`` the drag coefficients and
    ``drag[i]`` = (ρ_f r C_d, ρ_f π r C_ax) at each of the section's points (2 × P), the
    per-length constants c, c_ax of 𝒟(η).
    """

    inertia: tuple[Any, ...]
    stiffness: tuple[Any, ...]
    viscosity: tuple[Any, ...]
    weight: tuple[Any, ...]
    C_d: Any
    C_ax: Any
    drag: tuple[Any, ...]
    #: per rigid body, its ten inertial parameters (:data:`BODY_PARAMETERS`)
    bodies: tuple[Any, ...] = ()


#: The ten inertial parameters of a rigid body in Θ (docs/bodies.md): mass, first moment
#: m c and the inertia about the body frame's origin (body axes), I_O = I_c + m (|c|² 1 − c cᵀ).
BODY_PARAMETERS = ("m", "mcx", "mcy", "mcz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")


@dataclass(frozen=True)
class ThetaLayout:
    """Names, nominal values and positions of the entries of Θ: the sections' blocks,
    C_d, C_ax, then :data:`BODY_PARAMETERS` of each rigid body (``bodies``: their names)."""

    names: tuple[str, ...]
    nominal: np.ndarray
    sections: int
    bodies: tuple[str, ...] = ()

    @property
    def per_section(self) -> int:
        """Entries of one section's block (6 + 6 + 6 + 1)."""
        return sum(size for _, size in THETA_BLOCKS)

    @property
    def size(self) -> int:
        return self.per_section * self.sections + 2 + len(BODY_PARAMETERS) * len(self.bodies)

    def body(self, k: int) -> slice:
        """Slice of Θ holding the ten inertial parameters of rigid body k."""
        start = self.per_section * self.sections + 2 + len(BODY_PARAMETERS) * k
        return slice(start, start + len(BODY_PARAMETERS))

    def block(self, kind: str, section: int) -> slice:
        """Slice of Θ holding ``kind`` (one of :data:`THETA_KINDS`) of ``section``."""
        start = self.per_section * section
        for name, size in THETA_BLOCKS:
            if name == kind:
                return slice(start, start + size)
            start += size
        raise KeyError(kind)

    @property
    def C_d(self) -> int:
        return self.per_section * self.sections

    @property
    def C_ax(self) -> int:
        return self.per_section * self.sections + 1


@dataclass(frozen=True)
class PointLoad:
    """A point wrench at abscissa X (section ``section``, local ``s``).

    ``body``: the body-frame (follower) wrench (m, f), or None for a dead load whose
    moment and force are ``moment_base``, ``force_base`` in the base frame.
    """

    X: float
    section: int
    s: float
    body: np.ndarray | None
    moment_base: np.ndarray | None
    force_base: np.ndarray | None


@dataclass(frozen=True)
class Actuator:
    """An actuator: ``kind`` (generalized, cable, chamber, tendon), body ``offset`` d,
    chamber ``area``, and ``spans[i]``, the length of section i it runs along (cable/chamber);
    ``routing`` (k × 3: X, d_y, d_z) for a cable whose offset varies along the rod; ``via``
    (k × 4: X, r) for a tendon, its guide k at r in the rod's frame at X (a body's point
    moved to its rod frame, r = g_XB p) and ``via_at`` its (section, local s) in the tree
    (section −1: a fixed guide, r in the base frame; empty: X on the ``[rod]``);
    ``joint``, a motor's joint section (kind "joint")."""

    kind: str
    offset: np.ndarray
    area: float
    spans: tuple[float, ...]
    routing: np.ndarray | None = None
    via: np.ndarray | None = None
    joint: int = -1
    via_at: tuple[tuple[int, float], ...] = ()


@dataclass(frozen=True)
class RigidBody:
    """A rigid body fixed to the rod at abscissa X (section ``section``, local ``s``).

    ``offset`` g_XB (4 × 4): the body frame in the rod's frame at X (its fixed joints from
    the rod, composed); ``parameters``: its nominal :data:`BODY_PARAMETERS` (body frame);
    ``shape``: the rendering shape (``kind`` sphere/box, centred at the centre of mass).
    """

    name: str
    X: float
    section: int
    s: float
    offset: np.ndarray
    parameters: np.ndarray
    shape: tuple[tuple[str, Any], ...] = ()

    @property
    def mass(self) -> float:
        return float(self.parameters[0])

    @property
    def com(self) -> np.ndarray:
        """The centre of mass in the body frame (m)."""
        return np.asarray(self.parameters[1:4]) / self.mass


def body_parameters(mass: float, com: Any, inertia_com: Any) -> np.ndarray:
    """The ten parameters (m, m c, I_O) of a body from its mass, com and I_c (body frame)."""
    c = np.asarray(com, dtype=float)
    I_O = np.asarray(inertia_com, dtype=float) + mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
    return _frozen(
        [mass, *(mass * c), I_O[0, 0], I_O[1, 1], I_O[2, 2], I_O[0, 1], I_O[0, 2], I_O[1, 2]]
    )


@dataclass(frozen=True)
class RodPart:
    """One rod of a tree of rods (docs/bodies.md): sections ``first`` … ``first + count − 1``
    of q, started at the end of section ``parent`` (−1: at the base) times ``offset``
    (4 × 4, g_PC: its start frame in the parent section's end frame, or in the base frame)."""

    name: str
    first: int
    count: int
    parent: int
    offset: np.ndarray

    @property
    def sections(self) -> range:
        return range(self.first, self.first + self.count)


@dataclass(frozen=True)
class JointSection:
    """A joint with a degree of freedom as one section of the tree (docs/bodies.md, joints):
    section ``section`` of unit length, massless, strain ξ = ξ* + B q (``modes``: (2,), a
    turn θ about its z axis; (5,), a slide d along it; (0, 1, 2), a spherical joint's
    rotation vector ψ; ξ* = ``rest`` e_k), started at the end of section ``parent`` (−1:
    the base) times ``offset`` (g_PJ R_a, its z axis the joint's ``axis``). Its stiffness
    and damping are that section's Σ_k, Υ_k in Θ."""

    name: str
    kind: str
    section: int
    modes: tuple[int, ...]
    parent: int
    offset: np.ndarray
    axis_frame: np.ndarray
    #: the joint's axis of this section (0; 1 for a universal joint's second axis)
    axis: int = 0
    #: the bounds of its coordinate with their penalty (:mod:`pcs_sym.joint_limits`)
    limit: JointLimit | None = None


@dataclass(frozen=True)
class Model:
    """Everything numeric the algorithms need (immutable; see the module docstring).

    Per section i: ``lengths[i]``, ``starts[i]``, ``basis.slices[i]`` (its DoF), the modes
    ``modes`` (the same in every section). Per quadrature point p (arrays of length
    ``points``): ``X``, ``w`` (weight, m), ``section``, ``s`` (local abscissa),
    ``inertia`` (𝕄, 6×6), ``added`` (𝕄_f), ``stiffness`` (Σ), ``viscosity`` (Υ),
    ``weight`` ((ρ − ρ_f) A, kg/m), ``drag_coefficients`` (C_d, C_ax),
    ``drag_scale`` (ρ_f d/2, ρ_f π d/2; d the mean projected width, 2r for a circle),
    ``rest_strain`` (ξ0), ``basis_values`` (B, 6×m), ``theta_profile`` (points × 7: the
    point's diag 𝕄_a and weight over the section's Θ entries, 1 on a uniform section).
    ``grams[i]`` (variable-strain bases only; 2 × 6 × d × d): ℓ_i ∫ (Σ_c(X)/Σ̄_c) Φ_cᵀ Φ_c ds
    and the same with Υ, so that K_i = Σ_c Θ_Σ,c G_c and V_i = Σ_c Θ_Υ,c G'_c.
    Per section: ``section_density`` ρ_i (the buoyancy 1 − ρ_f/ρ_i of N).
    The quadrature rule of one section is ``nodes``, ``weights`` (on [0, 1]).
    """

    name: str
    n: int
    n_u: int
    sections: int
    modes: tuple[int, ...]
    basis: StrainLayout
    lengths: np.ndarray
    starts: np.ndarray
    quadrature: str
    nodes: np.ndarray
    weights: np.ndarray
    X: np.ndarray
    w: np.ndarray
    section: np.ndarray
    s: np.ndarray
    inertia: np.ndarray
    added: np.ndarray
    stiffness: np.ndarray
    viscosity: np.ndarray
    weight: np.ndarray
    drag_coefficients: np.ndarray
    drag_scale: np.ndarray
    rest_strain: np.ndarray
    basis_values: np.ndarray
    theta_profile: np.ndarray
    grams: tuple[np.ndarray, ...]
    section_density: np.ndarray
    density: float
    fluid_density: float
    gravity: np.ndarray
    g_r: np.ndarray
    loads: tuple[PointLoad, ...]
    actuators: tuple[Actuator, ...]
    theta: ThetaLayout
    #: Rigid obstacles (world frame); the contact points X_k (quadrature points and the
    #: tip of every rod; X_k on the point's own rod, ``contact_where`` its (section, s)),
    #: their contact lengths w_k (m: quadrature weights, the tip's end cap added), cross
    #: sections and half-thicknesses (m); the penalty stiffness per unit length (N/m²),
    #: obstacles × points (docs/math.md eqs. (23)–(25)).
    obstacles: tuple[ObstacleConfig, ...] = ()
    contact_X: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_where: tuple[tuple[int, float], ...] = ()
    contact_sections: tuple[geometry.Section, ...] = ()
    contact_radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_stiffness: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    #: The moving rigid bodies' contact points (body, point in its frame, support distance h:
    #: a sphere's centre and radius, a box's corners and 0), their contact lengths t (m: the
    #: sphere's radius, half the box's smallest side) and stiffnesses (N/m, obstacles ×
    #: points: the rods' per-length k times t).
    contact_body_points: tuple[tuple[str, tuple[float, float, float], float], ...] = ()
    contact_body_length: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_body_stiffness: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    #: α of the Rayleigh damping α M(q) + β K (1/s); β K is in Υ (``viscosity``) already.
    rayleigh_alpha: float = 0.0
    #: rigid bodies on the rod by fixed joints (docs/bodies.md); no fluid acts on them
    bodies: tuple[RigidBody, ...] = ()
    #: rigid bodies fixed to the world (static: no DoF; drawn): ``offset`` is g_WB, the
    #: body frame in the world (section −1, X = s = 0)
    static_bodies: tuple[RigidBody, ...] = ()
    #: a tree of rods (docs/bodies.md): the ``[rod]`` first, then the rod bodies, each
    #: with its sections and where it starts; empty for the one ``[rod]``
    rods: tuple[RodPart, ...] = ()
    #: joints with a degree of freedom, each one section of the tree (after its parent)
    joints: tuple[JointSection, ...] = ()

    # ---------------------------------------------------------------- topology

    @property
    def is_tree(self) -> bool:
        """Several rods (rod bodies) or joints: the sections form a tree, not a chain."""
        return bool(self.rods) or bool(self.joints)

    def section_modes(self, i: int) -> tuple[int, ...]:
        """The strain modes of section i (the rod's, or a joint's one mode)."""
        for jt in self.joints:
            if i == jt.section:
                return jt.modes
        return self.modes

    def section_parent(self, i: int) -> int:
        """The section whose end section i starts at (−1: the base)."""
        for jt in self.joints:
            if i == jt.section:
                return jt.parent
        for rod in self.rods:
            if i == rod.first:
                return rod.parent
        return i - 1

    def section_offset(self, i: int) -> np.ndarray | None:
        """g_PC of section i's start frame in its parent's end frame (None: the identity)."""
        for jt in self.joints:
            if i == jt.section:
                return jt.offset
        for rod in self.rods:
            if i == rod.first and not np.array_equal(rod.offset, np.eye(4)):
                return rod.offset
        return None

    @property
    def rod_sections(self) -> int:
        """The sections of the ``[rod]`` (all sections unless a tree; the joints' and the
        rod bodies' sections come after them)."""
        return self.rods[0].count if self.rods else self.sections - len(self.joints)

    def refuse_tree(self, what: str) -> None:
        """ConfigError naming ``what`` if the model is a tree of rods or has joints with a
        degree of freedom (not tree-aware yet)."""
        if self.joints and not self.rods:
            raise ConfigError(
                f"joints: revolute, prismatic, universal and spherical joints are not supported by "
                f"{what} yet "
                f'(expected only kind = "fixed" joints)'
            )
        if self.rods:
            raise ConfigError(
                f"bodies: a tree of rods is not supported by {what} yet (expected no "
                f'[[bodies]] of kind "rod")'
            )

    # ---------------------------------------------------------------- Rayleigh

    def rayleigh_shift(self, ddq: Any, dq: Any) -> Any:
        """q̈ + α q̇: the RNEA at this acceleration adds Rayleigh's α M(q) q̇ to τ (also any
        x + α y; ``x`` itself when α = 0, so that undamped expressions stay as they were)."""
        return ddq if self.rayleigh_alpha == 0.0 else ddq + self.rayleigh_alpha * dq

    def rayleigh_damped(self, ddq: Any, dq: Any) -> Any:
        """q̈ − α q̇: fd with Rayleigh's α M q̇ (M⁻¹ α M q̇ = α q̇); ``ddq`` when α = 0."""
        return ddq if self.rayleigh_alpha == 0.0 else ddq - self.rayleigh_alpha * dq

    # ---------------------------------------------------------------- derived

    @property
    def length(self) -> float:
        """The length of the ``[rod]`` (the whole rod unless a tree)."""
        return float(self.lengths[: self.rod_sections].sum())

    @property
    def ends(self) -> np.ndarray:
        return self.starts + self.lengths

    @property
    def R_r(self) -> np.ndarray:
        """Base rotation (world from base)."""
        return self.g_r[:3, :3]

    @property
    def p_r(self) -> np.ndarray:
        return self.g_r[:3, 3]

    @property
    def gravity_base(self) -> np.ndarray:
        """The gravity vector in the base frame, R_rᵀ 𝒢 (linear part of Ad⁻¹_{g_r} 𝒢)."""
        return self.R_r.T @ self.gravity

    @property
    def drag_on(self) -> bool:
        return self.fluid_density > 0

    @property
    def buoyancy(self) -> float:
        """1 − ρ_f/ρ, the factor of N (the base section's density)."""
        return 1.0 - self.fluid_density / self.density

    @property
    def mass(self) -> float:
        """Σ w ρ A over the quadrature points (kg): the rod's mass by the model's quadrature
        (the ``[rod]``'s alone on a tree of rods)."""
        on_rod = self.section < self.rod_sections
        return float(np.sum(self.w[on_rod] * self.inertia[on_rod, 3, 3]))

    def section_buoyancy(self, i: int) -> float:
        """1 − ρ_f/ρ_i of section i."""
        return 1.0 - self.fluid_density / float(self.section_density[i])

    def section_rest(self, i: int) -> np.ndarray:
        """The rest strain ξ*_i of section i (constant on a section)."""
        return self.section_value(self.rest_strain, i)

    @property
    def uniform_rest(self) -> bool:
        """Every section straight and unstretched at rest (ξ* = ξ0)."""
        return bool(np.all(self.rest_strain == XI0))

    @property
    def points(self) -> int:
        return int(self.X.size)

    def section_points(self, i: int) -> np.ndarray:
        """Indices of the quadrature points of section i."""
        return np.flatnonzero(self.section == i)

    def section_value(self, per_point: np.ndarray, i: int) -> np.ndarray:
        """The value of per-point data on section i (constant on a section today)."""
        values = per_point[self.section_points(i)]
        if not np.all(values == values[0]):
            raise ValueError("the recursions need data constant on each section")
        return values[0]

    def locate(self, X: float) -> tuple[int, float]:
        """(section, local abscissa) of X ∈ [0, L] on the ``[rod]``; a boundary belongs to
        the section it ends."""
        ends = self.ends[: self.rod_sections]
        i = int(np.searchsorted(ends, X - 1e-12 * ends[-1], side="left"))
        i = min(i, self.rod_sections - 1)
        return i, float(X - self.starts[i])

    def parameters(self, theta: Any = None) -> Parameters:
        """Θ (default: nominal; numbers or an SX/MX vector) as per-section values."""
        th = self.theta
        theta = th.nominal if theta is None else theta
        N = self.sections
        C_d, C_ax = theta[th.C_d], theta[th.C_ax]
        drag: list[Any] = []
        for i in range(N):
            scale = self.drag_scale[self.section_points(i)]  # P × 2
            drag.append((scale[:, 0] * C_d, scale[:, 1] * C_ax))
        weight = [theta[th.block("weight", i)] for i in range(N)]
        if isinstance(theta, np.ndarray):
            weight = [float(np.asarray(x).reshape(-1)[0]) for x in weight]
            drag = [np.array(d, dtype=float) for d in drag]
        return Parameters(
            inertia=tuple(theta[th.block("inertia", i)] for i in range(N)),
            stiffness=tuple(theta[th.block("stiffness", i)] for i in range(N)),
            viscosity=tuple(theta[th.block("viscosity", i)] for i in range(N)),
            weight=tuple(weight),
            C_d=C_d,
            C_ax=C_ax,
            drag=tuple(drag),
            bodies=tuple(theta[th.body(k)] for k in range(len(self.bodies))),
        )


def _theta_layout(
    sections: int,
    inertia: list[np.ndarray],
    stiffness: list[np.ndarray],
    viscosity: list[np.ndarray],
    weight: list[float],
    drag: tuple[float, float],
    bodies: tuple[RigidBody, ...] = (),
) -> ThetaLayout:
    names: list[str] = []
    values: list[float] = []
    for i in range(sections):
        p = f"s{i + 1}."
        names += [p + k for k in _INERTIA_NAMES + _STIFFNESS_NAMES + _VISCOSITY_NAMES]
        names.append(p + "w")
        values += [*np.diag(inertia[i]), *np.diag(stiffness[i]), *np.diag(viscosity[i])]
        values.append(weight[i])
    names += ["C_d", "C_ax"]
    values += list(drag)
    for body in bodies:
        names += [f"{body.name}.{p}" for p in BODY_PARAMETERS]
        values += list(body.parameters)
    layout = ThetaLayout(
        tuple(names), _frozen(values), sections, tuple(body.name for body in bodies)
    )
    assert len(names) == layout.size
    return layout


#: Gauss points of the section means of Θ on a tapered section (exact to degree 15).
_MEAN_POINTS = 8


def _lerp(pair: Any, u: float) -> float:
    a, b = float(pair[0]), float(pair[1])
    return a if a == b else (1.0 - u) * a + u * b


def _shape(seg: SegmentConfig, u: float) -> geometry.Section:
    """The cross section of a segment at arc fraction u ∈ [0, 1] (linear taper)."""
    if seg.cross_section == "rectangle":
        assert seg.width is not None and seg.height is not None
        return geometry.Rectangle(width=_lerp(seg.width, u), height=_lerp(seg.height, u))
    if seg.cross_section == "ellipse":
        assert seg.semi_axes is not None
        (ay0, az0), (ay1, az1) = seg.semi_axes
        return geometry.Ellipse(_lerp((ay0, ay1), u), _lerp((az0, az1), u))
    return geometry.Circle(_lerp(seg.radius, u), _lerp(seg.inner_radius, u))


def _is_tapered(seg: SegmentConfig) -> bool:
    pairs: list[Any] = [seg.radius, seg.inner_radius, seg.width, seg.height]
    if seg.semi_axes is not None:
        pairs += [tuple(x) for x in zip(*seg.semi_axes, strict=True)]
    return any(p is not None and p[0] != p[1] for p in pairs)


def mean_width(section: geometry.Section) -> float:
    """The projected width averaged over flow directions in the (y, z) plane.

    2r for a circle (the drag width of every direction), 2(w + h)/π for a rectangle,
    perimeter/π for an ellipse (Cauchy's formula; periodic trapezoid rule, spectrally exact).
    """
    if isinstance(section, geometry.Circle):
        return 2.0 * section.radius
    if isinstance(section, geometry.Rectangle):
        return 2.0 * (section.width + section.height) / np.pi
    t = np.linspace(0.0, np.pi, 256, endpoint=False)
    return float(np.mean([section.drag_width((np.cos(a), np.sin(a))) for a in t]))


def _section_values(
    section: geometry.Section, seg: SegmentConfig, rho_f: float, added_mass: bool
) -> dict[str, Any]:
    mats: dict[str, Any] = geometry.section_matrices(
        section,
        density=seg.density,
        youngs_modulus=seg.youngs_modulus,
        poisson_ratio=seg.poisson_ratio,
        shear_viscosity=seg.shear_viscosity,
        shear_factor=seg.shear_factor,  # type: ignore[arg-type]
        fluid_density=rho_f,
        added_mass=added_mass,
    )
    half = 0.5 * mean_width(section) if not isinstance(section, geometry.Circle) else None
    r = section.radius if isinstance(section, geometry.Circle) else half
    assert r is not None
    mats["weight"] = (seg.density - rho_f) * section.area
    mats["drag_scale"] = np.array([rho_f * r, rho_f * np.pi * r])
    return mats


def _damped(values: dict[str, Any], damping: Any, beta: float) -> dict[str, Any]:
    """The section values with Υ + diag(d) + β Σ: the generalized damping d per unit length
    and Rayleigh's β K both add to the viscous diagonal (docs/math.md, generalized damping)."""
    if beta == 0.0 and not any(damping):
        return values
    out = dict(values)
    out["viscosity"] = values["viscosity"] + np.diag(np.asarray(damping, dtype=float))
    out["viscosity"] = out["viscosity"] + beta * values["stiffness"]
    return out


def _point_data(cfg: RobotConfig, lengths: np.ndarray, nodes: np.ndarray) -> dict[str, Any]:
    """Per-point 𝕄, 𝕄_f, Σ, Υ, weight, drag scale and rest strain; per-section Θ.

    Θ of a section holds the section means (Gauss, :data:`_MEAN_POINTS` points) of diag 𝕄_a,
    diag Σ, diag Υ and the weight, so K_i = ℓ_i B_iᵀ Σ̄_i B_i = ∫ B_iᵀ Σ(X) B_i dX exactly
    for a constant strain; the points carry their 𝕄_a and weight as the profile
    (value / Θ entry, 1 on a uniform section) that keeps the dynamics linear in Θ.
    """
    env = cfg.environment
    rho_f = float(env.fluid_density)
    keys = ("inertia", "added", "stiffness", "viscosity", "weight", "drag_scale")
    out: dict[str, list[Any]] = {k: [] for k in keys}
    out.update(rest_strain=[], profile=[], density=[])
    th: dict[str, list[Any]] = {"inertia": [], "stiffness": [], "viscosity": [], "weight": []}
    g_nodes, g_weights = quadrature_rule("gauss", _MEAN_POINTS)
    beta = float(cfg.rod.rayleigh[1])
    i = 0
    for seg in cfg.rod.segment_configs:
        tapered = _is_tapered(seg)
        base = _section_values(_shape(seg, 0.0), seg, rho_f, env.added_mass)
        L_seg, start = seg.length, 0.0
        for k, ell in enumerate(seg.section_lengths):
            ell = float(lengths[i])

            def at(
                x: float,
                seg: SegmentConfig = seg,
                start: float = start,
                L_seg: float = L_seg,
                k: int = k,
            ) -> dict[str, Any]:
                u = min(max((start + x) / L_seg, 0.0), 1.0)
                own = _section_values(_shape(seg, u), seg, rho_f, env.added_mass)
                return _damped(own, seg.damping[k], beta)

            uniform = _damped(base, seg.damping[k], beta)
            values = [at(ell * x) for x in nodes] if tapered else [uniform] * len(nodes)
            if tapered:
                means = [at(ell * x) for x in g_nodes]

                def mean(key: str, means: list[Any] = means) -> Any:
                    return sum(w * m[key] for w, m in zip(g_weights, means, strict=True))

                theta = {
                    "inertia": mean("inertia") + mean("added"),
                    "stiffness": mean("stiffness"),
                    "viscosity": mean("viscosity"),
                    "weight": float(mean("weight")),
                }
            else:
                theta = {
                    "inertia": uniform["inertia"] + uniform["added"],
                    "stiffness": uniform["stiffness"],
                    "viscosity": uniform["viscosity"],
                    "weight": float(uniform["weight"]),
                }
            for key in th:
                th[key].append(theta[key])
            ref = np.append(np.diag(theta["inertia"]), theta["weight"])
            for v in values:
                for key in keys:
                    out[key].append(v[key])
                own = np.append(np.diag(v["inertia"] + v["added"]), v["weight"])
                prof = np.ones(7)
                nz = ref != 0.0
                prof[nz] = own[nz] / ref[nz] if tapered else 1.0
                out["profile"].append(prof)
                out["rest_strain"].append(np.asarray(seg.rest_strain[k], dtype=float))
            out["density"].append(seg.density)
            start += ell
            i += 1
    result: dict[str, Any] = {k: np.array(v, dtype=float) for k, v in out.items()}
    result.update({f"theta_{k}": v for k, v in th.items()})
    return result


def _grams(
    cfg: RobotConfig, basis: StrainLayout, lengths: np.ndarray, pts: dict[str, Any]
) -> tuple[np.ndarray, ...]:
    """Per section, ℓ ∫₀¹ (Σ_c(X)/Σ̄_c) Φ_cᵀ Φ_c ds and the same with Υ (2 × 6 × d × d).

    Φ_c is row c of B Φ(s); Gauss with max(8, p + 3) points (exact for a polynomial section
    parameter of degree ≤ 4 times Φ_j Φ_k of degree 2p). Empty for the constant basis.
    """
    if not basis.variable:
        return ()
    poly = basis.polynomial
    modes = list(basis.modes)
    nodes, weights = quadrature_rule("gauss", max(8, basis.degree + 3))
    rho_f = float(cfg.environment.fluid_density)
    beta = float(cfg.rod.rayleigh[1])
    out = []
    i = 0
    for seg in cfg.rod.segment_configs:
        start = 0.0
        for sec in range(len(seg.section_lengths)):
            ell = float(lengths[i])
            ref = [np.diag(pts[f"theta_{k}"][i]) for k in ("stiffness", "viscosity")]
            G = np.zeros((2, 6, poly.dof(len(modes)), poly.dof(len(modes))))
            for x, w in zip(nodes, weights, strict=True):
                u = min(max((start + ell * x) / seg.length, 0.0), 1.0)
                v = _damped(
                    _section_values(_shape(seg, u), seg, rho_f, False), seg.damping[sec], beta
                )
                BPhi = np.asarray(poly.strain_matrix(float(x), modes), dtype=float)
                for a, key in enumerate(("stiffness", "viscosity")):
                    own = np.diag(v[key])
                    for c in range(6):
                        r = own[c] / ref[a][c] if ref[a][c] != 0.0 else 1.0
                        G[a, c] += (w * ell * r) * np.outer(BPhi[c], BPhi[c])
            out.append(_frozen(G))
            start += ell
            i += 1
    return tuple(out)


def resolve(cfg: RobotConfig) -> Model:
    """Build the :class:`Model` of a configuration (the only reader of RobotConfig).

    Examples
    --------
    >>> import pcs_sym
    >>> m = resolve(pcs_sym.octopus_arm())
    >>> m.n, m.points, m.theta.size
    (24, 20, 78)
    """
    if not isinstance(cfg, RobotConfig):
        raise UsageError(
            f"config: expected a RobotConfig (pcs_sym.config_from_dict turns a dict into "
            f"one), got {type(cfg).__name__}"
        )
    rod, env = cfg.rod, cfg.environment
    modes = tuple(int(i) for i in rod.mode_indices)
    names, rod_cfgs = _tree_rods(cfg)
    N = sum(r.sections for r in rod_cfgs)
    first = np.cumsum([0, *(r.sections for r in rod_cfgs)])
    joint_modes = {
        int(first[k]): (names[k], r.modes)
        for k, r in enumerate(rod_cfgs)
        if isinstance(r, _JointPart)
    }
    if joint_modes and strain_basis(*rod.strain_basis).variable:
        raise ConfigError(
            "joints: a joint with a degree of freedom needs the constant strain basis of "
            f"PCS (expected strain_basis = constant), got {rod.strain_basis[0]!r}"
        )
    basis = strain_layout(modes, N, strain_basis(*rod.strain_basis), joint_modes)
    lengths = np.concatenate([np.asarray(r.section_lengths, dtype=float) for r in rod_cfgs])
    starts = np.concatenate(
        [np.cumsum(r.section_lengths) - np.asarray(r.section_lengths) for r in rod_cfgs]
    )
    nodes, wts = quadrature_rule(rod.quadrature, rod.quadrature_points)
    P = nodes.size
    per_rod = [
        r.point_data(P, float(pts_density(cfg)))
        if isinstance(r, _JointPart)
        else _point_data(_rod_view(cfg, r), np.asarray(r.section_lengths), nodes)
        for r in rod_cfgs
    ]
    pts: dict[str, Any] = {}
    for key in per_rod[0]:  # per point (arrays), per section (theta_*: lists)
        joined = [x for p in per_rod for x in p[key]]
        pts[key] = joined if key.startswith("theta_") else np.array(joined, dtype=float)
    is_rod = [not isinstance(r, _JointPart) for r in rod_cfgs]
    rods = _rod_parts(cfg, names, rod_cfgs) if sum(is_rod) > 1 else ()
    section = np.repeat(np.arange(N), P)
    s = np.concatenate([ell * nodes for ell in lengths])
    Np = section.size
    w = np.concatenate([ell * wts for ell in lengths])
    rod_points = np.repeat(is_rod, [r.sections * P for r in rod_cfgs])
    scale = (_scale_force(cfg, w, pts, rod_points), _reach(cfg))  # of the joints' limits
    joints = _joint_sections(cfg, names, rod_cfgs, scale)

    def tile(a: np.ndarray) -> np.ndarray:
        return np.broadcast_to(a, (Np, *np.shape(a)))

    rho_f = env.fluid_density
    R_r = np.asarray(cfg.base.rotation, dtype=float)
    g_r = np.eye(4)
    g_r[:3, :3], g_r[:3, 3] = R_r, np.asarray(cfg.base.position, dtype=float)

    loads = []
    for ld in cfg.loads:  # at on its own rod (the [rod] unless given)
        i, s_i = _on_rod(names, rod_cfgs, ld.rod, float(ld.at))
        m, f = np.asarray(ld.moment, dtype=float), np.asarray(ld.force, dtype=float)
        if ld.frame == "body":
            loads.append(PointLoad(float(ld.at), i, s_i, _frozen([*m, *f]), None, None))
        else:
            if ld.frame == "world":
                m, f = R_r.T @ m, R_r.T @ f
            loads.append(PointLoad(float(ld.at), i, s_i, None, _frozen(m), _frozen(f)))
    bodies = _rigid_bodies(cfg, names, rod_cfgs)
    first = np.cumsum([0, *(r.sections for r in rod_cfgs)])
    actuators = []
    n_u = 0
    for act in cfg.actuators:
        if act.via:
            rows, where = _guides(act.via, bodies, _static_bodies(cfg), g_r, names, rod_cfgs)
            actuators.append(
                Actuator("tendon", _frozen(np.zeros(3)), 0.0, (), None, _frozen(rows), via_at=where)
            )
            n_u += 1
            continue
        if act.kind == "generalized":
            actuators.append(Actuator("generalized", _frozen(np.zeros(3)), 0.0, ()))
            n_u += basis.n
            continue
        if act.joint:  # a motor: its joint's section (docs/bodies.md, motors)
            jt = next(j for j in joints if j.name == joint_part(act.joint))
            actuators.append(Actuator("joint", _frozen(np.zeros(3)), 0.0, (), joint=jt.section))
            n_u += len(jt.modes)
            continue
        k = names.index(act.rod)  # the rod it runs along (the [rod] unless given)
        own = range(int(first[k]), int(first[k]) + rod_cfgs[k].sections)
        spans = tuple(
            float(np.clip(act.until - starts[i], 0.0, lengths[i])) if i in own else 0.0
            for i in range(N)
        )
        area = float(getattr(act, "area", 0.0) or 0.0)
        routing = _frozen(act.routing) if act.routing else None
        actuators.append(Actuator(act.kind, _frozen(act.offset), area, spans, routing))
        n_u += 1

    theta = _theta_layout(
        N,
        pts["theta_inertia"],
        pts["theta_stiffness"],
        pts["theta_viscosity"],
        pts["theta_weight"],
        (env.drag_coefficient, env.axial_drag_coefficient),
        bodies,
    )
    return Model(
        name=cfg.name,
        n=basis.n,
        n_u=n_u,
        sections=N,
        modes=modes,
        basis=basis,
        lengths=_frozen(lengths),
        starts=_frozen(starts),
        quadrature=rod.quadrature,
        nodes=_frozen(nodes),
        weights=_frozen(wts),
        X=_frozen(starts[section] + s),
        w=_frozen(w),
        section=_frozen_int(section),
        s=_frozen(s),
        inertia=_frozen(pts["inertia"]),
        added=_frozen(pts["added"]),
        stiffness=_frozen(pts["stiffness"]),
        viscosity=_frozen(pts["viscosity"]),
        weight=_frozen(pts["weight"]),
        drag_coefficients=_frozen(
            tile(np.array([env.drag_coefficient, env.axial_drag_coefficient]))
        ),
        drag_scale=_frozen(pts["drag_scale"]),
        rest_strain=_frozen(pts["rest_strain"]),
        basis_values=_frozen(tile(basis.B[0])),
        theta_profile=_frozen(pts["profile"]),
        grams=tuple(
            g
            for r, p in zip(rod_cfgs, per_rod, strict=True)
            if not isinstance(r, _JointPart)
            for g in _grams(_rod_view(cfg, r), basis, np.asarray(r.section_lengths), p)
        ),
        section_density=_frozen(pts["density"]),
        density=float(pts["density"][0]),
        fluid_density=float(rho_f),
        gravity=_frozen(env.gravity),
        g_r=_frozen(g_r),
        loads=tuple(loads),
        actuators=tuple(actuators),
        theta=theta,
        rayleigh_alpha=float(rod.rayleigh[0]),
        bodies=bodies,
        static_bodies=_static_bodies(cfg),
        rods=rods,
        joints=joints,
        **_contact_data(cfg, rod_cfgs, w, pts, rod_points),
        **_body_contact_data(cfg, bodies, w, pts, rod_points),
    )


def _body_contact_data(
    cfg: RobotConfig,
    bodies: tuple[RigidBody, ...],
    w: np.ndarray,
    pts: dict[str, Any],
    rod_points: np.ndarray,
) -> dict[str, Any]:
    """The moving rigid bodies' contact points (their shapes, centred at the centre of
    mass), contact lengths and stiffnesses (N/m), for ``[[obstacles]]``."""
    if not cfg.obstacles:
        return {}
    points: list[tuple[str, tuple[float, float, float], float]] = []
    lengths: list[float] = []
    for body in bodies:
        shape = dict(body.shape)
        c = np.asarray(body.com, dtype=float)
        if shape.get("kind") == "sphere":
            r = float(shape["radius"])
            points.append((body.name, _point3(c), r))
            lengths.append(r)
        elif shape.get("kind") == "box":
            half = 0.5 * np.asarray(shape["size"], dtype=float)
            for signs in itertools.product((-1.0, 1.0), repeat=3):
                corner = c + half * np.asarray(signs)
                points.append((body.name, _point3(corner), 0.0))
                lengths.append(float(np.min(half)))
    if not points:
        return {}
    # the rods' force scale plus the moving bodies' weights (a body's own contact carries it)
    g = float(np.linalg.norm(cfg.environment.gravity))
    force = _scale_force(cfg, w, pts, rod_points, with_bodies=False)
    force += g * sum(b.mass for b in bodies)
    t = np.asarray(lengths)
    # k_j = k t_j: a point counts as a contact length t_j of the rods' per-length k (N/m²)
    default = np.array([default_stiffness(force, x) for x in t])
    stiffness = [
        (float(ob.stiffness) if ob.stiffness is not None else default) * t for ob in cfg.obstacles
    ]
    return {
        "contact_body_points": tuple(points),
        "contact_body_length": _frozen(t),
        "contact_body_stiffness": _frozen(np.array(stiffness)),
    }


def _point3(p: np.ndarray) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def _rod_view(cfg: RobotConfig, rod: Any) -> Any:
    """``cfg`` seen with ``rod`` as its rod (what the per-point data read: rod, environment)."""
    from types import SimpleNamespace

    return SimpleNamespace(rod=rod, environment=cfg.environment)


def _tree_rods(cfg: RobotConfig) -> tuple[list[str], list[Any]]:
    """The rods of the tree by name, ``[rod]`` first, each after its parent rod (file order
    otherwise); every rod with the strain modes, basis, quadrature and α of ``[rod]``."""
    from .config_bodies import ROD_PARENT, body_root
    from .errors import ConfigError

    pending = list(cfg.rod_bodies)
    parent = {b.name: body_root(b.name, cfg.bodies, cfg.joints)[0] for b in pending}
    names, rods = [ROD_PARENT], [cfg.rod]
    ref = cfg.rod
    for body in pending:
        for key in ("mode_indices", "strain_basis", "quadrature", "quadrature_points"):
            if getattr(body.rod, key) != getattr(ref, key):
                what = "strain_modes" if key == "mode_indices" else key
                raise ConfigError(
                    f"bodies[{body.name!r}]: expected the {what} "
                    f"of [rod] ({getattr(ref, key)!r}; the recursion needs the same in every rod), "
                    f"got {getattr(body.rod, key)!r}"
                )
        if body.rod.rayleigh[0] != ref.rayleigh[0]:
            raise ConfigError(
                f"bodies[{body.name!r}].rayleigh: expected the α of [rod] ({ref.rayleigh[0]!r}; "
                f"α M is one term of the whole tree), got {body.rod.rayleigh[0]!r}"
            )
    if not any(jt.dof for jt in cfg.joints):
        while pending:
            body = next(b for b in pending if parent[b.name] in (*names, "world"))
            pending.remove(body)
            names.append(body.name)
            rods.append(body.rod)
        return names, rods
    # with joints of one degree of freedom: each joint's section after its parent's root
    # (a universal joint's second axis after its first)
    from .config_bodies import joint_parts, root_placements, static_placements

    root = {b.name: r for b, r, _, _ in root_placements(cfg.bodies, cfg.joints)}
    root |= {b.name: "world" for b, _ in static_placements(cfg.bodies, cfg.joints)}
    joint = {jt.child: jt for jt in cfg.joints}
    items: list[tuple[str, Any, str]] = []
    for body in pending:
        jt = joint[body.name]
        up = joint_parts(jt)[-1] if jt.dof else root.get(jt.parent, jt.parent)
        items.append((body.name, body.rod, up))
    for jt in cfg.joints:
        if jt.dof:
            up = root.get(jt.parent, jt.parent)
            for k, part in enumerate(joint_parts(jt)):
                items.append((part, _JointPart(jt, k), up))
                up = part
    while items:
        item = next(x for x in items if x[2] in (*names, "world"))
        items.remove(item)
        names.append(item[0])
        rods.append(item[1])
    return names, rods


def pts_density(cfg: RobotConfig) -> float:
    """The density of the ``[rod]``'s first segment (a joint section's ρ: only 1 − ρ_f/ρ
    of its zero weight reads it)."""
    return float(cfg.rod.segment_configs[0].density)


@dataclass(frozen=True)
class _JointPart:
    """A joint with a degree of freedom among the rods of :func:`_tree_rods` (one section
    of unit length; :class:`JointSection`): axis ``axis`` of ``joint`` (0, or 1 for a
    universal joint's second)."""

    joint: Any
    axis: int = 0

    sections = 1
    section_lengths = (1.0,)

    @property
    def modes(self) -> tuple[int, ...]:
        """The strain modes of the joint's section: (2,) (κ_z, a turn; also each axis of a
        universal joint), (5,) (ε_z, a slide) or (0, 1, 2) (κ, a spherical joint's rotation
        vector)."""
        kinds = {"revolute": (2,), "universal": (2,), "prismatic": (5,), "spherical": (0, 1, 2)}
        return kinds[self.joint.kind]

    @property
    def axis_frame(self) -> np.ndarray:
        """R_a of the section's axis (its z axis in the joint frame)."""
        return np.asarray(self.joint.axis_frame_of(self.axis))

    def value(self, key: str) -> Any:
        """The joint's ``key`` (stiffness, damping, rest, limits, …) on this axis."""
        return self.joint.per_axis(key)[self.axis]

    def point_data(self, P: int, density: float) -> dict[str, Any]:
        """The per-point data of :func:`_point_data` for the joint's section: no inertia,
        no weight, Σ_k = stiffness, Υ_k = damping, ξ* = rest e_k (k its modes)."""
        e = np.zeros(6)
        e[list(self.modes)] = 1.0
        Sigma = np.diag(self.value("stiffness") * e)
        Upsilon = np.diag(self.value("damping") * e)
        rest = self.value("rest") * e if len(self.modes) == 1 else np.zeros(6)
        Z = np.zeros((6, 6))
        out: dict[str, Any] = {
            "inertia": np.array([Z] * P),
            "added": np.array([Z] * P),
            "stiffness": np.array([Sigma] * P),
            "viscosity": np.array([Upsilon] * P),
            "weight": np.zeros(P),
            "drag_scale": np.zeros((P, 2)),
            "rest_strain": np.array([rest] * P),
            "profile": np.ones((P, 7)),
            "density": np.array([density]),
        }
        out.update(
            theta_inertia=[Z],
            theta_stiffness=[Sigma],
            theta_viscosity=[Upsilon],
            theta_weight=[0.0],
        )
        return out


def _pose_R(R: np.ndarray) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3] = R
    return g


def _frame_of(
    cfg: RobotConfig, names: list[str], rods: list[Any], name: str, at: float | None
) -> tuple[int, np.ndarray]:
    """(section, g): the frame of ``name`` (world, a rod at ``at``, a rigid body, a joint's
    section) as the end of a section (−1: the base) times g."""
    from .config_bodies import root_placements, static_placements

    first = np.cumsum([0, *(r.sections for r in rods)])
    if name == "world":
        g_r = np.eye(4)
        g_r[:3, :3], g_r[:3, 3] = np.asarray(cfg.base.rotation), np.asarray(cfg.base.position)
        return -1, np.linalg.inv(g_r)
    if name in names:
        k = names.index(name)
        part = rods[k]
        if isinstance(part, _JointPart):  # its moving frame J exp(ξ q) = end · R_aᵀ
            return int(first[k]), _pose_R(part.axis_frame.T)
        ends = np.cumsum(part.section_lengths)
        assert at is not None
        j = int(np.argmin(np.abs(ends - float(at))))
        if abs(ends[j] - float(at)) > 1e-12 * float(ends[-1]):
            raise ConfigError(
                f"joints: a joint with a degree of freedom starts at a section end (expected "
                f"one of {[float(x) for x in ends]} m on {name!r}), got {at!r}"
            )
        return int(first[k]) + j, np.eye(4)
    for body, root, X, g_XB in root_placements(cfg.bodies, cfg.joints):
        if body.name == name:
            sec, g = _frame_of(cfg, names, rods, root, X)
            return sec, g @ g_XB
    for static, g_WB in static_placements(cfg.bodies, cfg.joints):
        if static.name == name:  # fixed to the world: g_r⁻¹ g_WB from the base
            sec, g = _frame_of(cfg, names, rods, "world", None)
            return sec, g @ g_WB
    raise AssertionError(f"unplaced {name!r}")  # pragma: no cover


def _joint_sections(
    cfg: RobotConfig, names: list[str], rods: list[Any], scale: tuple[float, float]
) -> tuple[JointSection, ...]:
    """Each joint's section: its parent frame's section end times g_PJ R_a (a universal
    joint's second axis: the first axis's moving frame J exp(θ₁ â₁) times R_a₂), with its
    limits (``scale``: the force and reach of :func:`pcs_sym.joint_limits.joint_limit`)."""
    from .config_bodies import joint_parts
    from .joint_limits import joint_limit

    first = np.cumsum([0, *(r.sections for r in rods)])
    out = []
    for k, part in enumerate(rods):
        if not isinstance(part, _JointPart):
            continue
        jt = part.joint
        if part.axis == 0:
            sec, g = _frame_of(cfg, names, rods, jt.parent, jt.at)
            g = g @ jt.offset
        else:
            sec, g = _frame_of(cfg, names, rods, joint_parts(jt)[part.axis - 1], None)
        R_a = part.axis_frame
        offset = g @ _pose_R(R_a)
        out.append(
            JointSection(
                names[k],
                jt.kind,
                int(first[k]),
                part.modes,
                sec,
                _frozen(offset),
                _frozen(R_a),
                part.axis,
                joint_limit(part, *scale),
            )
        )
    return tuple(out)


def _rod_parts(cfg: RobotConfig, names: list[str], rods: list[Any]) -> tuple[RodPart, ...]:
    """Each rod's sections and start: the frame of its joint's parent (a rod's section end
    at ``at``, a rigid body — static, on a rod or on a joint —, the world: g_r⁻¹ g_WJ) times
    the joint's offset, or the moving end of its own joint's section."""
    from .config_bodies import joint_parts

    joint = {jt.child: jt for jt in cfg.joints}
    first = np.cumsum([0, *(r.sections for r in rods)])
    out = [RodPart(names[0], 0, rods[0].sections, -1, _frozen(np.eye(4)))]
    for k in range(1, len(rods)):
        if isinstance(rods[k], _JointPart):
            continue
        jt = joint[names[k]]
        if jt.dof:  # on the joint's (last) section: its moving frame, end · R_aᵀ
            parent, offset = _frame_of(cfg, names, rods, joint_parts(jt)[-1], None)
        else:  # on the world, a rod at ``at`` or a rigid body
            parent, g = _frame_of(cfg, names, rods, jt.parent, jt.at)
            offset = g @ jt.offset
        out.append(RodPart(names[k], int(first[k]), rods[k].sections, parent, _frozen(offset)))
    return tuple(out)


def _rigid_bodies(cfg: RobotConfig, names: list[str], rods: list[Any]) -> tuple[RigidBody, ...]:
    """The rigid bodies with their section, arc length on their rod and offset g_XB."""
    from .config_bodies import root_placements

    out = []
    for body, rod_name, X, g_XB in root_placements(cfg.bodies, cfg.joints):
        if X is None:  # on a joint's section: at its end, in its moving frame
            i, g = _frame_of(cfg, names, rods, rod_name, None)
            params = body_parameters(body.mass, body.com, body.inertia)
            out.append(RigidBody(body.name, 1.0, i, 1.0, _frozen(g @ g_XB), params, body.shape))
            continue
        i, s = _on_rod(names, rods, rod_name, X)
        params = body_parameters(body.mass, body.com, body.inertia)
        out.append(RigidBody(body.name, X, i, s, _frozen(g_XB), params, body.shape))
    return tuple(out)


def _on_rod(names: list[str], rods: list[Any], rod: str, X: float) -> tuple[int, float]:
    """(section of the tree, local s) of arc length X on the rod named ``rod`` (its own
    arc lengths; a section end belongs to the section it ends)."""
    k = names.index(rod)
    lengths = np.asarray(rods[k].section_lengths, dtype=float)
    ends = np.cumsum(lengths)
    j = min(int(np.searchsorted(ends, X - 1e-12 * ends[-1], side="left")), len(lengths) - 1)
    first = sum(r.sections for r in rods[:k])
    return int(first) + j, float(X - (ends[j] - lengths[j]))


def _static_bodies(cfg: RobotConfig) -> tuple[RigidBody, ...]:
    """The rigid bodies fixed to the world, with their world pose g_WB as ``offset``."""
    from .config_bodies import static_placements

    return tuple(
        RigidBody(
            b.name, 0.0, -1, 0.0, _frozen(g), body_parameters(b.mass, b.com, b.inertia), b.shape
        )
        for b, g in static_placements(cfg.bodies, cfg.joints)
    )


def _guides(
    via: Any,
    bodies: tuple[RigidBody, ...],
    static: tuple[RigidBody, ...],
    g_r: np.ndarray,
    names: list[str],
    rods: list[Any],
) -> tuple[np.ndarray, tuple[tuple[int, float], ...]]:
    """A tendon's via points as rows (X, r), r in its rod's frame at X (r = g_XB p on a
    body), and each one's (section, s) in the tree; a guide on a body fixed to the world
    is fixed: section −1, r = g_r⁻¹ g_WB p in the base frame."""
    placed = {b.name: b for b in bodies}
    fixed = {b.name: b for b in static}
    rows, where = [], []
    for p in via:
        if p.body is None:
            rows.append([p.at, *p.offset])
            where.append(_on_rod(names, rods, p.rod, float(p.at)))
            continue
        if p.body in fixed:  # a static body: a fixed guide in the base frame
            g = np.linalg.solve(g_r, np.asarray(fixed[p.body].offset))
            rows.append([0.0, *(g[:3, :3] @ np.asarray(p.point) + g[:3, 3])])
            where.append((-1, 0.0))
            continue
        body = placed[p.body]
        g_XB = np.asarray(body.offset)
        rows.append([body.X, *(g_XB[:3, :3] @ np.asarray(p.point) + g_XB[:3, 3])])
        where.append((body.section, body.s))
    return np.asarray(rows, dtype=float), tuple(where)


def rod_config_of(cfg: RobotConfig, model: Model, i: int) -> Any:
    """``cfg`` seen with the rod of section i as its rod (``cfg`` itself unless a tree), for
    :func:`section_at` at that rod's own arc lengths (``model.starts`` are those)."""
    for part in model.rods[1:]:
        if i in part.sections:
            return _rod_view(cfg, next(b.rod for b in cfg.rod_bodies if b.name == part.name))
    return cfg


def section_at(cfg: RobotConfig, X: float) -> geometry.Section:
    """The cross section at arc length X (its segment's linear taper)."""
    start = 0.0
    segments = cfg.rod.segment_configs
    for k, seg in enumerate(segments):
        if X <= start + seg.length * (1 + 1e-12) or k == len(segments) - 1:
            return _shape(seg, min(max((X - start) / seg.length, 0.0), 1.0))
        start += seg.length
    raise AssertionError("unreachable")  # pragma: no cover


def _scale_force(
    cfg: RobotConfig,
    w: np.ndarray,
    pts: dict[str, Any],
    rods: np.ndarray | None = None,
    with_bodies: bool = True,
) -> float:
    """The force scale of the default penalty stiffnesses (N): the whole (buoyant) weight
    ∫ |ρ − ρ_f| A ‖g‖ dX plus the load forces, without either 1e-3 E A (docs). ``rods``
    (a mask of the rods' points, not the joints'): the mean E A of those points, and the
    rigid bodies' weights too unless ``with_bodies`` is False."""
    g = float(np.linalg.norm(cfg.environment.gravity))
    force = float(np.sum(w * np.abs(pts["weight"]))) * g
    if rods is not None and with_bodies:
        force += sum(float(b.mass) for b in cfg.bodies if hasattr(b, "mass")) * g
    force += sum(float(np.linalg.norm(ld.force)) for ld in cfg.loads)
    if force <= 0.0:
        on = slice(None) if rods is None else rods
        force = 1e-3 * float(np.sum(w[on] * pts["stiffness"][on, 3, 3])) / float(np.sum(w[on]))
    return force


def _reach(cfg: RobotConfig) -> float:
    """The length scale of the default limit stiffness (m): every rod's length plus the
    distances of every joint's offset and every rigid body's centre of mass."""
    reach = float(cfg.rod.length)
    reach += sum(float(b.rod.length) for b in cfg.bodies if hasattr(b, "rod"))
    reach += sum(float(np.linalg.norm(jt.position)) for jt in cfg.joints)
    return reach + sum(float(np.linalg.norm(b.com)) for b in cfg.bodies if hasattr(b, "com"))


def _contact_data(
    cfg: RobotConfig,
    rod_cfgs: list[Any],
    w: np.ndarray,
    pts: dict[str, Any],
    rod_points: np.ndarray,
) -> dict[str, Any]:
    """Obstacles, contact points (each rod's quadrature points and its tip's end cap) with
    their lengths, (section, s), cross sections and half-thicknesses, and the stiffness per
    unit length (N/m²)."""
    if not cfg.obstacles:
        return {}
    nodes, _ = quadrature_rule(cfg.rod.quadrature, cfg.rod.quadrature_points)
    X_all, w_all, where, sections = [], [], [], []
    first = 0
    for rod in rod_cfgs:  # every rod of the tree, in section order
        if isinstance(rod, _JointPart):  # a joint's section: no surface to touch
            first += rod.sections
            continue
        view = cfg if rod is cfg.rod else _rod_view(cfg, rod)
        ell = np.asarray(rod.section_lengths, dtype=float)
        ends = np.cumsum(ell)
        X_rod = np.concatenate([e - l + l * nodes for l, e in zip(ell, ends, strict=True)])
        w_rod = w[first * nodes.size : (first + rod.sections) * nodes.size]
        cap = section_at(view, rod.length).half_thickness
        X_c, w_c = contact_points(X_rod, w_rod, rod.length, cap)
        for x in X_c:  # a boundary belongs to the section it ends (Model.locate)
            j = min(int(np.searchsorted(ends, x - 1e-12 * ends[-1], side="left")), rod.sections - 1)
            where.append((first + j, float(x - (ends[j] - ell[j]))))
            sections.append(section_at(view, float(x)))
        X_all.append(X_c)
        w_all.append(w_c)
        first += rod.sections
    X_c, w_c = np.concatenate(X_all), np.concatenate(w_all)
    thickness = np.array([sec.half_thickness for sec in sections])
    # the rods' weight and the loads (the rods' points only: E A of the fallback)
    force = _scale_force(cfg, w, pts, rod_points, with_bodies=False)
    stiffness = [
        [float(ob.stiffness)] * X_c.size
        if ob.stiffness is not None
        else [default_stiffness(force, t) for t in thickness]
        for ob in cfg.obstacles
    ]
    return {
        "obstacles": tuple(cfg.obstacles),
        "contact_X": _frozen(X_c),
        "contact_w": _frozen(w_c),
        "contact_where": tuple(where),
        "contact_sections": tuple(sections),
        "contact_radius": _frozen(thickness),
        "contact_stiffness": _frozen(stiffness),
    }
