"""The RTI's linearization over the section kernels.

:func:`ocp.kernel_stage.kernel_stage` builds the collocation interval from the model's
``id`` and ``jac_id`` (one sweep through the section kernels) instead of the flat SX
inverse dynamics: its residuals, Jacobians, Gauss–Newton blocks and NLP diagnostics must
equal the SX stage's, and its Jacobian must equal central differences of the SX residuals
(code the kernel stage does not share). A compiled RTI step over the kernel stage must
take the VM's step.

Random linearization points come from a fixed seed.
"""

import numpy as np
import pytest

import ocp
import pcs_sym
from ocp.compiled import compiler_available
from ocp.kernel_stage import kernel_stage

from .conftest import HORIZONTAL, cable_planar2


def _problem(model):
    T_star = np.full(model.n_u, 20.0)
    q_star = pcs_sym.solve_statics(model, u=T_star).q
    problem = ocp.declare_ocp(
        model, horizon=3, sample_time=0.05, u_max=100.0, Q_q=10.0, Q_dq=0.1, R=1e-4
    )
    x0 = np.concatenate([pcs_sym.solve_statics(model).q, np.zeros(model.n)])
    return problem, x0, problem.reference(q_star, u_ref=T_star), T_star


@pytest.fixture(scope="module")
def planar():
    """2 planar sections (kz, ex, ey), two cables, 10 N tip load."""
    return _problem(cable_planar2())


@pytest.fixture(scope="module")
def spatial():
    """1 section with all six strains and one off-axis cable (twist and both bendings)."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "length": 0.2, "strain_modes": "all"},
        environment=HORIZONTAL,
        actuators=[{"kind": "cable", "offset": [0.0, 0.02, 0.01], "until": 0.2}],
    )
    return _problem(pcs_sym.build_model(cfg))


def _point(tr, x0, T_star, seed=0):
    rng = np.random.default_rng(seed)
    return tr.initial_guess(x0, T_star) + 1e-2 * rng.standard_normal(tr.n_w)


@pytest.mark.parametrize(
    "case, degree, elements", [("planar", 2, 1), ("planar", 3, 2), ("spatial", 2, 1)]
)
def test_kernel_stage_equals_the_sx_stage(request, case, degree, elements):
    """c, xend, Jc, Jx, H, g of the kernel stage equal the SX stage's to 1e-12 relative
    (measured ≤ 3e-16), and so do the NLP's f and g at a random point."""
    problem, x0, ref, T_star = request.getfixturevalue(case)
    tr = ocp.transcribe(problem, "collocation", degree=degree, elements=elements)
    ks = kernel_stage(tr)
    w = _point(tr, x0, T_star)
    z = w[: tr.nz]
    a = [np.asarray(v) for v in ks["stage_linearization"](z, ref)]
    b = [np.asarray(v) for v in tr.function("stage_linearization")(z, ref)]
    for name, x, y in zip(("c", "xend", "Jc", "Jx", "H", "g"), a, b, strict=True):
        assert x.shape == y.shape, name
        assert np.max(np.abs(x - y)) <= 1e-12 * (1.0 + np.max(np.abs(y))), name
    p = tr.parameters(x0, ref)
    f1, g1 = (np.asarray(v) for v in tr.function("diagnostics")(w, p))
    f2, g2 = (np.asarray(v) for v in ks["diagnostics"](w, p))
    assert abs(f1 - f2).item() <= 1e-12 * abs(f1).item()
    assert np.max(np.abs(g1 - g2)) <= 1e-12 * (1.0 + np.max(np.abs(g1)))


@pytest.mark.parametrize("case", ["planar", "spatial"])
def test_kernel_jacobian_equals_finite_differences(request, case):
    """∂c/∂z of the kernel stage against central differences (step 1e-6) of the flat SX
    residuals: 1e-6 relative to the Jacobian's size (measured ≤ 2e-9)."""
    problem, x0, ref, T_star = request.getfixturevalue(case)
    tr = ocp.transcribe(problem, "collocation", degree=2)
    z = _point(tr, x0, T_star, seed=3)[: tr.nz]
    Jc = np.asarray(kernel_stage(tr)["stage_linearization"](z, ref)[2])
    step, fd = 1e-6, np.empty_like(Jc)
    for i in range(tr.nz):
        e = np.zeros(tr.nz)
        e[i] = step
        hi, lo = np.asarray(tr.stage(z + e, ref)[0]), np.asarray(tr.stage(z - e, ref)[0])
        fd[:, i] = (hi - lo)[:, 0] / (2 * step)
    assert np.max(np.abs(Jc - fd)) <= 1e-6 * np.max(np.abs(Jc))


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One codegen cache for the module."""
    if not compiler_available():
        pytest.skip("no C compiler")
    root = tmp_path_factory.mktemp("ocp-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PCS_SYM_CACHE", str(root))
        yield root


def test_compiled_kernel_step_equals_the_vm_step(planar, cache, monkeypatch):
    """With the kernel stage forced (threshold 0), the compiled step — kernel linearization,
    expansion and diagnostics in generated C — takes the VM's step from a random
    point: w to 1e-10, cost to 1e-10 relative, NLP violation to 1e-10 (measured ≤ 1e-15)."""
    monkeypatch.setattr("ocp.rti.KERNEL_STAGE_ABOVE", 0)
    problem, x0, ref, T_star = planar
    tr = ocp.transcribe(problem, "collocation", degree=2)
    vm = ocp.OCPSolver(tr, "rti")
    cc = ocp.OCPSolver(tr, "rti", compiled=True)
    w = _point(tr, x0, T_star, seed=5)
    a, b = vm.solve(x0, ref, w), cc.solve(x0, ref, w)
    assert a.success and b.success, (a.status, b.status)
    assert np.max(np.abs(a.w - b.w)) < 1e-10
    assert abs(a.cost - b.cost) <= 1e-10 * abs(a.cost)
    assert abs(a.nlp_violation - b.nlp_violation) < 1e-10
    assert a.nlp_violation > 1e-6  # a real step: the linearization error from a random point
