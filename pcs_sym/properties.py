"""Numerical verification of the paper's structural properties (Section "Structural Properties").

Each property is evaluated on seeded random states and on the static
equilibrium, as a residual that could fail:

1. M symmetric positive definite: ‖M − Mᵀ‖/‖M‖ and λ_min(M) > 0.
2. M ≥ m I: the smallest λ_min over the samples (the constant m on the
   sampled set) and the largest λ_max (an upper bound there).
3. Ṁ − 2C skew-symmetric: ‖S + Sᵀ‖/‖S‖, S = Ṁ − 2C, Ṁ = ``jtimes(M, q, q̇)``
   (``model.M_dot``), for each factorization C: C̄ (``model.C``), the paper's
   literal C₁ + C₂ (``model.C_paper``) and the Christoffel form
   (``model.C_christoffel``); also ‖Ṁ − C − Cᵀ‖/‖Ṁ‖ (the remark after
   Property 3) and ‖C q̇ − bias‖/‖bias‖ (every form must give the same C q̇).
4. Linearity in the parameters: ‖Y Θ − τ‖/‖τ‖, τ = ``model.id`` + F (+ Q_c), and
   the Slotine–Li form Y_r Θ = M q̈_r + C̄ q̇_r + D q̇_r + K q + V q̇_r − G.

and the energy balance dE/dt = q̇ᵀ(B u + F_nc − D q̇ − V q̇), with dE/dt by
automatic differentiation of ``model.energy`` along (q̇, q̈ = fd(q, q̇, u)) and
F_nc = F + ∂U_load/∂q the part of the point loads that has no potential in
``model.energy`` (follower loads and dead moments), and Q_c + ∂U_c/∂q the contact's
(Hunt–Crossley damping and friction) with obstacles.

The paper's literal C₁ + C₂ (with the true J̇) is expected to fail the skew
test, and it does; C̄ and the Christoffel form pass. :func:`check_properties`
reports all of them and ``passed`` says whether every property holds in the
forms that are supposed to satisfy it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .atomic import save_figure
from .config import STRAIN_NAMES
from .functions import PCSModel
from .regressor import applied_force, random_states, slotine_li_regressor_function

__all__ = [
    "PAPER_CLAIMS",
    "TOLERANCES",
    "PropertyReport",
    "coriolis_forms",
    "evaluate_state",
    "check_properties",
    "mass_bounds_scan",
    "plot_report",
]

#: Thresholds of ``passed`` (relative residuals, dimensionless).
TOLERANCES: dict[str, float] = {
    "mass_symmetry": 1e-12,
    "skew": 1e-9,
    "mdot_identity": 1e-9,
    "coriolis_consistency": 1e-10,
    "regressor_residual": 1e-10,
    "slotine_li_residual": 1e-10,
    "energy_balance": 1e-9,
    # λ_min ≤ this × λ_max counts as numerically singular
    "singular_rcond": 1e-12,
}

#: What the paper states (Section "Structural Properties of the PCS Model"), beside each number.
PAPER_CLAIMS: dict[str, str] = {
    "mass_symmetry": "Property 1: M(q) is symmetric and positive definite",
    "mass_min_eig": "Property 2: M(q) >= m I with a positive constant m",
    "mass_max_eig": "not claimed; largest eigenvalue over the samples (an upper bound there)",
    "skew": "Property 3: Mdot - 2 (C1 + C2) is skew-symmetric",
    "mdot_identity": "Remark after Property 3: Mdot = (C1 + C2) + (C1 + C2)^T",
    "mdot_equals_2C": "Remark after Property 3: 'we have Mdot = 2 (C1 + C2)'",
    "coriolis_consistency": "all factorizations give the same C qdot (C1 q + C2 q of eq. 2)",
    "regressor_residual": "Property 4: M qdd + (C1 + C2 + D) qd - F - N Ad^-1 G "
    "= Y(q, qd, qdd) Theta",
    "slotine_li_residual": "not in the paper; Y_r Theta = M qdd_r + Cbar qd_r + D qd_r + K q "
    "+ V qd_r - G",
    "energy_balance": "not stated; follows from Property 3: "
    "dE/dt = qd^T (B u + F_nc - D qd - V qd)",
}

#: The forms expected to satisfy Property 3 (C_paper is reported but not required).
DEFAULT_REQUIRED_FORMS = ("C_bar", "christoffel")
DEFAULT_STRAIN_RANGE = 1.0


def coriolis_forms(model: PCSModel) -> dict[str, Callable[..., Any]]:
    """The three factorizations of C q̇: ``C_bar``, ``C_paper`` and ``christoffel``."""
    return {"C_bar": model.C, "C_paper": model.C_paper, "christoffel": model.C_christoffel}


def _energy_rate_function(model: PCSModel) -> ca.Function:
    """(q, q̇, q̈) ↦ (dE/dt, F_nc): AD of ``model.energy``; F_nc = F + ∂U_load/∂q, and with
    obstacles or joint limits + Q_c + Q_l + ∂(U_c + U_l)/∂q, the contact's damping and
    friction and the limits' dampers (cached)."""
    return model.cached("energy_rate", lambda: _energy_rate(model))


