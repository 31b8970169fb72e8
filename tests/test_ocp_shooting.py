"""The multiple-shooting linearization of the real-time iteration by RK4 sensitivities.

F(z) and ∂F/∂z of an interval come from the sensitivity recursion of the RK4 steps
(transcription._shooting_sensitivities: the model's fd and its forward-sweep Jacobian
called per stage, the steps a mapaccum) instead of the SX Jacobian of the unrolled RK4.
Checked against that SX Jacobian (a second method: CasADi's AD of the same RK4 map) and
against central differences of F; the generated C does not grow with the number of steps.
"""

import casadi as ca
import numpy as np
import pytest

import ocp
import pcs_sym

from .conftest import cable_planar1, cable_planar2


@pytest.fixture(scope="module")
def one_section():
    model = cable_planar1()
    problem = ocp.declare_ocp(model, horizon=3, sample_time=0.02, u_max=100.0, Q_q=10.0, R=1e-4)
    return ocp.transcribe(problem, "multiple_shooting", rk4_steps=4)


def test_sensitivities_equal_the_jacobian_of_the_unrolled_rk4(one_section):
    """At three seeded points: xend equal to 1e-12 (measured ≤ 7e-14), ∂F/∂z equal to the
    SX Jacobian of the unrolled RK4 to 1e-10 relative (measured ≤ 6e-15), and to central
    differences of F (step 1e-6) to 1e-6 relative (measured ≤ 2.4e-10); c and Jc are
    empty."""
    tr = one_section
    pr = tr.problem
    z, ref = ca.SX.sym("z", tr.nz), ca.SX.sym("ref", pr.n_ref)
    _, xend = tr.stage(z, ref)
    sx = ca.Function("sx", [z, ref], [xend, ca.jacobian(xend, z)])
    lin = tr.function("stage_linearization")
    rng = np.random.default_rng(11)
    r0 = np.zeros(pr.n_ref)
    for _ in range(3):
        zz = np.concatenate([1e-1 * rng.standard_normal(pr.nx), rng.uniform(0, 1, pr.nu)])
        c, xe, Jc, Jx, H, g = (np.asarray(v) for v in lin(zz, r0))
        assert c.size == 0 and Jc.shape == (0, tr.nz)
        x_ref, J_ref = (np.asarray(v) for v in sx(zz, r0))
        assert np.max(np.abs(xe - x_ref)) < 1e-12 * (1 + np.max(np.abs(x_ref)))
        assert np.max(np.abs(Jx - J_ref)) < 1e-10 * np.max(np.abs(J_ref))
        eps, fd = 1e-6, np.zeros_like(J_ref)
        for j in range(tr.nz):
            e = np.zeros(tr.nz)
            e[j] = eps
            hi = np.asarray(sx(zz + e, r0)[0]).ravel()
            lo = np.asarray(sx(zz - e, r0)[0]).ravel()
            fd[:, j] = (hi - lo) / (2 * eps)
        assert np.max(np.abs(Jx - fd)) < 1e-6 * np.max(np.abs(J_ref))


def test_the_generated_c_does_not_grow_with_the_steps(tmp_path):
    """The 2-section test arm's linearization: the C file for 18 RK4 steps (its
    rk4_steps_for) is below 2 MB (measured 0.69 MB; the unrolled SX Jacobian's was above 336 MB)
    and within 5 % of the one for 2 steps (measured 0.8 %): one step is generated, not M."""
    model = cable_planar2()
    problem = ocp.declare_ocp(model, horizon=2, sample_time=0.05, u_max=100.0, Q_q=1.0)
    sizes = {}
    for steps in (2, 18):
        tr = ocp.transcribe(problem, "multiple_shooting", rk4_steps=steps)
        f = tr.function("stage_linearization")
        cg = ca.CodeGenerator(f"lin{steps}.c")
        cg.add(f)
        cg.generate(str(tmp_path) + "/")
        sizes[steps] = (tmp_path / f"lin{steps}.c").stat().st_size
    assert sizes[18] < 2_000_000
    assert abs(sizes[18] - sizes[2]) < 0.05 * sizes[2]


def test_compiled_shooting_rti_takes_the_vm_steps(one_section, tmp_path, monkeypatch):
    """The RTI on the shooting transcription with its linearization and expansion as
    generated C (-O0) takes the VM's steps: five steps from the same guess agree to 1e-10
    in w, and they approach IPOPT's optimum (cost to 1e-4 relative)."""
    from ocp.compiled import compiler_available

    if not compiler_available():
        pytest.skip("no C compiler")
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path))
    tr = one_section
    pr = tr.problem
    T_star = np.array([0.0, 40.0])
    q_star = pcs_sym.solve_statics(pr.model, u=T_star).q
    x0, ref = np.zeros(pr.nx), pr.reference(q_star, u_ref=T_star)
    vm = ocp.OCPSolver(tr, "rti")
    cc = ocp.OCPSolver(tr, "rti", compiled=True, compile_flags=("-O0", "-fPIC", "-shared"))
    w_vm = w_cc = tr.initial_guess(x0)
    for _ in range(5):
        s_vm, s_cc = vm.solve(x0, ref, w_vm), cc.solve(x0, ref, w_cc)
        assert s_vm.success and s_cc.success
        w_vm, w_cc = s_vm.w, s_cc.w
        assert np.max(np.abs(w_cc - w_vm)) < 1e-10 * (1 + np.max(np.abs(w_vm)))
    best = ocp.OCPSolver(tr, "ipopt").solve(x0, ref)
    assert abs(s_cc.cost - best.cost) < 1e-4 * best.cost
