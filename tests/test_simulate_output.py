"""``simulate``'s accuracy and output: --rtol/--atol reach every adaptive method (a tighter
tolerance, a smaller error against a tight reference and a smaller energy drift of an
undamped rod), --out writes the trajectory (.npz exact, .csv to 17 digits) atomically."""

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.simulate import FIXED_STEP_METHODS, METHODS, closed_loop, simulate
from pcs_sym.trajectory_file import read_trajectory, trajectory_columns, write_trajectory

TINY = '[rod]\nsections = 1\nstrain_modes = ["kz", "ex"]\n'
ADAPTIVE = [m for m in METHODS if m not in FIXED_STEP_METHODS]
T = 0.5


@pytest.fixture(scope="module")
def undamped():
    """One planar section without viscosity, released bent (kz = 2 /m) under gravity: a
    conservative swing (total energy constant, the kinetic energy swings by ~0.1 J)."""
    rod = {"sections": 1, "strain_modes": "planar", "shear_viscosity": 0.0}
    model = pcs_sym.build_model(pcs_sym.octopus_arm(rod=rod))
    loop = closed_loop(model)
    x0 = np.zeros(loop.nx)
    x0[:3] = [2.0, 0.05, 0.02]
    ref = simulate(loop, T, x0, method="DOP853", rtol=1e-13, atol=1e-14, dt_out=T)
    assert ref.success
    return model, loop, x0, ref.x[-1]


def _error(loop, x0, x_ref, method, rtol):
    tr = simulate(loop, T, x0, method=method, rtol=rtol, atol=1e-2 * rtol, dt_out=T / 50)
    assert tr.success, tr.message
    return float(np.max(np.abs(tr.x[-1] - x_ref) / (1 + np.abs(x_ref)))), tr


@pytest.mark.parametrize("method", ADAPTIVE)
def test_a_tighter_rtol_reaches_every_adaptive_method(undamped, method):
    """rtol 1e-4 → 1e-8: the final-state error against DOP853 at rtol 1e-13 falls by more
    than 100× (measured: 300× (CVODES BDF) to 10⁵× (Radau))."""
    _, loop, x0, x_ref = undamped
    loose, _ = _error(loop, x0, x_ref, method, 1e-4)
    tight, _ = _error(loop, x0, x_ref, method, 1e-8)
    assert tight < 1e-2 * loose and tight < 1e-5


@pytest.mark.parametrize("method", ["RK45", "cvodes"])
def test_energy_drift_falls_with_rtol(undamped, method):
    """The total energy of the undamped rod is conserved: its drift over the run (relative
    to the kinetic energy's swing) and the state error fall at each tightening."""
    model, loop, x0, x_ref = undamped
    errors, drifts = [], []
    for rtol in (1e-4, 1e-6, 1e-8):
        err, tr = _error(loop, x0, x_ref, method, rtol)
        E = np.array(
            [
                np.asarray(model.energy(q, dq), dtype=float)[:2, 0]
                for q, dq in zip(tr.q, tr.dq, strict=True)
            ]
        )
        swing = np.ptp(E[:, 1])
        assert swing > 0.05, "the rod must actually swing"
        errors.append(err)
        drifts.append(np.ptp(E[:, 0]) / swing)
    assert errors[2] < errors[1] < errors[0] and errors[2] < 1e-2 * errors[0]
    assert drifts[2] < drifts[1] < drifts[0] and drifts[2] < 1e-2 * drifts[0]
    assert drifts[2] < 1e-6


@pytest.fixture(scope="module")
def run():
    model = pcs_sym.build_model(
        pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": ["kz", "ex"]})
    )
    return model, simulate(model, 0.05, method="BDF", dt_out=1e-2)


def test_tip_rotation_is_the_tip_pose(run):
    model, tr = run
    assert tr.tip_rotation.shape == (len(tr.t), 3, 3)
    for q, p, R in zip(tr.q, tr.tip_position, tr.tip_rotation, strict=True):
        g = np.asarray(model.tip_pose(q), dtype=float)
        assert np.array_equal(g[:3, 3], p) and np.allclose(g[:3, :3], R, rtol=0, atol=1e-15)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_trajectory_file_round_trip(run, tmp_path, suffix):
    """Written and read back: the same doubles (npz stores them, csv prints 17 digits)."""
    model, tr = run
    path = write_trajectory(tr, tmp_path / f"run{suffix}", model.basis.names)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"run{suffix}"]  # no temp file left
    back = read_trajectory(path)
    assert list(back["names"]) == list(model.basis.names) == ["s1.kz", "s1.ex"]
    for key in ("t", "q", "dq", "u", "tip_position", "tip_rotation"):
        assert np.array_equal(back[key], getattr(tr, key)), key
    if suffix == ".csv":
        header = path.read_text().splitlines()[0].split(",")
        assert header == trajectory_columns(model.basis.names, model.n_u)
        assert header[:5] == ["t", "q.s1.kz", "q.s1.ex", "dq.s1.kz", "dq.s1.ex"]


def _cli(argv, tmp_path):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY)
    out = io.StringIO()
    with redirect_stdout(out):
        code = main(["simulate", "--controller", "none", "--config", str(config), *argv, "--json"])
    return code, json.loads(out.getvalue()) if code == 0 else None


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_cli_out_and_tolerances(tmp_path, suffix):
    target = tmp_path / f"traj{suffix}"
    code, res = _cli(
        ["--time", "0.05", "--rtol", "1e-9", "--atol", "1e-11", "--out", str(target)], tmp_path
    )
    assert code == 0 and res["out"] == str(target)
    assert res["rtol"] == 1e-9 and res["atol"] == 1e-11
    back = read_trajectory(target)
    assert back["t"][-1] == res["t"] and back["q"][-1].tolist() == res["q_final"]
    assert back["tip_position"][-1].tolist() == res["tip_position"]
    code, default = _cli(["--time", "0.05"], tmp_path)
    assert default["rtol"] == 1e-7 and default["atol"] == 1e-9 and "out" not in default
    assert default["steps"] < res["steps"]  # the tolerance reached the integrator


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--rtol", "0"], "--rtol: expected a positive tolerance"),
        (["--atol", "-1e-9"], "--atol: expected a positive tolerance"),
        (["--rtol", "nan"], "--rtol"),
        (["--atol", "inf"], "--atol"),
        (["--method", "rk4", "--rtol", "1e-6"], "--dt"),
        (["--method", "gauss", "--atol", "1e-6"], "--dt"),
        (["--out", "run.txt"], "--out: expected a .npz or .csv file"),
        (["--out", "/nonexistent/run.csv"], "--out: no such folder"),
    ],
)
def test_bad_tolerance_or_out_exits_2_before_building(tmp_path, capsys, monkeypatch, argv, needle):
    def no_build(*_args, **_kwargs):
        raise AssertionError("the model was built before the options were checked")

    monkeypatch.setattr("pcs_sym.cli.simulate.cli_model", no_build)
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(_cli(argv, tmp_path)[0])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pcs-sym: error:") and needle in err[0]
