"""``ros4``: Shampine's Rosenbrock 4(3), linearly implicit, the step loop in generated C.

The scheme first in CasADi's VM (nothing compiled): its stability function against e^z and
on the imaginary axis, its convergence order on a forced Duffing oscillator (nonlinear and
non-autonomous, against scipy's DOP853 at rtol 1e-13) through both linear solvers (the
reduced n × n system and the full W), the order of the Hermite output; then the compiled
method on rods: against dopri5 at a tight tolerance, energy on an undamped rod, and the
documented steps on the PyElastica bench rod.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pcs_sym
from pcs_sym import embedded_rk as E
from pcs_sym import rosenbrock as R
from pcs_sym.simulate import closed_loop, simulate


def test_the_stability_function_is_fourth_order_and_a_stable():
    # R(z) − e^z = O(z⁵) (order 4): halving z divides the error by 2⁵ = 32
    errs = [abs(R.stability_function(z) - np.exp(z)) for z in (0.1, 0.05, 0.025)]
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(28 < r < 37 for r in ratios), ratios
    # |R(iy)| ≤ 1 on the imaginary axis (undamped modes never grow), |R(∞)| = 1/3
    y = np.concatenate([np.linspace(0.0, 10.0, 10001), np.logspace(1, 8, 2000)])
    assert np.max(np.abs(R.stability_function(1j * y))) <= 1.0 + 1e-12
    assert abs(R.stability_function(1e12) - 1 / 3) < 1e-9
    # and on the whole left half plane (rays at 10 angles)
    for th in np.linspace(np.pi / 2, np.pi, 10):
        z = np.logspace(-3, 8, 3000) * np.exp(1j * th)
        assert np.max(np.abs(R.stability_function(z))) <= 1.0 + 1e-12


#: q̈ = −q − q³ + ½ cos 2t from q = 1, q̇ = 0: nonlinear, forced (J_t ≠ 0).
def _duffing():
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2)
    xdot = ca.vertcat(x[1], -x[0] - x[0] ** 3 + 0.5 * ca.cos(2 * t))
    return ca.Function("f", [t, x], [xdot])


def _duffing_reference(T):
    def rhs(t, x):
        return [x[1], -x[0] - x[0] ** 3 + 0.5 * np.cos(2 * t)]

    sol = solve_ivp(rhs, (0.0, T), [1.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-15)
    return sol.y[:, -1]


def _fixed_steps(step, h, T, x0, f):
    """Steps of exactly h (tolerances so loose that every attempt is accepted, h_max = h)."""
    nx = len(x0)
    y = np.concatenate([[0.0, h, E.ERR_OLD, 0.0], x0, np.asarray(f(0.0, x0)).ravel()])
    p = np.array([T, 1e12, 1e12, h])
    while y[0] < T - 1e-12:
        y_next, d = (np.asarray(v).ravel() for v in step(y, p))
        assert d[0] == 1.0 and d[1] == pytest.approx(min(h, T - y[0]))
        y = y_next
    return y[E.HEAD : E.HEAD + nx]


@pytest.mark.parametrize("n", [1, None], ids=["reduced", "full"])
def test_the_global_error_falls_at_fourth_order(n):
    f = _duffing()
    step = R.attempt_function(f, R.jacobian_function(f, 2), 2, n)
    T = 2.0
    ref = _duffing_reference(T)
    errs = [
        np.max(np.abs(_fixed_steps(step, h, T, np.array([1.0, 0.0]), f) - ref))
        for h in (0.1, 0.05, 0.025)
    ]
    orders = [np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])]
    assert all(3.7 < p < 4.4 for p in orders), (errs, orders)
    assert errs[-1] < 1e-6


def test_the_hermite_output_is_of_order_four():
    # x = (sin t, cos t), f = (cos t, −sin t): the interpolant's largest error over a step
    # falls as h⁴ (h⁴/384 max|x⁗| for the cubic Hermite interpolant)
    errs = []
    for h in (0.2, 0.1, 0.05):
        t0, theta = np.array([0.3]), np.linspace(0.0, 1.0, 41)
        tg = t0 + theta * h

        def xs(t):
            return np.column_stack([np.sin(t), np.cos(t)])

        def fs(t):
            return np.column_stack([np.cos(t), -np.sin(t)])

        rep = np.ones(len(tg), dtype=int)
        X = R.hermite_samples(
            tg,
            np.repeat(t0, len(tg)),
            np.repeat(h, len(tg)),
            xs(t0)[rep - 1],
            fs(t0)[rep - 1],
            xs(t0 + h)[rep - 1],
            fs(t0 + h)[rep - 1],
            np.zeros((len(tg), 0)),
        )
        errs.append(np.max(np.abs(X - xs(tg))))
        assert errs[-1] <= h**4 / 384 * 1.01
    assert 14 < errs[0] / errs[1] < 18 and 14 < errs[1] / errs[2] < 18


@pytest.fixture(scope="module")
def swinging():
    """One undamped planar section swinging under gravity (the dopri5 test's)."""
    rod = {"sections": 1, "strain_modes": "planar", "shear_viscosity": 0.0}
    return closed_loop(pcs_sym.build_model(pcs_sym.octopus_arm(rod=rod)))


def test_ros4_agrees_with_dopri5_at_a_tight_tolerance(swinging):
    """0.1 s at rtol 1e-10 (ros4's error test on q) and 1e-12 (dopri5): the states and the
    positions agree within 1e-9 of their scale (measured 5e-11 and 7e-11)."""
    ref = simulate(swinging, 0.1, method="dopri5", rtol=1e-12, atol=1e-14, dt_out=0.01)
    tr = simulate(swinging, 0.1, method="ros4", rtol=1e-10, atol=1e-12, dt_out=0.01)
    assert ref.success and tr.success, tr.message
    assert np.array_equal(tr.t, ref.t)
    assert np.max(np.abs(tr.x - ref.x)) <= 1e-9 * np.max(np.abs(ref.x))
    assert np.max(np.abs(tr.q - ref.q)) <= 1e-9 * np.max(np.abs(ref.q))
    assert tr.extras["method_chosen"] == "ros4" and tr.n_rhs == 2 + 3 * (
        tr.n_steps + tr.extras["rejected_steps"]
    )


def test_auto_reads_the_spectrum_from_ros4s_library(swinging):
    """With ros4's library loaded, ``auto`` takes A = ∂f/∂x and f(x0) from it (its flat C):
    A equals the loop's symbolic Jacobian to 1e-12 of its scale at a bent, moving state, and
    the choice and every estimate equal those from the VM's central differences (1e-6)."""
    from pcs_sym.integrators import _memo, choose_auto, compile_rosenbrock

    compile_rosenbrock(swinging)
    x = 0.1 * np.random.default_rng(5).standard_normal(swinging.nx)
    A = np.asarray(_memo(swinging)[("ros4_jac", "None")](0.0, x)[1])
    J = np.asarray(swinging.jac(0.0, x))
    assert np.max(np.abs(A - J)) <= 1e-12 * np.max(np.abs(J))
    best, _, costs = choose_auto(swinging, x, 0.5, 1e-6)
    memo = _memo(swinging)  # as if neither ros4 nor the loop were loaded: the VM's
    saved = {k: memo.pop(k) for k in (("ros4", "None"), ("base", "None")) if k in memo}
    try:
        best_vm, _, costs_vm = choose_auto(swinging, x, 0.5, 1e-6)
    finally:
        memo.update(saved)
    assert best.method == best_vm.method
    for c, c_vm in zip(costs, costs_vm, strict=True):
        assert c.method == c_vm.method and c.total_s == pytest.approx(c_vm.total_s, rel=1e-6)


def test_energy_is_conserved_on_an_undamped_rod(swinging):
    """No damping, no control: the total energy (kinetic + elastic + gravity) stays within
    1e-6 of its swing (the largest |E(t) − E(0)| over the kinetic energy's maximum; measured
    2.3e-8) at rtol 1e-7 over 0.5 s."""
    model = swinging.model
    tr = simulate(swinging, 0.5, method="ros4", rtol=1e-7, atol=1e-9, dt_out=0.005)
    assert tr.success, tr.message
    En = model.energy.map(len(tr.t))(tr.q.T, tr.dq.T)
    total, kinetic = np.asarray(En[0]).ravel(), np.asarray(En[1]).ravel()
    swing = np.max(kinetic)
    assert swing > 0
    drift = np.max(np.abs(total - total[0])) / swing
    assert drift <= 1e-6, drift


def test_the_documented_ros4_steps():
    """docs/simulation.md, "`ros4` and the undamped rod": on the PyElastica bench rod (4 planar
    sections, 0.2 s) ros4 takes 207 accepted steps at rtol 1e-3, atol 1e-5 (2 %: the step
    sequence is deterministic up to the compiler's floating point), under a quarter of
    dopri5's 837, its tip within 1e-4 L of dopri5 at rtol 1e-10; auto's estimate of its
    steps (:func:`pcs_sym.method_cost.ros4_steps`) within 0.7–1.3 of the count."""
    from pcs_sym.bench.peers.pyelastica import _peer_rod_model
    from pcs_sym.bench.settings import PeerRod
    from pcs_sym.integrators import jacobian_vm
    from pcs_sym.method_cost import modal_amplitudes, ros4_steps

    rod = PeerRod()
    loop = closed_loop(_peer_rod_model(rod, 4, 3))
    tr = simulate(loop, 0.2, method="ros4", rtol=1e-3, atol=1e-5, dt_out=1e-3)
    assert tr.success and tr.n_steps == pytest.approx(207, rel=0.02)
    assert tr.n_steps < 837 / 4
    ref = simulate(loop, 0.2, method="dopri5", rtol=1e-10, atol=1e-12, dt_out=1e-3)
    gap = np.max(np.linalg.norm(tr.tip_position - ref.tip_position, axis=1)) / rod.length
    assert gap <= 1e-4, gap
    x0 = np.zeros(loop.nx)
    modal = modal_amplitudes(
        jacobian_vm(loop, x0), x0, np.asarray(loop.f(0.0, x0)).ravel(), loop.model.n
    )
    assert 0.7 <= ros4_steps(modal, 0.0, 0.2, 1e-3) / tr.n_steps <= 1.3
