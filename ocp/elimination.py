"""The per-interval elimination of the real-time iteration: S = C_s⁻¹ [c, C_x, C_v].

Per interval the linearized collocation constraints c + C_x δx + C_v δv + C_s δs = 0 are
solved for the collocation states, δs = −(S_c + S_x δx + S_v δv), with
[S_c, S_x, S_v] = C_s⁻¹ [c, C_x, C_v] (:meth:`ocp.rti.RTIBackend.condense`). Half of the rows of
C_s are the kinematic residuals Σ_r C_rj q_r − h q̇_j (:func:`ocp.transcription`'s Radau
collocation), linear in s with constant coefficients: with the rows split into kinematic
(K) and dynamic (D) ones and s into positions (Q) and velocities (V),

    C_s = [[K_Q, K_V], [D_Q, D_V]],   K_Q, K_V constant (K_V = −h I),

the Schur complement on K_V leaves a system half the size,

    (D_Q − D_V T) σ_Q = r_D − D_V K_V⁻¹ r_K,   σ_V = K_V⁻¹ r_K − T σ_Q,   T = K_V⁻¹ K_Q,

for the right-hand sides r = [c, C_x, C_v] (the same solution as the full solve; about
half the time of LAPACK on the full 2n·d system here). When the structure does not hold
(checked once, symbolically) the full system is solved.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .transcription import Transcription

__all__ = ["IntervalElimination"]


class IntervalElimination:
    """``S = C_s⁻¹ [c, C_x, C_v]`` for all intervals at once (see the module docstring).

    Parameters
    ----------
    tr : Transcription

    Attributes
    ----------
    reduced : bool
        Whether the kinematic Schur complement is used (collocation), or the full solve.
    """

    def __init__(self, tr: Transcription) -> None:
        pr = tr.problem
        self.ns, self.nxu, self.nz = tr.ns, pr.nx + pr.nu, tr.nz
        self.reduced = False
        n, ns = pr.n, tr.ns
        if tr.method != "collocation" or ns == 0 or n == 0:
            return
        points = ns // (2 * n)
        base = np.arange(points) * 2 * n
        kin = (base[:, None] + np.arange(n)[None, :]).ravel()
        pos, vel = kin, kin + n
        z = ca.SX.sym("z", tr.nz)
        ref = ca.SX.sym("ref", pr.n_ref)
        c, _ = tr.stage(z, ref)
        J_kin = ca.jacobian(c[kin.tolist()], z)
        if ca.depends_on(J_kin, ca.vertcat(z, ref)):
            return  # kinematic rows not linear in z: solve the full system
        Jk = np.asarray(ca.evalf(ca.densify(J_kin)))[:, self.nxu :]
        K_Q, K_V = Jk[:, pos], Jk[:, vel]
        if np.linalg.cond(K_V) > 1e8:
            return
        K_V_inv = np.linalg.inv(K_V)
        self.points, self.n = points, n
        self.K_V_inv, self.T = K_V_inv, K_V_inv @ K_Q
        self.reduced = True

    def __call__(self, c: np.ndarray, Jc: np.ndarray) -> np.ndarray:
        """S (N, ns, 1 + nx + nu) from the mapped stage linearization's ``c`` (ns, N)
        and ``Jc`` (ns, N·nz)."""
        ns, nxu = self.ns, self.nxu
        N = c.shape[1]
        Cb = Jc.reshape(ns, N, self.nz).transpose(1, 0, 2)
        rhs = np.concatenate([c.T[:, :, None], Cb[:, :, :nxu]], axis=2)
        if not self.reduced:
            return np.linalg.solve(Cb[:, :, nxu:], rhs)
        P, n = self.points, self.n
        # Rows and columns come in blocks of 2n per point: (kinematic | dynamic) rows,
        # (position | velocity) columns, so the four blocks are strided views.
        Cs = Cb[:, :, nxu:].reshape(N, P, 2, n, P, 2, n)
        D_Q = Cs[:, :, 1, :, :, 0, :].reshape(N, P * n, P * n)
        D_V = Cs[:, :, 1, :, :, 1, :].reshape(N, P * n, P * n)
        r = rhs.reshape(N, P, 2, n, -1)
        m1 = r.shape[-1]
        y_K = self.K_V_inv @ r[:, :, 0].reshape(N, P * n, m1)  # K_V⁻¹ r_K
        r_D = r[:, :, 1].reshape(N, P * n, m1)
        sigma_Q = np.linalg.solve(D_Q - D_V @ self.T, r_D - D_V @ y_K)
        S = np.empty((N, P, 2, n, m1))
        S[:, :, 0] = sigma_Q.reshape(N, P, n, m1)
        S[:, :, 1] = (y_K - self.T @ sigma_Q).reshape(N, P, n, m1)
        return S.reshape(N, ns, m1)

    def full(self, c: np.ndarray, Jc: np.ndarray) -> Any:
        """The same S by LAPACK on the full system (the reference of the tests)."""
        ns, nxu = self.ns, self.nxu
        N = c.shape[1]
        Cb = Jc.reshape(ns, N, self.nz).transpose(1, 0, 2)
        rhs = np.concatenate([c.T[:, :, None], Cb[:, :, :nxu]], axis=2)
        return np.linalg.solve(Cb[:, :, nxu:], rhs)