def _energy_rate(model: PCSModel) -> ca.Function:
    q, dq = model.q, model.dq
    ddq = ca.SX.sym("ddq", model.n)
    energy = model.energy(q, dq)
    rate = ca.jtimes(energy[0], ca.vertcat(q, dq), ca.vertcat(dq, ddq))
    f_nc = model.F(q) + ca.gradient(energy[4], q)
    if model.has_state_force:  # contact's and limits' damping, friction: Q_s + ∂U/∂q
        f_nc = f_nc + model.state_force(q, dq) + ca.gradient(energy[5] + energy[6], q)
    return ca.Function(
        "energy_rate", [q, dq, ddq], [rate, f_nc], ["q", "dq", "ddq"], ["dE", "F_nc"]
    )


def _rel(num: np.ndarray, den: np.ndarray) -> float:
    """‖num‖/‖den‖ (Frobenius), with 0/0 = 0 and x/0 = inf."""
    a, b = float(np.linalg.norm(num)), float(np.linalg.norm(den))
    if b > 0:
        return a / b
    return 0.0 if a == 0 else float("inf")


def _arr(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float)


def evaluate_state(
    model: PCSModel,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    u: np.ndarray,
    forms: Mapping[str, Callable[..., Any]],
) -> dict[str, float]:
    """Every residual of the module docstring at one state (q, q̇, q̈) and input u.

    Returns a flat dict: ``mass_symmetry``, ``mass_min_eig``, ``mass_max_eig``,
    ``skew.<form>``, ``mdot_identity.<form>``, ``mdot_equals_2C.<form>``,
    ``coriolis.<form>``, ``regressor``, ``slotine_li``, ``energy_balance``.
    Non-finite numbers (e.g. a singular M) come back as NaN, never as an exception.
    """
    out: dict[str, float] = {}
    with np.errstate(all="ignore"):
        M = _arr(model.M(q))
        finite = bool(np.all(np.isfinite(M)))
        out["mass_symmetry"] = _rel(M - M.T, M) if finite else float("nan")
        if finite:
            eig = np.linalg.eigvalsh(0.5 * (M + M.T))
            out["mass_min_eig"], out["mass_max_eig"] = float(eig[0]), float(eig[-1])
        else:
            out["mass_min_eig"] = out["mass_max_eig"] = float("nan")
        Mdot = _arr(model.M_dot(q, dq))
        bias = _arr(model.bias(q, dq)).ravel()
        for name, fn in forms.items():
            C = _arr(fn(q, dq))
            S = Mdot - 2.0 * C
            out[f"skew.{name}"] = _rel(S + S.T, S)
            out[f"mdot_identity.{name}"] = _rel(Mdot - C - C.T, Mdot)
            out[f"mdot_equals_2C.{name}"] = _rel(Mdot - 2.0 * C, Mdot)
            out[f"coriolis.{name}"] = _rel(C @ dq - bias, bias)
        theta = model.theta_nominal
        tau = _arr(model.id(q, dq, ddq)).ravel() + _arr(model.F(q)).ravel()
        if model.has_state_force:  # Q_c + Q_l is a force of the state, not in Y Θ
            tau = tau + _arr(model.state_force(q, dq)).ravel()
        out["regressor"] = _rel(_arr(model.Y(q, dq, ddq)) @ theta - tau, tau)
        # Slotine–Li with independent reference rates: the same terms from the model's Functions
        dq_r, ddq_r = ddq / 10.0, dq * 10.0
        alpha = model.model.rayleigh_alpha  # Rayleigh's α M q̇_r
        tau_r = (
            M @ (ddq_r + alpha * dq_r)
            + _arr(model.C(q, dq)) @ dq_r
            + _arr(model.D(q, dq)) @ dq_r
            + model.K_matrix @ q
            + model.V_matrix @ dq_r
            - _arr(model.G(q)).ravel()
        )
        Y_r = _arr(slotine_li_regressor_function(model)(q, dq, dq_r, ddq_r))
        out["slotine_li"] = _rel(Y_r @ theta - tau_r, tau_r)
        # energy balance along the motion the input u produces; the scale is the sum of the
        # magnitudes of every power term (kinetic, elastic, gravity, loads, input, dissipation),
        # so that cancellation among large terms is measured honestly
        out["energy_balance"] = float("nan")
        if finite:
            acc = _arr(model.fd(q, dq, u)).ravel()
            dE, f_nc = (_arr(v).ravel() for v in _energy_rate_function(model)(q, dq, acc))
            F = _arr(model.F(q)).ravel()
            rhs = np.array(
                [
                    dq @ (applied_force(model, q, u) - F),
                    dq @ f_nc,
                    -dq @ _arr(model.D(q, dq)) @ dq,
                    -dq @ model.V_matrix @ dq,
                    -alpha * dq @ M @ dq,
                    *_constraint_power(model, q, dq, u),
                ]
            )
            lhs = np.array(
                [
                    dq @ M @ acc,
                    0.5 * dq @ Mdot @ dq,
                    dq @ model.K_matrix @ q,
                    dq @ _arr(model.G(q)).ravel(),
                    dq @ (F - f_nc),
                ]
            )
            scale = float(np.abs(rhs).sum() + np.abs(lhs).sum())
            err = abs(float(dE[0]) - rhs.sum())
            out["energy_balance"] = err / scale if scale > 0 else err
        if model.n_lambda:
            from .constraint_analysis import constraint_acceleration_residual

            out["constraint_acceleration"] = constraint_acceleration_residual(model, q, dq, u)
    return out


