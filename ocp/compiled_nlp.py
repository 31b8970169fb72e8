"""The NLP solvers' functions as generated C: IPOPT and fatrop from a compiled library.

CasADi's ``nlpsol(name, solver, "<lib>.so", opts)`` builds a solver whose oracle is
the external ``nlp`` (x, p) → (f, g) of a shared library, and takes every derivative
Function it needs (``nlp_grad_f``, ``nlp_jac_g``, ``nlp_hess_l``, ``nlp_grad``, …) from
the same library by name. :func:`nlp_functions` writes those Functions from the
transcription's structured blocks — the staircase Jacobian and the block-diagonal exact
Hessian of the Lagrangian of :meth:`ocp.transcription.Transcription.functions`, the
gradients by reverse mode — and :func:`compiled_nlp_library` compiles them into one
library of the OCP cache (:func:`ocp.compiled.compiled_library`: content-addressed,
SHA-256-checked, built under a lock). The parameters p = (x̂, r_0, …, r_N) stay inputs of
every Function, so one library serves every MPC step.

Why this route and not the others CasADi 3.8 offers (measured on the 2-section test arm,
horizon 4): ``solver.generate_dependencies("nlp.c")`` writes only the oracle's own
Functions (``nlp``, ``nlp_f``, ``nlp_g``, ``nlp_grad_f``, ``nlp_grad``), not the
``jac_g`` and ``hess_lag`` given as options, so a library built from it makes CasADi
differentiate the external, which fails ("Derivatives cannot be calculated for nlp");
the ``jit`` option compiles with CasADi's own temporary files when a solver is
constructed, outside a content-addressed cache with a lock and a digest check.
Writing the library ourselves keeps the exact structured
derivatives and the cache. For fatrop the library's ``nlp_hess_l`` is the same
block-diagonal Hessian (rows and multipliers in fatrop's stagewise order), where the
VM path lets CasADi build it by generic AD.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from pcs_sym.errors import UsageError

from .compiled import OCP_FLAGS, compiled_library
from .transcription import Transcription

__all__ = ["nlp_functions", "compiled_nlp_library", "NLP_FUNCTION_NAMES"]

#: The Functions of an NLP library, by the names nlpsol looks up.
NLP_FUNCTION_NAMES = (
    "nlp",
    "nlp_f",
    "nlp_g",
    "nlp_grad_f",
    "nlp_grad",
    "nlp_jac_g",
    "nlp_hess_l",
)


def nlp_functions(
    tr: Transcription, perm: np.ndarray | None = None, solver: str = "ipopt"
) -> list[ca.Function]:
    """The NLP's Functions under the names ``nlpsol`` takes from a library.

    Parameters
    ----------
    tr : Transcription
    perm : ndarray, optional
        Order of the constraints (e.g. :meth:`Transcription.stagewise_order` for fatrop):
        g, the rows of its Jacobian and the multipliers λ_g are in this order.
    solver : str
        "ipopt" or "fatrop": the outputs each interface asks of the library's Functions
        (IPOPT's ``nlp_grad_f`` returns f and ∇f, fatrop's ∇f only).

    Returns
    -------
    list of casadi.Function
        ``nlp`` (x, p) → (f, g); ``nlp_f``; ``nlp_g``; ``nlp_grad_f`` → (f, ∇f);
        ``nlp_grad`` (x, p, λ_f, λ_g) → (f, g, ∇_x γ, ∇_p γ) with γ = λ_f f + λ_gᵀ g;
        ``nlp_jac_g`` → (g, ∂g/∂x); ``nlp_hess_l`` → the upper triangle of ∇²_xx γ
        (IPOPT), or (∇_x γ, ∇²_xx γ) (fatrop).
    """
    if solver not in ("ipopt", "fatrop"):
        raise UsageError(f"solver: expected 'ipopt' or 'fatrop', got {solver!r}")
    n_p = int(tr.nlp["p"].numel())
    x, p = ca.MX.sym("x", tr.n_w), ca.MX.sym("p", n_p)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", tr.n_g)
    rows = list(range(tr.n_g)) if perm is None else [int(i) for i in perm]
    f, g = tr.function("diagnostics")(x, p)
    g = g[rows]
    g_jac, J = tr.function("jac_g")(x, p)
    g_jac, J = g_jac[rows], J[rows, :]
    # λ_g in the solver's order → the transcription's order: lam_orig[perm] = lam_g
    lam_orig = lam_g[np.argsort(rows).tolist()] if perm is not None else lam_g
    H = tr.function("hess_exact")(x, p, lam_f, lam_orig)
    short = solver == "fatrop"
    gamma = lam_f * f + ca.dot(lam_g, g)
    xp, xpl = ["x", "p"], ["x", "p", "lam_f", "lam_g"]
    fs = [
        ca.Function("nlp", [x, p], [f, g], xp, ["f", "g"]),
        ca.Function("nlp_f", [x, p], [f], xp, ["f"]),
        ca.Function("nlp_g", [x, p], [g], xp, ["g"]),
        ca.Function(
            "nlp_grad_f",
            [x, p],
            [ca.gradient(f, x)] if short else [f, ca.gradient(f, x)],
            xp,
            ["grad_f_x"] if short else ["f", "grad_f_x"],
        ),
        ca.Function(
            "nlp_grad",
            [x, p, lam_f, lam_g],
            [f, g, ca.gradient(gamma, x), ca.gradient(gamma, p)],
            xpl,
            ["f", "g", "grad_gamma_x", "grad_gamma_p"],
        ),
        ca.Function(
            "nlp_jac_g",
            [x, p],
            [g_jac, J],
            xp,
            ["g", "jac_g_x"],
        ),
    ]
    if short:  # fatrop: (∇_x γ, full ∇²_xx γ), the gradient from the structured Jacobian
        grad_gamma = lam_f * ca.gradient(f, x) + ca.mtimes(J.T, lam_g)
        hess = ca.Function(
            "nlp_hess_l",
            [x, p, lam_f, lam_g],
            [grad_gamma, H],
            xpl,
            ["grad_gamma_x", "hess_gamma_x_x"],
        )
    else:  # IPOPT: the upper triangle
        hess = ca.Function(
            "nlp_hess_l", [x, p, lam_f, lam_g], [ca.triu(H)], xpl, ["triu_hess_gamma_x_x"]
        )
    return [*fs, hess]


def compiled_nlp_library(
    tr: Transcription,
    perm: np.ndarray | None = None,
    solver: str = "ipopt",
    flags: tuple[str, ...] = OCP_FLAGS,
    cache: Path | str | None = None,
) -> tuple[Path, dict[str, Any]]:
    """The compiled library of :func:`nlp_functions`, cached by
    :func:`ocp.compiled.compiled_library`.

    Returns
    -------
    (pathlib.Path, dict)
        The library, to pass as ``nlpsol(name, solver, str(library), opts)``, and the
        build facts (``cached``, ``rebuilt``, ``compile_s``, …).

    Raises
    ------
    CodegenError
        No C compiler, or it failed.
    """
    return compiled_library(nlp_functions(tr, perm, solver), flags, cache)
