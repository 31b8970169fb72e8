"""The model in other tools: .casadi files, VTK files, python-control, do-mpc."""

import json
import subprocess
import sys
import warnings

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.interop import export_functions, linearize_ss, to_nlsys

RELOAD = r"""
import json, sys
import casadi as ca
import numpy as np
folder, q, dq, u = sys.argv[1], *(json.loads(a) for a in sys.argv[2:5])
manifest = json.load(open(folder + "/manifest.json"))
fd = ca.Function.load(folder + "/" + manifest["functions"]["fd"]["file"])
ddq = np.asarray(fd(q, dq, u)).ravel()
assert not any(m.startswith("pcs_sym") for m in sys.modules), "pcs_sym was imported"
print(json.dumps({"ddq": ddq.tolist(), "inputs": manifest["functions"]["fd"]["inputs"]}))
"""


def test_saved_fd_reloads_without_pcs_sym(rod3, tmp_path):
    out = export_functions(rod3, tmp_path, names=["fd", "M", "tip_pose"])
    assert set(out["functions"]) == {"fd", "M", "tip_pose"}
    rng = np.random.default_rng(5)
    q, dq = 0.3 * rng.standard_normal(rod3.n), rng.standard_normal(rod3.n)
    u = rng.standard_normal(rod3.n_u)
    args = [json.dumps(v.tolist()) for v in (q, dq, u)]
    proc = subprocess.run(
        [sys.executable, "-c", RELOAD, str(tmp_path), *args],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,  # not the repository: pcs_sym is not importable there by accident
        env={"PATH": "/usr/bin:/bin"},
    )
    got = json.loads(proc.stdout)
    ddq = np.asarray(rod3.fd(q, dq, u)).ravel()
    assert np.max(np.abs(np.asarray(got["ddq"]) - ddq)) <= 1e-14 * max(1.0, np.max(np.abs(ddq)))
    assert got["inputs"] == [
        {"name": "q", "shape": [rod3.n, 1]},
        {"name": "dq", "shape": [rod3.n, 1]},
        {"name": "u", "shape": [rod3.n_u, 1]},
    ]
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["config_hash"] == pcs_sym.config_hash(rod3.config)
    assert manifest["n"] == rod3.n