def _constraint_power(model: PCSModel, q: Any, dq: Any, u: Any) -> list[float]:
    """[−Φ̇ · λ]: the power of the constraint forces −Aᵀλ (none without constraints)."""
    if not model.n_lambda:
        return []
    phi_dot = _arr(model.constraint_state(q, dq)[1]).ravel()
    return [-float(phi_dot @ _arr(model.constraint_forces(q, dq, u)).ravel())]


@dataclass
class PropertyReport:
    """Residuals of the structural properties over samples (worst case) and at equilibrium.

    ``per_sample`` holds the per-sample values (one array per key of
    :func:`evaluate_state`) for plotting; ``failures`` says in words what did
    not hold; ``passed`` is true when every property holds in the forms that
    are supposed to satisfy it (``required_forms``).
    """

    n: int
    samples: int
    seed: int
    strain_range: float
    mass_symmetry: float
    mass_min_eig: float
    mass_max_eig: float
    skew: dict[str, float]
    mdot_identity: dict[str, float]
    mdot_equals_2C: dict[str, float]
    coriolis_consistency: dict[str, float]
    regressor_residual: float
    slotine_li_residual: float
    energy_balance: float
    singular_samples: int
    equilibrium: dict[str, Any]
    required_forms: tuple[str, ...]
    failures: list[str]
    passed: bool
    wall_time_s: float = 0.0
    per_sample: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    #: with ``[[constraints]]``: drift, work and the stabilized-constraint residual
    #: (:func:`pcs_sym.constraint_analysis.constraint_check`)
    constraints: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The report as plain numbers (the JSON of ``pcs-sym check``), without per-sample data."""
        return {
            "n": self.n,
            "samples": self.samples,
            "seed": self.seed,
            "strain_range": self.strain_range,
            "mass_symmetry": self.mass_symmetry,
            "mass_min_eig": self.mass_min_eig,
            "mass_max_eig": self.mass_max_eig,
            "skew": dict(self.skew),
            "mdot_identity": dict(self.mdot_identity),
            "mdot_equals_2C": dict(self.mdot_equals_2C),
            "coriolis_consistency": dict(self.coriolis_consistency),
            "regressor_residual": self.regressor_residual,
            "slotine_li_residual": self.slotine_li_residual,
            "energy_balance": self.energy_balance,
            "singular_samples": self.singular_samples,
            "equilibrium": dict(self.equilibrium),
            "required_forms": list(self.required_forms),
            "tolerances": dict(TOLERANCES),
            "claims": dict(PAPER_CLAIMS),
            "failures": list(self.failures),
            "passed": self.passed,
            "wall_time_s": self.wall_time_s,
            **({"constraints": dict(self.constraints)} if self.constraints else {}),
        }


def _worst(values: np.ndarray, lowest: bool = False) -> float:
    """Worst case over samples; a NaN (a state that could not be evaluated) makes it NaN."""
    values = np.asarray(values, dtype=float)
    if values.size == 0 or np.any(np.isnan(values)):
        return float("nan")
    return float(values.min() if lowest else values.max())


def _judge(
    rows: list[dict[str, float]], required: tuple[str, ...], where: str
) -> tuple[list[str], int]:
    """Failures (sentences) of a set of evaluated states, and the number of singular M."""
    failures: list[str] = []
    tol = TOLERANCES
    data = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    lo, hi = data["mass_min_eig"], data["mass_max_eig"]
    with np.errstate(all="ignore"):
        singular = ~np.isfinite(lo) | ~np.isfinite(hi) | (lo <= tol["singular_rcond"] * hi)
    count = int(singular.sum())
    if count:
        cond = np.nanmax(hi / np.where(lo > 0, lo, np.nan)) if np.any(lo > 0) else float("inf")
        failures.append(
            f"{where}: M numerically singular or not positive definite at {count} of "
            f"{len(rows)} states (min eigenvalue {np.nanmin(lo):.3g}, condition up to {cond:.3g})"
        )
    checks = [("mass_symmetry", "mass_symmetry", "M asymmetric")]
    checks += [(f"skew.{f}", "skew", f"Mdot - 2C not skew for {f}") for f in required]
    checks += [
        (f"mdot_identity.{f}", "mdot_identity", f"Mdot != C + C^T for {f}") for f in required
    ]
    checks += [
        (f"coriolis.{f}", "coriolis_consistency", f"C qdot differs from the bias for {f}")
        for f in required
    ]
    checks += [
        ("regressor", "regressor_residual", "Y Theta != tau"),
        ("slotine_li", "slotine_li_residual", "Y_r Theta != reference torque"),
        ("energy_balance", "energy_balance", "energy balance violated"),
    ]
    for key, tol_key, sentence in checks:
        worst, limit = _worst(data[key]), tol[tol_key]
        if not (worst <= limit):
            failures.append(f"{where}: {sentence} (worst {worst:.3g} > {limit:g})")
    return failures, count


def check_properties(
    model: PCSModel,
    samples: int = 20,
    seed: int = 0,
    *,
    strain_range: float = DEFAULT_STRAIN_RANGE,
    rate_range: float = 1.0,
    accel_range: float = 10.0,
    extra_forms: Mapping[str, Callable[..., Any]] | None = None,
    required_forms: tuple[str, ...] | None = None,
    equilibrium: bool = True,
    progress: bool = False,
) -> PropertyReport:
    """Evaluate every structural property on seeded random states and on the equilibrium.

    Parameters
    ----------
    model : PCSModel
    samples : int
        Number of random states (q, q̇, q̈, u); must be positive.
    seed : int
    strain_range : float
        q uniform in [−R, R]ⁿ, each coordinate in its unit (1/m, or 1).
    rate_range, accel_range : float
        q̇ in [−R_v, R_v]ⁿ (1/s), q̈ in [−R_a, R_a]ⁿ (1/s²).
    extra_forms : mapping, optional
        More factorizations ``name -> C(q, q̇)`` to test (e.g. a deliberately
        wrong one); they are required to pass unless ``required_forms`` says otherwise.
    required_forms : tuple of str, optional
        The forms that must satisfy Property 3 (default: ``C_bar``,
        ``christoffel`` and every extra form).
    equilibrium : bool
        Also evaluate at the static equilibrium of the config's loads
        (:func:`pcs_sym.solve_statics`), with the first few random rates.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    PropertyReport

    Raises
    ------
    ValueError
        ``samples`` ≤ 0 or a range that is not a positive finite number.

    Examples
    --------
    >>> import pcs_sym
    >>> model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    >>> report = check_properties(model, samples=3)
    >>> report.passed, report.skew["C_paper"] > 1e-3
    (True, True)
    """
    start = time.perf_counter()
    q, dq, ddq = random_states(
        model,
        samples,
        seed,
        strain_range=strain_range,
        rate_range=rate_range,
        accel_range=accel_range,
    )
    rng = np.random.default_rng([seed, 1])
    u = rng.uniform(-1.0, 1.0, (samples, model.n_u))
    forms: dict[str, Callable[..., Any]] = coriolis_forms(model)
    forms.update(extra_forms or {})
    if required_forms is None:
        required_forms = DEFAULT_REQUIRED_FORMS + tuple(extra_forms or {})
    unknown = [f for f in required_forms if f not in forms]
    if unknown:
        raise ValueError(f"required_forms: unknown form {unknown[0]!r}; have {sorted(forms)}")

    index = range(samples)
    if progress:
        from tqdm import tqdm

        index = tqdm(index, desc="check", unit="state")
    rows = [evaluate_state(model, q[k], dq[k], ddq[k], u[k], forms) for k in index]
    failures, singular = _judge(rows, required_forms, "random states")
    per_sample = {k: np.array([r[k] for r in rows]) for k in rows[0]}

    eq: dict[str, Any] = {"evaluated": False}
    q_eq = model.zeros()  # where a closed chain's check run starts
    if equilibrium:
        from .statics import solve_statics

        st = solve_statics(model)
        eq = {"evaluated": True, "converged": st.converged, "q_norm": float(np.linalg.norm(st.q))}
        if st.converged:
            q_eq = st.q
            m = min(samples, 5)
            eq_rows = [evaluate_state(model, st.q, dq[k], ddq[k], u[k], forms) for k in range(m)]
            eq_failures, eq_singular = _judge(eq_rows, required_forms, "equilibrium")
            failures += eq_failures
            singular += eq_singular
            eq_data = {k: np.array([r[k] for r in eq_rows]) for k in eq_rows[0]}
            eq["mass_min_eig"] = float(eq_data["mass_min_eig"].min())
            eq["mass_max_eig"] = float(eq_data["mass_max_eig"].max())
            eq["mass_symmetry"] = _worst(eq_data["mass_symmetry"])
            for name in forms:
                eq[f"skew_{name}"] = _worst(eq_data[f"skew.{name}"])
            eq["regressor_residual"] = _worst(eq_data["regressor"])
            eq["energy_balance"] = _worst(eq_data["energy_balance"])
        else:
            eq["message"] = st.message

    def worst(key: str, lowest: bool = False) -> float:
        return _worst(per_sample[key], lowest)

    constraints: dict[str, Any] = {}
    if model.n_lambda:
        from .constraint_analysis import CHECK_TOLERANCES, constraint_check

        constraints = {
            **constraint_check(model, q_eq, seed),
            "acceleration_residual": worst("constraint_acceleration"),
        }
        for key, sentence in (
            ("drift", "constraint drift"),
            ("work", "work of the constraint forces"),
            ("acceleration_residual", "stabilized constraint A qdd != gamma"),
        ):
            limit = CHECK_TOLERANCES[key.split("_")[0]]
            if not constraints[key] <= limit:
                failures.append(f"constraints: {sentence} {constraints[key]:.3g} > {limit:g}")

    return PropertyReport(
        n=model.n,
        samples=samples,
        seed=seed,
        strain_range=float(strain_range),
        mass_symmetry=worst("mass_symmetry"),
        mass_min_eig=float(np.nanmin(per_sample["mass_min_eig"]))
        if np.any(np.isfinite(per_sample["mass_min_eig"]))
        else float("nan"),
        mass_max_eig=float(np.nanmax(per_sample["mass_max_eig"]))
        if np.any(np.isfinite(per_sample["mass_max_eig"]))
        else float("nan"),
        skew={f: worst(f"skew.{f}") for f in forms},
        mdot_identity={f: worst(f"mdot_identity.{f}") for f in forms},
        mdot_equals_2C={f: worst(f"mdot_equals_2C.{f}") for f in forms},
        coriolis_consistency={f: worst(f"coriolis.{f}") for f in forms},
        regressor_residual=worst("regressor"),
        slotine_li_residual=worst("slotine_li"),
        energy_balance=worst("energy_balance"),
        singular_samples=singular,
        equilibrium=eq,
        required_forms=tuple(required_forms),
        failures=failures,
        passed=not failures,
        wall_time_s=time.perf_counter() - start,
        per_sample=per_sample,
        constraints=constraints,
    )


def mass_bounds_scan(model: PCSModel, magnitudes: Any, modes: str = "curvature") -> np.ndarray:
    """λ_min and λ_max of M along a ray of states: all curvatures (or stretches) = s.

    Tests Property 2's "uniformly bounded": with every curvature coordinate
    equal to s the eigenvalues of M are returned as a (len(s), 2) array.
    ``modes="stretch"`` sets the ex coordinates instead (ex = −1 is a section
    of zero length).
    """
    prefix = {"curvature": "k", "stretch": "ex"}[modes]
    layout = model.basis
    chosen = [j for j in layout.modes if STRAIN_NAMES[j].startswith(prefix)]
    unit = sum((layout.constant_strain(j, 1.0) for j in chosen), np.zeros(model.n))
    out = []
    for s in np.asarray(magnitudes, dtype=float):
        q = s * unit
        eig = np.linalg.eigvalsh(_arr(model.M(q)))
        out.append((eig[0], eig[-1]))
    return np.array(out)


def plot_report(report: PropertyReport, path: str) -> str:
    """Save a figure of the residuals over the samples (log scale) and of M's eigenvalues.

    Returns the path written. Uses matplotlib's Agg backend (no display).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    data = report.per_sample
    k = np.arange(1, report.samples + 1)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    floor = 1e-18
    series = [("mass_symmetry", "‖M−Mᵀ‖/‖M‖")]
    series += [(f"skew.{f}", f"skew, {f}") for f in report.skew]
    series += [
        ("regressor", "‖YΘ−τ‖/‖τ‖"),
        ("slotine_li", "Slotine–Li"),
        ("energy_balance", "dE/dt"),
    ]
    markers = "osv^D<>ph*"
    for i, (key, label) in enumerate(series):
        y = np.maximum(np.nan_to_num(data[key], nan=1.0), floor)
        ax.semilogy(k, y, markers[i % len(markers)], ms=4, label=label, alpha=0.8)
    ax.axhline(TOLERANCES["skew"], color="k", lw=0.8, ls="--", label="skew tolerance 1e-9")
    ax.set_xlabel("sample")
    ax.set_ylabel("relative residual")
    ax.set_title(f"structural properties, n = {report.n}, strain range ±{report.strain_range:g}")
    ax.legend(fontsize=7, ncol=2, loc="center right")
    ax2.semilogy(k, data["mass_min_eig"], "o", ms=4, label="λ_min(M)")
    ax2.semilogy(k, data["mass_max_eig"], "s", ms=4, label="λ_max(M)")
    ax2.set_xlabel("sample")
    ax2.set_ylabel("eigenvalue of M (SI, mixed units)")
    ax2.set_title("Properties 1–2: M > 0 and its bounds")
    ax2.legend(fontsize=8)
    for a in (ax, ax2):
        a.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path
