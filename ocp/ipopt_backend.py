"""IPOPT on the transcribed NLP, with the exact block-diagonal Hessian of the Lagrangian.

With ``compiled=True`` every NLP Function comes from one generated, compiled and cached
library (:func:`ocp.compiled_nlp.compiled_nlp_library`), the parameters (x̂, references)
still inputs, so one library serves every MPC step.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .backend import IPOPT_QUIET, NLPBackend
from .compiled_nlp import compiled_nlp_library

__all__ = ["IpoptBackend"]


class IpoptBackend(NLPBackend):
    """Interior point (IPOPT), exact Hessian; the final point honours the input bounds."""

    name = "ipopt"
    plugin = "ipopt"

    def nlp_options(self) -> dict[str, Any]:
        o, tol = self.opts, self.opts.tol
        out = {
            **IPOPT_QUIET,
            **self.tr.functions("exact", triangular=True),
            "ipopt.max_iter": int(o.max_iter),
            "ipopt.tol": tol,
            "ipopt.acceptable_tol": max(tol, 1e-6),
            "ipopt.acceptable_iter": 5,
            # Bounds are tensions: the final point is put back inside them exactly.
            "ipopt.honor_original_bounds": "yes",
            "error_on_fail": False,
        }
        if o.warm_start:
            out.update(
                {
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.warm_start_bound_push": 1e-8,
                    "ipopt.warm_start_mult_bound_push": 1e-8,
                    "ipopt.mu_init": 1e-4,
                }
            )
        return out

    def library_replaces(self) -> tuple[str, ...]:
        return ("jac_g", "hess_lag")  # the library's nlp_jac_g and nlp_hess_l

    def compiled_library(self) -> Path:
        library, self.compile_facts = compiled_nlp_library(self.tr, flags=self.opts.compile_flags)
        return library
