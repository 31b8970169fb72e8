"""Time the paper's own code (robotsorcerer/DCM, PyTorch) on this CPU; prints one JSON object.

Run by :mod:`pcs_sym.bench.peers.dcm` with an interpreter that has PyTorch
(``PCS_SYM_DCM_PYTHON``)::

    python _dcm_driver.py DCM_PYTHON_DIR '{"sections": 4, "steps": 25, "step": 4e-5, ...}'

``DCM_PYTHON_DIR`` is the ``python/`` folder of a DCM checkout kept outside this
repository (``PCS_SYM_DCM_PATH``). This file imports nothing from pcs_sym (the DCM
interpreter need not have CasADi) and contains none of DCM's code: it sets up DCM's
global parameter bundle as DCM's ``main.py`` does and calls its right-hand side
``piecewise_pdes`` and its fixed-grid ``odeint``.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any


def main(argv: list[str]) -> int:
    """Measure one RHS evaluation and a fixed-step run; print the result as JSON."""
    path, spec = argv[1], json.loads(argv[2])
    sys.path.insert(0, path)
    import torch

    torch.set_default_dtype(torch.float64)
    torch.set_num_threads(int(spec.get("threads", 1)))
    from ode_solvers import odeint
    from pde_solvers import cosserat_derivs
    from utils import config as dcm_config
    from utils.matlab_utils import Bundle

    pieces = int(spec["sections"])
    gv_dict: dict[str, Any] = dict(dcm_config.gv)
    gv_dict.update(
        {
            "controller": "PD",
            "with_cable": True,
            "with_drag": False,
            "with_grav": True,
            "verbose": False,
            "num_pieces": pieces,
            "tip_load": float(spec["tip_load"]),
            "desired_strain": float(spec["desired_strain"]),
            "gain_prop": float(spec["Kp"]),
            "gain_deriv": float(spec["Kd"]),
            "gain_integ": 0.0,
            "sol": torch.zeros([1, 12 * pieces]),
        }
    )
    gv = Bundle(gv_dict)
    xi_d = torch.tensor([[0.0, 0.0, 0.0, 1.0, float(spec["desired_strain"]), 0.0]]).T
    gv.qd = lambda t: torch.tile(xi_d, (pieces, 1))
    gv.qd_dot = gv.qd
    gv.qd_ddot = gv.qd
    n = 6 * pieces
    gv.Kp = float(spec["Kp"]) * torch.eye(n)
    gv.Kd = float(spec["Kd"]) * torch.eye(n)
    gv.Ki = torch.zeros((n, n))

    xi0 = torch.tensor([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    y0 = torch.hstack((torch.tile(xi0, [1, pieces]), torch.zeros((1, n)))).T

    def rhs(t: Any, y: Any) -> Any:
        return cosserat_derivs.piecewise_pdes(t, y, gv)

    def reset_history() -> None:  # DCM appends every evaluation to gv.sol; start each run empty
        gv.sol = torch.zeros([1, 12 * pieces])
        gv.tsol = dcm_config.gv["tsol"]
        gv.qd_save = dcm_config.gv["qd_save"]
        gv.qd_dot_save = dcm_config.gv["qd_dot_save"]

    evals = []
    for _ in range(int(spec.get("rhs_repeats", 3))):
        reset_history()
        start = time.perf_counter()
        _, ydot = rhs(torch.tensor(0.0), y0)
        evals.append(time.perf_counter() - start)
    evals.sort()

    steps, h = int(spec["steps"]), float(spec["step"])
    reset_history()
    tspan = torch.linspace(0.0, steps * h, steps + 1)
    start = time.perf_counter()
    sol = odeint(rhs, y0, tspan, method="midpoint") if steps else y0.reshape(1, -1)
    run_s = time.perf_counter() - start
    final = sol[-1].reshape(-1)
    grid: dict[str, Any] = {}
    grid_steps = int(spec.get("grid_steps", 0))
    if grid_steps:  # DCM's own output grid (1 ms), as its main.py hands it to odeint
        reset_history()
        start = time.perf_counter()
        gsol = odeint(
            rhs, y0, torch.linspace(0.0, grid_steps * 1e-3, grid_steps + 1), method="midpoint"
        )
        grid = {
            "grid_seconds": time.perf_counter() - start,
            "grid_steps": grid_steps,
            "grid_max_abs_strain": float(gsol[-1].reshape(-1)[:n].sub(y0[:n, 0]).abs().max()),
        }
    strains = (final[:n].reshape(pieces, 6) - xi0).tolist()
    out = {
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "rhs_seconds": evals[len(evals) // 2],
        "rhs_seconds_all": evals,
        "rhs_at_rest": ydot.reshape(-1).tolist(),
        "run_seconds": run_s,
        "run_steps": steps,
        "run_step": h,
        "run_time": steps * h,
        "run_rhs_evaluations": 2 * steps,
        "final_strain_deviation": strains,
        "final_finite": bool(torch.isfinite(final).all()),
        **grid,
    }
    sys.stdout.write(json.dumps(out) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
