"""MPC on the paper's 24-strain arm with eight cables (``examples/arm24_cables.toml``).

The target is the equilibrium that the tensions ``ocp.tasks.ARM24_TENSIONS`` hold
(``pcs_sym.solve_statics``, Newton on the static balance): the closed loop — the RTI on
its collocation model, the plant integrated by BDF — must bring the tip there, a point
the MPC code did not compute. A short horizon of degree 1 in CasADi's VM keeps the test
fast (the bench case ``mpc/rti-step/arm24`` runs the full setting, compiled).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pcs_sym
from ocp import tasks
from pcs_sym.cli import main

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "arm24_cables.toml"


def test_example_is_the_task_arm():
    """The example file is ``ocp.tasks.arm24_config``: 24 strains, eight cables, hanging."""
    cfg = pcs_sym.load_config(EXAMPLE)
    assert cfg.to_dict() == tasks.arm24_config().to_dict()
    model = pcs_sym.build_model(cfg)
    assert (model.n, model.n_u) == (24, 8)


@pytest.fixture(scope="module")
def arm24_run():
    model = pcs_sym.build_model(tasks.arm24_config())
    task = tasks.setpoint_task(model, tasks.ARM24_TENSIONS, duration=1.5)
    problem = tasks.setpoint_ocp(task, horizon=3, sample_time=0.1)
    res = tasks.compare(task, problem, laws=("MPC",), degree=1, compiled=False)["MPC"]
    return task, problem, res


def test_arm24_mpc_reaches_the_statics_target(arm24_run):
    """From rest at T = 0 (tip 86 mm from the target) to within 10 mm of the tip of the
    statics solution in 1.5 s, with every requested tension in [0, T_max] to 1e-6 N."""
    task, problem, res = arm24_run
    model, run = task.model, res["run"]
    st = pcs_sym.solve_statics(model, u=np.asarray(tasks.ARM24_TENSIONS))
    assert st.converged
    p_star = np.asarray(model.tip_pose(st.q))[:3, 3].ravel()
    start = np.linalg.norm(run.tip_position[0] - p_star)
    final = np.linalg.norm(run.tip_position[-1] - p_star)
    assert abs(start - 0.086) < 0.001  # docs/mpc.md: 86 mm away
    assert final < 0.010, f"final tip error {final:.4f} m"
    assert run.failed_steps == 0
    assert res["requested_violation_N"] < 1e-6


@pytest.mark.parametrize(
    "extra, fragment",
    [(["--task", "tracking"], "--config"), (["--tensions", "0", "100"], "--tensions")],
)
def test_arm24_cli_bad_input_exits_2(extra, fragment, capsys):
    """Eight cables: the tracking task (4 cables) is refused, and two tensions for eight
    (without --tensions the setpoint is a quarter of each T_max: tests/test_mpc_loops.py)."""
    assert main(["mpc", "--config", str(EXAMPLE), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
