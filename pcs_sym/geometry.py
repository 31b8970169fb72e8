"""Cross sections of a rod: area, second moments, torsion constant, shear factors, outline.

Pure functions and frozen dataclasses on numbers (one section at one point of the rod;
the Model evaluates them at each quadrature point). Body frame: the rod runs along x,
the section lies in the (y, z) plane. Definitions (docs/rods.md):

    A = ∫ dA,  I_y = ∫ z² dA (bending about y),  I_z = ∫ y² dA (bending about z),
    J_p = I_y + I_z (polar moment: rotary inertia),  J the Saint-Venant torsion constant
    (J = J_p for circles and tubes only).

Screw inertia, stiffness and viscosity per unit length (docs/rods.md; today's circular
matrices with the torsion constant and the shear factors made explicit)::

    𝕄 = ρ diag(J_p, I_y, I_z, A, A, A)
    Σ = diag(G J, E I_y, E I_z, E A, κ_y G A, κ_z G A),   G = E / (2 (1 + ν))
    Υ = μ diag(J, 3 I_y, 3 I_z, 3 A, κ_y A, κ_z A)

For a solid circle with κ = 1 these are exactly today's
:func:`pcs_sym.model.cross_section_matrices` (J = J_p there).

>>> c = Circle(radius=0.1)
>>> round(c.area / (3.141592653589793 * 0.01), 12), c.J == c.polar
(1.0, True)
>>> r = Rectangle(width=0.02, height=0.01)
>>> round(r.J / (0.02 * 0.01**3), 4)  # Saint-Venant beta(2) = 0.229
0.2287
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import casadi as ca
import numpy as np
from scipy.special import zeta

from pcs_sym.errors import ConfigError

__all__ = [
    "Section",
    "Circle",
    "Rectangle",
    "Ellipse",
    "Taper",
    "rectangle_torsion_beta",
    "shear_modulus",
    "section_matrices",
    "screw_inertia",
    "stiffness_matrix",
    "viscosity_matrix",
    "added_mass_matrix",
]

ShearFactor = Literal["unit", "cowper"]

#: Σ_{n odd} 1/n⁵ = (1 − 2⁻⁵) ζ(5), used by the Saint-Venant series of the rectangle.
_LAMBDA5 = (31.0 / 32.0) * float(zeta(5.0, 1.0))


def _check_positive(value: float, name: str) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ConfigError(f"{name}: expected a positive number (m), got {value!r}")
    return v


def rectangle_torsion_beta(aspect: float) -> float:
    """Saint-Venant coefficient β(b/t) of a solid rectangle, J = β b t³ (b ≥ t).

    β = 1/3 − (64/π⁵)(t/b) Σ_{n odd} tanh(nπb/(2t)) / n⁵ (Timoshenko & Goodier,
    Theory of Elasticity, §109), summed as λ(5) − Σ_{n odd} (1 − tanh(nπb/2t))/n⁵ with
    λ(5) = (31/32) ζ(5): the remaining terms fall like e^{−πn}, so the sum is exact to
    rounding (< 1e-15 relative) after a handful of terms.

    >>> round(rectangle_torsion_beta(1.0), 4), round(rectangle_torsion_beta(1e9), 6)
    (0.1406, 0.333333)
    """
    r = float(aspect)
    if not r >= 1.0:
        raise ValueError(f"aspect: expected b/t >= 1, got {aspect!r}")
    x = math.pi * r / 2.0
    correction = 0.0
    n = 1
    while True:
        # 1 − tanh(n x) = 2 / (e^{2 n x} + 1), written without cancellation
        term = 2.0 / (math.exp(min(2.0 * n * x, 700.0)) + 1.0) / n**5
        correction += term
        if term < 1e-18:
            break
        n += 2
    return 1.0 / 3.0 - (64.0 / math.pi**5) * (_LAMBDA5 - correction) / r


@dataclass(frozen=True)
class Section:
    """Base class: a cross section with area, second moments and torsion constant."""

    @property
    def area(self) -> float:
        raise NotImplementedError

    @property
    def Iy(self) -> float:
        """∫ z² dA (m⁴), bending about body y."""
        raise NotImplementedError

    @property
    def Iz(self) -> float:
        """∫ y² dA (m⁴), bending about body z."""
        raise NotImplementedError

    @property
    def polar(self) -> float:
        """Polar moment J_p = I_y + I_z (m⁴): the rotary inertia of torsion."""
        return self.Iy + self.Iz

    @property
    def J(self) -> float:
        """Saint-Venant torsion constant (m⁴): the torsional stiffness is G J."""
        raise NotImplementedError

    @property
    def outer_area(self) -> float:
        """Area inside the outer contour (m²): what the surrounding fluid sees."""
        return self.area

    def shear_factors(self, poisson_ratio: float) -> tuple[float, float]:
        """Cowper's (1966) Timoshenko shear coefficients (κ_y, κ_z)."""
        raise NotImplementedError

    def outline(self, points: int = 64) -> tuple[np.ndarray, ...]:
        """Closed contours in body (y, z), each (points, 2): outer counter-clockwise,
        holes clockwise (so signed polygon integrals subtract them)."""
        raise NotImplementedError

    def drag_width(self, flow_yz: Any = (1.0, 0.0)) -> Any:
        """Projected width (m) of the section normal to a flow direction in the (y, z) plane.

        The extent of the outline along the unit vector perpendicular to ``flow_yz``;
        written with ``+ * abs **`` only, so it also takes CasADi expressions.
        """
        raise NotImplementedError

    @property
    def characteristic_width(self) -> float:
        """The drag width for flow along body y (2r for a circle, today's drag width)."""
        return float(self.drag_width((1.0, 0.0)))

    @property
    def half_extents(self) -> tuple[float, float]:
        """(a_y, a_z): the largest |y| and |z| of the outline (m); (r, r) for a circle."""
        raise NotImplementedError

    @property
    def half_thickness(self) -> float:
        """The smallest distance from the centre to the outline (m): r, min(w, h)/2, min a."""
        return min(self.half_extents)

    @property
    def outer_radius(self) -> float:
        """The largest distance from the centre to the outline (m): r, the half-diagonal."""
        return max(self.half_extents)

    def support(self, direction_yz: Any) -> tuple[Any, Any, Any]:
        """(h, y, z): the outline's point (y, z) farthest along the unit direction u in the
        (y, z) plane, and h = u · (y, z), its distance along u (the support function).

        Written with arithmetic, ``fabs``/``sign`` and ``sqrt`` only, so it also takes CasADi
        expressions (u need not be normalized for the rectangle and the ellipse; the
        circle normalizes it, regularized at u = 0).
        """
        raise NotImplementedError


