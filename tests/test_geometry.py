"""Cross sections against independent references: polygon and double integrals over the
outline, the Saint-Venant table, the Prandtl stress function (finite differences and exact),
Cowper's limits, and today's circular cross-section matrices."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.integrate import dblquad

from pcs_sym.config import octopus_arm
from pcs_sym.dynamics import cross_section_matrices
from pcs_sym.errors import ConfigError
from pcs_sym.geometry import (
    Circle,
    Ellipse,
    Rectangle,
    Section,
    Taper,
    added_mass_matrix,
    rectangle_torsion_beta,
    section_matrices,
)

SECTIONS: list[Section] = [
    Circle(0.1),
    Circle(0.1, inner_radius=0.07),
    Rectangle(width=0.03, height=0.012),
    Rectangle(width=0.01, height=0.04),
    Ellipse(a_y=0.02, a_z=0.05),
]


def polygon_moments(loops: tuple[np.ndarray, ...]) -> tuple[float, float, float]:
    """(A, ∫z² dA, ∫y² dA) of closed polygons by Green's theorem (holes clockwise)."""
    A = Iy = Iz = 0.0
    for P in loops:
        y, z = P[:, 0], P[:, 1]
        y1, z1 = np.roll(y, -1), np.roll(z, -1)
        c = y * z1 - y1 * z
        A += c.sum() / 2
        Iz += (c * (y * y + y * y1 + y1 * y1)).sum() / 12
        Iy += (c * (z * z + z * z1 + z1 * z1)).sum() / 12
    return A, Iy, Iz


@pytest.mark.parametrize("section", SECTIONS, ids=repr)
def test_area_and_second_moments_match_the_outline(section: Section) -> None:
    # a polygon of 20000 points has relative error ≈ (2π/N)²/3 ≈ 3e-8 on a curved contour
    A, Iy, Iz = polygon_moments(section.outline(20000))
    assert A == pytest.approx(section.area, rel=1e-7)
    assert Iy == pytest.approx(section.Iy, rel=1e-7)
    assert Iz == pytest.approx(section.Iz, rel=1e-7)
    assert section.polar == pytest.approx(Iy + Iz, rel=1e-7)


def test_ellipse_moments_by_double_integral() -> None:
    e = Ellipse(a_y=0.02, a_z=0.05)
    a, b = e.a_y, e.a_z

    def integral(f: object) -> float:
        value, _ = dblquad(
            f,  # type: ignore[arg-type]
            -a,
            a,
            lambda y: -b * math.sqrt(max(0.0, 1 - (y / a) ** 2)),
            lambda y: b * math.sqrt(max(0.0, 1 - (y / a) ** 2)),
            epsabs=0,
            epsrel=1e-11,
        )
        return float(value)

    assert integral(lambda z, y: 1.0) == pytest.approx(e.area, rel=1e-9)
    assert integral(lambda z, y: z * z) == pytest.approx(e.Iy, rel=1e-9)
    assert integral(lambda z, y: y * y) == pytest.approx(e.Iz, rel=1e-9)
    # Prandtl stress function φ = C(1 − y²/a² − z²/b²) solves ∇²φ = −2 with C = a²b²/(a²+b²);
    # J = 2 ∫ φ dA (Timoshenko & Goodier §106)
    C = a * a * b * b / (a * a + b * b)
    J = integral(lambda z, y: 2 * C * (1 - (y / a) ** 2 - (z / b) ** 2))
    assert J == pytest.approx(e.J, rel=1e-9)
    assert e.J == pytest.approx(math.pi * a**3 * b**3 / (a**2 + b**2), rel=1e-15)


# Timoshenko & Goodier, Theory of Elasticity, table of §109: J = β b t³, b/t → β
SAINT_VENANT_TABLE = [(1.0, 0.1406), (1.5, 0.196), (2.0, 0.229), (3.0, 0.263), (4.0, 0.281),
                      (5.0, 0.291), (10.0, 0.312), (1e12, 1 / 3)]  # fmt: skip


@pytest.mark.parametrize(("aspect", "beta"), SAINT_VENANT_TABLE)
def test_rectangle_torsion_matches_the_saint_venant_table(aspect: float, beta: float) -> None:
    # the table is rounded to 3–4 digits: half a unit of its last digit
    tol = 5e-5 if aspect == 1.0 else 5e-4
    assert rectangle_torsion_beta(aspect) == pytest.approx(beta, abs=tol)
    r = Rectangle(width=0.01 * aspect, height=0.01) if aspect < 1e6 else None
    if r is not None:
        assert r.J == pytest.approx(beta * r.width * r.height**3, abs=tol * r.width * 1e-6)
        # orientation does not change J
        assert Rectangle(width=r.height, height=r.width).J == pytest.approx(r.J, rel=1e-15)