def test_cli_export(tmp_path, capsys):
    toml = tmp_path / "arm.toml"
    toml.write_text('[rod]\nsections = 1\nstrain_modes = "planar"\n')
    assert main(["export", "--config", str(toml), "--out", str(tmp_path / "f"), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert (tmp_path / "f" / "fd.casadi").is_file() and result["functions"]["fd"].endswith(
        "fd.casadi"
    )
    assert json.loads((tmp_path / "f" / "manifest.json").read_text())["n"] == 3
    (tmp_path / "file").write_text("")
    assert main(["export", "--out", str(tmp_path / "file")]) == 2


@pytest.fixture(scope="module")
def cable_arm():
    """Two planar sections driven by two cables (n = 6, n_u = 2), gravity and a tip load."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "strain_modes": "planar", "radius": 0.02},
        actuators=[
            {"kind": "cable", "offset": [0, 0.01, 0], "until": 0.4},
            {"kind": "cable", "offset": [0, -0.01, 0], "until": 0.2},
        ],
    )
    return pcs_sym.build_model(cfg)


class _Ramp:
    """Open-loop u(t) = a + b t (linear: python-control interpolates it exactly)."""

    n_z = 0

    def __init__(self, a, b):
        self.a, self.b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)

    def expressions(self, model, t, q, dq, z):
        return ca.DM(self.a) + ca.DM(self.b) * t, ca.SX(0, 1)

    def __call__(self, t):
        return self.a[:, None] + self.b[:, None] * np.atleast_1d(t)[None, :]


def test_nlsys_response_matches_simulate(cable_arm):
    """control.input_output_response on to_nlsys = pcs_sym.simulate, same ramp input."""
    control = pytest.importorskip("control")
    from pcs_sym.simulate import simulate

    ramp = _Ramp([0.2, 0.0], [2.0, 1.0])
    tol = {"rtol": 1e-10, "atol": 1e-12}
    traj = simulate(cable_arm, 0.2, controller=ramp, method="Radau", dt_out=0.01, **tol)
    assert traj.success
    sys = to_nlsys(cable_arm)
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (12, 2, 3)
    resp = control.input_output_response(
        sys, traj.t, ramp(traj.t), np.zeros(12), solve_ivp_method="Radau", solve_ivp_kwargs=tol
    )
    assert np.max(np.abs(resp.outputs.T - traj.tip_position)) < 1e-6
    assert np.max(np.abs(resp.states[: cable_arm.n].T - traj.q)) < 1e-6
    assert np.max(np.abs(traj.tip_position[-1] - traj.tip_position[0])) > 1e-3  # it moved


def test_exact_linearization_matches_finite_differences(cable_arm):
    """linearize_ss (CasADi Jacobians) = control.linearize (forward differences), 1e-6 rel."""
    control = pytest.importorskip("control")
    u0 = np.array([0.5, 0.2])
    st = pcs_sym.solve_statics(cable_arm, u=u0)
    assert st.converged
    for outputs in ("tip", "tip_pose"):
        lin = linearize_ss(cable_arm, st.q, u0, outputs=outputs)
        x0 = np.concatenate([st.q, np.zeros(cable_arm.n)])
        fd = control.linearize(to_nlsys(cable_arm, outputs), x0, u0)
        for name in "ABC":
            exact, approx = getattr(lin, name), getattr(fd, name)
            rel = np.linalg.norm(exact - approx) / np.linalg.norm(exact)
            assert rel < 1e-6, (outputs, name, rel)
        assert np.all(lin.D == 0)
    # the structure of ẋ = (q̇, q̈): ∂q̇/∂q = 0, ∂q̇/∂q̇ = I
    n = cable_arm.n
    assert np.array_equal(lin.A[:n, :n], np.zeros((n, n)))
    assert np.array_equal(lin.A[:n, n:], np.eye(n))


def test_find_eqpt_is_the_statics_equilibrium(cable_arm):
    """control.find_eqpt on to_nlsys at fixed tensions = solve_statics (Newton, continuation)."""
    control = pytest.importorskip("control")
    u0 = np.array([0.5, 0.2])
    st = pcs_sym.solve_statics(cable_arm, u=u0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # outputs are unconstrained here
        guess = np.concatenate([1.05 * st.q, np.zeros(cable_arm.n)])  # equilibria are not unique
        xe, ue = control.find_eqpt(to_nlsys(cable_arm), guess, u0, iu=[0, 1])
    assert np.max(np.abs(xe[: cable_arm.n] - st.q)) < 1e-7
    assert np.max(np.abs(xe[cable_arm.n :])) < 1e-9 and np.array_equal(ue, u0)


def test_linearize_ss_rejects_wrong_shapes(cable_arm):
    with pytest.raises(ValueError, match=r"q0: expected shape \(6,\)"):
        linearize_ss(cable_arm, np.zeros(5))
    with pytest.raises(ValueError, match="outputs: expected one of"):
        to_nlsys(cable_arm, outputs="elbow")


@pytest.mark.slow
def test_nlsys_compiled_matches_symbolic(cable_arm):
    """to_nlsys(compiled=True) calls the compiled C fd: the same ẋ to rounding."""
    x = 0.3 * np.random.default_rng(0).standard_normal(12)
    u = np.array([0.4, 0.1])
    exact = to_nlsys(cable_arm)._rhs(0.0, x, u)
    compiled = to_nlsys(cable_arm, compiled=True)._rhs(0.0, x, u)
    assert np.max(np.abs(compiled - exact)) <= 1e-12 * np.max(np.abs(exact))


def test_do_mpc_model_simulates_like_pcs_sym(cable_arm):
    """do-mpc's simulator on to_do_mpc = pcs_sym.simulate (both CVODES), constant tensions."""
    do_mpc = pytest.importorskip("do_mpc")
    from pcs_sym.interop import actuator_bounds, to_do_mpc
    from pcs_sym.simulate import simulate

    dm = to_do_mpc(cable_arm)
    assert (dm.n_x, dm.n_u) == (12, 2)
    sim = do_mpc.simulator.Simulator(dm)
    sim.set_param(t_step=0.01, integration_tool="cvodes", abstol=1e-12, reltol=1e-10)
    sim.setup()
    sim.x0 = np.zeros(12)
    u = np.array([[0.5], [0.2]])
    for _ in range(20):
        x = np.asarray(sim.make_step(u)).ravel()
    traj = simulate(
        cable_arm,
        0.2,
        controller=_Ramp(u.ravel(), [0, 0]),
        method="cvodes",
        rtol=1e-10,
        atol=1e-12,
        dt_out=0.01,
    )
    assert np.max(np.abs(x - traj.x[-1])) < 1e-6 * np.max(np.abs(traj.x[-1]))
    tip = np.asarray(sim.data["_aux", "tip"])  # recorded at the start of each step
    assert np.max(np.abs(tip - traj.tip_position[:-1])) < 1e-6
    lower, upper = actuator_bounds(cable_arm)
    assert np.array_equal(lower, [0.0, 0.0]) and np.all(np.isinf(upper))


def test_do_mpc_controller_respects_cable_bounds(cable_arm):
    """One MPC step on to_do_mpc: the NLP solves and pulls (T ≥ 0) within T_max."""
    do_mpc = pytest.importorskip("do_mpc")
    from pcs_sym.interop import apply_actuator_bounds, to_do_mpc

    dm = to_do_mpc(cable_arm)
    mpc = do_mpc.controller.MPC(dm)
    quiet = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}
    mpc.set_param(n_horizon=5, t_step=0.02, collocation_deg=2, nlpsol_opts=quiet)
    tip = dm.aux["tip"]
    target = np.asarray(cable_arm.tip_pose(np.zeros(6)))[:3, 3] + np.array([0.0, 0.05, 0.0])
    cost = ca.sumsqr(tip - target)
    mpc.set_objective(mterm=100 * cost, lterm=100 * cost)
    mpc.set_rterm(u=1e-3)
    apply_actuator_bounds(mpc, cable_arm)
    mpc.bounds["upper", "_u", "u"] = 5.0
    mpc.setup()
    mpc.x0 = np.zeros(12)
    mpc.set_initial_guess()
    u0 = np.asarray(mpc.make_step(np.zeros(12))).ravel()
    assert mpc.solver_stats["success"]
    assert np.all(u0 >= -1e-8) and np.all(u0 <= 5.0 + 1e-8)
