"""The groundwork assembled into a cantilever: geometry + bases + Magnus give the classical
deflections (a preview of the integration into the model; issue "Rods as users build them").

A static cantilever by virtual work on the strain coordinates: K q = J(L)ᵀ ℱ(L) + ∫ Jᵀ f dX,
with K = Σ_k w_k ℓ (BΦ_k)ᵀ Σ(X_k) (BΦ_k) (Gauss quadrature of the per-point stiffness of
:func:`pcs_sym.geometry.stiffness_matrix`), J from :mod:`pcs_sym.magnus`, dead loads given in
the base frame and rotated into the body frame. References (written here, independent):
Timoshenko's cantilever δ = ∫ P(L − X)²/(E I) dX + ∫ P/(G A) dX (unit-load method) and, for
its own weight, w L⁴/(8 E I) + w L²/(2 G A).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from pcs_sym.bases import StrainBasis, strain_basis
from pcs_sym.geometry import Circle, Rectangle, Section, Taper, shear_modulus, stiffness_matrix
from pcs_sym.magnus import integrate, section_strain

PLANAR = [2, 3, 4]  # kz, ex, ey: bending in the x–y plane
XI_REST = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
E, NU = 1.0e6, 0.45


@dataclass
class Piece:
    """One section of a rod: length, section (tapered or not), Young's modulus, basis."""

    length: float
    taper: Taper
    basis: StrainBasis
    youngs_modulus: float = E
    modes: list[int] = field(default_factory=lambda: list(PLANAR))
    xi_rest: np.ndarray = field(default_factory=lambda: XI_REST.copy())


def tip_deflection(
    pieces: list[Piece], tip_force: float = 0.0, weight: float = 0.0, sub: int = 8
) -> float:
    """y of the tip (base frame) under a dead tip force and a weight per length along +y."""
    return float(cantilever(pieces, tip_force, weight, sub)[0][1])


