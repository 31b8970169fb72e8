"""Shared small models (built once per session: symbolic builds take seconds)."""

import importlib.util

import numpy as np
import pytest

import pcs_sym

IDENTITY_BASE = {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "position": [0, 0, 0]}
#: Gravity along −z: the planar arms of the OCP tests bend in a horizontal plane.
HORIZONTAL = {"gravity": [0.0, 0.0, -9.81]}
#: Two antagonistic cables over the first 0.4 m.
TWO_CABLES = [
    {"kind": "cable", "offset": [0, 0.05, 0], "until": 0.4},
    {"kind": "cable", "offset": [0, -0.05, 0], "until": 0.4},
]


def pytest_addoption(parser):
    """Without pytest-xdist (an environment older than the test extra), accept the ``-n`` and
    ``--dist`` of pyproject's addopts and run the suite in one process."""
    if importlib.util.find_spec("xdist") is None:
        group = parser.getgroup("xdist", "pytest-xdist absent: one process")
        group._addoption("-n", "--numprocesses", dest="numprocesses", default=None)
        group._addoption("--dist", dest="dist", default="no")


def cable_planar2():
    """2 sections, planar strains (kz, ex, ey), two cables, 10 N tip load, horizontal."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "strain_modes": "planar"},
        environment=HORIZONTAL,
        actuators=TWO_CABLES,
    )
    return pcs_sym.build_model(cfg)


def cable_planar1():
    """1 planar section of 0.2 m, two antagonistic cables over all of it, horizontal."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 1, "length": 0.2, "strain_modes": "planar"},
        environment=HORIZONTAL,
        actuators=[{**c, "until": 0.2} for c in TWO_CABLES],
    )
    return pcs_sym.build_model(cfg)


def section_pd_loop(Ki=0.0):
    """One damped planar section under gravity, PD (PID with ``Ki``) with gravity
    compensation towards (2.0, 0.05, 0.0)."""
    from pcs_sym.control import PDController, Reference
    from pcs_sym.simulate import closed_loop

    model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}))
    ctrl = PDController(
        Kp=5.0,
        Kd=0.5,
        Ki=Ki,
        reference=Reference.setpoint(np.array([2.0, 0.05, 0.0])),
        compensate_gravity=True,
    )
    return closed_loop(model, ctrl)


def unstable_run(method):
    """An undamped section under a negative stiffness gain, from a small strain: it blows
    up; the run must fail and keep its samples up to the failure."""
    from pcs_sym.control import PDController, Reference
    from pcs_sym.simulate import closed_loop, simulate

    model = pcs_sym.build_model(
        pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar", "shear_viscosity": 0.0})
    )
    ctrl = PDController(Kp=-1e6, Kd=0.0, reference=Reference.setpoint(np.zeros(model.n)))
    loop = closed_loop(model, ctrl)
    x0 = np.zeros(loop.nx)
    x0[0] = 1e-3
    tr = simulate(loop, 1.0, x0, method=method, dt_out=1e-3)
    assert not tr.success
    assert "diverged" in tr.message or "failed" in tr.message
    assert 1 < len(tr.t) < 1001 and np.all(np.isfinite(tr.q))
    return tr


def rotation(axis, a):
    """The rotation by angle a (rad) about axis 0, 1 or 2 (x, y, z)."""
    c, s_ = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s_, s_, c
    return R


def energy_drift(model, T, dt_out):
    """An undamped free run (DOP853, rtol 1e-12): max |E(t) − E(0)| and the kinetic swing."""
    from pcs_sym.simulate import simulate

    traj = simulate(model, T, method="DOP853", rtol=1e-12, atol=1e-14, dt_out=dt_out)
    assert traj.success
    energies = np.array(
        [np.asarray(model.energy(q, dq)[:2]).ravel() for q, dq in zip(traj.q, traj.dq, strict=True)]
    )
    E, kinetic = energies[:, 0], energies[:, 1]
    return float(np.abs(E - E[0]).max()), float(kinetic.max() - kinetic.min())


def small_config(**overrides):
    """A 3-section rod, unequal sections, all six modes, gravity and a tip load."""
    data = {
        "rod": {
            "section_lengths": [0.2, 0.15, 0.25],
            "strain_modes": "all",
            "quadrature_points": 4,
        },
    }
    data.update(overrides)
    return pcs_sym.config_from_dict(data)


@pytest.fixture(scope="session")
def arm():
    """The paper's arm (4 sections, 24 DoF, Gauss 5)."""
    return pcs_sym.build_model(pcs_sym.octopus_arm())


@pytest.fixture(scope="session")
def rod3():
    return pcs_sym.build_model(small_config())


