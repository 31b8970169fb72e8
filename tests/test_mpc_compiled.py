"""The real-time iteration's fast path: the per-interval elimination by the kinematic Schur
complement solves the same collocation system as the full solve (checked by the residual
C_s S − [c, C_x, C_v], an identity, and against LAPACK on the full system), and the step
with its linearization, expansion and diagnostics as generated C takes the VM's steps:
one step from a perturbed guess and a closed MPC loop on the simulated arm agree to
rounding, with strain bounds and a terminal constraint active in the QP.

Random linearization points come from a fixed seed.
"""

import numpy as np
import pytest

import ocp
import pcs_sym
from ocp.elimination import IntervalElimination

from .conftest import HORIZONTAL, TWO_CABLES, cable_planar2


@pytest.fixture(scope="module")
def planar2():
    """2 sections, planar strains (kz, ex, ey), two cables, 10 N tip load."""
    return cable_planar2()


@pytest.fixture(scope="module")
def setpoint(planar2):
    """A bent setpoint with a strain bound on the way (section 2's kz ≥ −0.06 /m)."""
    model = planar2
    T_star = np.array([0.0, 40.0])
    q_free = pcs_sym.solve_statics(model).q
    q_star = pcs_sym.solve_statics(model, u=T_star).q
    q_min = np.full(model.n, -np.inf)
    q_min[3] = -0.06
    problem = ocp.declare_ocp(
        model, horizon=4, sample_time=0.05, u_max=100.0, Q_q=10.0, Q_dq=0.1, R=1e-4, q_min=q_min
    )
    problem = problem.with_terminal_cost(ocp.lqr_terminal_cost(problem, q_star, T_star))
    x0 = np.concatenate([q_free, np.zeros(model.n)])
    return problem, x0, problem.reference(q_star, u_ref=T_star), T_star


def _random_point(tr, x0, T_star, seed=0):
    """A linearization point near the initial guess: strains, rates, inputs perturbed."""
    rng = np.random.default_rng(seed)
    w = tr.initial_guess(x0, T_star)
    return w + 1e-2 * rng.standard_normal(tr.n_w)


@pytest.mark.parametrize("degree, elements", [(2, 1), (3, 2)])
def test_elimination_solves_the_collocation_system(setpoint, degree, elements):
    """S = C_s⁻¹ [c, C_x, C_v] per interval: the residual C_s S − [c, C_x, C_v] is below
    1e-11 of the right-hand side's size (measured 8e-14 and 3e-13), and S equals LAPACK's
    full solve to 1e-10 relative (measured 2e-14 and 3e-13)."""
    problem, x0, ref, T_star = setpoint
    tr = ocp.transcribe(problem, "collocation", degree=degree, elements=elements)
    N, nz, ns, nxu = tr.N, tr.nz, tr.ns, problem.nx + problem.nu
    w = _random_point(tr, x0, T_star)
    Z = w[: N * nz].reshape(N, nz)
    refs = np.tile(ref, (N, 1))
    c, _, Jc, *_ = (np.asarray(v) for v in tr.function("stage_linearization").map(N)(Z.T, refs.T))
    elim = IntervalElimination(tr)
    assert elim.reduced
    S = elim(c, Jc)
    assert S.shape == (N, ns, 1 + nxu)
    Cb = Jc.reshape(ns, N, nz).transpose(1, 0, 2)
    rhs = np.concatenate([c.T[:, :, None], Cb[:, :, :nxu]], axis=2)
    residual = Cb[:, :, nxu:] @ S - rhs
    assert np.max(np.abs(residual)) <= 1e-11 * (1.0 + np.max(np.abs(rhs)))
    full = elim.full(c, Jc)
    assert np.max(np.abs(S - full)) <= 1e-10 * np.max(np.abs(full))


def test_shooting_has_no_interval_system(setpoint):
    problem = setpoint[0]
    tr = ocp.transcribe(problem, "multiple_shooting", rk4_steps=2)
    assert not IntervalElimination(tr).reduced


