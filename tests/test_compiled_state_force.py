"""Obstacles and joint limits in the compiled library (``state_force``, pcs_sym.codegen).

References: the model's own SX Functions (fd, id and CasADi's SX Jacobian of fd, the flat
expressions with the contact and limit terms, docs/math.md eq. (23), docs/bodies.md) at
states pressed into the obstacle or the limit; SciPy's DOP853 and BDF in the VM on the
symbolic model; and the energy bound of a swing into a limit (the penalty holds all the
energy of the fall: overshoot ≤ ε/2 + √(2 m g c (cos hi − cos θ₀)/k)).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.codegen import BuildOptions, compile_model, library_functions, verify
from pcs_sym.contact import contact_report
from pcs_sym.integrators import FLAT_MAX_SECTIONS
from pcs_sym.simulate import simulate

from .test_contact import model as rod_on_obstacles
from .test_joint_limits import C_L, EPS, M_L, G, link

#: the swing of tests/test_joint_limits.py: from rest at θ₀ = −0.9 rad into hi = 0.5 rad
K_LIMIT, HI, TH0, T_SWING = 500.0, 0.5, -0.9, 1.2


@pytest.fixture(scope="module")
def limited():
    model = pcs_sym.build_model(link([-1.5, HI], limit_stiffness=K_LIMIT, limit_damping=0.05))
    x0 = np.array([0.0, TH0, 0.0, 0.0])
    ref = simulate(model, T_SWING, x0, method="DOP853", rtol=1e-12, atol=1e-14, dt_out=1e-3)
    assert ref.success and ref.q[:, 1].max() > HI  # it reaches the limit
    return model, x0, ref


@pytest.fixture(scope="module")
def on_floor():
    """A 5-section bending rod (above the flat loop's 4: the compiled loop calls the
    library's fd) falling onto a floor."""
    floor = {"kind": "plane", "point": [0, 0, -0.05], "normal": [0, 0, 1], "damping": 0.5}
    over = {"sections": 5, "strain_modes": ["kz"], "youngs_modulus": 1e7}
    return rod_on_obstacles([floor], over)


def _pressed_states(model, q_centre, rng, k=3):
    for _ in range(k):
        q = q_centre + 0.02 * rng.normal(size=model.n)
        yield q, rng.normal(size=model.n), rng.normal(size=model.n_u)


@pytest.mark.parametrize("jacobian", ["sweep", "adjoint"])
@pytest.mark.parametrize("case", ["limit", "floor"])
def test_library_carries_the_state_force(case, jacobian, limited, on_floor):
    """fd, id, jac_fd and jac_id of the library (VM, MX over the kernels) equal the model's
    SX fd, id and the SX Jacobian of fd at states pressed into the limit or the floor,
    where the state force is not small (1e-10 relative)."""
    if case == "limit":
        model, centre = limited[0], np.array([0.0, HI + 0.01])
    else:  # the rod bent down 0.5 rad per section: its tip below the floor
        model, centre = on_floor, np.full(on_floor.n, -0.5)
    lib = library_functions(model, BuildOptions(jacobian=jacobian))
    q, dq, u = model.q, model.dq, model.u
    sym = ca.Function("J", [q, dq, u], [ca.jacobian(model.fd(q, dq, u), v) for v in (q, dq)])
    rng = np.random.default_rng(4)
    for xq, xd, xu in _pressed_states(model, centre, rng):
        Q = np.asarray(model.state_force(xq, xd)).ravel()
        assert np.max(np.abs(Q)) > 0.1 * np.max(np.abs(np.asarray(model.K_matrix) @ xq) + 1e-3)
        ddq = np.asarray(model.fd(xq, xd, xu))
        assert np.allclose(
            np.asarray(lib["fd"](xq, xd, xu)), ddq, rtol=0, atol=1e-10 * np.abs(ddq).max()
        )
        a = rng.normal(size=model.n)
        tau = np.asarray(model.id(xq, xd, a))
        assert np.allclose(
            np.asarray(lib["id"](xq, xd, a)), tau, rtol=0, atol=1e-10 * np.abs(tau).max()
        )
        for got, want in zip(lib["jac_fd"](xq, xd, xu, ddq)[:2], sym(xq, xd, xu), strict=True):
            got, want = np.asarray(got), np.asarray(want)
            assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))
        if "jac_id" in lib:  # ∂τ/∂q, ∂τ/∂q̇ against the SX Jacobian of the model's id
            ref = [ca.jacobian(model.id(q, dq, ca.DM(a)), v) for v in (q, dq)]
            want_fn = ca.Function("Jid", [q, dq], ref)
            for got, want in zip(lib["jac_id"](xq, xd, a, tau)[:2], want_fn(xq, xd), strict=True):
                got, want = np.asarray(got), np.asarray(want)
                assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))


def test_codegen_builds_and_verifies_a_model_with_limits(limited, tmp_path):
    cm = compile_model(limited[0], cache=tmp_path)
    report = verify(cm, scale=1.0)
    assert report["max_rel_error"] < 1e-10 and report["model_max_rel_error"] < 1e-10


@pytest.mark.parametrize(
    ("method", "options", "tol"),
    [("gauss", {"dt": 5e-5}, 1e-6), ("idas-dae", {"rtol": 1e-10, "atol": 1e-12}, 1e-7)],
)
def test_library_methods_swing_into_the_limit(limited, method, options, tol):
    """gauss and idas-dae (both only the library) equal DOP853 at rtol 1e-12 on the swing
    (measured 1.7e-7 and 1.8e-9 rad) and keep the overshoot under the energy bound."""
    model, x0, ref = limited
    tr = simulate(model, T_SWING, x0, method=method, dt_out=1e-3, **options)
    assert tr.success, tr.message
    assert np.max(np.abs(tr.q - ref.q)) < tol
    fall = M_L * G * C_L * (np.cos(HI) - np.cos(TH0))
    assert 0 < tr.q[:, 1].max() - HI <= EPS / 2 + np.sqrt(2 * fall / K_LIMIT)


def test_compiled_loop_above_four_sections_keeps_the_floor(on_floor):
    """bdf and dopri5 on the 5-section rod falling onto the floor (its loop calls the
    library's fd) equal SciPy's BDF on the symbolic model (measured below 1e-6 of the
    strains), and the rod did reach the floor."""
    assert on_floor.model.sections > FLAT_MAX_SECTIONS
    ref = simulate(on_floor, 0.4, method="BDF", dt_out=5e-3, rtol=1e-10, atol=1e-12)
    assert ref.success
    assert max(contact_report(on_floor, q)["max_penetration"] for q in ref.q) > 0
    scale = np.abs(ref.q).max()
    for method in ("bdf", "dopri5"):
        tr = simulate(on_floor, 0.4, method=method, dt_out=5e-3, rtol=1e-10, atol=1e-12)
        assert tr.success, tr.message
        assert np.max(np.abs(tr.q - ref.q)) < 1e-6 * scale, method
