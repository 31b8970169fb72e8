"""The compiled methods and ``codegen`` on closed chains (docs/constraints.md).

References: CasADi's CVODES in the VM at rtol 1e-10 on the model's own Baumgarte ODE (the
symbolic fd with the KKT rows), the model's SX ``fd`` and its SX Jacobian (CasADi's AD in
the VM), and the energy balance of an undamped chain: the ideal constraint force −Aᵀλ does
no work along a motion with Φ̇ = A q̇ = 0, so E = T + V_elastic + V_gravity stays at E(0)
up to the drift the Baumgarte terms correct (docs/constraints.md).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.codegen import BuildOptions, compile_model, library_functions, verify
from pcs_sym.config import config_from_dict, load_config
from pcs_sym.simulate import closed_loop, simulate
from pcs_sym.validation_suite import ConstantInput

T, DT_OUT = 0.5, 0.01
#: |q − q_ref| (strains, 1/m; q reaches 8.5 on the pinned arm) of an adaptive compiled
#: method at rtol 1e-10 and of rk4 at dt = 1e-4 s against CVODES at rtol 1e-10 (measured
#: 2e-10 and 4e-9)
Q_TOL = 1e-7
#: the drift max |Φ| (m, rad) allowed on the output grid (measured ≤ 6e-13)
DRIFT_TOL = 1e-8


#: the parallel robot's cable tensions (N): unequal, the platform moves sideways
HELD = ConstantInput((6.0, 1.0))


@pytest.fixture(scope="module")
def parallel():
    model = pcs_sym.build_model(load_config("examples/parallel_robot.toml"))
    loop = closed_loop(model, HELD)
    ref = simulate(loop, T, method="cvodes", rtol=1e-10, atol=1e-12, dt_out=DT_OUT)
    assert ref.success and ref.extras["constraint_drift"] < DRIFT_TOL
    assert np.ptp(ref.tip_position[:, 0]) > 5e-4  # the held tensions move the platform
    return model, loop, ref


@pytest.fixture(scope="module")
def undamped_pin():
    """examples/pinned_arm.toml at 2 sections, without viscosity (energy is conserved)."""
    d = load_config("examples/pinned_arm.toml").to_dict()
    d["rod"].pop("section_lengths", None)
    d["rod"].update(sections=2, shear_viscosity=0.0)
    model = pcs_sym.build_model(config_from_dict(d))
    loop = closed_loop(model)
    ref = simulate(loop, T, method="cvodes", rtol=1e-10, atol=1e-12, dt_out=DT_OUT)
    assert ref.success
    return model, loop, ref


def _agrees(tr, ref, length):
    assert tr.success, tr.message
    assert np.max(np.abs(tr.q - ref.q)) < Q_TOL, tr.method
    # the tip to 1e-7 L (the parallel robot's left rod carries the platform: its tip moves)
    assert np.max(np.abs(tr.tip_position - ref.tip_position)) < 1e-7 * length, tr.method
    assert tr.extras["constraint_drift"] < DRIFT_TOL, tr.method


@pytest.mark.parametrize("method", ["adams", "bdf", "dopri5", "ros4"])
def test_adaptive_compiled_methods_equal_cvodes_on_the_parallel_robot(parallel, method):
    model, loop, ref = parallel
    tr = simulate(loop, T, method=method, rtol=1e-10, atol=1e-12, dt_out=DT_OUT)
    _agrees(tr, ref, model.model.length)


def test_auto_on_a_closed_chain_weighs_the_compiled_methods(parallel):
    """``auto`` estimates every candidate on the loop (its reason says the closed chain's
    ODE is the Baumgarte one) and its run equals CVODES's."""
    model, loop, ref = parallel
    tr = simulate(loop, T, method="auto", rtol=1e-10, atol=1e-12, dt_out=DT_OUT)
    assert tr.extras["method_reason"].startswith("closed chains: the Baumgarte ODE")
    assert {"cvodes", "adams", "bdf", "dopri5"} <= set(tr.extras["method_estimates_s"])
    _agrees(tr, ref, model.model.length)


@pytest.mark.parametrize("method", ["rk4", "rk38"])
def test_fixed_step_methods_conserve_the_undamped_chains_energy(undamped_pin, method):
    """rk4 / rk38 at dt = 1e-4 s equal CVODES, and E(t) − E(0) stays below 1e-9 of the
    largest kinetic energy (measured 6e-13 J of 0.196 J)."""
    model, loop, ref = undamped_pin
    tr = simulate(loop, T, method=method, dt=1e-4, dt_out=DT_OUT)
    _agrees(tr, ref, model.model.length)
    pairs = zip(tr.q, tr.dq, strict=True)
    energy = np.array([np.asarray(model.energy(q, v)[:2]).ravel() for q, v in pairs])
    kinetic_max = float(np.max(energy[:, 1]))
    assert kinetic_max > 0.1  # the chain swings (a test that could fail at rest)
    assert np.max(np.abs(energy[:, 0] - energy[0, 0])) < 1e-9 * kinetic_max


def test_idas_dae_equals_cvodes_on_the_closed_chain(undamped_pin):
    """IDAS on the implicit residual with the KKT rows (algebraic q̈ and λ) equals CVODES on
    the Baumgarte ODE (measured 1.4e-9 in q, drift 4e-14)."""
    model, loop, ref = undamped_pin
    tr = simulate(loop, T, method="idas-dae", rtol=1e-10, atol=1e-12, dt_out=DT_OUT)
    _agrees(tr, ref, model.model.length)


