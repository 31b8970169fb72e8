"""IPOPT and fatrop given the NLP's Functions as generated C (``OCPSolver(compiled=True)``).

The compiled library (ocp.compiled_nlp) holds the same Functions the VM solver
evaluates, so the two solves must agree: same iteration count, primal solution and
multipliers to 1e-8 relative, the same objective. The parameters (initial state,
references) stay inputs: one library solves every parameter set. The cache is
content-addressed and checked by SHA-256: a corrupted library is rebuilt, a sound one
reused without compiling. Problems are small (one planar section, horizon 4) and
compiled at -O0, a few seconds each.
"""

import io
import os
from contextlib import redirect_stdout
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import ocp
import pcs_sym
from pcs_sym.cli import main
from pcs_sym.errors import CodegenError

from .conftest import cable_planar1

FLAGS = ("-O0", "-fPIC", "-shared")


@pytest.fixture(scope="module")
def small():
    """One planar section, two cables, 10 N tip load; a bent setpoint; horizon 4."""
    model = cable_planar1()
    T_star = np.array([0.0, 40.0])
    q_free = pcs_sym.solve_statics(model).q
    q_star = pcs_sym.solve_statics(model, u=T_star).q
    problem = ocp.declare_ocp(
        model, horizon=4, sample_time=0.05, u_max=100.0, Q_q=10.0, Q_dq=0.1, R=1e-4
    )
    tr = ocp.transcribe(problem, "collocation", degree=2)
    x0 = np.concatenate([q_free, np.zeros(model.n)])
    return tr, x0, problem.reference(q_star, u_ref=T_star), problem.reference(q_free)


@pytest.fixture(scope="module")
def cache(ocp_cache):
    """One cache for the module (``conftest.ocp_cache``): each library compiles once."""
    return ocp_cache


@pytest.fixture(scope="module")
def ipopt_pair(small, cache):
    tr = small[0]
    return ocp.OCPSolver(tr, "ipopt"), ocp.OCPSolver(
        tr, "ipopt", compiled=True, compile_flags=FLAGS
    )


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / max(1e-300, float(np.max(np.abs(b)))))


def _agree(s_c, s_vm, iters=0):
    assert s_vm.success and s_c.success, (s_vm.status, s_c.status)
    assert abs(s_c.iterations - s_vm.iterations) <= iters
    assert _rel(s_c.w, s_vm.w) < 1e-8
    assert _rel(s_c.lam_g, s_vm.lam_g) < 1e-8
    assert abs(s_c.cost - s_vm.cost) <= 1e-10 * abs(s_vm.cost)


def test_compiled_ipopt_takes_the_vm_solves_steps(small, ipopt_pair):
    """Same Functions in C and in the VM: the same IPOPT iterations (count equal),
    primal and dual solution to 1e-8 relative (measured 0: identical to the bit on the
    2-section arm), the same cost to 1e-10."""
    tr, x0, ref, _ = small
    vm, cc = ipopt_pair
    assert cc.compile_facts is not None and Path(cc.compile_facts["library"]).exists()
    _agree(cc.solve(x0, ref), vm.solve(x0, ref))


def test_one_library_serves_every_parameter(small, ipopt_pair):
    """x̂ and the references are inputs of the library's Functions: new parameters
    (another initial state, another reference, per-stage references) give the VM's new
    solution, and a solution that differs from the first one (so the parameters act)."""
    tr, x0, ref, ref_free = small
    vm, cc = ipopt_pair
    first = cc.solve(x0, ref)
    rng = np.random.default_rng(3)
    x1 = x0 + 1e-2 * rng.standard_normal(x0.size)
    refs = np.vstack([ref_free, ref, ref, ref, ref])  # one reference per node
    for x_hat, r in [(x1, ref), (x0, ref_free), (x1, refs)]:
        s_c, s_vm = cc.solve(x_hat, r), vm.solve(x_hat, r)
        _agree(s_c, s_vm, iters=0)
        assert _rel(s_c.w, first.w) > 1e-4
    # warm start (shifted plan and multipliers) as the MPC does it
    s_vm = vm.solve(x1, ref, tr.shift(first.w), tr.shift_duals(first.lam_g), first.lam_w)
    s_c = cc.solve(x1, ref, tr.shift(first.w), tr.shift_duals(first.lam_g), first.lam_w)
    _agree(s_c, s_vm)


