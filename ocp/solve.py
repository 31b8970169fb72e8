"""Solvers of a transcribed OCP: :class:`OCPSolver`, a façade over :mod:`ocp.backends`.

- ``"ipopt"`` (:mod:`ocp.ipopt_backend`): interior point, exact block-diagonal Hessian of
  the Lagrangian.
- ``"fatrop"`` (:mod:`ocp.fatrop_backend`): the structure-exploiting interior point method
  for OCPs (when CasADi was built with it), on the same NLP with its constraints reordered
  stage by stage; CasADi's generic AD Hessian unless ``compiled=True``.
- ``compiled=True`` (IPOPT, fatrop): every NLP Function from one generated, compiled and
  cached library (:func:`ocp.compiled_nlp.compiled_nlp_library`), the parameters
  (x̂, references) still inputs, so one library serves every MPC step.
- ``"rti"`` (:mod:`ocp.rti`): one Gauss–Newton SQP step per call (Diehl's real-time
  iteration): linearize, condense onto the inputs, a dense QP (``qpsol`` "daqp" or
  "qpoases": :data:`RTI_QPSOLS`, others refused by :func:`check_qpsol`), expand.

Every solve returns an :class:`OCPSolution` with the solver's status string and a
``success`` flag; a failed solve is never passed off as a plan. A back-end is a
:class:`ocp.backend.Backend` in :data:`ocp.backends.BACKENDS`; :data:`SOLVERS` lists them.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from pcs_sym.errors import UsageError

from .backend import Backend, BackendOptions, OCPSolution
from .backends import BACKENDS, available_backends
from .rti import RTI_QPSOLS, check_qpsol
from .transcription import Transcription

__all__ = [
    "CLOSED_CHAIN_VM",
    "SOLVERS",
    "RTI_QPSOLS",
    "OCPSolution",
    "OCPSolver",
    "check_qpsol",
    "solve_ocp",
    "available_solvers",
]

#: The back-end names of :data:`ocp.backends.BACKENDS` (at import).
SOLVERS = tuple(BACKENDS)


def available_solvers() -> tuple[str, ...]:
    """The solvers of :data:`ocp.backends.BACKENDS` this CasADi build provides."""
    return available_backends()


#: Why ``compiled="auto"`` leaves a closed chain's step solver in CasADi's VM. Its generated
#: C carries the constraints (it is the same SX: a − fd with the KKT solve at every
#: collocation point), but it is large: the RTI's library of examples/parallel_robot.toml is
#: 7.1 MB of C, which gcc -O2 compiled in 292 s (2 shared cores, development run of
#: 2026-12-22). ``compiled=True`` (``--compiled``) builds it (once: it is cached).
CLOSED_CHAIN_VM = (
    "closed chains ([[constraints]]): the step solver in CasADi's VM by default (its "
    "generated C, with the constrained dynamics at every collocation point, takes minutes "
    "to compile; --compiled builds it)"
)


class OCPSolver:
    """A reusable solver of one :class:`Transcription` (built once, called per MPC step).

    Parameters
    ----------
    transcription : Transcription
    solver : str
        A name of :data:`ocp.backends.BACKENDS` (:data:`SOLVERS`).
    qpsol : str, optional
        QP solver of "rti" (default "daqp", on the condensed QP): one of :data:`RTI_QPSOLS`,
        others raise :class:`~pcs_sym.errors.UsageError`.
    max_iter : int
        Iteration limit of the NLP solvers.
    tol : float
        Convergence tolerance of the NLP solvers.
    warm_start : bool
        Pass the previous multipliers to IPOPT (``warm_start_init_point``).
    options : dict, optional
        Extra options for ``nlpsol`` / ``conic``.
    check_feasibility : bool
        When IPOPT or fatrop fails, solve the phase-1 problem (:meth:`phase1`); if even
        the smallest constraint violation exceeds ``feasibility_tol``, the status is
        "infeasible" (the solver's own status is kept in ``extras["solver_status"]``).
    feasibility_tol : float
        Σ |g| above which the phase-1 minimum certifies infeasibility.
    compiled : bool or "auto"
        "ipopt" and "fatrop": the NLP's Functions (objective, constraints, their
        derivatives and the exact block-diagonal Hessian of the Lagrangian) from one
        compiled library of the cache (:func:`ocp.compiled_nlp.compiled_nlp_library`),
        parameters (x̂, references) left as inputs so one library serves every step;
        fatrop then gets the block-diagonal Hessian too, instead of CasADi's generic AD.
        The phase-1 problem (:meth:`phase1`) stays in the VM.
        "rti": evaluate the stage linearization (collocation residuals, their Jacobians,
        the Gauss–Newton cost blocks, over the horizon) and the expansion of the step
        with its diagnostics (:func:`ocp.expansion.expansion_function`) as generated C
        (:func:`ocp.compiled.compiled_functions`, one cached library) instead of in
        CasADi's VM and NumPy. The condensing stays in NumPy: as generated C (CasADi MX
        over the dense blocks) it took longer than NumPy's BLAS on the default task.
        ``compile_facts`` says where and whether the library was built.
        ``"auto"``: compile as with True, but when the generated C is above
        :data:`ocp.compiled.AUTO_MAX_SOURCE_BYTES` skip the compiler and stay in the VM
        (one line on stderr, ``compile_facts == {"skipped": why}``, :attr:`compiled` False).
        On a closed chain ``"auto"`` stays in the VM (``{"skipped": CLOSED_CHAIN_VM}``);
        True compiles it (the same SX, the constraints included).
    compile_flags : tuple of str, optional
        Compiler flags of the compiled library (default :data:`ocp.compiled.OCP_FLAGS`).

    Examples
    --------
    >>> import pcs_sym, ocp
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"},
    ...     environment={"gravity": [0, 0, 0]},
    ...     actuators=[{"kind": "cable", "offset": [0, -0.05, 0], "until": 0.8}])
    >>> model = pcs_sym.build_model(cfg)
    >>> problem = ocp.declare_ocp(model, horizon=5, u_max=50.0, Q_q=1.0, R=1e-4)
    >>> tr = ocp.transcribe(problem, "collocation")
    >>> sol = ocp.OCPSolver(tr, "ipopt").solve(model.zeros().repeat(2), problem.reference())
    >>> sol.success, sol.status
    (True, 'Solve_Succeeded')
    """

    def __init__(
        self,
        transcription: Transcription,
        solver: str = "ipopt",
        *,
        qpsol: str | None = None,
        max_iter: int = 100,
        tol: float = 1e-8,
        warm_start: bool = False,
        options: dict[str, Any] | None = None,
        check_feasibility: bool = True,
        feasibility_tol: float = 1e-6,
        compiled: bool | str = False,
        compile_flags: tuple[str, ...] | None = None,
    ) -> None:
        if solver not in BACKENDS:
            raise UsageError(f"solver: expected one of {', '.join(BACKENDS)}, got {solver!r}")
        if not BACKENDS[solver].available():
            raise UsageError(f"solver: {solver!r} is not available in this CasADi build")
        self.tr = transcription
        self.name = solver
        self.warm_start = warm_start
        self.feasibility_tol = float(feasibility_tol)
        if compiled not in (True, False, "auto"):
            raise UsageError(f"compiled: expected True, False or 'auto', got {compiled!r}")
        self._vm_reason: str | None = None
        if compiled == "auto" and transcription.problem.model.n_lambda:
            compiled, self._vm_reason = False, CLOSED_CHAIN_VM  # the VM, and why
        opts = BackendOptions(
            qpsol="daqp" if qpsol is None else qpsol,  # dense active set, small condensed QP
            max_iter=max_iter,
            tol=tol,
            warm_start=warm_start,
            options=dict(options or {}),
            check_feasibility=check_feasibility,
            feasibility_tol=self.feasibility_tol,
            compiled=compiled is not False,
            compile_fallback=compiled == "auto",
            **({} if compile_flags is None else {"compile_flags": tuple(compile_flags)}),
        )
        start = time.perf_counter()
        #: The back-end that builds and solves (:class:`ocp.backend.Backend`).
        self.backend: Backend = BACKENDS[solver](transcription, opts)
        self.build_time_s = time.perf_counter() - start

    @property
    def qpsol(self) -> str | None:
        """The QP solver of a back-end that ``uses_qp``, else None."""
        return self.backend.qpsol

    @property
    def uses_qp(self) -> bool:
        """Whether the back-end solves one QP per call (the real-time iteration)."""
        return self.backend.uses_qp

    @property
    def check_feasibility(self) -> bool:
        """Whether a failed NLP solve is followed by the phase-1 problem."""
        return self.backend.check_feasibility

    @property
    def compiled(self) -> bool:
        """Whether the step solver's functions run as generated C (after ``"auto"``'s
        choice: a library too large to compile by default leaves them in the VM)."""
        facts = self.backend.compile_facts
        return bool(self.backend.opts.compiled) and not (facts and "skipped" in facts)

    @property
    def compile_facts(self) -> dict[str, Any] | None:
        """Build facts of the compiled library (``compiled=True``), else None; ``"auto"``
        on a closed chain: ``{"skipped": why}`` (:data:`CLOSED_CHAIN_VM`)."""
        if self._vm_reason is not None:
            return {"skipped": self._vm_reason}
        return self.backend.compile_facts

    def solve(
        self,
        x0: Any,
        refs: Any,
        guess: Any = None,
        lam_g: Any = None,
        lam_w: Any = None,
        u_first: Any = None,
    ) -> OCPSolution:
        """Solve from state ``x0`` with references ``refs`` (see :meth:`Transcription.parameters`).

        Parameters
        ----------
        x0 : array_like
            Measured state (2n,).
        refs : array_like
            (n_ref,) or (N+1, n_ref) references.
        guess : array_like, optional
            Primal warm start w (default: :meth:`Transcription.initial_guess` at x0).
        lam_g, lam_w : array_like, optional
            Multiplier warm starts.
        u_first : array_like, optional
            Fix the first interval's input to this (physical) value, e.g. an input already
            sent to the plant (computation delay); it must lie within the input bounds.

        Returns
        -------
        OCPSolution
        """
        tr = self.tr
        p = tr.parameters(x0, refs)
        if guess is None:
            guess = tr.initial_guess(x0)
        guess = np.asarray(guess, dtype=float).ravel()
        pr = tr.problem
        v_first = None
        if u_first is not None:
            v_first = np.clip(np.asarray(u_first, dtype=float), pr.u_min, pr.u_max) / pr.u_scale
        return self.backend.solve(p, guess, lam_g, lam_w, v_first)

    def phase1(self, p: np.ndarray, guess: np.ndarray) -> tuple[float, np.ndarray]:
        """The phase-1 problem of an NLP back-end (:meth:`ocp.backend.NLPBackend.phase1`)."""
        phase1 = getattr(self.backend, "phase1", None)
        if phase1 is None:
            raise TypeError(f"{self.name}: no phase-1 problem (not an NLP back-end)")
        return phase1(p, guess)


def solve_ocp(
    transcription: Transcription,
    x0: Any,
    refs: Any,
    solver: str = "ipopt",
    guess: Any = None,
    **options: Any,
) -> OCPSolution:
    """Build a solver for ``transcription`` and solve once (see :class:`OCPSolver`).

    Parameters
    ----------
    transcription : Transcription
    x0 : array_like
        Initial state (2n,).
    refs : array_like
        References (n_ref,) or (N+1, n_ref).
    solver : str
        A name of :data:`SOLVERS`.
    guess : array_like, optional
        Primal initial guess.
    **options
        Passed to :class:`OCPSolver`.

    Returns
    -------
    OCPSolution
    """
    return OCPSolver(transcription, solver, **options).solve(x0, refs, guess)
