"""pcs-sym's side of a peer case as a user runs it: ``simulate`` with its default method.

The compiled loop and the libraries of dopri5 and ros4 are built first when a C compiler is
there, and the same call runs once untimed (its wall time kept as ``pcs_first_run_s``): the
first call of a process loads the libraries and initializes LAPACK (tens of ms on the
PyElastica bench rod), as PyElastica's numba warm-up run is untimed; the cost of a first
build is ``simulate/first-result``'s case. Then ``simulate(method=DEFAULT_METHOD)`` runs at
the case's tolerances and the case records what ``auto`` picked and why.
"""

from __future__ import annotations

import time
from typing import Any

from ..simulate import DEFAULT_METHOD, Trajectory, simulate
from .realtime import compiled_support
from .settings import ATOL, RTOL

__all__ = ["default_run"]


def default_run(
    loop: Any, T: float, dt_out: float = 1e-3, rtol: float = RTOL, atol: float = ATOL
) -> tuple[Trajectory, dict[str, Any]]:
    """(the trajectory, the case's ``pcs_method``, ``pcs_method_reason``,
    ``pcs_loop_build_s``, ``pcs_first_run_s``, ``pcs_tolerances``); the bench's tolerances
    unless given."""
    build_s = first_s = None
    if compiled_support()[0]:
        from ..integrators import compile_embedded, compile_loop, compile_rosenbrock

        start = time.perf_counter()
        compile_loop(loop)
        compile_embedded(loop)
        compile_rosenbrock(loop)
        build_s = time.perf_counter() - start
        first = simulate(loop, T, method=DEFAULT_METHOD, rtol=rtol, atol=atol, dt_out=dt_out)
        first_s = first.wall_time_s
    traj = simulate(loop, T, method=DEFAULT_METHOD, rtol=rtol, atol=atol, dt_out=dt_out)
    return traj, {
        "pcs_method": traj.extras.get("method_chosen", traj.method),
        "pcs_default_method": DEFAULT_METHOD,
        "pcs_method_reason": traj.extras.get("method_reason"),
        "pcs_loop_build_s": build_s,
        "pcs_first_run_s": first_s,
        "pcs_tolerances": [rtol, atol],
    }