def test_gauss_on_the_closed_chain_equals_cvodes_and_keeps_its_energy(undamped_pin):
    """``gauss`` in (q, p = M q̇) with ṗ = M q̈ + Ṁ q̇, q̈ the Baumgarte fd: equal to CVODES
    (measured 2.4e-9 in q at dt = 1e-4 s) and E(t) − E(0) below 1e-9 of the largest kinetic
    energy (measured 3.4e-13)."""
    model, loop, ref = undamped_pin
    tr = simulate(loop, T, method="gauss", dt=1e-4, dt_out=DT_OUT)
    _agrees(tr, ref, model.model.length)
    pairs = zip(tr.q, tr.dq, strict=True)
    energy = np.array([np.asarray(model.energy(q, v)[:2]).ravel() for q, v in pairs])
    assert np.max(energy[:, 1]) > 0.1
    assert np.max(np.abs(energy[:, 0] - energy[0, 0])) < 1e-9 * np.max(energy[:, 1])


def test_dae_residual_of_a_closed_chain_vanishes_on_the_kkt_solution(parallel):
    """The idas-dae residual is zero at the model's own (q̈, λ) of the Baumgarte KKT system
    (its SX fd and constraint forces), and its hand-built Jacobian equals CasADi's AD of the
    residual (VM, 1e-9 relative), at random states."""
    from pcs_sym.integrators import _dae_functions

    model, loop, _ = parallel
    fns = _dae_functions(loop)
    f, jac = fns["dae_f"], fns["jac_dae_f"]
    t, x, a = (ca.MX.sym(k, *f.size_in(i)) for i, k in enumerate(("t", "x", "a")))
    ad = ca.Function("ad", [t, x, a], [ca.jacobian(f(t, x, a), v) for v in (t, x, a)])
    keep = model.constraint_terms.keep
    n = model.n
    for q, dq, _ in _random_states(model, np.random.default_rng(3)):
        xs = np.concatenate([q, dq])
        u = np.asarray(loop.u(0.0, xs)).ravel()
        ddq = np.asarray(model.fd(q, dq, u)).ravel()
        lam = np.asarray(model.constraint_forces(q, dq, u)).ravel()[keep]
        alg = np.concatenate([ddq, lam])
        r = np.asarray(f(0.0, xs, alg)).ravel()
        scale = np.max(np.abs(np.asarray(model.M(q)) @ ddq))
        assert np.max(np.abs(r[2 * n :])) < 1e-9 * scale
        for got, want in zip(jac(0.0, xs, alg, r), ad(0.0, xs, alg), strict=True):
            got, want = np.asarray(got), np.asarray(want)
            assert np.max(np.abs(got - want)) <= 1e-9 * max(np.max(np.abs(want)), 1.0)


def _random_states(model, rng, k=4):
    for _ in range(k):
        yield 0.3 * rng.normal(size=model.n), rng.normal(size=model.n), rng.normal(size=model.n_u)


def test_library_jacobian_of_the_constrained_fd_is_the_symbolic_one(parallel):
    """``jac_fd`` of the library (VM, the MX graph) against CasADi's SX Jacobian of the
    model's constrained fd at random states (1e-10 relative)."""
    model = parallel[0]
    lib = library_functions(model, BuildOptions(functions=("fd", "jac_fd")))
    q, dq, u = model.q, model.dq, model.u
    ddq = model.fd(q, dq, u)
    sym = ca.Function("J", [q, dq, u], [ca.jacobian(ddq, v) for v in (q, dq, u)])
    for x in _random_states(model, np.random.default_rng(1)):
        got = lib["jac_fd"](*x, lib["fd"](*x))
        for a, b in zip(got, sym(*x), strict=True):
            a, b = np.asarray(a), np.asarray(b)
            assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(b))


def test_codegen_library_carries_the_constrained_fd_and_rows(parallel):
    """The compiled fd equals the model's constrained fd, and Φ, Φ̇, A its rows, at random
    states (1e-10 relative); ``verify`` reports the same; CVODES in the VM on the compiled
    fd (``--compiled``, its exact Jacobian from ``jac_fd``) equals the symbolic run."""
    model, _, ref = parallel
    cm = compile_model(model, BuildOptions(functions=("fd", "jac_fd", "constraint_state")))
    rng = np.random.default_rng(2)
    for q, dq, u in _random_states(model, rng):
        want = np.asarray(model.fd(q, dq, u))
        assert np.max(np.abs(np.asarray(cm.fd(q, dq, u)) - want)) <= 1e-10 * np.max(np.abs(want))
        free = np.asarray(model.fd_free(q, dq, u))
        assert np.max(np.abs(free - want)) > 1e-3 * np.max(np.abs(want))  # the rows act
        for a, b in zip(cm.constraint_state(q, dq), model.constraint_state(q, dq), strict=True):
            assert np.max(np.abs(np.asarray(a) - np.asarray(b))) <= 1e-10 * max(
                1.0, float(np.max(np.abs(np.asarray(b))))
            )
    report = verify(cm)
    assert set(report["functions"]) == {"fd", "jac_fd", "constraint_state"}
    assert report["max_rel_error"] < 1e-10 and report["model_max_rel_error"] < 1e-10
    tr = simulate(
        closed_loop(model, HELD, compiled=cm),
        T,
        method="cvodes",
        rtol=1e-10,
        atol=1e-12,
        dt_out=DT_OUT,
    )
    _agrees(tr, ref, model.model.length)
