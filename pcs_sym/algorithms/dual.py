"""Forward-mode derivatives of the section passes, all directions in one matrix.

A value of a pass carries its tangent: the pair (v, T) with T = ∂vec(v)/∂s (rows: the
entries of v, columns: the n_d directions s, e.g. (q, q̇) with n_d = 2n). Each section
kernel k (inputs x = the differentiable inputs stacked, p = its parameters) is called
once as the SX Function (x, p) ↦ (y, ∂y/∂x), and the chain rule

    T_y = (∂y/∂x) T_x                                        (docs/math.md, eq. 29)

is one sparse product per call, itself straight-line SX code: :func:`tangent_product`
groups the directions by their row pattern (those of one earlier section share one) and
calls one small product kernel, the same for all sections, per block of
:data:`PRODUCT_COLUMNS` directions of a group. Sums add tangents, slices slice their rows.
So the MX graph of the derivative has the nodes of the pass plus one product call per
block, unlike CasADi's MX forward mode (one node per operation *and* direction), whose
generated skeleton grew to megabytes at 16 sections. This is the forward-mode analogue of
the analytical RNEA derivatives of Carpentier & Mansard (2018), applied to the PCS
kernels (docs/math.md, eqs. 28–29).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from .linkage import linked
from .sweeps import Sweep

__all__ = [
    "Dual",
    "DualKernel",
    "dual_kernel",
    "seeds",
    "vertcat",
    "backward",
    "load_terms",
    "rnea_tangent",
    "gravity_tangent",
    "load_tangent",
    "tangent_product",
]

#: Kernel inputs held constant (section parameters; q̈, fixed by the residual's Jacobian)
#: and outputs no derivative reads (energies): not differentiated.
CONSTANT_INPUTS = frozenset({"ddq", "ell", "inertia", "weight", "drag", "s", "w", "skew", "pi"})
UNUSED_OUTPUTS = frozenset({"kinetic", "U_gravity", "weight_sum"})


@dataclass(frozen=True)
class Dual:
    """A value ``v`` (MX or DM) and its tangent ``T`` (numel(v) × n_d; None: zero)."""

    v: Any
    T: Any = None

    def __add__(self, other: Dual) -> Dual:
        return Dual(self.v + other.v, _add(self.T, other.T))

    def __sub__(self, other: Dual) -> Dual:
        neg = None if other.T is None else -other.T
        return Dual(self.v - other.v, _add(self.T, neg))

    def rows(self, sl: slice) -> Dual:
        """v[sl] of a column vector."""
        return Dual(self.v[sl], None if self.T is None else self.T[sl, :])


def _add(a: Any, b: Any) -> Any:
    if a is None:
        return b
    return a if b is None else a + b


def vertcat(parts: list[Dual], n_d: int) -> Dual:
    """Stacked column vectors."""
    T = [p.T if p.T is not None else ca.MX(p.v.numel(), n_d) for p in parts]
    return Dual(ca.vertcat(*(p.v for p in parts)), ca.vertcat(*T))


def seeds(n: int, blocks: int) -> list[Any]:
    """Tangents of ``blocks`` independent n-vectors, directions (s_1, …, s_blocks):
    block b is [0 … I … 0] (n × blocks·n, structurally sparse)."""
    rows = list(range(n))
    return [
        ca.DM(ca.Sparsity.triplet(n, blocks * n, rows, [b * n + r for r in rows]), 1.0)
        for b in range(blocks)
    ]


class DualKernel:
    """A kernel as (x, p) ↦ (y, ∂y/∂x), called on :class:`Dual` inputs by name (eq. 29)."""

    def __init__(self, f: ca.Function) -> None:
        g = f if f.is_a("SXFunction") else f.expand()
        sx = [ca.SX.sym(f.name_in(i), *f.size_in(i)) for i in range(f.n_in())]
        outs = g.call(sx)
        self.name_in, self.name_out = f.name_in(), f.name_out()
        self.diff_in = [i for i, k in enumerate(self.name_in) if k not in CONSTANT_INPUTS]
        self.const_in = [i for i, k in enumerate(self.name_in) if k in CONSTANT_INPUTS]
        self.diff_out = [j for j, k in enumerate(self.name_out) if k not in UNUSED_OUTPUTS]
        self.shape_out = [f.size_out(j) for j in self.diff_out]
        x = ca.vertcat(*(ca.vec(sx[i]) for i in self.diff_in))
        y = ca.vertcat(*(ca.vec(ca.densify(outs[j])) for j in self.diff_out))
        x_sym = ca.SX.sym("x", x.numel())
        y_x = ca.substitute(y, x, x_sym)
        self.f = ca.Function(
            f"{f.name()}_dual",
            [x_sym, *(sx[i] for i in self.const_in)],
            [y_x, ca.jacobian(y_x, x_sym)],
            {"cse": True},
        )

    def call(self, args: dict[str, Any], n_d: int) -> dict[str, Dual]:
        """Outputs (values and tangents) for inputs by name (Dual, or plain constants)."""
        duals = [args[k] if isinstance(args[k], Dual) else Dual(args[k]) for k in self.name_in]
        x = ca.vertcat(*(ca.vec(ca.densify(ca.MX(duals[i].v))) for i in self.diff_in))
        T = [duals[i].T for i in self.diff_in]
        consts = [duals[i].v for i in self.const_in]
        y, J = linked(self.f)(x, *consts)
        T_y = None
        if any(t is not None for t in T):
            sizes = [duals[i].v.numel() for i in self.diff_in]
            T_y = tangent_product(J, list(zip(sizes, T, strict=True)), n_d)
        out, offset = {}, 0
        for j, (r, c) in zip(self.diff_out, self.shape_out, strict=True):
            k = r * c
            out[self.name_out[j]] = Dual(
                ca.reshape(y[offset : offset + k], r, c),
                None if T_y is None else T_y[offset : offset + k, :],
            )
            offset += k
        return out


#: Most columns of T per call of a product kernel: larger blocks are fewer calls and more
#: code (the widest divisor of a column group's width up to this is used); 0: CasADi's
#: sparse product instead
PRODUCT_COLUMNS = 6
#: Above this many directions, CasADi's sparse product: at 16 sections (192 directions) the
#: thousands of product calls made gcc take 19.5 s on the closed loop's skeleton (the
#: product kernels compiled apart) against 6 s with CasADi's product, for a ``jac_cl_f``
#: 1.2–1.4× faster (measured by hand, 2026-12-16); at 4 sections (48) the kernels give the faster
#: ``jac_fd`` of ``benchmarks/results/codegen_options.md``.
PRODUCT_MAX_DIRECTIONS = 48
_PRODUCTS: dict[tuple[Any, ...], ca.Function] = {}


def _product_kernel(
    spJ: ca.Sparsity, blocks: tuple[tuple[int, int, tuple[int, ...]], ...], width: int
) -> ca.Function:
    """(J, T_b…) ↦ J T: T (``width`` columns) stacked from blocks (row offset, rows, row
    pattern of every column)."""
    key = (spJ.size1(), spJ.size2(), tuple(spJ.colind()), tuple(spJ.row()), blocks, width)
    if key not in _PRODUCTS:
        J = ca.SX.sym("J", spJ)
        Ts, stacked, top = [], [], 0
        for offset, rows, pattern in blocks:
            if offset > top:
                stacked.append(ca.SX(offset - top, width))
            cols = [c for c in range(width) for _ in pattern]
            Ts.append(ca.SX.sym("T", ca.Sparsity.triplet(rows, width, list(pattern) * width, cols)))
            stacked.append(Ts[-1])
            top = offset + rows
        if spJ.size2() > top:
            stacked.append(ca.SX(spJ.size2() - top, width))
        JT = ca.mtimes(J, ca.vertcat(*stacked))
        # named by its pattern, not by the order of creation: the generated C (and so
        # every cache key made from it) must not depend on what the process built before
        tag = hashlib.sha256(repr(key).encode()).hexdigest()[:12]
        _PRODUCTS[key] = ca.Function(f"pcs_tangent_product_{tag}", [J, *Ts], [JT])
    return _PRODUCTS[key]


def tangent_product(
    J: Any, blocks: list[tuple[int, Any]], n_d: int, columns: int | None = None
) -> Any:
    """T_y = J T_x (eq. 29), T_x the stack of ``blocks`` (rows, tangent or None: zero),
    with the structural zeros of J and T_x, as straight-line SX products.

    The columns (directions) are grouped by their row pattern in T_x (the directions of
    one earlier section share one); each block of at most :data:`PRODUCT_COLUMNS` columns
    of a group is one call of an SX kernel (J, T_b[:, block]…) ↦ J T_x[:, block], the
    same kernel for every block and section, J passed by pointer (CasADi's map would copy
    it per block). So T_x is never stacked (CasADi stacks
    sparse matrices through transposes) and the C code holds one small kernel per pattern
    instead of CasADi's generic sparse product; empty columns stay empty. ``columns``
    overrides :data:`PRODUCT_COLUMNS` (``PRODUCT_COLUMNS = 0``, or more than
    :data:`PRODUCT_MAX_DIRECTIONS` directions without ``columns``: CasADi's sparse product
    of the stacked T_x).
    """
    if PRODUCT_COLUMNS == 0 or (columns is None and n_d > PRODUCT_MAX_DIRECTIONS):
        T_x = ca.vertcat(*(ca.MX(r, n_d) if t is None else t for r, t in blocks))
        return ca.mtimes(J, T_x)
    offsets, top = [], 0
    for rows, _ in blocks:
        offsets.append(top)
        top += rows
    patterns: list[list[tuple[int, tuple[int, ...]]]] = [[] for _ in range(n_d)]
    for b, (_rows, t) in enumerate(blocks):
        if t is None:
            continue
        colind, row = t.sparsity().colind(), t.sparsity().row()
        for c in range(n_d):
            if colind[c + 1] > colind[c]:
                patterns[c].append((b, tuple(row[colind[c] : colind[c + 1]])))
    groups: dict[tuple[tuple[int, tuple[int, ...]], ...], list[int]] = {}
    for c, pat in enumerate(patterns):
        if pat:
            groups.setdefault(tuple(pat), []).append(c)
    parts, order = [], []
    for key, cols in groups.items():
        most = PRODUCT_COLUMNS if columns is None else columns
        width = max(w for w in range(1, most + 1) if len(cols) % w == 0)
        spec = tuple((offsets[b], blocks[b][0], p) for b, p in key)
        f = _product_kernel(J.sparsity(), spec, width)
        # one call per block of columns: J by pointer (CasADi's map copies J per block)
        for c in range(0, len(cols), width):
            sel = cols[c : c + width]
            parts.append(f(J, *(blocks[b][1][:, sel] for b, _ in key)))
        order += cols
    if not parts:
        return None
    if order == list(range(n_d)):
        return ca.horzcat(*parts)
    position = {c: i for i, c in enumerate(order)}
    Z = ca.horzcat(*parts, ca.MX(J.size1(), 1))
    return Z[:, [position.get(c, len(order)) for c in range(n_d)]]


@lru_cache(maxsize=256)
def dual_kernel(f: ca.Function) -> DualKernel:
    """The (cached) :class:`DualKernel` of a kernel Function."""
    return DualKernel(f)


_R, _v = ca.SX.sym("R", 3, 3), ca.SX.sym("v", 3)
#: v ↦ Rᵀ v (dead loads carried into a section's frame)
_ROTATE = ca.Function("pcs_rotate_T", [_R, _v], [ca.mtimes(_R.T, _v)], ["R", "v"], ["Rv"])
_m, _f = ca.SX.sym("m", 3), ca.SX.sym("f", 3)
#: (m, f) ↦ (Rᵀ m, Rᵀ f) (a dead wrench in a point's body frame)
_WRENCH = ca.Function(
    "pcs_body_wrench",
    [_R, _m, _f],
    [ca.vertcat(ca.mtimes(_R.T, _m), ca.mtimes(_R.T, _f))],
    ["R", "m", "f"],
    ["F"],
)


def backward(
    sw: Sweep, outs: list[dict[str, Dual]], key: str, terms: dict[int, list[Any]], n_d: int
) -> Dual:
    """The backward pass of :meth:`Sweep.backward` on duals (τ_l = τ_l^loc + S_Eᵀ W_l, …;
    on a tree, the children's root wrenches add at their parent's end)."""
    backs = {id(k): dual_kernel(k.force_back(1)) for k in map(sw.end_kernels, range(sw.N))}
    parts: list[Dual] = [Dual(ca.DM())] * sw.N
    arriving: dict[int, Dual] = {}
    for i in range(sw.N - 1, -1, -1):
        o = outs[i]
        tau_i = o[key] if key else Dual(ca.DM.zeros(sw.m_of(i)))
        W_i = o["W"] if key else Dual(ca.DM.zeros(6))
        W = arriving.get(i)
        if W is not None:
            m = backs[id(sw.end_kernels(i))].call(
                {"R": o["R_E"], "t": o["t_E"], "S": o["S_E"], "W": W}, n_d
            )
            tau_i, W_i = tau_i + m["SW"], W_i + m["PW"]
        for SW, PW in terms.get(i, []):
            tau_i, W_i = tau_i - SW, W_i - PW
        parts[i] = tau_i
        sw.arrive(arriving, i, sw.to_parent(i, W_i, constant_times))
    return vertcat(parts, n_d)


def constant_times(A: Any, x: Dual) -> Dual:
    """A x for a constant matrix A (a joint's offset on a tree of rods)."""
    return Dual(ca.mtimes(A, x.v), None if x.T is None else ca.mtimes(A, x.T))


def _ends(sw: Sweep, q: Dual, n_d: int) -> list[dict[str, Dual]]:
    outs = []
    for i in range(sw.N):
        k = dual_kernel(sw.kernels_of(i).point)
        L = sw.lengths[i]
        o = k.call({"q": q.rows(sw.basis.slices[i]), "s": L, "ell": L}, n_d)
        outs.append({"R_E": o["R"], "t_E": o["t"], "S_E": o["S"]})
    return outs


def load_terms(sw: Sweep, q: Dual, outs: list[dict[str, Dual]], n_d: int) -> dict[int, list[Any]]:
    """:func:`pcs_sym.algorithms.loads.load_terms` on duals (the potential is not needed)."""
    terms: dict[int, list[Any]] = {}
    back = dual_kernel(sw.kernels.force_back(1))
    rotate, wrench = dual_kernel(_ROTATE), dual_kernel(_WRENCH)
    for ld in sw.model.loads:
        i = ld.section
        point = dual_kernel(sw.kernels_of(i).point)
        p = point.call({"q": q.rows(sw.basis.slices[i]), "s": ld.s, "ell": sw.lengths[i]}, n_d)
        if ld.body is not None:
            F = Dual(ca.DM(ld.body))
        else:
            m_i = Dual(ca.DM(np.asarray(ld.moment_base)))
            f_i = Dual(ca.DM(np.asarray(ld.force_base)))
            for a in sw.path(i):  # base → the load's section, as in loads.load_terms
                J = sw.junction(a)
                if J is not None:
                    m_i, f_i = constant_times(J[0].T, m_i), constant_times(J[0].T, f_i)
                if a == i:
                    break
                m_i = rotate.call({"R": outs[a]["R_E"], "v": m_i}, n_d)["Rv"]
                f_i = rotate.call({"R": outs[a]["R_E"], "v": f_i}, n_d)["Rv"]
            F = wrench.call({"R": p["R"], "m": m_i, "f": f_i}, n_d)["F"]
        m = back.call({"R": p["R"], "t": p["t"], "S": p["S"], "W": F}, n_d)
        terms.setdefault(i, []).append((m["SW"], m["PW"]))
    return terms


def rnea_tangent(sw: Sweep, q: Dual, dq: Dual, ddq: Any, n_d: int) -> Dual:
    """τ(q, q̇, q̈) = M q̈ + C q̇ + D q̇ − G − F (the RNEA of
    :func:`pcs_sym.algorithms.rnea.rnea`, all terms) and its tangent; q̈ held fixed."""
    zero6 = Dual(ca.DM.zeros(6))
    base = {"eta": zero6, "eta_dot": zero6, "a": Dual(ca.DM(sw.gravity))}
    outs: list[dict[str, Any]] = []
    bodies: dict[int, list[Any]] = {}
    for i in range(sw.N):
        st = sw.start(i, outs, base, constant_times)
        eta0, eta_dot0, a0 = st["eta"], st["eta_dot"], st["a"]
        sl = sw.basis.slices[i]
        k = dual_kernel(sw.kernels_of(i).rnea)
        inputs = sw.rnea_inputs(i, q.rows(sl), dq.rows(sl), ddq[sl], eta0, eta_dot0, a0, True)
        o = k.call(inputs, n_d)
        outs.append(o)
        for _, bk, pi in sw.bodies_of(i):  # a rigid body (algorithms.bodies)
            args = {"q": q.rows(sl), "dq": dq.rows(sl), "ddq": ddq[sl], "eta0": eta0}
            args |= {"eta_dot0": eta_dot0, "a0": a0, "pi": pi}
            b = dual_kernel(bk.wrench).call(args, n_d)
            bodies.setdefault(i, []).append((_negated(b["tau"]), _negated(b["W"])))
    terms = load_terms(sw, q, outs, n_d) if sw.model.loads else {}
    for i, extra in bodies.items():
        terms[i] = [*terms.get(i, []), *extra]
    return backward(sw, outs, "tau", terms, n_d)


def _negated(x: Dual) -> Dual:
    return Dual(-x.v, None if x.T is None else -x.T)


def gravity_tangent(sw: Sweep, q: Dual, n_d: int) -> Dual:
    """G(q) of :func:`pcs_sym.algorithms.rnea.gravity_force` and its tangent."""
    base = {"a": Dual(ca.DM(sw.gravity))}
    outs: list[dict[str, Any]] = []
    weights: dict[int, list[Any]] = {}
    for i in range(sw.N):
        a0 = sw.start(i, outs, base, constant_times)["a"]
        k = dual_kernel(sw.kernels_of(i).gravity)
        o = k.call(
            {
                "q": q.rows(sw.basis.slices[i]),
                "a0": a0,
                "ell": sw.lengths[i],
                "weight": sw.weight(i),
            },
            n_d,
        )
        outs.append(o)
        for _, bk, pi in sw.bodies_of(i):
            args = {"q": q.rows(sw.basis.slices[i]), "a0": a0, "pi": pi}
            b = dual_kernel(bk.gravity).call(args, n_d)
            weights.setdefault(i, []).append((_negated(b["G"]), _negated(b["W"])))
    return backward(sw, outs, "G", weights, n_d)


def load_tangent(sw: Sweep, q: Dual, n_d: int) -> Dual:
    """F(q) of :func:`pcs_sym.algorithms.loads.load_force` and its tangent."""
    if not sw.model.loads:
        return Dual(ca.DM.zeros(sw.n))
    outs = _ends(sw, q, n_d)
    tau = backward(sw, outs, "", load_terms(sw, q, outs, n_d), n_d)
    return Dual(-tau.v, None if tau.T is None else -tau.T)
