"""Optimal control of PCS soft robots: problem declaration, transcription, solvers, MPC.

Declare a problem from a :class:`pcs_sym.PCSModel` (:func:`declare_ocp`), transcribe it
(:func:`transcribe`: multiple shooting with RK4, or Radau collocation), solve it
(:class:`OCPSolver` over the back-ends of :mod:`ocp.backends`: IPOPT or fatrop with
exact Hessians, or a real-time iteration), and
close the loop (:class:`MPCController`, :func:`run_mpc`).
"""

from .mpc import ClosedLoopRun, MPCController, Plant, StepInfo, run_mpc, run_sampled
from .problem import (
    INPUT_KINDS,
    OCP,
    check_setpoint,
    declare_ocp,
    discretize,
    equilibrium_input,
    input_kind,
    linearized_state_weight,
    lqr_terminal_cost,
    tip_jacobian,
    tip_position_jacobian_world,
)
from .solve import (
    RTI_QPSOLS,
    SOLVERS,
    OCPSolution,
    OCPSolver,
    available_solvers,
    check_qpsol,
    solve_ocp,
)
from .transcription import (
    METHODS,
    TRANSCRIPTION_METHODS,
    Transcription,
    radau_coefficients,
    rk4_steps_for,
    transcribe,
)

__all__ = [
    "INPUT_KINDS",
    "METHODS",
    "TRANSCRIPTION_METHODS",
    "RTI_QPSOLS",
    "OCP",
    "OCPSolution",
    "OCPSolver",
    "SOLVERS",
    "Transcription",
    "ClosedLoopRun",
    "MPCController",
    "Plant",
    "StepInfo",
    "available_solvers",
    "check_qpsol",
    "check_setpoint",
    "declare_ocp",
    "discretize",
    "equilibrium_input",
    "input_kind",
    "linearized_state_weight",
    "lqr_terminal_cost",
    "radau_coefficients",
    "rk4_steps_for",
    "run_mpc",
    "run_sampled",
    "solve_ocp",
    "tip_jacobian",
    "tip_position_jacobian_world",
    "transcribe",
]