def test_the_cache_is_reused_without_compiling(small, ipopt_pair):
    """A second solver of the same transcription loads the library the first built: no
    generation, no compile, the library file untouched."""
    tr, x0, ref, _ = small
    _, first = ipopt_pair
    library = Path(first.compile_facts["library"])
    stamp = library.stat().st_mtime_ns
    again = ocp.OCPSolver(tr, "ipopt", compiled=True, compile_flags=FLAGS)
    assert again.compile_facts["cached"] is True
    assert "compile_s" not in again.compile_facts
    assert again.compile_facts["library"] == str(library)
    assert library.stat().st_mtime_ns == stamp
    assert again.solve(x0, ref).success


def test_a_corrupted_cached_library_is_detected_and_rebuilt(small, ipopt_pair):
    """Bytes changed in the cached library (same size): its SHA-256 no longer matches the
    one recorded at build time, so it is rebuilt (never loaded), and the solve is right."""
    tr, x0, ref, _ = small
    vm, first = ipopt_pair
    library = Path(first.compile_facts["library"])
    data = bytearray(library.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = b"\xff" * 64
    tmp = library.with_suffix(".corrupt")
    tmp.write_bytes(bytes(data))
    os.replace(tmp, library)  # a new file: the process's mapping of the old one stays valid
    rebuilt = ocp.OCPSolver(tr, "ipopt", compiled=True, compile_flags=FLAGS)
    facts = rebuilt.compile_facts
    assert facts["cached"] is False and "SHA-256" in facts["rebuilt"]
    assert library.read_bytes() != bytes(data)
    _agree(rebuilt.solve(x0, ref), vm.solve(x0, ref))
    assert ocp.OCPSolver(tr, "ipopt", compiled=True, compile_flags=FLAGS).compile_facts["cached"]


def test_without_a_compiler_it_says_so(small, tmp_path, monkeypatch):
    """No C compiler on PATH: a CodegenError naming it, never a VM solver that claims to
    be compiled; through the CLI, exit 2 and one line."""
    tr = small[0]
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path / "empty-cache"))
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(CodegenError, match="not found on PATH"):
        ocp.OCPSolver(tr, "ipopt", compiled=True, compile_flags=FLAGS)
    err = io.StringIO()
    with redirect_stdout(io.StringIO()), pytest.MonkeyPatch.context() as mp:
        mp.setattr("sys.stderr", err)
        code = main(["mpc", "--solver", "ipopt", "--compiled", "--json"])
    assert code == 2
    lines = err.getvalue().strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pcs-sym: error:") and "compiler" in lines[0]


def test_compiled_contradicts_no_codegen():
    """--compiled with --no-codegen is refused: exit 2, one line naming --compiled."""
    err = io.StringIO()
    with redirect_stdout(io.StringIO()), pytest.MonkeyPatch.context() as mp:
        mp.setattr("sys.stderr", err)
        argv = ["mpc", "--solver", "ipopt", "--compiled", "--no-codegen", "--json"]
        assert main(argv) == 2
    assert "--compiled" in err.getvalue()


