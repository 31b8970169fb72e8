"""Every tree, joint and loop example through the downstream commands (docs/bodies.md,
docs/constraints.md, "what is built"): `info` and `check` exit 0 on each, `check`'s
skew-symmetry, regressor and energy residuals within its tolerances; `identify` on the
examples without actuators (Y Θ = 0: no scale) or with a loop is a one-line exit 2."""

import json
from pathlib import Path

import pytest

from pcs_sym.cli import main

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


@pytest.mark.parametrize("example", ["y_branch", "hybrid_arm", "pinned_arm"])
def test_identify_without_actuators_is_one_line_exit_2(example, capsys):
    config = str(EXAMPLES / f"{example}.toml")
    assert main(["identify", "--config", config, "--time", "0.2", "--samples", "200"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "identify" in err and "Traceback" not in err