def _prandtl_fd(b: float, t: float, n: int) -> float:
    """J = 2 ∫ φ dA with ∇²φ = −2 on [0,b]×[0,t], φ = 0 on the boundary (5-point FD)."""
    nx, ny = n * round(b / t), n
    hx, hy = b / (nx + 1), t / (ny + 1)
    Dx = sp.diags([1.0, -2.0, 1.0], [-1, 0, 1], shape=(nx, nx)) / hx**2
    Dy = sp.diags([1.0, -2.0, 1.0], [-1, 0, 1], shape=(ny, ny)) / hy**2
    L = sp.kron(sp.identity(ny), Dx) + sp.kron(Dy, sp.identity(nx))
    phi = spla.spsolve(L.tocsc(), -2.0 * np.ones(nx * ny))
    return float(2.0 * phi.sum() * hx * hy)


@pytest.mark.parametrize("aspect", [1.0, 2.0, 3.0])
def test_rectangle_torsion_matches_a_finite_difference_prandtl_solution(aspect: float) -> None:
    b, t = aspect * 0.01, 0.01
    # second-order FD and trapezoid sum, Richardson-extrapolated (h → h/2)
    coarse, fine = _prandtl_fd(b, t, 39), _prandtl_fd(b, t, 79)
    J_fd = (4 * fine - coarse) / 3
    assert Rectangle(width=b, height=t).J == pytest.approx(J_fd, rel=1e-5)


def test_hollow_circle_torsion_and_polar_moment() -> None:
    r, ri = 0.1, 0.07
    c = Circle(r, inner_radius=ri)
    assert c.J == pytest.approx(math.pi * (r**4 - ri**4) / 2, rel=1e-15)
    assert c.area == pytest.approx(math.pi * (r * r - ri * ri), rel=1e-15)
    assert c.outer_area == pytest.approx(math.pi * r * r, rel=1e-15)


def test_cowper_shear_coefficients() -> None:
    nu = 0.3
    # Cowper (1966) table values at ν = 0.3: solid circle 0.886, rectangle 0.850
    assert Circle(0.1).shear_factors(nu)[0] == pytest.approx(0.886, abs=5e-4)
    assert Rectangle(0.02, 0.01).shear_factors(nu)[1] == pytest.approx(0.850, abs=5e-4)
    # the tube tends to Cowper's thin-walled tube 2(1+ν)/(4+3ν) as r_i → r
    thin = Circle(0.1, inner_radius=0.1 * (1 - 1e-7)).shear_factors(nu)[0]
    assert thin == pytest.approx(2 * (1 + nu) / (4 + 3 * nu), rel=1e-6)
    # and to the solid circle as r_i → 0
    solid = Circle(0.1).shear_factors(nu)[0]
    assert Circle(0.1, inner_radius=1e-6).shear_factors(nu)[0] == pytest.approx(solid, rel=1e-9)
    with pytest.raises(ConfigError, match="ellipse"):
        Ellipse(0.01, 0.02).shear_factors(nu)


@pytest.mark.parametrize("section", SECTIONS, ids=repr)
def test_drag_width_is_the_projected_outline(section: Section) -> None:
    P = np.vstack(section.outline(40000))
    for angle in np.linspace(0.0, np.pi, 7):
        flow = np.array([np.cos(angle), np.sin(angle)])
        normal = np.array([-flow[1], flow[0]])
        extent = P @ normal
        width = float(section.drag_width(flow))
        assert width == pytest.approx(extent.max() - extent.min(), rel=1e-7)
        # the flow speed does not matter, only its direction
        assert float(section.drag_width(3.0 * flow)) == pytest.approx(width, rel=1e-14)


def test_drag_width_of_the_circle_is_today_2r() -> None:
    assert Circle(0.1).characteristic_width == 0.2
    assert Rectangle(width=0.03, height=0.01).characteristic_width == pytest.approx(0.03)


