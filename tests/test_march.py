"""One march of g(X): every user of a variable-strain section's pose gets the same numbers,
and that march converges at 4th order to an independent fine integration (issue 24).

Reference: scipy DOP853 (rtol 1e-12) of g' = g ξ̂(X) with ξ(X) = ξ0 + B Φ(X/ℓ) q and
Φ written here from numpy.polynomial (shifted Legendre P_k(2s − 1) and Chebyshev
T_k(2s − 1), docs/rods.md), not from pcs_sym.bases.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import pytest
from numpy.polynomial import chebyshev, legendre
from scipy.integrate import solve_ivp

import pcs_sym
from pcs_sym.algorithms import gvs
from pcs_sym.algorithms.sweeps import Sweep

ELL = 0.2
COEFFICIENT = 5.0  # 1/m: bending about y and z, every coefficient
TIP_FORCE = np.array([1.0, 2.0, 3.0])  # N, base frame (dead load)


CASES = [("constant", 0), ("legendre", 1), ("legendre", 2), ("legendre", 3), ("chebyshev", 1)]


def _xi(X: float, q: np.ndarray, kind: str, p: int) -> np.ndarray:
    """ξ(X) of a spatial section (all six modes, mode-major coefficients)."""
    val = chebyshev.chebval if kind == "chebyshev" else legendre.legval
    xi = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    for j in range(6):
        xi[j] += val(2.0 * X / ELL - 1.0, q[j * (p + 1) : (j + 1) * (p + 1)])
    return xi


def reference_pose(q: np.ndarray, kind: str, p: int) -> np.ndarray:
    """g(ℓ) by DOP853 at rtol 1e-12 of g' = g ξ̂."""

    def rhs(X: float, y: np.ndarray) -> np.ndarray:
        g = np.eye(4)
        g[:3] = y.reshape(3, 4)
        xi = _xi(X, q, kind, p)
        (kx, ky, kz), e = xi[:3], xi[3:]
        H = np.zeros((4, 4))
        H[:3, :3] = [[0, -kz, ky], [kz, 0, -kx], [-ky, kx, 0]]
        H[:3, 3] = e
        return (g @ H)[:3].ravel()

    sol = solve_ivp(rhs, (0.0, ELL), np.eye(4)[:3].ravel(), "DOP853", rtol=1e-12, atol=1e-14)
    g = np.eye(4)
    g[:3] = sol.y[:, -1].reshape(3, 4)
    return g


@pytest.fixture(scope="module", params=CASES, ids=[f"{k}{p}" for k, p in CASES])
def section(request: pytest.FixtureRequest) -> tuple[tuple[str, int], pcs_sym.PCSModel, Any]:
    """One 0.2 m spatial section of a basis of degree p, a tip dead load, the bending state."""
    kind, p = request.param
    basis = "constant" if p == 0 else {"kind": kind, "degree": p}
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "length": ELL, "strain_basis": basis},
        loads=[{"kind": "tip_wrench", "force": list(TIP_FORCE), "frame": "base"}],
    )
    model = pcs_sym.build_model(cfg)
    q = np.zeros(model.n)
    for mode in ("ky", "kz"):
        for k in range(p + 1):
            q[model.basis.index(0, mode, k)] = COEFFICIENT
    return (kind, p), model, q


def _base_pose(model: pcs_sym.PCSModel, q: np.ndarray) -> np.ndarray:
    return np.linalg.inv(np.asarray(model.model.g_r)) @ np.asarray(model.tip_pose(q))


def test_dynamics_loads_tip_pose_and_backbone_share_one_march(section) -> None:
    _, model, q = section
    g = _base_pose(model, q)
    kern = Sweep(model.model).kernels_of(0)
    _, _, _, R_E, t_E, _ = kern.mass(q, ELL, np.ones((6, kern.P)))  # the dynamics' g(ℓ)
    R_p, t_p, _ = kern.point(q, ELL, ELL)  # the point loads' g(ℓ)
    p_W = np.asarray(model.backbone(q))[:, -1]
    np.testing.assert_allclose(np.asarray(R_E), g[:3, :3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(t_E).ravel(), g[:3, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(R_p), g[:3, :3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(t_p).ravel(), g[:3, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(p_W, np.asarray(model.tip_pose(q))[:3, 3], rtol=0, atol=1e-12)
    # the transported tip load is J(ℓ)ᵀ (0, Rᵀ f) with tip_pose's J and R
    J = np.asarray(model.tip_jacobian(q))
    wrench = np.concatenate([np.zeros(3), g[:3, :3].T @ TIP_FORCE])
    F = np.asarray(model.F(q)).ravel()
    np.testing.assert_allclose(F, J.T @ wrench, rtol=0, atol=1e-12 * np.abs(F).max())


def test_default_steps_within_1e5_of_the_section_length(section) -> None:
    (kind, p), model, q = section
    err = np.linalg.norm(_base_pose(model, q)[:3, 3] - reference_pose(q, kind, p)[:3, 3]) / ELL
    assert err < (1e-12 if p == 0 else 1e-5), err


def test_the_march_converges_at_fourth_order(section) -> None:
    (kind, p), model, q = section
    layout = model.basis
    ref = reference_pose(q, kind, p)
    errors = []
    for K in (4, 8, 16, 32):
        ((g, _, _),) = gvs.march(
            layout.basis, layout.modes, model.model.section_rest(0), q, q, ELL, [1.0],
            rates=False, steps=K,
        )  # fmt: skip
        errors.append(float(np.linalg.norm(np.asarray(g)[:3, 3] - ref[:3, 3])))
    if p == 0:  # a constant strain: one Magnus step is exact
        assert max(errors) < 1e-13
        return
    rates = [a / b for a, b in zip(errors, errors[1:], strict=False)]
    assert all(12.0 < r < 20.0 for r in rates), (errors, rates)


def test_symbolic_point_equals_the_numeric_march_inside_a_section(section) -> None:
    """A point load at 0.37 ℓ sits on the same grid as rod_poses' point there."""
    _, model, q = section
    kern = Sweep(model.model).kernels_of(0)
    X = 0.37 * ELL
    _, t_p, _ = kern.point(q, X, ELL)
    from pcs_sym.algorithms.kinematics import locations, rod_poses

    (g,) = rod_poses(model.model, q, locations(model.model, [X]))
    np.testing.assert_allclose(np.asarray(t_p).ravel(), np.asarray(ca.evalf(g))[:3, 3], atol=1e-12)