def _unit_normal(flow_yz: Any) -> tuple[Any, Any]:
    """(p_y, p_z): the flow direction turned by 90°, normalized."""
    fy, fz = flow_yz[0], flow_yz[1]
    norm = (fy * fy + fz * fz) ** 0.5
    return -fz / norm, fy / norm


def _sign(x: Any) -> Any:
    """sign(x) (0 at 0) for numbers and CasADi expressions."""
    if isinstance(x, (int, float, np.floating)):
        return float(np.sign(x))
    return ca.sign(x)


def _ring(a_y: float, a_z: float, points: int, clockwise: bool = False) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, points, endpoint=False)
    if clockwise:
        t = -t
    return np.column_stack([a_y * np.cos(t), a_z * np.sin(t)])


@dataclass(frozen=True)
class Circle(Section):
    """A solid circle (``inner_radius = 0``) or a tube.

    A = π(r² − r_i²), I_y = I_z = π(r⁴ − r_i⁴)/4, J = J_p = π(r⁴ − r_i⁴)/2
    (exact for circles and concentric tubes: no warping).
    """

    radius: float
    inner_radius: float = 0.0

    def __post_init__(self) -> None:
        r = _check_positive(self.radius, "radius")
        ri = float(self.inner_radius)
        if not math.isfinite(ri) or ri < 0 or ri >= r:
            raise ConfigError(
                f"inner_radius: expected a number in [0, radius = {r:g}) (m), "
                f"got {self.inner_radius!r}"
            )
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "inner_radius", ri)

    @property
    def area(self) -> float:
        # the same expression as config.RodConfig.area for the solid circle
        if self.inner_radius == 0.0:
            return math.pi * self.radius**2
        return math.pi * (self.radius**2 - self.inner_radius**2)

    @property
    def Iy(self) -> float:
        if self.inner_radius == 0.0:
            return math.pi * self.radius**4 / 4.0
        return math.pi * (self.radius**4 - self.inner_radius**4) / 4.0

    @property
    def Iz(self) -> float:
        return self.Iy

    @property
    def J(self) -> float:
        return self.polar

    @property
    def outer_area(self) -> float:
        return math.pi * self.radius**2

    def shear_factors(self, poisson_ratio: float) -> tuple[float, float]:
        """Cowper: κ = 6(1+ν)(1+m²)² / ((7+6ν)(1+m²)² + (20+12ν)m²), m = r_i/r."""
        nu = float(poisson_ratio)
        m2 = (self.inner_radius / self.radius) ** 2
        k = 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)
        return k, k

    def outline(self, points: int = 64) -> tuple[np.ndarray, ...]:
        outer = _ring(self.radius, self.radius, points)
        if self.inner_radius == 0.0:
            return (outer,)
        return outer, _ring(self.inner_radius, self.inner_radius, points, clockwise=True)

    def drag_width(self, flow_yz: Any = (1.0, 0.0)) -> Any:
        return 2.0 * self.radius + 0.0 * flow_yz[0]

    @property
    def half_extents(self) -> tuple[float, float]:
        return self.radius, self.radius

    def support(self, direction_yz: Any) -> tuple[Any, Any, Any]:
        """r‖u‖ at r u/‖u‖ (‖u‖ regularized by 1e-12 where the direction vanishes)."""
        u_y, u_z = direction_yz[0], direction_yz[1]
        norm = (u_y * u_y + u_z * u_z + 1e-24) ** 0.5
        y, z = self.radius * u_y / norm, self.radius * u_z / norm
        return u_y * y + u_z * z, y, z


