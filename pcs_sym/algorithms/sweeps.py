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

A tree of rods (docs/bodies.md): each section starts at the end E_p of a parent section p
(or at the base) times a fixed offset g_PC. Its start state is the parent's end state moved
by A = Ad_{g_PC⁻¹} (η₀ = A η_E, a₀ = R_PCᵀ a_E); in the backward pass its root wrench
Aᵀ W arrives at E_p and the wrenches of all children add there (a child at E_p acts on p
like a rigid body at E_p); composites move by Aᵀ X A; the off-diagonal blocks of M exist
between a section and its ancestors only. A chain is the tree with p = l − 1 and A = 1.

:class:`Sweep` holds what every pass reads (the :class:`~pcs_sym.model.Model`, the
per-section parameters, the kernels) and works on SX (inlined) and MX (kernel calls).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .bodies import BodyKernels, adjoint_inverse, body_kernels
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
        P = int(model.nodes.size)
        kind, modes = model.basis.basis.key, model.basis.modes
        self.kernels: SectionKernels = section_kernels(
            modes, model.quadrature, P, granularity, basis=kind
        )
        self._section_kernels = [
            section_kernels(modes, model.quadrature, P, granularity, model.section_rest(i), kind)
            if model.section_modes(i) == modes
            else section_kernels(  # a joint's section: its own mode, constant strain
                model.section_modes(i), model.quadrature, P, granularity, model.section_rest(i)
            )
            for i in range(self.N)
        ]
        #: the kernels of the sections' end data (independent of ξ*): the rod's, or a joint's
        self._end_kernels = [
            self.kernels if model.section_modes(i) == modes else self._section_kernels[i]
            for i in range(self.N)
        ]
        self.lengths = [float(x) for x in model.lengths]
        self.gravity = model.gravity_base
        self.parent = [model.section_parent(i) for i in range(self.N)]
        self._junction: list[tuple[Any, Any, Any] | None] = []
        for i in range(self.N):
            g = model.section_offset(i)
            self._junction.append(
                None
                if g is None
                else (ca.DM(adjoint_inverse(g)), ca.DM(g[:3, :3]), ca.DM(g[:3, 3]))
            )

    # ------------------------------------------------------------------ topology

    def start(
        self, i: int, outs: list[dict[str, Any]], base: dict[str, Any], mul: Any = ca.mtimes
    ) -> dict[str, Any]:
        """Section i's start state: ``base`` (at the base) or its parent's end (``key_E``),
        moved by the offset (twists by A = Ad_{g_PC⁻¹}, the gravity ``a`` by R_PCᵀ; ``mul``
        multiplies a constant matrix and a value, :func:`casadi.mtimes` or on duals)."""
        p = self.parent[i]
        vals = dict(base) if p < 0 else {k: outs[p][k + "_E"] for k in base}
        J = self._junction[i]
        if J is None:
            return vals
        A, R, _ = J
        return {k: mul(R.T if k == "a" else A, v) for k, v in vals.items()}

    def to_parent(self, i: int, W: Any, mul: Any = ca.mtimes) -> Any:
        """Section i's root wrench (columns) in its parent's end frame: Aᵀ W."""
        J = self._junction[i]
        return W if J is None else mul(J[0].T, W)

    def rows_to_parent(self, i: int, V: Any) -> Any:
        """Row matrices acting on section i's start twist, on its parent's end twist: V A."""
        J = self._junction[i]
        return V if J is None else ca.mtimes(V, J[0])

    def composite_to_parent(self, i: int, X: Any) -> Any:
        """A composite at section i's start, at its parent's end: Aᵀ X A."""
        J = self._junction[i]
        return X if J is None else ca.mtimes(J[0].T, ca.mtimes(X, J[0]))

    def start_height(self, i: int, outs: list[dict[str, Any]], heights: list[Any], a: Any) -> Any:
        """a · p of section i's start (base frame) from its parent's start height, its end
        position t_E in the parent's frame and ``a`` (the gravity there, parent's frame)."""
        p = self.parent[i]
        J = self._junction[i]
        h: Any = 0.0 if p < 0 else heights[p] + ca.dot(outs[p]["t_E"], a[p])
        if J is not None:
            a_E = ca.DM(self.gravity) if p < 0 else outs[p]["a_E"]
            h = h + ca.dot(J[2], a_E)
        return h

    def start_poses(self, ends: list[dict[str, Any]]) -> list[tuple[Any, Any]]:
        """(R, p) of every section's start in the base frame from the end poses (R_E, t_E)."""
        out: list[tuple[Any, Any]] = []
        for i in range(self.N):
            p = self.parent[i]
            R: Any = ca.DM.eye(3)
            t: Any = ca.DM.zeros(3)
            if p >= 0:
                Rp, tp = out[p]
                t = tp + ca.mtimes(Rp, ends[p]["t_E"])
                R = ca.mtimes(Rp, ends[p]["R_E"])
            J = self._junction[i]
            if J is not None:
                t = t + ca.mtimes(R, J[2])
                R = ca.mtimes(R, J[1])
            out.append((R, t))
        return out

    def junction(self, i: int) -> tuple[Any, Any] | None:
        """(R_PC, t_PC): section i's start frame in its parent's end frame (or in the base
        frame if it starts at the base); None for the identity (along a rod)."""
        J = self._junction[i]
        return None if J is None else (J[1], J[2])

    def path(self, i: int) -> list[int]:
        """The sections from the base to section i (i last): its ancestors, base first."""
        return [*reversed(self.ancestors(i)), i]

    def ancestors(self, i: int) -> list[int]:
        """The sections from i's parent to the base (nearest first)."""
        out, a = [], self.parent[i]
        while a >= 0:
            out.append(a)
            a = self.parent[a]
        return out

    def end_kernels(self, i: int) -> SectionKernels:
        """The kernels of section i's end data (``force_back``, ``mass_end``,
        ``coriolis_end``, ``rows_back``): those of its number of modes."""
        return self._end_kernels[i]

    def m_of(self, i: int) -> int:
        """The number of coordinates of section i."""
        return self._end_kernels[i].m

    def back(self, i: int, cols: int) -> Any:
        """Section i's ``force_back(cols)`` kernel, linked: (R, t, S, W) → (Sᵀ W, Pᵀ W)."""
        return linked(self._end_kernels[i].force_back(cols))  # linked at each call

    def up(self, i: int, W: Any, ends: list[dict[str, Any]], cols: int) -> list[tuple[int, Any]]:
        """(a, S_{E_a}ᵀ W) for each ancestor a of section i: W (section i's force matrix at
        its start, 6 × ``cols``) carried towards the base (W ← P_{E_a}ᵀ Aᵀ W)."""
        out = []
        c = i
        for a in self.ancestors(i):
            e = ends[a]
            SW, W = self.back(a, cols)(e["R_E"], e["t_E"], e["S_E"], self.to_parent(c, W))
            out.append((a, SW))
            c = a
        return out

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
        """The n × n matrix of N × N blocks; a missing (a, b) is the transpose of (b, a),
        zero if both are missing (sections of different branches of a tree)."""
        rows = []
        for a in range(self.N):
            row = []
            for b in range(self.N):
                blk = blocks.get((a, b))
                if blk is None:
                    other = blocks.get((b, a))
                    blk = self.zeros(like, self.m_of(a), self.m_of(b)) if other is None else other.T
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
        parts: list[Any] = [None] * self.N
        arriving: dict[int, Any] = {}  # the children's root wrenches at each section's end
        for i in range(self.N - 1, -1, -1):
            o = outs[i]
            tau_i = o[tau_key] if tau_key else self.zeros(o["S_E"], self.m_of(i), cols)
            W_i = o["W"] if tau_key else self.zeros(o["S_E"], 6, cols)
            W = arriving.get(i)
            if W is not None:
                SW, PW = self.back(i, cols)(o["R_E"], o["t_E"], o["S_E"], W)
                tau_i, W_i = tau_i + SW, W_i + PW
            for SW, PW in terms.get(i, []):
                tau_i, W_i = tau_i - SW, W_i - PW
            parts[i] = tau_i
            self.arrive(arriving, i, self.to_parent(i, W_i))
        return ca.vertcat(*parts)

    def arrive(self, arriving: dict[int, Any], i: int, value: Any) -> None:
        """Add section i's ``value`` (moved to its parent's end) to its parent's entry."""
        p = self.parent[i]
        if p >= 0:
            arriving[p] = value if p not in arriving else arriving[p] + value

    def symmetric(
        self, q: Any, local: list[dict[str, Any]], force_key: str = "W"
    ) -> tuple[Any, list[Any]]:
        """M-like symmetric assembly from per-section (diag, W, Xc, R_E, t_E, S_E)."""
        blocks: dict[tuple[int, int], Any] = {}
        forces: list[Any] = [None] * self.N
        arriving: dict[int, Any] = {}  # the children's composites at each section's end
        for i in range(self.N - 1, -1, -1):
            o = local[i]
            diag, W, Xc_i = o["diag"], o[force_key], o["Xc"]
            Xc = arriving.get(i)
            if Xc is not None:
                d2, W2, X2 = linked(self.end_kernels(i).mass_end)(o["R_E"], o["t_E"], o["S_E"], Xc)
                diag, W, Xc_i = diag + d2, W + W2, Xc_i + X2
            blocks[(i, i)] = diag
            forces[i] = W
            self.arrive(arriving, i, self.composite_to_parent(i, Xc_i))
            for a, SW in self.up(i, W, local, self.m_of(i)):
                blocks[(a, i)] = SW
        return self.blocks(q, blocks), forces