@pytest.mark.skipif(not ca.has_nlpsol("fatrop"), reason="this CasADi build has no fatrop")
def test_compiled_fatrop_finds_the_vm_solution(small, cache):
    """fatrop from the library (its block-diagonal Hessian, rows in stagewise order) against
    fatrop in the VM (CasADi's AD Hessian): the same solution to 1e-8 relative, the same
    cost to 1e-10, iteration counts within 2; IPOPT's cost to 1e-6 relative."""
    tr, x0, ref, _ = small
    vm = ocp.OCPSolver(tr, "fatrop")
    cc = ocp.OCPSolver(tr, "fatrop", compiled=True, compile_flags=FLAGS)
    assert cc.compile_facts is not None
    ip = ocp.OCPSolver(tr, "ipopt").solve(x0, ref)
    s_vm, s_c = vm.solve(x0, ref), cc.solve(x0, ref)
    _agree(s_c, s_vm, iters=2)
    # IPOPT stops elsewhere on this flat optimum (w differs by 3e-4 relative): the cost
    assert abs(s_c.cost - ip.cost) <= 1e-6 * abs(ip.cost), (s_c.cost, ip.cost)
    rng = np.random.default_rng(5)
    x1 = x0 + 1e-2 * rng.standard_normal(x0.size)
    _agree(cc.solve(x1, ref), vm.solve(x1, ref), iters=2)


def test_mpc_loop_with_compiled_ipopt_matches_the_vm(small, cache):
    """Three closed-loop MPC steps (warm-started IPOPT) on the simulated arm: the plans of
    the compiled solver equal the VM's to 1e-8 relative at every step."""
    tr, x0, ref, _ = small
    problem = tr.problem
    plans = {}
    for compiled in (False, True):
        ctrl = ocp.MPCController(problem, solver="ipopt")
        if compiled:  # the controller's own solver, compiled at the tests' -O0
            ctrl.solver = ctrl.initial = ocp.OCPSolver(
                ctrl.tr,
                "ipopt",
                warm_start=True,
                check_feasibility=False,
                compiled=True,
                compile_flags=FLAGS,
            )
        run = ocp.run_mpc(ctrl, ocp.Plant(problem.model), x0, 3 * problem.sample_time)
        assert run.failed_steps == 0 and run.extras["compiled"] is compiled
        plans[compiled] = np.array([s.u for s in run.steps])
    assert plans[True].shape[0] >= 3
    assert _rel(plans[True], plans[False]) < 1e-8


@pytest.mark.parametrize("degree, elements", [(2, 1), (3, 2)])
def test_the_point_kernel_hessian_is_the_hessian_of_the_lagrangian(small, degree, elements):
    """The interval's exact Hessian from one kernel per collocation point
    (transcription._collocation_hessian) equals CasADi's SX Hessian of the whole interval
    Lagrangian σ ℓ − λ_xᵀ F + λ_cᵀ c at seeded points to 1e-12 relative (measured ≤ 4e-16
    on the 2-section arm), with the same sparsity."""
    tr0 = small[0]
    pr = tr0.problem
    tr = ocp.transcribe(pr, "collocation", degree=degree, elements=elements)
    z, ref = ca.SX.sym("z", tr.nz), ca.SX.sym("ref", pr.n_ref)
    c, xend = tr.stage(z, ref)
    cost, _ = tr.stage_cost(z, ref)
    sig, lc, lx = ca.SX.sym("s"), ca.SX.sym("lc", tr.n_res), ca.SX.sym("lx", pr.nx)
    lag = sig * cost - ca.dot(lx, xend) + ca.dot(lc, c)
    H_sx = ca.Function("H_sx", [z, ref, sig, lc, lx], [ca.hessian(lag, z)[0]])
    H = tr.function("stage_hess")
    assert H.sparsity_out(0) == H_sx.sparsity_out(0)
    rng = np.random.default_rng(2)
    for _ in range(3):
        args = [
            1e-1 * rng.standard_normal(tr.nz),
            rng.standard_normal(pr.n_ref),
            1.3,
            rng.standard_normal(tr.n_res),
            rng.standard_normal(pr.nx),
        ]
        a, b = np.asarray(H(*args)), np.asarray(H_sx(*args))
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))