@pytest.fixture(scope="module")
def terminal():
    """Bending only (kz, 2 sections, two cables): a terminal equality on the strains that
    two tensions over four intervals can meet."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "strain_modes": ["kz"]},
        environment=HORIZONTAL,
        actuators=TWO_CABLES,
    )
    model = pcs_sym.build_model(cfg)
    T_star = np.array([0.0, 40.0])
    q_star = pcs_sym.solve_statics(model, u=T_star).q
    x0 = np.concatenate([pcs_sym.solve_statics(model).q, np.zeros(model.n)])
    problem = ocp.declare_ocp(
        model, horizon=4, sample_time=0.05, u_max=100.0, Q_q=10.0, R=1e-4,
        terminal_constraint=True,
    )  # fmt: skip
    return problem, x0, problem.reference(q_star, u_ref=T_star), T_star


@pytest.mark.parametrize(
    "case, stage", [("setpoint", "flat"), ("terminal", "flat"), ("setpoint", "kernels")]
)
def test_compiled_step_equals_the_vm_step(request, ocp_cache, monkeypatch, case, stage):
    """One RTI step from a random point: the new point, its objective and its constraint
    violation (compiled: one generated call for the expansion and the diagnostics; VM:
    NumPy and CasADi's VM) agree to 1e-10 (w), 1e-10 relative (cost), 1e-10 (violation),
    measured ≤ 5e-16; with the strain-bound rows (setpoint) or the terminal equality
    (terminal) in the QP; with the flat SX linearization or, forced by a threshold of 0,
    the one over the section kernels (``ocp.kernel_stage``, built at -O1: a third of -O2's
    build time, the same arithmetic)."""
    problem, x0, ref, T_star = request.getfixturevalue(case)
    tr = ocp.transcribe(problem, "collocation", degree=2)
    vm = ocp.OCPSolver(tr, "rti")
    flags = {}
    if stage == "kernels":
        monkeypatch.setattr("ocp.rti.KERNEL_STAGE_ABOVE", 0)
        flags = {"compile_flags": ("-O1", "-fPIC", "-shared")}
    cc = ocp.OCPSolver(tr, "rti", compiled=True, **flags)
    w = _random_point(tr, x0, T_star, seed=1)
    a, b = vm.solve(x0, ref, w), cc.solve(x0, ref, w)
    assert a.success and b.success, (a.status, b.status)
    assert np.max(np.abs(a.w - b.w)) < 1e-10
    assert abs(a.cost - b.cost) <= 1e-10 * abs(a.cost)
    assert abs(a.nlp_violation - b.nlp_violation) < 1e-10
    assert a.nlp_violation > 1e-6  # the linearization error of a step from a random point
    # The violation is the NLP's own, evaluated independently at the compiled step's point.
    assert abs(b.nlp_violation - tr.nlp_violation(b.w, tr.parameters(x0, ref))) < 1e-12


def test_compiled_mpc_loop_equals_the_vm_loop(setpoint, ocp_cache):
    """Ten samples of the closed loop on the simulated arm (plant: BDF at rtol 1e-7): inputs
    and tip positions of the compiled and the VM controller agree to 1e-8 N and 1e-10 m
    (the steps agree to rounding; the plant integration amplifies nothing over 0.5 s)."""
    problem, x0, ref, T_star = setpoint
    runs = {}
    for compiled in (False, True):
        ctrl = ocp.MPCController(problem, compiled=compiled, reference=lambda t: ref)
        runs[compiled] = ocp.run_mpc(ctrl, ocp.Plant(problem.model), x0, 0.5)
    vm, cc = runs[False], runs[True]
    assert vm.success and cc.success and vm.failed_steps == cc.failed_steps == 0
    assert len(vm.steps) == len(cc.steps) == 10
    assert np.max(np.abs(vm.u - cc.u)) < 1e-8
    assert np.max(np.abs(vm.tip_position - cc.tip_position)) < 1e-10
    assert cc.extras["qpsol"] == vm.extras["qpsol"] == "daqp"


def test_large_sources_are_compiled_at_O1(tmp_path, monkeypatch):
    """-O2 is kept below the size limit (8 MB; the default MPC's library is 4.2 MB) and
    lowered to -O1 above it (gcc's -O2 on a 29 MB multiple-shooting linearization took
    more than 10 GB)."""
    from ocp import compiled

    source = tmp_path / "f.c"
    source.write_text("x" * 1000)
    flags = ("-O2", "-march=native", "-fPIC", "-shared")
    assert compiled.flags_for(source, flags) == flags
    monkeypatch.setattr(compiled, "O2_MAX_SOURCE_BYTES", 999)
    assert compiled.flags_for(source, flags) == ("-O1", "-march=native", "-fPIC", "-shared")


def test_auto_skips_a_source_too_large_and_steps_in_the_vm(
    setpoint, ocp_cache, monkeypatch, capsys
):
    """``compiled="auto"`` with the size limit lowered below this library's generated C
    (4 MB on the default task): nothing is compiled (no library in the cache), one line on
    stderr says why, ``compiled`` is False, and the step equals the VM's to 1e-12 (the same
    arithmetic); ``compiled=True`` ignores the limit, and a bad value is a UsageError."""
    from ocp import compiled

    problem, x0, ref, T_star = setpoint
    tr = ocp.transcribe(problem, "collocation", degree=1)
    monkeypatch.setattr(compiled, "AUTO_MAX_SOURCE_BYTES", 1000)
    monkeypatch.setattr("ocp.rti.AUTO_MAX_SOURCE_BYTES", 1000)
    libraries = set(ocp_cache.rglob("*.so"))  # the module's other tests compile into this cache
    auto = ocp.OCPSolver(tr, "rti", compiled="auto")
    err = capsys.readouterr().err
    assert "above the 0.001 MB that is compiled by default" in err and err.count("\n") == 1
    assert auto.compiled is False and set(auto.compile_facts) == {"skipped"}
    assert set(ocp_cache.rglob("*.so")) == libraries
    vm = ocp.OCPSolver(tr, "rti")
    w = _random_point(tr, x0, T_star, seed=2)
    a, b = vm.solve(x0, ref, w), auto.solve(x0, ref, w)
    assert a.success and b.success
    assert np.max(np.abs(a.w - b.w)) < 1e-12
    with pytest.raises(pcs_sym.errors.UsageError, match="compiled: expected True, False"):
        ocp.OCPSolver(tr, "rti", compiled="yes")
