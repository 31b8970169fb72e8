"""Every tree, joint and loop example through the downstream commands (docs/bodies.md,
docs/constraints.md, "what is built"): `info`, `check`, `statics`, `modes` and `simulate`
exit 0 on each, `check`'s
skew-symmetry, regressor and energy residuals within its tolerances; a too short `identify`
demo on the examples with a loop is a one-line exit 2 (the identification on a loop:
tests/test_identify_loops.py; without actuators: tests/test_identification_tree.py); a
`sweep` of statics jobs on a tree or a loop gives the example's own equilibrium."""

import json
from pathlib import Path

import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.config import load_config
from pcs_sym.sweep import find_table, read_table

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TREES = [
    "gripper",
    "hybrid_arm",
    "parallel_robot",
    "pinned_arm",
    "y_branch",
    "guided_tendon",
    "tip_payload",
]


def run_json(capsys, *argv):
    """One CLI command's exit code and JSON."""
    code = main([*argv, "--json"])
    return code, json.loads(capsys.readouterr().out)


@pytest.mark.slow
@pytest.mark.parametrize("example", TREES)
def test_statics_modes_and_simulate_run_on_each_example(example, capsys):
    config = str(EXAMPLES / f"{example}.toml")
    code, out = run_json(capsys, "statics", "--config", config)
    assert code == 0 and out["converged"] is True
    code, out = run_json(capsys, "modes", "--config", config, "--count", "2")
    f = out["frequencies_hz"]
    assert code == 0 and out["stable"] is True and 0 < f[0] <= f[1]
    sim = ["simulate", "--config", config, "--controller", "none", "--time", "0.01"]
    code, out = run_json(capsys, *sim)
    assert code == 0 and out["success"] is True and out["t"] == pytest.approx(0.01)


@pytest.mark.slow
@pytest.mark.parametrize("example", TREES)
def test_info_and_check_pass_on_each_example(example, capsys):
    config = str(EXAMPLES / f"{example}.toml")
    assert main(["info", "--config", config, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["n"] > 0
    assert main(["check", "--config", config, "--samples", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] is True and out["failures"] == []
    tol = out["tolerances"]
    # M SPD, Ṁ − 2C̄ skew, Y Θ = τ, Y_r Θ and the energy balance, each within its bound
    assert out["mass_min_eig"] > 0
    for key in ("mass_symmetry", "regressor_residual", "slotine_li_residual", "energy_balance"):
        assert out[key] <= tol[key], key
    assert out["skew"]["C_bar"] <= tol["skew"] and out["skew"]["christoffel"] <= tol["skew"]


@pytest.mark.parametrize("example", ["pinned_arm", "parallel_robot"])
def test_a_too_short_identify_on_a_loop_is_one_line_exit_2(example, capsys):
    config = str(EXAMPLES / f"{example}.toml")
    assert main(["identify", "--config", config, "--time", "0.2", "--samples", "200"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "too short" in err and "Traceback" not in err


@pytest.mark.parametrize("example", ["y_branch", "pinned_arm", "parallel_robot"])
def test_a_statics_sweep_on_a_tree_or_loop_is_the_statics(example, tmp_path, capsys):
    # one job at the config's own gravity: its q equals solve_statics of the example (1e-10)
    config = EXAMPLES / f"{example}.toml"
    spec = tmp_path / "spec.toml"
    spec.write_text(
        f'task = "statics"\nconfig = "{config}"\n[list]\n"environment.gravity[1]" = [-9.81]\n'
    )
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "0", "--no-progress"]) == 0
    capsys.readouterr()
    (row,) = read_table(find_table(out))
    assert row["status"] == "done"
    q = np.load(out / row["arrays"])["q"]
    ref = pcs_sym.solve_statics(pcs_sym.build_model(load_config(config))).q
    np.testing.assert_allclose(q, ref, rtol=0, atol=1e-10 * max(1.0, np.abs(ref).max()))