def test_taper_interpolates_parameters_and_integrals_follow() -> None:
    r0, r1 = 0.1, 0.04
    taper = Taper(Circle(r0), Circle(r1))
    s, w = np.polynomial.legendre.leggauss(5)
    s, w = (s + 1) / 2, w / 2
    # ∫₀¹ π r(s)⁴/4 ds for linear r(s) (exact with 5 Gauss points: a quartic)
    exact = math.pi * (r0**5 - r1**5) / (20 * (r0 - r1))
    assert sum(wi * taper.at(si).Iy for si, wi in zip(s, w, strict=True)) == pytest.approx(
        exact, rel=1e-14
    )
    rect = Taper(Rectangle(0.02, 0.01), Rectangle(0.01, 0.004)).at(0.25)
    assert (rect.width, rect.height) == pytest.approx((0.0175, 0.0085), rel=1e-15)  # type: ignore[attr-defined]
    tube = Taper(Circle(0.1, 0.05), Circle(0.06, 0.02)).at(0.5)
    assert tube.inner_radius == pytest.approx(0.035, rel=1e-15)  # type: ignore[attr-defined]
    ell = Taper(Ellipse(0.02, 0.04), Ellipse(0.01, 0.01)).at(1.0)
    assert (ell.a_y, ell.a_z) == (0.01, 0.01)  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="same shape"):
        Taper(Circle(0.1), Ellipse(0.1, 0.1))
    with pytest.raises(ValueError, match="s:"):
        taper.at(1.5)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Circle(0.1, inner_radius=0.1), "inner_radius"),
        (lambda: Circle(-0.1), "radius"),
        (lambda: Rectangle(width=0.0, height=0.01), "width"),
        (lambda: Rectangle(width=0.01, height=float("nan")), "height"),
        (lambda: Ellipse(0.01, -1.0), r"semi_axes\[1\]"),
    ],
)
def test_invalid_sections_raise_one_line_config_errors(make: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        make()  # type: ignore[operator]
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("added_mass", [False, True])
def test_solid_circle_reproduces_todays_cross_section_matrices(added_mass: bool) -> None:
    cfg = octopus_arm(environment={"added_mass": added_mass, "fluid_density": 1000.0})
    rod, env = cfg.rod, cfg.environment
    reference = cross_section_matrices(cfg)
    ours = section_matrices(
        Circle(rod.radius),
        density=rod.density,
        youngs_modulus=rod.youngs_modulus,
        poisson_ratio=rod.poisson_ratio,
        shear_viscosity=rod.shear_viscosity,
        fluid_density=env.fluid_density,
        added_mass=env.added_mass,
    )
    assert sorted(ours) == sorted(reference)
    for key, value in reference.items():
        scale = max(1.0, float(np.abs(value).max()))
        assert np.abs(ours[key] - value).max() <= 1e-15 * scale, key
    assert np.count_nonzero(ours["added"]) == (4 if added_mass else 0)


def test_new_shapes_matrices_use_torsion_constant_and_cowper() -> None:
    r = Rectangle(width=0.03, height=0.01)
    E, nu, mu = 1e6, 0.3, 10.0
    m = section_matrices(
        r, density=1000.0, youngs_modulus=E, poisson_ratio=nu, shear_viscosity=mu,
        shear_factor="cowper",
    )  # fmt: skip
    G = E / (2 * (1 + nu))
    kappa = 10 * (1 + nu) / (12 + 11 * nu)
    A = 0.03 * 0.01
    assert np.diag(m["stiffness"]) == pytest.approx(
        [G * r.J, E * 0.01 * 0.03**3 / 12, E * 0.03 * 0.01**3 / 12, E * A, kappa * G * A,
         kappa * G * A], rel=1e-14)  # fmt: skip
    # rotary inertia is polar (J_p = I_y + I_z), torsional stiffness the smaller J
    assert m["inertia"][0, 0] == pytest.approx(1000.0 * (r.Iy + r.Iz), rel=1e-15)
    assert r.J < r.polar
    # docs/rods.md: J / J_p = 0.32 for w/h = 3 (β(3) = 0.263 of the table)
    assert r.J / r.polar == pytest.approx(0.32, abs=5e-3)
    expected = mu * np.array([r.J, 3 * r.Iy, 3 * r.Iz, 3 * A, kappa * A, kappa * A])
    assert np.diag(m["viscosity"]) == pytest.approx(expected, rel=1e-14)
    with pytest.raises(ConfigError, match="rectangle"):
        added_mass_matrix(r, 1000.0)
    e = Ellipse(a_y=0.01, a_z=0.03)
    added = np.diag(added_mass_matrix(e, 1000.0))
    # potential flow: an ellipse moving along y carries ρ π a_z², along z ρ π a_y²
    assert added[4:] == pytest.approx(1000.0 * math.pi * np.array([0.03**2, 0.01**2]), rel=1e-15)
    tube = Circle(0.1, inner_radius=0.05)
    assert np.diag(added_mass_matrix(tube, 1000.0))[4] == pytest.approx(1000 * math.pi * 0.01)
