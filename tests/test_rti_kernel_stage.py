"""The RTI's linearization over the section kernels.

:func:`ocp.kernel_stage.kernel_stage` builds the collocation interval from the model's
``id`` and ``jac_id`` (one sweep through the section kernels) instead of the flat SX
inverse dynamics: its residuals, Jacobians, Gauss–Newton blocks and NLP diagnostics must
equal the SX stage's, and its Jacobian must equal central differences of the SX residuals
(code the kernel stage does not share); ``tests/test_mpc_compiled.py`` checks that a
compiled RTI step over it takes the VM's step.

Random linearization points come from a fixed seed.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import ocp
import pcs_sym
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


def test_docs_quote_the_stored_rti_bench():
    """docs/mpc.md's step times and its verdicts on the issue's targets (10 / 20 ms on the
    24-strain arm, 1 / 2 ms on the planar arm, wall time) are those of the stored runs
    ``benchmarks/results/issue26/mpc-rti.json`` and ``mpc-rti-load7.json`` (to the text's
    rounding)."""
    root = Path(__file__).resolve().parents[1]
    text = " ".join((root / "docs/mpc.md").read_text(encoding="utf-8").split())
    runs = {}
    for name in ("mpc-rti", "mpc-rti-load7"):
        stored = json.loads((root / f"benchmarks/results/issue26/{name}.json").read_text())
        runs[name] = {c["id"]: c for c in stored["cases"]}
        assert all(c["rti_compiled"] and c["failed_steps"] == 0 for c in stored["cases"])
    arm24, planar = runs["mpc-rti"]["mpc/rti-step/arm24"], runs["mpc-rti"]["mpc/rti-step"]
    a_ms, p_ms = arm24["compute_ms"], planar["compute_ms"]
    assert (
        f"(median {a_ms['median']:.2f} ms, largest {a_ms['max']:.2f} ms, wall) meets both" in text
    )
    assert a_ms["median"] <= 10.0 and a_ms["max"] <= 20.0
    assert f"the planar arm's ({p_ms['median']:.2f} / {p_ms['max']:.2f} ms) misses both" in text
    assert p_ms["median"] > 1.0 and p_ms["max"] > 2.0
    busy_arm24, busy_planar = (
        runs["mpc-rti-load7"][k] for k in ("mpc/rti-step/arm24", "mpc/rti-step")
    )
    for c, arm in ((busy_arm24, "the 24-strain arm's step"), (busy_planar, "the planar arm's")):
        wall, cpu = c["compute_ms"], c["cpu_ms"]
        assert (
            f"{arm} at {wall['median']:.3g} / {wall['max']:.3g} ms wall and "
            f"{cpu['median']:.3g} / {cpu['max']:.3g} ms CPU"
        ) in text, arm
