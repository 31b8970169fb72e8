"""fatrop, the structure-exploiting interior point method for OCPs (when CasADi has it).

The NLP is IPOPT's with its constraints reordered stage by stage (gap k, then interval k's
path constraints), as fatrop's structure requires. Fatrop takes no user Hessian, so CasADi
builds it by generic AD through the mapped intervals: on the default task it converges to
IPOPT's optimum but each Hessian costs ≈ 0.7 s against 30 ms for the block-diagonal one
IPOPT gets. A check, not a fast path. With ``compiled=True`` it takes the NLP library of
:mod:`ocp.compiled_nlp` instead, whose ``nlp_hess_l`` is the block-diagonal exact Hessian
(rows in fatrop's order).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .backend import NLPBackend
from .compiled_nlp import compiled_nlp_library

__all__ = ["FatropBackend"]


class FatropBackend(NLPBackend):
    """fatrop on the stagewise-ordered NLP (``structure_detection="manual"``)."""

    name = "fatrop"
    plugin = "fatrop"

    def row_order(self) -> np.ndarray:
        return self.tr.stagewise_order()

    def nlp_options(self) -> dict[str, Any]:
        tr, pr = self.tr, self.tr.problem
        nu_k = tr.nz - pr.nx
        n_term = pr.n if pr.terminal_constraint else 0
        return {
            "structure_detection": "manual",
            "expand": True,  # SX for the AD of its Hessian: ≈ 1 s instead of ≈ 19 s
            "N": tr.N,
            "nx": [pr.nx] * (tr.N + 1),
            "nu": [nu_k] * tr.N + [0],
            "ng": [pr.nx + tr.n_res] + [tr.n_res] * (tr.N - 1) + [n_term],
            "print_time": False,
            "fatrop.print_level": 0,
            "fatrop.max_iter": int(self.opts.max_iter),
            "fatrop.tol": self.opts.tol,
            "error_on_fail": False,
        }

    def library_replaces(self) -> tuple[str, ...]:
        return ("expand",)  # the library's block-diagonal Hessian, not CasADi's generic AD

    def compiled_library(self) -> Path:
        library, self.compile_facts = compiled_nlp_library(
            self.tr, self.perm, "fatrop", flags=self.opts.compile_flags
        )
        return library
