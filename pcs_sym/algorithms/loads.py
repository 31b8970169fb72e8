"""Point loads: F(q) = Σ J(X̄)ᵀ ℱ_body and the potential of the dead loads (paper eq. 6).

A follower (body-frame) wrench enters as given; a dead wrench (m, f) in the base frame
is rotated into the body frame of its point, ℱ = (Rᵀ m, Rᵀ f), and has the potential
−f · p(X̄). Both are moved to the base by the backward pass of
:mod:`pcs_sym.algorithms.sweeps` (only the section poses are needed). On a tree of rods
a load on any rod's section is carried from the base along that section's path (each
ancestor's end pose, each junction's offset g_PC), then enters the same backward pass.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .linkage import linked
from .sweeps import Sweep

if TYPE_CHECKING:
    from ..model import Model, Parameters

__all__ = ["load_terms", "load_force"]


def load_terms(sw: Sweep, q: Any, outs: list[dict[str, Any]]) -> tuple[dict[int, Any], Any]:
    """Per section, (Sᵀ ℱ, Pᵀ ℱ) of its point loads (body wrenches), and −Σ f · p.

    ``outs`` holds the end poses (R_E, t_E) of the sections before each load.
    """
    terms: dict[int, list[Any]] = {}
    U_load: Any = 0.0
    if not sw.model.loads:
        return terms, U_load
    back = linked(sw.kernels.force_back(1))
    # base-frame vectors and their heights, carried from section start to section start
    for ld in sw.model.loads:
        R, t, S = linked(sw.kernels_of(ld.section).point)(
            sw.part(q, ld.section), ld.s, sw.lengths[ld.section]
        )
        if ld.body is not None:
            f = ca.DM(ld.body)
        else:
            m_i: Any = ca.DM(np.asarray(ld.moment_base))
            f_i: Any = ca.DM(np.asarray(ld.force_base))
            height: Any = 0.0
            for i in sw.path(ld.section):  # base → the load's section (a chain: 0 … section)
                J = sw.junction(i)
                if J is not None:  # into section i's start frame, g_PC = (R_J, t_J)
                    height = height + ca.dot(J[1], f_i)
                    m_i, f_i = ca.mtimes(J[0].T, m_i), ca.mtimes(J[0].T, f_i)
                if i == ld.section:
                    break
                height = height + ca.dot(outs[i]["t_E"], f_i)
                m_i = ca.mtimes(outs[i]["R_E"].T, m_i)
                f_i = ca.mtimes(outs[i]["R_E"].T, f_i)
            U_load = U_load - (height + ca.dot(t, f_i))
            f = ca.vertcat(ca.mtimes(R.T, m_i), ca.mtimes(R.T, f_i))
        terms.setdefault(ld.section, []).append(back(R, t, S, f))
    return terms, U_load


def load_force(
    model: Model, q: Any, *, params: Parameters | None = None, granularity: str = "point"
) -> tuple[Any, Any]:
    """F(q) = Σ J(X̄)ᵀ ℱ of the point loads and their potential −Σ f · p (end poses only)."""
    sw = Sweep(model, params, granularity)
    if not model.loads:
        return sw.zeros(q, sw.n), 0.0
    outs = []
    for i in range(sw.N):
        R, t, S = linked(sw.kernels_of(i).point)(sw.part(q, i), sw.lengths[i], sw.lengths[i])
        outs.append({"R_E": R, "t_E": t, "S_E": S})
    terms, U_load = load_terms(sw, q, outs)
    return -sw.backward(outs, None, terms), U_load
