"""Benchmarks: pcs-sym against real time, against itself as N grows, and against its peers.

Every case reports ``seconds`` and a ``ratio = seconds / baseline_seconds`` against a
baseline measured in the same run (the machine is shared and noisy, so only ratios are
worth comparing between runs). One module per case group:

1. :mod:`~pcs_sym.bench.realtime` (``realtime …``): the paper's arm (b2:
   gravity-compensated PD, paper reading, 10 N tip load) simulated for 10 s (quick: 1 s)
   at rtol 1e-7 / atol 1e-9 with BDF and RK45, and with compiled dynamics when a C
   compiler is there. Baseline: the simulated time (ratio < 1 is faster than real time).
2. :mod:`~pcs_sym.bench.scaling` (``scaling: …``): N = 1, 2, 4, 8, 16 sections (quick:
   1, 2, 4) of the same 0.8 m arm, all six strain modes: symbolic build, per-call ``fd``,
   simulation, and compile time; baseline N = 1, fitted exponent p of t ∝ N^p, log-log
   plot.
3. :mod:`~pcs_sym.bench.peers.pyelastica` (``pyelastica: …``): the same Cosserat rod
   (planar cantilever under tip load and gravity, released from rest) in PyElastica: wall
   time, tip-trajectory difference, and the static tip of each code against the elastica
   and Reissner references of :mod:`pcs_sym.references`.
4. :mod:`~pcs_sym.bench.peers.mujoco_cable` (``mujoco: …``): the same rod in MuJoCo's
   cable plugin (inextensible, unshearable) against pcs-sym's inextensible rod, statics
   and dynamics, both codes' tip errors against the same references.
5. :mod:`~pcs_sym.bench.peers.dcm` (``dcm: …``): the paper's own PyTorch code
   (robotsorcerer/DCM, a checkout outside this repository, ``PCS_SYM_DCM_PATH``): one
   right-hand-side evaluation and a fixed-step midpoint run of its 4-section closed loop,
   against pcs-sym on the same setting.
6. :mod:`~pcs_sym.bench.mpc_step` (``mpc/rti-step``): the median and largest step of
   the MPC's real-time iteration on ``pcs-sym mpc``'s setpoint task.
7. :mod:`~pcs_sym.bench.simulate_cases` (``simulate/auto-vs-best``,
   ``simulate/first-result``, ``rollouts/threads``): the user's path of ``simulate`` (its
   default ``auto`` against the fastest method, the first result on an empty cache) and
   the batched rollouts on 1 and 2 threads.

Every case has a stable ``id`` (``realtime/arm-b2``, ``derivatives/jac-over-fd``,
``build/closed-loop/N=…``, ``peer/pyelastica-dynamics``, ``peer/pyelastica-statics``,
``peer/mujoco-dynamics``, ``peer/mujoco-statics``, ``peer/dcm-…``, ``mpc/rti-step``,
``scaling/…``); the peer cases carry ``tip_error_L = {"pcs_sym": …, "peer": …}``, each
code's largest tip error against the same reference, over L.

:mod:`~pcs_sym.bench.run` runs the groups and writes ``bench.json`` and ``bench.md``
(:mod:`~pcs_sym.bench.report`: the tables and the scaling plot; ``bench.md`` is what
``python -m pcs_sym.bench.tables DIR/bench.json`` prints, :mod:`~pcs_sym.bench.tables`
also prints the stored results of the scripts in ``benchmarks/``). Only a missing optional
peer (PyElastica, DCM or PyTorch, a C compiler) gives a case ``"skipped": "skipped: …"``;
a failure of pcs-sym's own case or of the comparison code is a case with ``"error"``, the
run stops there and :func:`run_benchmarks` raises :class:`pcs_sym.errors.SolverError`
with the result so far (``pcs-sym bench`` exits with status 1).
"""

from __future__ import annotations

from .common import fit_exponent, machine_info, time_evaluation, time_per_call
from .mpc_step import MPC_ID, mpc_cases
from .peers.dcm import DCM_PATH_ENV, DCM_PYTHON_ENV, dcm_cases
from .peers.mujoco_cable import mujoco_cases
from .peers.pyelastica import elastica_cantilever, pyelastica_cases
from .realtime import compiled_support, realtime_cases
from .report import markdown_report
from .run import jsonable, run_benchmarks
from .scaling import scaling_cases
from .settings import ATOL, CASE_GROUPS, RTOL, BenchSettings, PeerRod

__all__ = [
    "BenchSettings",
    "PeerRod",
    "CASE_GROUPS",
    "RTOL",
    "ATOL",
    "run_benchmarks",
    "realtime_cases",
    "scaling_cases",
    "pyelastica_cases",
    "dcm_cases",
    "mujoco_cases",
    "mpc_cases",
    "MPC_ID",
    "compiled_support",
    "elastica_cantilever",
    "fit_exponent",
    "time_evaluation",
    "time_per_call",
    "machine_info",
    "markdown_report",
    "jsonable",
    "DCM_PATH_ENV",
    "DCM_PYTHON_ENV",
]
