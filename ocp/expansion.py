"""The expansion of the real-time iteration's step and its diagnostics, as one Function.

After the condensed QP (:meth:`ocp.rti.RTIBackend.solve_qp`) returns δV = (δv_0, …, δv_{N−1}),
the states follow from the reduced dynamics δx_{k+1} = A_k δx_k + B_k δv_k + a_k
(δx_0 = x̂ − x̄_0), the collocation states from δs_k = −(S_c + S_x δx_k + S_v δv_k)
(:class:`ocp.elimination.IntervalElimination`), and the new point is w⁺ = w + δw; the
step's diagnostics are the NLP's objective and constraints at w⁺.
:func:`expansion_function` does all of it in one MX Function, generated as C with the
linearization (:mod:`ocp.compiled`), so a compiled step makes one call where the NumPy
expansion and the VM's evaluation of f and g made many.
"""

from __future__ import annotations

import casadi as ca

from .transcription import Transcription

__all__ = ["expansion_function"]


def expansion_function(tr: Transcription, diagnostics: ca.Function | None = None) -> ca.Function:
    """``rti_expand(w, p, S, A, B, a, dV)`` → (w⁺, f(w⁺), g(w⁺)).

    ``diagnostics`` (w, p) → (f, g) is the NLP's (default ``tr.function("diagnostics")``;
    e.g. :func:`ocp.kernel_stage.kernel_stage`'s, the same values over the section kernels).

    The arguments are laid out as the NumPy arrays of :meth:`ocp.rti.RTIBackend.condense` are in
    memory (C order), so they are passed without a copy: ``S`` (N, ns, 1 + nx + nu) as
    (1 + nx + nu) × N·ns, ``A`` (N, nx, nx) as nx × N·nx, ``B`` (N, nx, nu) as
    nu × N·nx, ``a`` (N, nx) as nx × N. The states δx_{k+1} = A_k δx_k + B_k δv_k + a_k
    from δx_0 = x̂ − x̄_0, the interval variables δs_k = −(S_c + S_x δx_k + S_v δv_k),
    w⁺ = w + δw, and the NLP's objective and constraints at w⁺.
    """
    pr = tr.problem
    N, nx, nu, ns = tr.N, pr.nx, pr.nu, tr.ns
    m1 = 1 + nx + nu
    w, p = ca.MX.sym("w", tr.n_w), ca.MX.sym("p", nx + (N + 1) * pr.n_ref)
    S = ca.MX.sym("S", m1, N * ns)
    A, B = ca.MX.sym("A", nx, N * nx), ca.MX.sym("B", nu, N * nx)
    a, dV = ca.MX.sym("a", nx, N), ca.MX.sym("dV", N * nu)
    Z = ca.reshape(w[: N * tr.nz], tr.nz, N)
    dx = p[:nx] - Z[:nx, 0]
    parts = []
    for k in range(N):
        dv = dV[k * nu : (k + 1) * nu]
        parts += [dx, dv]
        if ns:
            Sk = S[:, k * ns : (k + 1) * ns].T  # ns × (1 + nx + nu): [S_c, S_x, S_v]
            parts.append(
                -(Sk[:, 0] + ca.mtimes(Sk[:, 1 : 1 + nx], dx) + ca.mtimes(Sk[:, 1 + nx :], dv))
            )
        cols = slice(k * nx, (k + 1) * nx)
        dx = ca.mtimes(A[:, cols].T, dx) + ca.mtimes(B[:, cols].T, dv) + a[:, k]
    parts.append(dx)
    w_plus = w + ca.vertcat(*parts)
    f, g = (diagnostics or tr.function("diagnostics"))(w_plus, p)
    return ca.Function(
        "rti_expand",
        [w, p, S, A, B, a, dV],
        [ca.densify(w_plus), ca.densify(f), ca.densify(g)],
        ["w", "p", "S", "A", "B", "a", "dV"],
        ["w_plus", "f", "g"],
    )
