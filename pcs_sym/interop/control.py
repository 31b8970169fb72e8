"""The model as a python-control system: ``to_nlsys`` and an exact ``linearize_ss``.

States x = (q, q̇), inputs the model's actuators u (``model.n_u``), outputs the tip
position p_WT (``outputs="tip"``, world frame, m), the tip pose (``"tip_pose"``: p_WT
and the rows of R_WT, 12), the strain coordinates q (``"strains"``) or the state
(``"state"``). The update and output functions are CasADi Functions of (x, u),

    ẋ = f(x, u) = (q̇, fd(q, q̇, u)),   y = h(x, u),

evaluated on numbers (or the compiled C fd with ``compiled=True``); ``linearize_ss``
differentiates them exactly (CasADi ``jacobian``), where ``control.linearize`` takes
forward differences.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..errors import ShapeError, UsageError

__all__ = ["OUTPUTS", "io_functions", "to_nlsys", "linearize_ss"]

#: Output choices of :func:`to_nlsys` and :func:`linearize_ss`.
OUTPUTS = ("tip", "tip_pose", "strains", "state")


def _output_names(model: Any, outputs: str) -> list[str]:
    if outputs == "tip":
        return ["p_WT_x", "p_WT_y", "p_WT_z"]
    if outputs == "tip_pose":
        return ["p_WT_x", "p_WT_y", "p_WT_z"] + [f"R_WT_{i}{j}" for i in range(3) for j in range(3)]
    if outputs == "strains":
        return [name.replace(".", "_") for name in model.basis.names]
    return _state_names(model)


def _state_names(model: Any) -> list[str]:
    names = [name.replace(".", "_") for name in model.basis.names]  # "s1_kz"
    return names + [f"d{name}" for name in names]


def io_functions(model: Any, outputs: str = "tip", *, compiled: Any = False) -> tuple[Any, Any]:
    """(f, h): ẋ = f(x, u) and y = h(x, u) as CasADi Functions (see the module docstring).

    ``compiled=True`` (or a :class:`pcs_sym.codegen.CompiledModel`) calls the compiled fd.
    """
    if outputs not in OUTPUTS:
        raise UsageError(f"outputs: expected one of {', '.join(OUTPUTS)}, got {outputs!r}")
    n, n_u = int(model.n), int(model.n_u)
    fd = model.fd
    sym: Any = ca.SX
    if compiled is not False and compiled is not None:
        from ..codegen import compile_model

        cm = compiled if hasattr(compiled, "functions") else compile_model(model)
        fd, sym = cm.fd, ca.MX
    x, u = sym.sym("x", 2 * n), sym.sym("u", n_u)
    q, dq = x[:n], x[n:]
    xdot = ca.vertcat(dq, fd(q, dq, u))
    g_WT = model.tip_pose(q)
    y = {
        "tip": g_WT[0:3, 3],
        "tip_pose": ca.vertcat(g_WT[0:3, 3], ca.reshape(g_WT[0:3, 0:3].T, 9, 1)),
        "strains": q,
        "state": x,
    }[outputs]
    f = ca.Function("f", [x, u], [xdot], ["x", "u"], ["xdot"])
    h = ca.Function("h", [x, u], [y], ["x", "u"], ["y"])
    return f, h


def to_nlsys(
    model: Any, outputs: str = "tip", *, compiled: Any = False, name: str | None = None
) -> Any:
    """The model as a ``control.NonlinearIOSystem`` with states (q, q̇) and inputs u.

    Parameters
    ----------
    model : PCSModel
    outputs : str
        "tip" (p_WT, 3), "tip_pose" (p_WT and R_WT row by row, 12), "strains" (q, n) or
        "state" (x, 2n).
    compiled : bool or CompiledModel
        Evaluate the compiled C fd (:func:`pcs_sym.codegen.compile_model`).

    Returns
    -------
    control.NonlinearIOSystem
        ``control.input_output_response``, ``control.find_eqpt`` and ``control.linearize``
        work on it.

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.interop import to_nlsys
    >>> m = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}))
    >>> sys = to_nlsys(m)
    >>> sys.nstates, sys.ninputs, sys.noutputs
    (6, 3, 3)
    """
    import control

    f, h = io_functions(model, outputs, compiled=compiled)

    def updfcn(t: float, x: Any, u: Any, params: Any) -> np.ndarray:
        return np.asarray(f(x, u)).ravel()

    def outfcn(t: float, x: Any, u: Any, params: Any) -> np.ndarray:
        return np.asarray(h(x, u)).ravel()

    return control.nlsys(
        updfcn,
        outfcn,
        states=_state_names(model),
        inputs=[f"u[{i}]" for i in range(model.n_u)],
        outputs=_output_names(model, outputs),
        name=name or model.config.name,
    )


def linearize_ss(model: Any, q0: Any, u0: Any = None, *, outputs: str = "tip") -> Any:
    """``control.StateSpace`` (A, B, C, D) about (q0, q̇ = 0, u0), exact CasADi Jacobians.

    A = ∂f/∂x, B = ∂f/∂u, C = ∂h/∂x, D = ∂h/∂u of :func:`io_functions` at x0 = (q0, 0).
    (q0, u0) need not be an equilibrium; at one, the linear model is the usual one.

    Examples
    --------
    >>> import numpy as np, pcs_sym
    >>> from pcs_sym.interop import linearize_ss
    >>> m = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}))
    >>> lin = linearize_ss(m, np.zeros(3))
    >>> lin.A.shape, lin.B.shape, lin.C.shape
    ((6, 6), (6, 3), (3, 6))
    """
    import control

    n, n_u = int(model.n), int(model.n_u)
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    if q0.shape != (n,):
        raise ShapeError(f"q0: expected shape ({n},), got {q0.shape}")
    u0 = np.zeros(n_u) if u0 is None else np.asarray(u0, dtype=float).reshape(-1)
    if u0.shape != (n_u,):
        raise ShapeError(f"u0: expected shape ({n_u},), got {u0.shape}")
    f, h = io_functions(model, outputs)
    x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", n_u)
    xdot, y = f(x, u), h(x, u)
    jac = ca.Function(
        "ABCD",
        [x, u],
        [ca.jacobian(xdot, x), ca.jacobian(xdot, u), ca.jacobian(y, x), ca.jacobian(y, u)],
    )
    A, B, C, D = (np.asarray(m) for m in jac(np.concatenate([q0, np.zeros(n)]), u0))
    return control.ss(
        A,
        B,
        C,
        D,
        states=_state_names(model),
        inputs=[f"u[{i}]" for i in range(n_u)],
        outputs=_output_names(model, outputs),
        name=f"{model.config.name}_linearized",
    )