@pytest.fixture(scope="session")
def planar2():
    cfg = pcs_sym.octopus_arm(rod={"sections": 2, "length": 0.4, "strain_modes": "planar"})
    return pcs_sym.build_model(cfg)


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture(scope="module")
def ocp_cache(tmp_path_factory):
    """A codegen cache of the module's own (each transcription compiles once); skips without
    a C compiler."""
    from ocp.compiled import compiler_available

    if not compiler_available():
        pytest.skip("no C compiler")
    root = tmp_path_factory.mktemp("ocp-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PCS_SYM_CACHE", str(root))
        yield root


@pytest.fixture
def cli_json(capsys):
    """``run(*args)`` → (exit code, the JSON it printed) of ``pcs-sym`` in this process."""
    import json

    from pcs_sym.cli import main

    def run(*args):
        code = main(list(args))
        return code, json.loads(capsys.readouterr().out)

    return run


def check_properties(model, rng, samples=3, atol_christoffel=1e-14):
    """At random states: M symmetric, Ṁ (finite differences along q̇) − 2C̄ skew,
    C̄ q̇ = C_Γ q̇, Y Θ = τ and Y_r Θ = M q̈_r + C̄ q̇_r + K q + V q̇_r − G (no fluid)."""
    n = model.n
    for _ in range(samples):
        q, dq, ddq = (rng.standard_normal(n) for _ in range(3))
        M = np.asarray(model.M(q))
        assert np.abs(M - M.T).max() <= 1e-15 * np.abs(M).max()
        h = 1e-6
        Mdot = (np.asarray(model.M(q + h * dq)) - np.asarray(model.M(q - h * dq))) / (2 * h)
        S = Mdot - 2 * np.asarray(model.C(q, dq))
        assert np.abs(S + S.T).max() <= 1e-7 * np.abs(Mdot).max()
        Cg = np.asarray(model.C_christoffel(q, dq))
        np.testing.assert_allclose(np.asarray(model.C(q, dq)) @ dq, Cg @ dq, atol=atol_christoffel)
        tau = np.asarray(model.id(q, dq, ddq)).ravel()
        Y = np.asarray(model.Y(q, dq, ddq))
        assert np.abs(Y @ model.theta_nominal - tau).max() <= 1e-12 * np.abs(tau).max()
        dq_r, ddq_r = rng.standard_normal(n), rng.standard_normal(n)
        ref = M @ ddq_r + np.asarray(model.C(q, dq)) @ dq_r + model.K_matrix @ q
        ref = ref + model.V_matrix @ dq_r - np.asarray(model.G(q)).ravel()
        Y_r = np.asarray(model.Y_r(q, dq, dq_r, ddq_r))
        assert np.abs(Y_r @ model.theta_nominal - ref).max() <= 1e-12 * np.abs(ref).max()
        yield M


def run_example(main, example, tmp_path, capsys):
    """`statics`, `check`, `simulate` (0.02 s, RK45, saved) and `render` of an example
    through the CLI, each exiting 0 and `check` passing; returns `statics`' JSON."""
    import json

    ex = str(example)
    assert main(["statics", "--config", ex, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["converged"] is True
    assert main(["check", "--samples", "2", "--config", ex, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True
    traj = tmp_path / "run.npz"
    args = ["simulate", "--config", ex, "--controller", "none", "--time", "0.02"]
    assert main([*args, "--method", "RK45", "--out", str(traj), "--json"]) == 0
    capsys.readouterr()
    assert traj.exists()
    png = tmp_path / "run.png"
    assert main(["render", "--config", ex, "--statics", "--out", str(png)]) == 0
    assert png.stat().st_size > 0
    return out


def cli_error(main, tmp_path, capsys, text):
    """`info` on a config of TOML ``text``: (exit code, stderr stripped)."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["info", "--config", str(path)])
    return code, capsys.readouterr().err.strip()


@pytest.fixture
def pyvista_drawn(monkeypatch):
    """The points of every mesh handed to ``pyvista.Plotter.add_mesh`` (a list filled as
    the plotter draws; the meshes are still drawn). The test extra installs pyvista, so
    under CI (``CI`` set) a missing one fails instead of skipping."""
    import os

    if os.environ.get("CI"):
        import pyvista
    else:
        pyvista = pytest.importorskip("pyvista", reason="pyvista: install the test extra")
    drawn = []
    add_mesh = pyvista.Plotter.add_mesh

    def spy(self, mesh, *a, **kw):
        drawn.append(np.asarray(getattr(mesh, "points", np.zeros((0, 3)))))
        return add_mesh(self, mesh, *a, **kw)

    monkeypatch.setattr(pyvista.Plotter, "add_mesh", spy)
    return drawn
