"""``dopri5``: Dormand–Prince 5(4) with error control, the step loop in generated C.

The scheme on a linear ODE with an exact solution (run in CasADi's VM: nothing compiled):
its order (fixed steps through h_max), the order of its continuous extension, and that every
accepted step's true local error meets the tolerance; then the compiled method on a rod
against scipy's DOP853 at rtol 1e-12.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

import pcs_sym
from pcs_sym import embedded_rk as E
from pcs_sym.simulate import closed_loop, simulate

#: ẋ = J x + (0, 0, cos 3t): a rotation and a forced integrator, x(t) = (sin t, cos t, sin 3t / 3).
J = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
X0 = np.array([0.0, 1.0, 0.0])


def _linear():
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 3)
    f = ca.Function("f", [t, x], [ca.mtimes(ca.DM(J), x) + ca.vertcat(0, 0, ca.cos(3 * t))])
    return f, E.chunk_function(f, 3)


def _exact(t):
    t = np.asarray(t, dtype=float)
    return np.column_stack([np.sin(t), np.cos(t), np.sin(3 * t) / 3])


@pytest.fixture(scope="module")
def linear():
    return _linear()


def _run(linear, t_grid, rtol, atol, h_max=None):
    f, fn = linear
    return E.integrate(
        fn, f, t_grid, X0, rtol, atol, divergence=1e9, max_attempts=10**6, h_max=h_max
    )


def test_the_global_error_falls_at_fifth_order(linear):
    """Every step accepted (tolerances 1e30) and h = h_max: the error at T = 5 s (a step
    point) against the exact solution falls as h⁵ (slopes 4.8–5.2)."""
    errors = []
    for h in (0.2, 0.1, 0.05, 0.025):
        t, X, *_ = _run(linear, np.array([0.0, 5.0]), 1e30, 1e30, h_max=h)
        errors.append(np.max(np.abs(X[-1] - _exact(t)[-1])))
    slopes = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((4.8 < slopes) & (slopes < 5.2)), slopes


def test_the_dense_output_is_of_order_four_or_better(linear):
    """Samples between the steps (t = k·0.0137 s, never on a step point): their largest error
    falls at least as h⁴ (the continuous extension's order)."""
    grid = 0.0137 * np.arange(365)
    errors = []
    for h in (0.2, 0.1, 0.05):
        t, X, *_ = _run(linear, grid, 1e30, 1e30, h_max=h)
        assert np.array_equal(t, grid)
        errors.append(np.max(np.abs(X - _exact(t))))
    slopes = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(slopes > 3.8), slopes


@pytest.mark.parametrize("rtol", [1e-4, 1e-7, 1e-10])
def test_each_accepted_step_meets_the_tolerance(linear, rtol):
    """The true local error of every accepted step, x₅ − φ_h(x_old) with φ the exact flow
    from the step's start (not the pair's estimate), has the RMS norm of the controller
    (sc = atol + rtol max(|x_old|, |x_new|)) at most 1; and the global error stays within
    30 × rtol over 5 s."""
    f, fn = linear
    atol = rtol * 1e-2
    y = np.concatenate([[0.0, 1e-3, E.ERR_OLD, 0.0], X0, np.asarray(f(0.0, X0)).ravel()])
    p = np.array([5.0, rtol, atol, 5.0])
    worst, accepted = 0.0, 0
    while y[0] < 5.0:
        Y, D = (np.asarray(v) for v in fn(y, p))
        prev = np.hstack([y[:, None], Y[:, :-1]])
        for j in np.nonzero((D[0] > 0.5) & (D[1] > 0))[0]:
            t0, h, x_old, x_new = prev[0, j], D[1, j], prev[4:7, j], Y[4:7, j]
            # exact flow of the forced integrator from (t0, x_old) over h
            exact = expm(J * h) @ x_old
            exact[2] = x_old[2] + (np.sin(3 * (t0 + h)) - np.sin(3 * t0)) / 3
            sc = atol + rtol * np.maximum(np.abs(x_old), np.abs(x_new))
            worst = max(worst, float(np.sqrt(np.mean(((x_new - exact) / sc) ** 2))))
            accepted += 1
        y = Y[:, -1]
    assert accepted > 5 and worst <= 1.0, worst
    t, X, *_ = _run(linear, np.linspace(0.0, 5.0, 51), rtol, atol)
    assert np.max(np.abs(X - _exact(t))) <= 30 * rtol


def test_dopri5_agrees_with_dop853_on_a_rod():
    """One undamped planar section swinging under gravity, 0.1 s: the compiled dopri5 and
    scipy's DOP853 (the symbolic loop), both at rtol 1e-12, atol 1e-14, within 1e-9 of the
    state's scale; the JSON summary names the rejected steps."""
    rod = {"sections": 1, "strain_modes": "planar", "shear_viscosity": 0.0}
    loop = closed_loop(pcs_sym.build_model(pcs_sym.octopus_arm(rod=rod)))
    kw = {"rtol": 1e-12, "atol": 1e-14, "dt_out": 0.01}
    ref = simulate(loop, 0.1, method="DOP853", **kw)
    tr = simulate(loop, 0.1, method="dopri5", **kw)
    assert ref.success and tr.success, tr.message
    assert np.array_equal(tr.t, ref.t)
    scale = np.max(np.abs(ref.x))
    assert np.max(np.abs(tr.x - ref.x)) <= 1e-9 * scale
    summary = tr.summary()
    assert summary["rejected_steps"] >= 0 and summary["steps"] > 0
    # a loose tolerance: far fewer steps, the state still within 1e-4 of its scale
    loose = simulate(loop, 0.1, method="dopri5", rtol=1e-6, atol=1e-8, dt_out=0.01)
    assert loose.n_steps < tr.n_steps / 5
    assert np.max(np.abs(loose.x - ref.x)) <= 1e-4 * scale


def test_the_documented_dopri5_steps():
    """docs/simulation.md, "Choosing the integrator": on the undamped PyElastica bench rod
    (4 planar sections, 0.2 s, |λ|max T = 947) dopri5 takes 837 accepted steps at rtol 1e-3
    (|λ|max T / steps = 1.13) and 5460 at 1e-7 (5.8 per radian), atol = rtol / 100, with at
    most 6.8 evaluations per accepted step (2 %: the step sequence is deterministic up to
    the compiler's floating point)."""
    from pcs_sym.bench.peers.pyelastica import _peer_rod_model
    from pcs_sym.bench.settings import PeerRod
    from pcs_sym.integrators import jacobian_vm
    from pcs_sym.method_cost import spectrum_facts

    loop = closed_loop(_peer_rod_model(PeerRod(), 4, 3))
    rho_T = spectrum_facts(np.linalg.eigvals(jacobian_vm(loop, np.zeros(loop.nx))), 0.2)["rho_T"]
    assert rho_T == pytest.approx(947, rel=0.01)
    for rtol, steps in ((1e-3, 837), (1e-7, 5460)):
        tr = simulate(loop, 0.2, method="dopri5", rtol=rtol, atol=rtol / 100, dt_out=1e-2)
        assert tr.success and tr.n_steps == pytest.approx(steps, rel=0.02)
        assert tr.n_rhs / tr.n_steps <= 6.8 * 1.02


class _Counted(ca.Callback):
    """ẋ = J x + (0, 0, cos 3t) as a Python callback that counts its evaluations."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.calls = 0
        self.construct("counted", {})

    def get_n_in(self):
        return 2

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(1, 1) if i == 0 else ca.Sparsity.dense(3, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(3, 1)

    def eval(self, arg):
        self.calls += 1
        t, x = float(arg[0]), np.asarray(arg[1]).ravel()
        return [ca.DM(J @ x + np.array([0.0, 0.0, np.cos(3 * t)]))]


def test_attempts_past_the_horizon_evaluate_nothing():
    """A chunk of 100 attempts over a horizon of 4 steps (h_max = T / 4, tolerances 1e30:
    every step accepted): the right-hand side is evaluated 6 × 4 times (FSAL), not 6 × 100
    (the callback counts them), the attempts past t_end leave y unchanged with d = 0, and
    the end state is the 4-step solution of the same pair (a separate 4-attempt chunk)."""
    f = _Counted()
    fn = E.chunk_function(f, 3, attempts=100)
    T = 0.4
    y = np.concatenate([[0.0, T / 4, E.ERR_OLD, 0.0], X0, np.asarray(f(0.0, X0)).ravel()])
    p = np.array([T, 1e30, 1e30, T / 4])
    f.calls = 0
    Y, D = (np.asarray(v) for v in fn(y, p))
    assert f.calls == 6 * 4
    assert np.all(Y[:, 4:] == Y[:, [3]]) and np.all(D[:, 4:] == 0.0)
    assert Y[0, 3] == T and np.all(D[0, :4] == 1.0)
    Y4, _ = (np.asarray(v) for v in E.chunk_function(f, 3, attempts=4)(y, p))
    np.testing.assert_array_equal(Y[:, 3], Y4[:, 3])
    # and the 4 steps are the pair's: 5th order at h = 0.1 is within 1e-6 of the exact solution
    assert np.max(np.abs(Y[4:7, 3] - _exact(T))) < 1e-6
