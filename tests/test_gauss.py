"""Gauss–Legendre collocation on the compiled loop (``method="gauss"``, pcs_sym.integrators).

The canonical right-hand side rests on the Lagrangian property Ṁ = C + Cᵀ: checked first
against finite differences of M and of p = M q̇ along a tight CVODES trajectory. Then the
method itself on one undamped, gravity-free planar section under its dead tip load (a
conservative system, energy = kinetic + elastic + load potential): the step map is
symplectic in (q, p) (RK4's is not), the energy error stays bounded over 4000 steps near
RK4's stability limit while RK4's drifts, and the observed order against a tight CVODES
reference is 2s (s = 1: 2, s = 2: 4).
"""

from __future__ import annotations

import shutil

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.integrators import canonical_rhs, gauss_tableau, run_gauss
from pcs_sym.simulate import closed_loop, simulate

from .conftest import section_pd_loop

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")


@pytest.fixture(scope="module")
def free_loop():
    """One undamped section, gravity off, no controller (the dead tip load stays)."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "strain_modes": "planar", "shear_viscosity": 0.0},
        environment={"gravity": [0.0, 0.0, 0.0]},
    )
    return closed_loop(pcs_sym.build_model(cfg))


@pytest.fixture(scope="module")
def pd_loop():
    """One damped section under gravity and PD with gravity compensation."""
    return section_pd_loop()


X0 = np.array([2.0, 0.05, 0.0, 1.0, 0.0, 0.3])  # bent, stretched, moving


def _energy(loop, tr):
    E = loop.model.energy.map(len(tr.t))(tr.q.T, tr.dq.T)[0]
    return np.asarray(E).ravel()


def test_gauss_tableau_is_the_collocation_method():
    # s = 2: c = 1/2 ∓ √3/6, b = 1/2, A = [[1/4, 1/4 − √3/6], [1/4 + √3/6, 1/4]]
    A, b, c = gauss_tableau(2)
    r = np.sqrt(3) / 6
    assert np.allclose(c, [0.5 - r, 0.5 + r], atol=1e-15)
    assert np.allclose(b, [0.5, 0.5], atol=1e-15)
    assert np.allclose(A, [[0.25, 0.25 - r], [0.25 + r, 0.25]], atol=1e-15)
    # order conditions B(2s) and C(s) for s = 3: Σ b c^(k−1) = 1/k, Σ_j a_ij c_j^(k−1) = c_i^k/k
    A, b, c = gauss_tableau(3)
    for k in range(1, 7):
        assert abs(b @ c ** (k - 1) - 1 / k) < 1e-14
    for k in range(1, 4):
        assert np.allclose(A @ c ** (k - 1), c**k / k, atol=1e-14)


def test_mdot_is_c_plus_c_transpose(pd_loop):
    """Ṁ = C + Cᵀ: directional central differences of M along q̇ against C̄ + C̄ᵀ."""
    model = pd_loop.model
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, dq = rng.uniform(-1, 1, model.n), rng.uniform(-1, 1, model.n)
        eps = 1e-6
        M_dot = (np.asarray(model.M(q + eps * dq)) - np.asarray(model.M(q - eps * dq))) / (2 * eps)
        C = np.asarray(model.C(q, dq))
        assert np.max(np.abs(M_dot - C - C.T)) <= 1e-7 * np.max(np.abs(M_dot))


def test_canonical_rhs_equals_the_rate_of_p_along_a_trajectory(pd_loop):
    """ṗ from the canonical RHS against central differences of p = M(q) q̇ (CVODES 1e-12)."""
    model, n = pd_loop.model, pd_loop.model.n
    x0 = np.concatenate([X0, np.zeros(pd_loop.n_z)])
    d = 1e-3
    tr = simulate(pd_loop, 0.3, x0, method="cvodes", rtol=1e-12, atol=1e-14, dt_out=d)
    p = np.array([np.asarray(model.M(q)) @ dq for q, dq in zip(tr.q, tr.dq, strict=True)])
    g = canonical_rhs(pd_loop)
    for k in (50, 150, 250):
        w = np.concatenate([tr.q[k], p[k], tr.z[k]])
        w_dot = np.asarray(g(tr.t[k], w)).ravel()
        assert np.allclose(w_dot[:n], tr.dq[k], rtol=1e-10, atol=1e-12)  # q̇ = M⁻¹ p
        p_dot_fd = (p[k + 1] - p[k - 1]) / (2 * d)  # O(d²) truncation
        assert np.max(np.abs(w_dot[n : 2 * n] - p_dot_fd)) <= 1e-5 * np.max(np.abs(p_dot_fd))


def _one_step_map(loop, step):
    """Jacobian ∂w₁/∂w₀ of one step at t = 0 (CasADi AD through the Newton solve)."""
    w = ca.MX.sym("w", loop.nx)
    return ca.Function("phi", [w], [ca.jacobian(step(w), w)])


def test_the_gauss_step_is_symplectic_and_rk4s_is_not(free_loop):
    """Φᵀ J Φ = J for the Gauss step map in (q, p) (round-off), not for RK4 at the same h."""
    from pcs_sym.integrators import _gauss_function, canonical_jacobian

    n, nx, h = free_loop.model.n, free_loop.nx, 0.05
    g = canonical_rhs(free_loop)
    chunk = _gauss_function(g, canonical_jacobian(free_loop), 2, nx)
    H = np.zeros((1, chunk.size1_in(1) * chunk.size2_in(1)))
    H[0, 0] = h

    def gauss(w):
        return chunk(ca.vertcat(0.0, w, 0.0), H)[1 : nx + 1, 0]

    def rk4(w):
        k1 = g(0, w)
        k2 = g(h / 2, w + h / 2 * k1)
        k3 = g(h / 2, w + h / 2 * k2)
        k4 = g(h, w + h * k3)
        return w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    J = np.block([[np.zeros((n, n)), np.eye(n)], [-np.eye(n), np.zeros((n, n))]])
    model = free_loop.model
    phi_g, phi_rk = _one_step_map(free_loop, gauss), _one_step_map(free_loop, rk4)
    for x in (X0, np.array([-1.0, 0.02, 0.01, -2.0, 0.5, 0.0])):
        w0 = np.concatenate([x[:n], np.asarray(model.M(x[:n])) @ x[n:]])
        P = np.asarray(phi_g(w0))
        assert np.max(np.abs(P.T @ J @ P - J)) < 1e-10
        R = np.asarray(phi_rk(w0))
        assert np.max(np.abs(R.T @ J @ R - J)) > 1e-3  # RK4: not symplectic


@needs_gcc
def test_gauss_energy_error_stays_bounded_while_rk4_drifts(free_loop):
    """4000 steps of 50 ms (0.59 × RK4's limit at x0, 84.5 ms), 200 s: the conservative rod.

    Measured (2026-12-16): Gauss mean relative energy error 5.1e-4 over the first tenth and
    5.3e-4 over the last (max 1.8e-3); RK4 0.254 then 0.311 (energy drains monotonically).
    """
    h = 0.05
    gauss = simulate(free_loop, 4000 * h, X0, method="gauss", dt=h, dt_out=h)
    rk4 = simulate(free_loop, 4000 * h, X0, method="rk4", dt=h, dt_out=h)
    assert gauss.success and rk4.success and len(gauss.t) == 4001
    assert gauss.extras["dt"] == pytest.approx(h) and gauss.extras["order"] == 4
    limit = rk4.extras["stability"]["dt_limit_s"]
    assert 0.5 * limit < h < limit
    tenth = 400
    errs = {}
    for name, tr in (("gauss", gauss), ("rk4", rk4)):
        E = _energy(free_loop, tr)
        err = np.abs(E - E[0]) / abs(E[0])
        errs[name] = (err[:tenth].mean(), err[-tenth:].mean(), err.max())
    g_first, g_last, g_max = errs["gauss"]
    r_first, r_last, _ = errs["rk4"]
    assert g_max < 5e-3, errs  # bounded ...
    assert g_last < 1.5 * g_first, errs  # ... without drift
    assert r_last > 1.1 * r_first and r_last > 20 * g_max, errs  # RK4 drifts
    E_rk = _energy(free_loop, rk4)
    assert np.all(np.diff(E_rk[::100]) < 0)  # RK4 dissipates near its limit


@needs_gcc
@pytest.mark.parametrize(("stages", "h0"), [(1, 0.004), (2, 0.02)])
def test_gauss_converges_at_order_2s(free_loop, stages, h0):
    """Final state after 1 s at h0 and h0/2 against CVODES at rtol 1e-12: order 2s ± 0.4.

    h0 keeps h|λ|max ≤ 0.7 (|λ|max = 33 rad/s), inside the asymptotic range.
    """
    T = 1.0
    ref = simulate(free_loop, T, X0, method="cvodes", rtol=1e-12, atol=1e-14, dt_out=0.1)
    errors = []
    for h in (h0, h0 / 2):
        t_grid = np.linspace(0.0, T, int(round(T / h)) + 1)
        t, X, _, steps, ok, msg, extras = run_gauss(free_loop, t_grid, X0, h, stages)
        assert ok, msg
        assert steps == len(t_grid) - 1 and extras["newton_residual"] < 1e-10
        errors.append(np.max(np.abs(X[-1] - ref.x[-1])))
    order = np.log2(errors[0] / errors[1])
    assert abs(order - 2 * stages) < 0.4, (errors, order)


@needs_gcc
def test_gauss_takes_any_step_and_reports_it(free_loop):
    """A-stable: 250 ms (about 3× RK4's limit) is refused for rk4, taken by gauss from rest.

    The step is limited only by the convergence of the simplified Newton iteration: from a
    fast-moving state (strain rates up to 1 s⁻¹) 250 ms is too far, and the run stops with
    the reason (success False) instead of returning unconverged stages.
    """
    from pcs_sym.errors import UsageError

    h, T = 0.25, 5.0
    x0 = np.zeros(free_loop.nx)  # the straight rod at rest under its tip load: it swings
    tr = simulate(free_loop, T, x0, method="gauss", dt_out=h, dt=h)
    assert tr.success, tr.message
    assert tr.extras["dt"] == h and tr.summary()["dt"] == h
    assert tr.extras["newton_residual"] < 1e-10
    assert tr.summary()["newton_residual"] == tr.extras["newton_residual"]
    total, kinetic = free_loop.model.energy.map(len(tr.t))(tr.q.T, tr.dq.T)[:2]
    total, kinetic = np.asarray(total).ravel(), np.asarray(kinetic).ravel()
    # still conservative: measured 1.3e-4 J against a kinetic-energy swing of 0.75 J
    assert np.max(np.abs(total - total[0])) < 1e-3 * np.max(kinetic)
    with pytest.raises(UsageError, match="stability limit"):
        simulate(free_loop, T, x0, method="rk4", dt_out=h, dt=h)
    fast = simulate(free_loop, T, X0, method="gauss", dt_out=h, dt=h)
    assert not fast.success and "Newton did not converge" in fast.message
    assert 1 <= len(fast.t) < len(tr.t) and np.all(np.isfinite(fast.x))


@needs_gcc
def test_gauss_with_a_law_and_integral_states_matches_cvodes():
    """PID with gravity compensation (z = ∫q̃ in w) on a damped section: 0.5 s at h = 5 ms
    against CVODES at rtol 1e-11: states within 1e-7 of their scale (measured 2.9e-9)."""
    loop = section_pd_loop(Ki=1.0)
    assert loop.n_z == loop.model.n
    ref = simulate(loop, 0.5, method="cvodes", rtol=1e-11, atol=1e-13, dt_out=0.01)
    tr = simulate(loop, 0.5, method="gauss", dt=0.005, dt_out=0.01)
    assert tr.success and tr.extras["steps_per_sample"] == 2, tr.message
    assert np.max(np.abs(tr.x - ref.x)) < 1e-7 * np.max(np.abs(ref.x))
