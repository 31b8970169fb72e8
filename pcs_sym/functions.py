"""The typed bundle of named CasADi Functions of one model (paper eq. loads_full_form).

    M(q) q̈ + C(q,q̇) q̇ + D(q,q̇) q̇ + K q + V q̇ = B(q) u + F(q) + N(q) Ad⁻¹_{g_r} 𝒢

:func:`build_model` resolves a :class:`~pcs_sym.config.RobotConfig` into a
:class:`~pcs_sym.model.Model` once and forms every Function from the algorithms of
:mod:`pcs_sym.algorithms` with SX arguments (the generated C of :mod:`pcs_sym.codegen`
calls the same algorithms with MX arguments). Call conventions (:class:`CheckedFunction`):
numeric arguments are shape- and finiteness-checked (:class:`~pcs_sym.errors.ShapeError`),
a wrong number of arguments is a ShapeError naming the inputs, and a Function without
inputs called without arguments returns its matrix (``model.K()``).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property
from typing import Any, TypeVar

import casadi as ca
import numpy as np

from .algorithms.actuation import actuation_matrix
from .algorithms.contact import contact_terms
from .algorithms.coriolis import christoffel, coriolis_matrix, mass_matrix_rate
from .algorithms.crba import gravity_matrix, mass_matrix
from .algorithms.dissipation import drag_matrix
from .algorithms.elastic import elastic_matrices
from .algorithms.energy import energy
from .algorithms.kinematics import locations, rod_kinematics, rod_poses
from .algorithms.limits import limit_terms
from .algorithms.loads import load_force
from .algorithms.regressor import regressor, slotine_li_regressor
from .algorithms.rnea import forward_dynamics_terms, gravity_force, rnea
from .config import RobotConfig
from .errors import ShapeError, UsageError
from .model import Model, StrainLayout, resolve

__all__ = ["CheckedFunction", "PCSModel", "Functions", "build_model"]

T = TypeVar("T")


class CheckedFunction(ca.Function):
    """A ``casadi.Function`` whose numeric calls check their arguments first.

    Symbolic (SX/MX) calls pass straight through; a numeric argument of the wrong size
    or not finite raises :class:`ShapeError` (``q: expected shape (24,), got (12,)``), a
    wrong number of arguments too (``fd: expected 3 arguments (q, dq, u), got 2``). A
    Function without inputs called without arguments returns its single output.
    """

    def __init__(self, f: ca.Function) -> None:
        super().__init__(f)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        n_in = self.n_in()
        if not kwargs and len(args) != n_in:
            names = ", ".join(self.name_in())
            raise ShapeError(
                f"{self.name()}: expected {n_in} argument{'s' if n_in != 1 else ''} "
                f"({names}), got {len(args)}"
            )
        for i, a in enumerate(args):
            self._check(self.name_in(i), self.size_in(i), a)
        for name, a in kwargs.items():
            if name not in self.name_in():
                raise ShapeError(
                    f"{self.name()}: unknown argument {name!r}; expected "
                    f"{', '.join(self.name_in())}"
                )
            self._check(name, self.size_in(self.index_in(name)), a)
        if n_in == 0 and not kwargs:
            out = self.call([])
            return out[0] if len(out) == 1 else tuple(out)
        return super().__call__(*args, **kwargs)

    @staticmethod
    def _check(name: str, expected: tuple[int, int], value: Any) -> None:
        if isinstance(value, (ca.SX, ca.MX)):
            return
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(f"{name}: expected numbers, got {type(value).__name__}") from None
        rows, cols = expected
        if rows * cols == 0 and arr.size == 0:
            return
        ok = arr.shape in {(rows, cols), (rows * cols,)} if cols == 1 else arr.shape == (rows, cols)
        if rows * cols == 1 and arr.size == 1:
            ok = True
        if not ok:
            want = f"({rows},)" if cols == 1 else f"({rows}, {cols})"
            raise ShapeError(f"{name}: expected shape {want}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ShapeError(f"{name}: expected finite numbers")


def _fn(name: str, ins: list[Any], in_names: list[str], outs: list[Any], out_names: list[str]):
    return CheckedFunction(ca.Function(name, ins, outs, in_names, out_names))


class PCSModel:
    """The symbolic PCS model of one :class:`RobotConfig`: its Functions as attributes.

    Functions (all ``casadi.Function``, numeric calls checked): ``M(q)``, ``C(q, dq)``
    (skew form C̄; also ``C_bar``), ``C_paper`` (C₁+C₂), ``C_christoffel``, ``M_dot``,
    ``bias(q, dq)`` = C q̇, ``N(q)`` (n×6), ``G(q)`` = N Ad⁻¹_{g_r} 𝒢, ``D(q, dq)``,
    ``K()``, ``V()`` (no inputs: they return the matrices, also ``K_matrix``,
    ``V_matrix``), ``F(q)``, ``B(q)``, ``fd(q, dq, u)`` → q̈, ``id(q, dq, ddq)`` → τ
    (the generalized force B u that produces q̈), ``Y(q, dq, ddq)`` and
    ``Y_r(q, dq, dq_r, ddq_r)`` (regressors), ``energy(q, dq)`` → (total, kinetic,
    elastic, gravity, load, contact, limits), ``tip_pose(q)`` (world 4×4), ``tip_jacobian(q)``
    (6×n body), ``backbone(q)`` (3×P world points along the rod), ``contact(q, dq)`` → Q_c
    and ``contact_state(q, dq)`` (penetrations and forces of ``[[obstacles]]``),
    ``limits(q, dq)`` → Q_l (the joints' ``limits``) and ``state_force(q, dq)`` → Q_c + Q_l
    (the forces of the state outside Y Θ).
    K, V, B, G, F and fd are built with the model; the others on first use.
    """

    K: CheckedFunction
    V: CheckedFunction
    B: CheckedFunction
    G: CheckedFunction
    F: CheckedFunction
    fd: CheckedFunction
    #: rows of Φ (0 without ``[[constraints]]``); with them also ``fd_free``,
    #: ``constraint_forces``, ``constraint_state``, ``constraint_dae`` (see ``_constrain``)
    n_lambda: int = 0
    fd_free: CheckedFunction
    constraint_forces: CheckedFunction
    constraint_state: CheckedFunction
    constraint_dae: CheckedFunction
    constraint_terms: Any

    def __init__(self, config: RobotConfig, model: Model) -> None:
        self.config = config
        self.model = model
        self.basis: StrainLayout = model.basis
        self.n, self.n_u = model.n, model.n_u
        self.theta_names: tuple[str, ...] = model.theta.names
        self.theta_nominal: np.ndarray = np.array(model.theta.nominal)
        self.matrices = {
            name: np.array(getattr(model, name)[0])
            for name in ("inertia", "added", "stiffness", "viscosity")
        }
        n, n_u = self.n, self.n_u
        self.q, self.dq, self.u = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("u", n_u)
        self.ddq = ca.SX.sym("ddq", n)
        self._cache: dict[str, Any] = {}
        self._build()

    # ---------------------------------------------------------------- the Functions

    def _build(self) -> None:
        """K, V, B, G, F and fd now (they validate the model: a pass that cannot be built
        fails here); the other Functions on first use (cached properties below)."""
        mdl, q, dq, u = self.model, self.q, self.dq, self.u
        K_sx, V_sx = elastic_matrices(mdl)
        self.K_matrix = np.asarray(ca.evalf(K_sx))
        self.V_matrix = np.asarray(ca.evalf(V_sx))
        K, V = ca.DM(self.K_matrix), ca.DM(self.V_matrix)
        B = actuation_matrix(mdl, q)
        ddq_expr, ldl = self._ddq(B, K, V, None)
        if self.config.constraints:  # closed chains: the Baumgarte KKT solve (constraints.py)
            self._constrain(ddq_expr, ldl)
            ddq_expr = self._ddq_constrained
        self.K = _fn("K", [], [], [K], ["K"])
        self.V = _fn("V", [], [], [V], ["V"])
        self.B = _fn("B", [q], ["q"], [B], ["B"])
        self.G = _fn("G", [q], ["q"], [gravity_force(mdl, q)], ["G"])
        self.F = _fn("F", [q], ["q"], [load_force(mdl, q)[0]], ["F"])
        self.fd = _fn("fd", [q, dq, u], ["q", "dq", "u"], [ddq_expr], ["ddq"])

    def _constrain(self, ddq_free: Any, ldl: Any) -> None:
        """The constrained model's Functions (docs/constraints.md): ``fd`` becomes the
        Baumgarte-stabilized q̈; ``fd_free(q, dq, u)`` is the unconstrained q̈,
        ``constraint_forces(q, dq, u)`` → λ (every row; zero at rows that hold for every q),
        ``constraint_state(q, dq)`` → (Φ, Φ̇ of every row, A of the kept rows),
        ``constraint_dae(q, dq, u, lam)`` → (q̈ = q̈_free − M⁻¹Aᵀλ, the residual of A q̈ = γ;
        λ of the kept rows)."""
        from .constraint_terms import constrained_acceleration, constraint_terms

        q, dq, u = self.q, self.dq, self.u
        terms = constraint_terms(self.model, self.config.constraints, q, dq)
        self._ddq_constrained, lam_kept = constrained_acceleration(terms, ddq_free, ldl)
        lam = terms.full(lam_kept)  # zeros at rows that hold for every q
        self.n_lambda = terms.total
        self.constraint_terms = terms
        lam_s = ca.SX.sym("lam", len(terms.keep))
        ddq_lam = ddq_free - ca.mtimes(ca.ldl_solve(terms.A.T, *ldl), lam_s)
        alg = ca.mtimes(terms.A, ddq_lam) - terms.gamma()
        self.fd_free = _fn("fd_free", [q, dq, u], ["q", "dq", "u"], [ddq_free], ["ddq"])
        self.constraint_forces = _fn(
            "constraint_forces", [q, dq, u], ["q", "dq", "u"], [lam], ["lam"]
        )
        self.constraint_state = _fn(
            "constraint_state",
            [q, dq],
            ["q", "dq"],
            [terms.full(terms.phi), terms.full(terms.phi_dot), terms.A],
            ["phi", "phi_dot", "A"],
        )
        self.constraint_dae = _fn(
            "constraint_dae",
            [q, dq, u, lam_s],
            ["q", "dq", "u", "lam"],
            [ddq_lam, alg],
            ["ddq", "alg"],
        )

    def _ddq(self, B: Any, K: Any, V: Any, params: Any) -> tuple[Any, Any]:
        """q̈ = M⁻¹ (B u − C q̇ − D q̇ + G + F − K q − V q̇ + Q_c) (eq. (14)) at the
        parameters ``params`` (:meth:`pcs_sym.model.Model.parameters`; None: nominal), with the
        LDLᵀ factors of M (the constraints' KKT solve reuses them)."""
        mdl, q, dq, u = self.model, self.q, self.dq, self.u
        M_fd, rnea_fd = forward_dynamics_terms(mdl, q, dq, params=params)
        Bu = ca.mtimes(B, u) if self.n_u else ca.SX(self.n, 1)
        # one backward pass gives C q̇ + D q̇ − G − F (and with q̈, M q̈ + … for id)
        D_ldl, LT, perm = ca.ldl(M_fd)
        Q_s = self._state_force  # obstacles, joint limits: a force on the right-hand side
        ddq = ca.ldl_solve(Bu - rnea_fd - ca.mtimes(K, q) - ca.mtimes(V, dq) + Q_s, D_ldl, LT, perm)
        return mdl.rayleigh_damped(ddq, dq), (D_ldl, LT, perm)

    @cached_property
    def fd_theta(self) -> CheckedFunction:
        """fd(q, dq, u, theta) → q̈ at the parameter vector Θ (layout ``theta_names``; every
        entry independent: Υ is not rescaled with Σ, the rest of the model is fixed); on a
        closed chain the Baumgarte KKT solve at M(Θ), as ``fd``."""
        theta = ca.SX.sym("theta", len(self.theta_names))
        params = self.model.parameters(theta)
        K, V = elastic_matrices(self.model, params)
        ddq, ldl = self._ddq(actuation_matrix(self.model, self.q), K, V, params)
        if self.config.constraints:  # Φ is kinematic: the same rows, M(Θ) in the KKT solve
            from .constraint_terms import constrained_acceleration

            ddq = constrained_acceleration(self.constraint_terms, ddq, ldl)[0]
        ins = [self.q, self.dq, self.u, theta]
        return _fn("fd_theta", ins, ["q", "dq", "u", "theta"], [ddq], ["ddq"])

    @cached_property
    def _contact(self) -> Any:
        return contact_terms(self.model, self.q, self.dq)

    @cached_property
    def _limits(self) -> Any:
        return limit_terms(self.model, self.q, self.dq)

    @property
    def has_limits(self) -> bool:
        """Whether a joint has ``limits`` (a force of the state outside Y Θ, as contact)."""
        return any(jt.limit is not None for jt in self.model.joints)

    @property
    def has_state_force(self) -> bool:
        """Whether Q_c + Q_l is not identically zero: ``[[obstacles]]`` or joint limits."""
        return bool(self.config.obstacles) or self.has_limits

    @cached_property
    def _state_force(self) -> Any:
        return self._contact.generalized_force + self._limits.generalized_force

    @cached_property
    def _M_expr(self) -> Any:
        return mass_matrix(self.model, self.q)[0]

    @cached_property
    def _C_bar_expr(self) -> Any:
        return coriolis_matrix(self.model, self.q, self.dq, skew=True)

    @cached_property
    def _tip(self) -> Any:
        mdl = self.model
        return rod_kinematics(mdl, self.q, self.dq, [mdl.locate(mdl.length)], with_rates=False)[0]

    @cached_property
    def M(self) -> CheckedFunction:
        return _fn("M", [self.q], ["q"], [self._M_expr], ["M"])

    @cached_property
    def C(self) -> CheckedFunction:
        """The skew form C̄ (Ṁ − 2C̄ skew-symmetric)."""
        return _fn("C", [self.q, self.dq], ["q", "dq"], [self._C_bar_expr], ["C"])

    @cached_property
    def C_bar(self) -> CheckedFunction:
        return _fn("C_bar", [self.q, self.dq], ["q", "dq"], [self._C_bar_expr], ["C"])

    @cached_property
    def C_paper(self) -> CheckedFunction:
        """C₁ + C₂ of the paper."""
        q, dq = self.q, self.dq
        C_paper = coriolis_matrix(self.model, q, dq, skew=False)
        return _fn("C_paper", [q, dq], ["q", "dq"], [C_paper], ["C"])

    @cached_property
    def bias(self) -> CheckedFunction:
        """C q̇ (the RNEA without gravity, drag and loads)."""
        q, dq = self.q, self.dq
        bias = rnea(self.model, q, dq, gravity=False, drag=False, loads=False)["tau"]
        return _fn("bias", [q, dq], ["q", "dq"], [bias], ["Cdq"])

    @cached_property
    def N(self) -> CheckedFunction:
        return _fn("N", [self.q], ["q"], [gravity_matrix(self.model, self.q)], ["N"])

    @cached_property
    def D(self) -> CheckedFunction:
        q, dq = self.q, self.dq
        return _fn("D", [q, dq], ["q", "dq"], [drag_matrix(self.model, q, dq)], ["D"])

    @cached_property
    def id(self) -> CheckedFunction:
        """τ = M (q̈ + α q̇) + C q̇ + D q̇ + K q + V q̇ − G − F − Q_c − Q_l (the RNEA; α
        Rayleigh's)."""
        q, dq, ddq = self.q, self.dq, self.ddq
        K, V = ca.DM(self.K_matrix), ca.DM(self.V_matrix)
        tau = (
            rnea(self.model, q, dq, self.model.rayleigh_shift(ddq, dq))["tau"]
            + ca.mtimes(K, q)
            + ca.mtimes(V, dq)
        )
        tau = tau - self._state_force
        return _fn("id", [q, dq, ddq], ["q", "dq", "ddq"], [tau], ["tau"])

    @cached_property
    def energy(self) -> CheckedFunction:
        q, dq, ct, lt = self.q, self.dq, self._contact, self._limits
        E = energy(self.model, q, dq, ca.DM(self.K_matrix))
        names = ["total", "kinetic", "elastic", "gravity", "load", "contact", "limits"]
        total = E["total"] + ct.potential + lt.potential
        E = {**E, "total": total, "contact": ct.potential, "limits": lt.potential}
        return _fn("energy", [q, dq], ["q", "dq"], [E[k] for k in names], names)

    @cached_property
    def contact(self) -> CheckedFunction:
        q, dq = self.q, self.dq
        return _fn("contact", [q, dq], ["q", "dq"], [self._contact.generalized_force], ["Q_c"])

    @cached_property
    def limits(self) -> CheckedFunction:
        q, dq = self.q, self.dq
        return _fn("limits", [q, dq], ["q", "dq"], [self._limits.generalized_force], ["Q_l"])

    @cached_property
    def state_force(self) -> CheckedFunction:
        q, dq = self.q, self.dq
        return _fn("state_force", [q, dq], ["q", "dq"], [self._state_force], ["Q_s"])

    @cached_property
    def contact_state(self) -> CheckedFunction:
        ct = self._contact
        return _fn(
            "contact_state",
            [self.q, self.dq],
            ["q", "dq"],
            [ct.penetration, ct.normal_force, ct.normal_force_W, ct.force_W],
            ["penetration", "normal_force", "normal_force_W", "force_W"],
        )

    @cached_property
    def tip_pose(self) -> CheckedFunction:
        g_r = ca.DM(np.asarray(self.model.g_r))
        return _fn("tip_pose", [self.q], ["q"], [ca.mtimes(g_r, self._tip.g)], ["g_WT"])

    @cached_property
    def tip_jacobian(self) -> CheckedFunction:
        """J(L)(q), the tip's 6 × n Jacobian in its body frame (also :attr:`tip_jacobian_body`)."""
        return _fn("tip_jacobian", [self.q], ["q"], [self._tip.J], ["J"])

    @property
    def tip_jacobian_body(self) -> CheckedFunction:
        """The frame-explicit name of :attr:`tip_jacobian` (6 × n, tip body frame); the world
        tip-position Jacobian (3 × n) is :func:`ocp.problem.tip_position_jacobian_world`."""
        return self.tip_jacobian

    @cached_property
    def backbone(self) -> CheckedFunction:
        """World points along the rod (the ``[rod]`` of a tree of rods), 8 per section and
        the section ends."""
        mdl, per_section, N = self.model, 8, self.model.rod_sections
        X_backbone = np.unique(
            np.concatenate(
                [
                    s + ell * np.linspace(0, 1, per_section + 1)
                    for s, ell in zip(mdl.starts[:N], mdl.lengths[:N], strict=True)
                ]
            )
        )
        bb = rod_poses(mdl, self.q, locations(mdl, X_backbone))
        R_r, p_r = ca.DM(np.asarray(mdl.R_r)), ca.DM(np.asarray(mdl.p_r))
        backbone = ca.horzcat(*[ca.mtimes(R_r, g[0:3, 3]) + p_r for g in bb])
        return _fn("backbone", [self.q], ["q"], [backbone], ["p_W"])

    #: The Functions of the bundle, by name (``C_christoffel``, ``M_dot``, ``Y``, ``Y_r``
    #: are built on first use).
    FUNCTION_NAMES = (
        "M",
        "C",
        "C_bar",
        "C_paper",
        "bias",
        "N",
        "G",
        "D",
        "K",
        "V",
        "F",
        "B",
        "fd",
        "id",
        "energy",
        "tip_pose",
        "tip_jacobian",
        "backbone",
        "contact",
        "contact_state",
        "limits",
        "state_force",
        "C_christoffel",
        "M_dot",
        "Y",
        "Y_r",
    )

    @property
    def function_names(self) -> tuple[str, ...]:
        return self.FUNCTION_NAMES

    def function(self, name: str) -> CheckedFunction:
        """The Function called ``name`` (one of :attr:`function_names`)."""
        if name not in self.FUNCTION_NAMES:
            raise UsageError(
                f"function: expected one of {', '.join(self.FUNCTION_NAMES)}, got {name!r}"
            )
        return getattr(self, name)

    @cached_property
    def C_christoffel(self) -> CheckedFunction:
        """C = ½(Ṁ + Z − Zᵀ), Z = ∂(M q̇)/∂q, Ṁ = jtimes(M, q, q̇) (AD of M only)."""
        q, dq = self.q, self.dq
        C = christoffel(self._M_expr, q, dq)
        return _fn("C_christoffel", [q, dq], ["q", "dq"], [C], ["C"])

    @cached_property
    def M_dot(self) -> CheckedFunction:
        """Ṁ(q, q̇) = d/dt M along q̇ (``jtimes``, exact)."""
        q, dq = self.q, self.dq
        Mdot = mass_matrix_rate(self._M_expr, q, dq)
        return _fn("M_dot", [q, dq], ["q", "dq"], [Mdot], ["M_dot"])

    @cached_property
    def Y(self) -> CheckedFunction:
        """Regressor Y(q, q̇, q̈), Y Θ = M q̈ + C q̇ + D q̇ + K q + V q̇ − G (by the recursion)."""
        q, dq, ddq = self.q, self.dq, self.ddq
        return _fn(
            "Y", [q, dq, ddq], ["q", "dq", "ddq"], [regressor(self.model, q, dq, ddq)], ["Y"]
        )

    @cached_property
    def Y_r(self) -> CheckedFunction:
        """Slotine–Li Y_r(q, q̇, q̇_r, q̈_r), Y_r Θ = M q̈_r + C̄ q̇_r + D q̇_r + K q + V q̇_r − G."""
        q, dq = self.q, self.dq
        dq_r, ddq_r = ca.SX.sym("dq_r", self.n), ca.SX.sym("ddq_r", self.n)
        Y_r = slotine_li_regressor(self.model, q, dq, dq_r, ddq_r)
        return _fn("Y_r", [q, dq, dq_r, ddq_r], ["q", "dq", "dq_r", "ddq_r"], [Y_r], ["Y_r"])

    def kinematics(self, X: Any) -> ca.Function:
        """g (base frame, 4×4 each), J and J̇ at ascending abscissae X, one Function of (q, q̇)."""
        q, dq = self.q, self.dq
        pts = rod_kinematics(self.model, q, dq, locations(self.model, X))
        outs = [ca.horzcat(*[p.g for p in pts]), ca.horzcat(*[p.J for p in pts])]
        outs.append(ca.horzcat(*[p.Jdot for p in pts]))
        return ca.Function("kinematics", [q, dq], outs, ["q", "dq"], ["g", "J", "Jdot"])

    # ---------------------------------------------------------------- caches, helpers

    def cached(self, name: str, build: Callable[[], T]) -> T:
        """``build()`` once per model and ``name`` (derived Functions of other modules)."""
        if name not in self._cache:
            self._cache[name] = build()
        return self._cache[name]  # type: ignore[no-any-return]

    def zeros(self) -> np.ndarray:
        """q = 0: the straight, unstretched rod."""
        return np.zeros(self.n)

    def strains(self, q: Any) -> np.ndarray:
        """Section strains as a (sections, 6) array: the section means ξ*_i + B ∫₀¹ Φ ds q_i
        (ξ* the rest strain; Gauss with p + 1 points, exact; ξ_i itself for PCS)."""
        CheckedFunction._check("q", (self.n, 1), q)
        q = np.asarray(q, dtype=float).reshape(-1)
        layout = self.basis
        x, w = np.polynomial.legendre.leggauss(layout.degree + 1)
        mean = sum(
            0.5 * wk * np.asarray(layout.basis.strain_matrix(0.5 * (xk + 1), layout.modes))
            for xk, wk in zip(x, w, strict=True)
        )
        return np.array(  # a joint's section: its own one mode, constant strain
            [
                self.model.section_rest(i)
                + (mean if layout.modes_of(i) == layout.modes else layout.B[i]) @ q[sl]
                for i, sl in enumerate(layout.slices)
            ]
        )

    def strain_at(self, q: Any, X: Any, where: Any = None) -> np.ndarray:
        """ξ(X) = ξ*_i + B Φ(s) q_i at the abscissae X (m) of the ``[rod]`` (or at the points
        ``where`` = [(section, local s), …] of any rod of a tree), as a (len(X), 6) array."""
        CheckedFunction._check("q", (self.n, 1), q)
        q = np.asarray(q, dtype=float).reshape(-1)
        layout, mdl = self.basis, self.model
        if where is None:
            where = [mdl.locate(float(x)) for x in np.atleast_1d(np.asarray(X, dtype=float))]
        out = []
        for i, s in where:
            BPhi = layout.basis.strain_matrix(s / float(mdl.lengths[i]), layout.modes)
            out.append(mdl.section_rest(i) + BPhi @ q[layout.slices[i]])
        return np.array(out)

    def __repr__(self) -> str:
        return f"PCSModel({self.config.name!r}, n={self.n}, n_u={self.n_u})"


#: The bundle's name in the design notes (Pinocchio: Model/Data; here Model/Functions).
Functions = PCSModel


def build_model(cfg: RobotConfig) -> PCSModel:
    """Build the symbolic PCS model of ``cfg`` (SX expressions, named Functions).

    M by composite inertias (CRBA), C q̇, G, F and the inverse dynamics by one backward
    pass (RNEA), the C matrices and D by composite assemblies (:mod:`pcs_sym.algorithms`).

    Parameters
    ----------
    cfg : RobotConfig
        The robot, e.g. :func:`pcs_sym.octopus_arm` (a dict: :func:`pcs_sym.config_from_dict`).

    Returns
    -------
    PCSModel
        With Functions ``M``, ``C``, ``N``, ``G``, ``K``, ``fd``, ``id``, ``Y``, ``energy``, …

    Examples
    --------
    >>> import pcs_sym
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> model.n
    6
    """
    return PCSModel(cfg, resolve(cfg))
