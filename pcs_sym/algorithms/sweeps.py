"""The passes shared by the recursive algorithms: forward over sections, backward to the base.

A generalized force Σ_p J_pᵀ f_p is one backward pass (RNEA; Featherstone 2008, eq. 5.9
for rigid bodies, Renda et al. 2018 for PCS):

    τ_l = Σ_{p∈l} S_pᵀ f_p + S_Eᵀ W_l,    W_{l−1} = Σ_{p∈l} P_pᵀ f_p + P_Eᵀ W_l.

A matrix Σ_p J_pᵀ X_p J_p (M: X = w 𝕄_a; D: X = w 𝒟(η)) is assembled from composites
carried by the section ends (CRBA; Featherstone 2008, eq. 6.4),

    X^c_{l−1} = Σ_b P_bᵀ X_b P_b,

b running over the points of section l and its end E_l (which carries X^c_l): the
diagonal block is Σ_b S_bᵀ X_b S_b, the blocks above it come from the force matrix
W_l = Σ_b P_bᵀ X_b S_b moved towards the base (W ← P_Eᵀ W, block (a, l) = S_{E_a}ᵀ W).

:class:`Sweep` holds what every pass reads (the :class:`~pcs_sym.model.Model`, the
per-section parameters, the kernels) and works on SX (inlined) and MX (kernel calls).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .bodies import BodyKernels, body_kernels
from .kernels import SectionKernels, section_kernels
from .linkage import linked

if TYPE_CHECKING:
    from ..model import Model, Parameters

__all__ = ["Sweep", "GRANULARITIES"]

#: ``point``: section Functions are MX calling point kernels (smallest code);
#: ``section``: each section Function expanded into one SX kernel (fastest);
#: ``hybrid``: expanded on the forward-dynamics path, point-level elsewhere.
GRANULARITIES = ("point", "section", "hybrid")


def _numeric(x: Any) -> Any:
    """DM of numbers; SX/MX (symbolic parameters) unchanged."""
    return x if isinstance(x, (ca.SX, ca.MX)) else ca.DM(np.asarray(x, dtype=float))


class Sweep:
    """What the passes over the sections of one model read, for SX or MX arguments."""

    def __init__(
        self, model: Model, params: Parameters | None = None, granularity: str = "point"
    ) -> None:
        if granularity not in GRANULARITIES:
            raise ValueError(
                f"granularity: expected 'point', 'section' or 'hybrid', got {granularity!r}"
            )
        self.model = model
        self.params = model.parameters() if params is None else params
        self.basis = model.basis
        self.N, self.n = model.sections, model.n
        B0 = model.basis.B[0]
        if any(not np.array_equal(B, B0) for B in model.basis.B):
            raise ValueError("strain_modes: the recursion needs the same modes in every section")
        P = int(model.nodes.size)
        kind, modes = model.basis.basis.key, model.basis.modes
        self.kernels: SectionKernels = section_kernels(
            modes, model.quadrature, P, granularity, basis=kind
        )
        self._section_kernels = [
            section_kernels(modes, model.quadrature, P, granularity, model.section_rest(i), kind)
            for i in range(self.N)
        ]
        self.lengths = [float(x) for x in model.lengths]
        self.gravity = model.gravity_base

    def bodies_of(self, i: int) -> list[tuple[int, BodyKernels, Any]]:
        """The rigid bodies on section i: (index, kernels, their ten parameters π)."""
        out = []
        for k, body in enumerate(self.model.bodies):
            if body.section == i:
                pi = _numeric(self.params.bodies[k])
                out.append((k, body_kernels(self.kernels_of(i), body, self.lengths[i]), pi))
        return out

    def kernels_of(self, i: int) -> SectionKernels:
        """The kernels of section i (its rest strain ξ*_i is part of the kernel)."""
        return self._section_kernels[i]

    # ------------------------------------------------------------------ parameters

    def profile(self, i: int) -> np.ndarray:
        """7 × P: each point's diag 𝕄_a and weight over the section's Θ entries."""
        return np.asarray(self.model.theta_profile[self.model.section_points(i)]).T

    def _scaled(self, theta: Any, prof: np.ndarray) -> Any:
        """θ ⊙ profile at every point (rows × P): numbers give DM, SX/MX stay symbolic."""
        if isinstance(theta, (ca.SX, ca.MX)):
            theta = ca.reshape(theta, prof.shape[0], 1)
            if np.all(prof == 1.0):
                return ca.repmat(theta, 1, prof.shape[1])
            return ca.repmat(theta, 1, prof.shape[1]) * ca.DM(prof)
        th = np.asarray(theta, dtype=float).reshape(-1, 1)
        return ca.DM(th * prof)

    def inertia(self, i: int) -> Any:
        return self._scaled(self.params.inertia[i], self.profile(i)[:6])

    def plain_inertia(self, i: int) -> Any:
        """6 × P: diag 𝕄 (no added mass) at the section's points."""
        pts = self.model.section_points(i)
        return ca.DM(np.array([np.diag(self.model.inertia[p]) for p in pts]).T)

    def weight(self, i: int) -> Any:
        return self._scaled(self.params.weight[i], self.profile(i)[6:7])

    def drag(self, i: int) -> Any:
        d = self.params.drag[i]
        if isinstance(d, (tuple, list)) and any(isinstance(x, (ca.SX, ca.MX)) for x in d):
            return ca.vertcat(*[ca.reshape(x, 1, -1) for x in d])
        return ca.DM(np.array([np.asarray(x, dtype=float).reshape(-1) for x in d]))

    def drag_scale(self, i: int) -> Any:
        """2 × P: (ρ_f d/2, ρ_f π d/2) at the section's points (the drag columns of Y)."""
        return ca.DM(np.asarray(self.model.drag_scale[self.model.section_points(i)]).T)

    def rnea_inputs(
        self, i: int, q: Any, dq: Any, ddq: Any, eta0: Any, eta_dot0: Any, a0: Any, drag: bool
    ) -> dict[str, Any]:
        """The inputs of section i's ``rnea``/``dynamics`` kernel: its q, q̇, q̈, the state
        handed on by the section before, its length and parameters (no drag: zeros)."""
        drag_on = drag and self.model.drag_on
        return {
            "q": q,
            "dq": dq,
            "ddq": ddq,
            "eta0": eta0,
            "eta_dot0": eta_dot0,
            "a0": a0,
            "ell": self.lengths[i],
            "inertia": self.inertia(i),
            "weight": self.weight(i),
            "drag": self.drag(i) if drag_on else ca.DM.zeros(2, self.kernels.P),
        }

    # ------------------------------------------------------------------ helpers

    @staticmethod
    def zeros(like: Any, rows: int, cols: int = 1) -> Any:
        return (ca.MX if isinstance(like, ca.MX) else ca.SX)(rows, cols)

    def part(self, v: Any, i: int) -> Any:
        return v[self.basis.slices[i]]

    def blocks(self, like: Any, blocks: dict[tuple[int, int], Any]) -> Any:
        """The n × n matrix of N × N blocks; a missing (a, b) is the transpose of (b, a)."""
        rows = []
        for a in range(self.N):
            row = []
            for b in range(self.N):
                blk = blocks.get((a, b))
                if blk is None:
                    blk = blocks[(b, a)].T
                row.append(blk)
            rows.append(ca.horzcat(*row))
        return ca.vertcat(*rows)

    def backward(
        self,
        outs: list[dict[str, Any]],
        tau_key: str | None,
        terms: dict[int, Any],
        cols: int = 1,
    ) -> Any:
        """The backward pass: τ_l = τ_l^loc + S_Eᵀ W_l, W_{l−1} = W_l^loc + P_Eᵀ W_l."""
        back = linked(self.kernels.force_back(cols))
        parts: list[Any] = [None] * self.N
        W: Any = None
        for i in range(self.N - 1, -1, -1):
            o = outs[i]
            tau_i = o[tau_key] if tau_key else self.zeros(o["S_E"], self.kernels.m, cols)
            W_i = o["W"] if tau_key else self.zeros(o["S_E"], 6, cols)
            if W is not None:
                SW, PW = back(o["R_E"], o["t_E"], o["S_E"], W)
                tau_i, W_i = tau_i + SW, W_i + PW
            for SW, PW in terms.get(i, []):
                tau_i, W_i = tau_i - SW, W_i - PW
            parts[i] = tau_i
            W = W_i
        return ca.vertcat(*parts)

    def symmetric(
        self, q: Any, local: list[dict[str, Any]], force_key: str = "W"
    ) -> tuple[Any, list[Any]]:
        """M-like symmetric assembly from per-section (diag, W, Xc, R_E, t_E, S_E)."""
        end = linked(self.kernels.mass_end)
        back = linked(self.kernels.force_back(self.kernels.m))
        blocks: dict[tuple[int, int], Any] = {}
        forces: list[Any] = [None] * self.N
        Xc: Any = None
        for i in range(self.N - 1, -1, -1):
            o = local[i]
            diag, W, Xc_i = o["diag"], o[force_key], o["Xc"]
            if Xc is not None:
                d2, W2, X2 = end(o["R_E"], o["t_E"], o["S_E"], Xc)
                diag, W, Xc_i = diag + d2, W + W2, Xc_i + X2
            blocks[(i, i)] = diag
            forces[i] = W
            Xc = Xc_i
            for a in range(i - 1, -1, -1):
                e = local[a]
                SW, PW = back(e["R_E"], e["t_E"], e["S_E"], W)
                blocks[(a, i)] = SW
                W = PW
        return self.blocks(q, blocks), forces