@dataclass(frozen=True)
class Rectangle(Section):
    """A solid rectangle: ``width`` along body z, ``height`` along body y.

    A = w h, I_y = ∫z² dA = h w³/12, I_z = ∫y² dA = w h³/12, J = β(b/t) b t³ with
    b = max(w, h), t = min(w, h) and β the Saint-Venant series
    (:func:`rectangle_torsion_beta`).
    """

    width: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", _check_positive(self.width, "width"))
        object.__setattr__(self, "height", _check_positive(self.height, "height"))

    @property
    def area(self) -> float:
        return self.width * self.height

    @property
    def Iy(self) -> float:
        return self.height * self.width**3 / 12.0

    @property
    def Iz(self) -> float:
        return self.width * self.height**3 / 12.0

    @property
    def J(self) -> float:
        b, t = max(self.width, self.height), min(self.width, self.height)
        return rectangle_torsion_beta(b / t) * b * t**3

    def shear_factors(self, poisson_ratio: float) -> tuple[float, float]:
        """Cowper: κ = 10(1+ν)/(12+11ν), both directions."""
        nu = float(poisson_ratio)
        k = 10 * (1 + nu) / (12 + 11 * nu)
        return k, k

    def outline(self, points: int = 64) -> tuple[np.ndarray, ...]:
        hy, hz = self.height / 2.0, self.width / 2.0
        corners = np.array([[-hy, -hz], [hy, -hz], [hy, hz], [-hy, hz], [-hy, -hz]])
        per_side = max(1, points // 4)
        t = np.linspace(0.0, 1.0, per_side, endpoint=False)[:, None]
        sides = [corners[i] + t * (corners[i + 1] - corners[i]) for i in range(4)]
        return (np.vstack(sides),)

    def drag_width(self, flow_yz: Any = (1.0, 0.0)) -> Any:
        p_y, p_z = _unit_normal(flow_yz)
        return self.height * abs(p_y) + self.width * abs(p_z)

    @property
    def half_extents(self) -> tuple[float, float]:
        return self.height / 2.0, self.width / 2.0

    @property
    def outer_radius(self) -> float:
        return math.hypot(self.height, self.width) / 2.0

    def support(self, direction_yz: Any) -> tuple[Any, Any, Any]:
        """(h/2) |u_y| + (w/2) |u_z| at the corner (h/2 sign u_y, w/2 sign u_z): a face
        parallel to the direction (u_y = 0 or u_z = 0) gives its middle."""
        u_y, u_z = direction_yz[0], direction_yz[1]
        a_y, a_z = self.height / 2.0, self.width / 2.0
        y, z = a_y * _sign(u_y), a_z * _sign(u_z)
        return u_y * y + u_z * z, y, z


@dataclass(frozen=True)
class Ellipse(Section):
    """A solid ellipse with semi-axes ``a_y`` (along body y) and ``a_z`` (along body z).

    A = π a_y a_z, I_y = π a_y a_z³/4, I_z = π a_y³ a_z/4,
    J = π a_y³ a_z³ / (a_y² + a_z²) (exact; Timoshenko & Goodier §106).
    """

    a_y: float
    a_z: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a_y", _check_positive(self.a_y, "semi_axes[0]"))
        object.__setattr__(self, "a_z", _check_positive(self.a_z, "semi_axes[1]"))

    @property
    def area(self) -> float:
        return math.pi * self.a_y * self.a_z

    @property
    def Iy(self) -> float:
        return math.pi * self.a_y * self.a_z**3 / 4.0

    @property
    def Iz(self) -> float:
        return math.pi * self.a_y**3 * self.a_z / 4.0

    @property
    def J(self) -> float:
        a, b = self.a_y, self.a_z
        return math.pi * a**3 * b**3 / (a**2 + b**2)

    def shear_factors(self, poisson_ratio: float) -> tuple[float, float]:
        raise ConfigError(
            "ellipse: Cowper shear coefficients are not implemented; use shear_factor = 'unit'"
        )

    def outline(self, points: int = 64) -> tuple[np.ndarray, ...]:
        return (_ring(self.a_y, self.a_z, points),)

    def drag_width(self, flow_yz: Any = (1.0, 0.0)) -> Any:
        p_y, p_z = _unit_normal(flow_yz)
        return 2.0 * (self.a_y**2 * p_y * p_y + self.a_z**2 * p_z * p_z) ** 0.5

    @property
    def half_extents(self) -> tuple[float, float]:
        return self.a_y, self.a_z

    def support(self, direction_yz: Any) -> tuple[Any, Any, Any]:
        """√(a_y² u_y² + a_z² u_z²) at (a_y² u_y, a_z² u_z)/h (regularized at u = 0)."""
        u_y, u_z = direction_yz[0], direction_yz[1]
        h = (self.a_y**2 * u_y * u_y + self.a_z**2 * u_z * u_z + 1e-24) ** 0.5
        y, z = self.a_y**2 * u_y / h, self.a_z**2 * u_z / h
        return u_y * y + u_z * z, y, z


@dataclass(frozen=True)
class Taper:
    """A section whose parameters vary linearly from ``base`` (s = 0) to ``tip`` (s = 1).

    ``at(s)`` interpolates every parameter (radius, inner radius, width, height, semi-axes)
    linearly in the arc fraction s; A, I, J follow nonlinearly from them, exactly.

    >>> t = Taper(Circle(0.1), Circle(0.05))
    >>> round(t.at(0.5).radius, 12)
    0.075
    """

    base: Section
    tip: Section

    def __post_init__(self) -> None:
        if type(self.base) is not type(self.tip):
            raise ConfigError(
                f"taper: base and tip must be the same shape, got "
                f"{type(self.base).__name__} and {type(self.tip).__name__}"
            )

    def at(self, s: float) -> Section:
        """The section at arc fraction s ∈ [0, 1]."""
        s = float(s)
        if not 0.0 <= s <= 1.0:
            raise ValueError(f"s: expected a number in [0, 1], got {s!r}")
        values = {
            f.name: (1.0 - s) * getattr(self.base, f.name) + s * getattr(self.tip, f.name)
            for f in dataclasses.fields(self.base)
        }
        return type(self.base)(**values)

    @classmethod
    def uniform(cls, section: Section) -> Taper:
        """A rod of constant section."""
        return cls(section, section)


def shear_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    """G = E / (2 (1 + ν)), the expression of ``config.MaterialConfig.shear_modulus``."""
    return youngs_modulus / (2.0 * (1.0 + poisson_ratio))


def _kappa(section: Section, poisson_ratio: float, shear_factor: ShearFactor) -> tuple[float, ...]:
    if shear_factor == "unit":
        return 1.0, 1.0
    if shear_factor == "cowper":
        return section.shear_factors(poisson_ratio)
    raise ConfigError(f"shear_factor: expected 'unit' or 'cowper', got {shear_factor!r}")


def screw_inertia(section: Section, density: float) -> np.ndarray:
    """𝕄 = ρ diag(J_p, I_y, I_z, A, A, A) (kg m per m, kg per m)."""
    A = section.area
    return density * np.diag([section.polar, section.Iy, section.Iz, A, A, A])


def stiffness_matrix(
    section: Section,
    youngs_modulus: float,
    poisson_ratio: float,
    shear_factor: ShearFactor = "unit",
) -> np.ndarray:
    """Σ = diag(G J, E I_y, E I_z, E A, κ_y G A, κ_z G A)."""
    E = youngs_modulus
    G = shear_modulus(E, poisson_ratio)
    ky, kz = _kappa(section, poisson_ratio, shear_factor)
    A = section.area
    return np.diag([G * section.J, E * section.Iy, E * section.Iz, E * A, ky * G * A, kz * G * A])


def viscosity_matrix(
    section: Section,
    shear_viscosity: float,
    poisson_ratio: float = 0.5,
    shear_factor: ShearFactor = "unit",
) -> np.ndarray:
    """Υ = μ diag(J, 3 I_y, 3 I_z, 3 A, κ_y A, κ_z A): Σ with G → μ, E → 3μ (Trouton)."""
    mu = shear_viscosity
    ky, kz = _kappa(section, poisson_ratio, shear_factor)
    A = section.area
    return mu * np.diag([section.J, 3 * section.Iy, 3 * section.Iz, 3 * A, ky * A, kz * A])


def added_mass_matrix(section: Section, fluid_density: float) -> np.ndarray:
    """𝕄_f = ρ_f diag(0, I_y°, I_z°, 0, m_y, m_z) of the outer (filled) contour.

    m_y, m_z: potential-flow added mass per length for motion along y, z (coefficient 1
    on the circle: π r²; ellipse: π a_z² along y, π a_y² along z). Not available for the
    rectangle (its coefficient depends on the aspect ratio; no closed form).
    """
    rho = fluid_density
    if isinstance(section, Circle):
        filled = Circle(section.radius)
        if section.inner_radius == 0.0:
            filled = section
        A = filled.area
        return rho * np.diag([0.0, filled.Iy, filled.Iz, 0.0, A, A])
    if isinstance(section, Ellipse):
        my, mz = math.pi * section.a_z**2, math.pi * section.a_y**2
        return rho * np.diag([0.0, section.Iy, section.Iz, 0.0, my, mz])
    raise ConfigError(f"added_mass: not implemented for a {type(section).__name__.lower()} section")


def section_matrices(
    section: Section,
    *,
    density: float,
    youngs_modulus: float,
    poisson_ratio: float,
    shear_viscosity: float,
    shear_factor: ShearFactor = "unit",
    fluid_density: float = 0.0,
    added_mass: bool = False,
) -> dict[str, np.ndarray]:
    """𝕄, 𝕄_f, Σ, Υ of one section: the keys of ``dynamics.cross_section_matrices``.

    >>> m = section_matrices(Circle(0.1), density=2000.0, youngs_modulus=1.1e5,
    ...                      poisson_ratio=0.45, shear_viscosity=3e3)
    >>> sorted(m), m["stiffness"].shape
    (['added', 'inertia', 'stiffness', 'viscosity'], (6, 6))
    """
    added = np.zeros((6, 6))
    if added_mass:
        added = added_mass_matrix(section, fluid_density)
    return {
        "inertia": screw_inertia(section, density),
        "added": added,
        "stiffness": stiffness_matrix(section, youngs_modulus, poisson_ratio, shear_factor),
        "viscosity": viscosity_matrix(section, shear_viscosity, poisson_ratio, shear_factor),
    }