def cantilever(
    pieces: list[Piece],
    tip_force: float = 0.0,
    weight: float = 0.0,
    sub: int = 8,
    direction: tuple[float, float, float] = (0.0, 1.0, 0.0),
    steps: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """(tip position, q) of the static equilibrium; loads along ``direction`` (base frame)."""
    dofs = [p.basis.dof(len(p.modes)) for p in pieces]
    n = sum(dofs)
    offsets = np.cumsum([0, *dofs])
    q = ca.SX.sym("q", n)
    total = sum(p.length for p in pieces)
    K = np.zeros((n, n))
    s_nodes, s_weights = np.polynomial.legendre.leggauss(12)
    s_nodes, s_weights = (s_nodes + 1) / 2, s_weights / 2
    g, J = ca.DM.eye(4), ca.DM.zeros(6, n)
    Q = ca.DM.zeros(n, 1)
    X0 = 0.0
    f_W = ca.DM(direction)
    for p, off in zip(pieces, offsets, strict=False):
        sl = slice(int(off), int(off) + p.basis.dof(len(p.modes)))
        for s, w in zip(s_nodes, s_weights, strict=True):
            Sigma = stiffness_matrix(p.taper.at(s), p.youngs_modulus, NU)
            BPhi = p.basis.strain_matrix(s, p.modes)
            K[sl, sl] += w * p.length * BPhi.T @ Sigma @ BPhi
        strain = section_strain(
            p.basis, p.modes, q, p.length, xi_rest=p.xi_rest, X0=X0, offset=sl.start
        )
        gs, Js = integrate(strain, X0, X0 + p.length, sub, g, J)
        # own weight: composite Simpson over the sub-interval ends
        h = p.length / sub
        for k, (gk, Jk) in enumerate(zip(gs, Js, strict=True)):
            c = 1 if k in (0, sub) else (4 if k % 2 else 2)
            wrench = ca.vertcat(ca.DM.zeros(3, 1), ca.mtimes(gk[0:3, 0:3].T, weight * f_W))
            Q += (h / 3) * c * ca.mtimes(Jk.T, wrench)
        g, J = gs[-1], Js[-1]
        X0 += p.length
    assert math.isclose(X0, total)
    tip = ca.vertcat(ca.DM.zeros(3, 1), ca.mtimes(g[0:3, 0:3].T, tip_force * f_W))
    # load continuation: K q = λ (Q + Jᵀ ℱ) for λ = 1/steps … 1, each from the last q
    lam = ca.SX.sym("lam")
    residual = ca.mtimes(ca.DM(K), q) - lam * (Q + ca.mtimes(J.T, tip))
    solve = ca.rootfinder(
        "statics", "newton", ca.Function("r", [q, lam], [residual]), {"abstol": 1e-13}
    )
    q_star = ca.DM.zeros(n, 1)
    for k in range(1, steps + 1):
        q_star = solve(q_star, k / steps)
    tip_position = np.asarray(ca.Function("p", [q], [g[0:3, 3]])(q_star)).ravel()
    return tip_position, np.asarray(q_star).ravel()


def timoshenko(taper: Taper, length: float, P: float, E_of_X=None) -> float:
    """δ = ∫ P (L − X)² / (E I_z) dX + ∫ P / (G A) dX for a tip load P along y."""

    def E_at(X: float) -> float:
        return E if E_of_X is None else float(E_of_X(X))

    def section(X: float) -> Section:
        return taper.at(X / length)

    bend = quad(lambda X: P * (length - X) ** 2 / (E_at(X) * section(X).Iz), 0, length,
                epsabs=0, epsrel=1e-12, points=[length / 2])[0]  # fmt: skip
    shear = quad(lambda X: P / (shear_modulus(E_at(X), NU) * section(X).area), 0, length,
                 epsabs=0, epsrel=1e-12, points=[length / 2])[0]  # fmt: skip
    return bend + shear


LENGTH = 0.5
ARM = Taper.uniform(Circle(0.02))


def small_load(taper: Taper, fraction: float = 1e-3) -> float:
    """A tip force giving a deflection of about ``fraction`` L (geometric nonlinearity ≈ 1e-6)."""
    return fraction * LENGTH / timoshenko(taper, LENGTH, 1.0)


def test_one_linear_element_captures_the_tip_load_that_pcs_misses_by_25_percent() -> None:
    P = small_load(ARM)
    exact = timoshenko(ARM, LENGTH, P)
    pcs = tip_deflection([Piece(LENGTH, ARM, strain_basis())], tip_force=P)
    linear = tip_deflection([Piece(LENGTH, ARM, strain_basis("legendre", 1))], tip_force=P)
    bending = P * LENGTH**3 / (3 * E * ARM.base.Iz)
    shear = exact - bending
    # PCS with one section: constant curvature PL/(2EI), bending deflection PL³/(4EI)
    assert pcs == pytest.approx(0.75 * bending + shear, rel=1e-4)
    assert (exact - pcs) / exact == pytest.approx(0.25 * bending / exact, rel=1e-3)
    # one Legendre p = 1 element: the exact linear curvature (small geometric nonlinearity)
    assert linear == pytest.approx(exact, rel=1e-4)


def test_one_quadratic_element_captures_the_own_weight() -> None:
    w = 1e-3 * LENGTH / (LENGTH**4 / (8 * E * ARM.base.Iz))
    G, A, I = shear_modulus(E, NU), ARM.base.area, ARM.base.Iz
    exact = w * LENGTH**4 / (8 * E * I) + w * LENGTH**2 / (2 * G * A)
    s = np.linspace(0.0, 1.0, 11)
    kappa = w * (LENGTH * (1 - s)) ** 2 / (2 * E * I)  # the own-weight curvature, quadratic
    errors = {}
    for degree in (1, 2):
        basis = strain_basis("legendre", degree)
        # 16 sub-intervals: the composite Simpson rule of the weight is then 1e-5 accurate
        tip_position, q = cantilever([Piece(LENGTH, ARM, basis)], weight=w, sub=16)
        tip = tip_position[1]
        # the tip deflection is exact already for p = 1 (its virtual-work dual, a tip load,
        # has linear curvature: Galerkin is exact for it); the curvature field needs p = 2
        assert tip == pytest.approx(exact, rel=1e-4)
        kz = np.array([(basis.strain_matrix(si, PLANAR) @ q)[2] for si in s])
        errors[degree] = np.abs(kz - kappa).max() / kappa.max()
    assert errors[2] < 1e-4
    assert errors[1] > 5e-2


@pytest.mark.parametrize(
    "section",
    [
        Circle(0.02, inner_radius=0.015),
        Rectangle(width=0.03, height=0.01),
        Rectangle(width=0.01, height=0.03),
    ],  # fmt: skip
    ids=repr,
)
def test_hollow_and_rectangular_sections_bend_with_their_I_and_A(section: Section) -> None:
    taper = Taper.uniform(section)
    P = small_load(taper)
    expected = P * LENGTH**3 / (3 * E * section.Iz) + P * LENGTH / (
        shear_modulus(E, NU) * section.area
    )
    got = tip_deflection([Piece(LENGTH, taper, strain_basis("legendre", 1))], tip_force=P)
    assert got == pytest.approx(expected, rel=1e-4)


TAPER = Taper(Circle(0.03), Circle(0.012))
# docs/rods.md: relative tip error (computed − exact)/exact of the tapered arm, by DoF
TAPER_TABLE = {
    ("legendre", 1): -1.33e-2,
    ("legendre", 2): -1.12e-2,
    ("legendre", 3): -3.66e-3,
    ("legendre", 4): -7.37e-4,
    ("pcs", 5): -1.07e-2,
    ("pcs", 10): -3.16e-3,
    ("pcs", 20): -8.28e-4,
}


def taper_error(kind: str, count: int) -> tuple[int, float]:
    """(DoF, relative tip error) of the tapered arm: one Legendre element of degree ``count``
    or ``count`` PCS sections, each PCS section with the section's own taper."""
    P = small_load(TAPER)
    exact = timoshenko(TAPER, LENGTH, P)
    if kind == "legendre":
        pieces = [Piece(LENGTH, TAPER, strain_basis("legendre", count))]
        # the Magnus sub-intervals must resolve the basis: 4 (p + 1) per element (at p = 5,
        # 8 sub-intervals still leave 2e-4 of quadrature error in the generalized force)
        got = tip_deflection(pieces, tip_force=P, sub=4 * (count + 1))
    else:
        pieces = [Piece(LENGTH / count, Taper(TAPER.at(i / count), TAPER.at((i + 1) / count)),
                        strain_basis()) for i in range(count)]  # fmt: skip
        got = tip_deflection(pieces, tip_force=P, sub=1)  # PCS: one Magnus step is exact
    dof = sum(p.basis.dof(len(p.modes)) for p in pieces)
    return dof, (got - exact) / exact


def test_tapered_arm_converges_to_the_unit_load_integral() -> None:
    errors = {key: taper_error(*key)[1] for key in TAPER_TABLE}
    assert errors == pytest.approx(TAPER_TABLE, rel=0.02)
    legendre = [abs(errors["legendre", p]) for p in (1, 2, 3, 4)]
    assert legendre == sorted(legendre, reverse=True)
    # at the same ≈ 0.08 % tip error PCS needs 60 DoF, one Legendre element 15
    assert abs(errors["pcs", 20]) < 2e-3 and abs(errors["legendre", 4]) < abs(errors["pcs", 20])


def test_two_materials_base_half_four_times_stiffer() -> None:
    half = LENGTH / 2
    pieces = [
        Piece(half, ARM, strain_basis("legendre", 1), youngs_modulus=4 * E),
        Piece(half, ARM, strain_basis("legendre", 1), youngs_modulus=E),
    ]
    P = small_load(ARM)
    exact = timoshenko(ARM, LENGTH, P, E_of_X=lambda X: 4 * E if X < half else E)
    assert tip_deflection(pieces, tip_force=P) == pytest.approx(exact, rel=1e-4)


def precurved_reference(kappa0: float, F: np.ndarray, section: Section) -> np.ndarray:
    """Tip (x, y) of a planar pre-curved shearable, extensible rod under a tip force F
    (base frame), by shooting on the base moment m(0) with ``solve_ivp`` (rtol 1e-12).

    θ' = κ* + m/(E I),  m' = −((1 + e_x) n_y − e_y n_x),  (n_x, n_y) = Rᵀ F,
    e_x = n_x/(E A),  e_y = n_y/(G A),  p' = R (1 + e_x, e_y);  m(L) = 0.
    """
    EI, EA, GA = E * section.Iz, E * section.area, shear_modulus(E, NU) * section.area

    def rhs(X: float, y: np.ndarray) -> np.ndarray:
        theta, m = y[0], y[1]
        c, s = math.cos(theta), math.sin(theta)
        nx, ny = c * F[0] + s * F[1], -s * F[0] + c * F[1]
        ex, ey = nx / EA, ny / GA
        return np.array([kappa0 + m / EI, -((1 + ex) * ny - ey * nx),
                         c * (1 + ex) - s * ey, s * (1 + ex) + c * ey])  # fmt: skip

    def shoot(m0: float) -> np.ndarray:
        sol = solve_ivp(rhs, (0, LENGTH), [0.0, m0, 0.0, 0.0], rtol=1e-12, atol=1e-14)
        return np.asarray(sol.y[:, -1])

    m0 = brentq(lambda m: shoot(m)[1], -50.0, 50.0, xtol=1e-14)
    return shoot(m0)[2:]


# measured: PCS 20 sections 1.9e-4 L (O(N⁻²): 3.1e-3, 7.8e-4, 1.9e-4 L at 5, 10, 20), one
# Legendre element of degree 2: 2.4e-5 L
@pytest.mark.parametrize(("kind", "count", "tol"), [("pcs", 20, 3e-4), ("legendre", 2, 5e-5)])
def test_loaded_quarter_circle_matches_a_shooting_solution(
    kind: str, count: int, tol: float
) -> None:
    kappa0 = math.pi / 2 / LENGTH  # unloaded: a quarter circle
    section = ARM.base
    rest = np.array([0.0, 0.0, kappa0, 1.0, 0.0, 0.0])
    F = np.array([0.0, -1.0, 0.0]) * E * section.Iz / LENGTH**2  # opens it by 0.23 L
    if kind == "pcs":
        pieces = [Piece(LENGTH / count, ARM, strain_basis(), xi_rest=rest) for _ in range(count)]
        sub = 1
    else:
        pieces = [Piece(LENGTH, ARM, strain_basis("legendre", count), xi_rest=rest)]
        sub = 8
    tip, _ = cantilever(
        pieces, tip_force=float(np.linalg.norm(F)), sub=sub, direction=(0, -1, 0), steps=4
    )
    reference = precurved_reference(kappa0, F, section)
    unloaded = np.array([1 / kappa0, 1 / kappa0])
    # a large deflection (docs/rods.md: 0.23 L)
    assert np.linalg.norm(reference - unloaded) == pytest.approx(0.23 * LENGTH, abs=5e-3 * LENGTH)
    assert np.linalg.norm(tip[:2] - reference) < tol * LENGTH


if __name__ == "__main__":
    # the table of docs/rods.md: PYTHONPATH=. python tests/test_rods_statics.py
    print("basis | DoF | relative tip error")
    for key in TAPER_TABLE:
        dof, err = taper_error(*key)
        label = f"Legendre p = {key[1]}, 1 element" if key[0] == "legendre" else f"PCS, {key[1]}"
        print(f"{label} | {dof} | {err:.3e}")
