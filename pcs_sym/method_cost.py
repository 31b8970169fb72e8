"""The cost model behind ``method="auto"``: which integrator gives the result first.

For each candidate the wall time to the result is estimated as

    build + steps × (RHS evaluations per step) × (seconds per evaluation),

from the spectrum of the linearization A = ∂f/∂x at x0 (central differences of the loop in
CasADi's VM: nothing is compiled to decide), the horizon T, the relative tolerance and
whether the compiled closed loop is already in the cache. Candidates:

- ``cvodes``: CVODES BDF in CasADi's VM (nothing to build, the slowest evaluations);
- ``adams``: CVODES Adams (functional iteration) on the compiled loop: explicit-like, its
  steps bounded by stability on the fastest mode (|λ|max h ≲ :data:`ADAMS_RADIUS`) and by
  accuracy;
- ``bdf``: CVODES BDF with the compiled Jacobian: steps bounded by accuracy only;
- ``dopri5``: Dormand–Prince 5(4) with error control, the step loop in generated C
  (:mod:`pcs_sym.embedded_rk`): steps bounded by stability (|λ|max h ≲
  :data:`DOPRI5_RADIUS`) and by accuracy; its own library, built unless cached (the
  compiled loop is not needed);
- ``ros4``: Shampine's Rosenbrock 4(3) with the exact compiled Jacobian, the step loop in
  generated C (:mod:`pcs_sym.rosenbrock`): A-stable, its error test on q only, so its
  steps are bounded by accuracy alone; one Jacobian, one inverse of W and three
  evaluations per attempt (:data:`ROS4_ATTEMPT_S`); its own library, built unless cached
  (:data:`ROS4_BUILD_S`: the flat Jacobian is large);
- ``rk4``: fixed steps: h = min(0.9 × RK4's stability limit, the step whose global phase
  error on the fastest persistent mode, ω T (h ω)⁴ / 120, is ``rtol``). Estimated and
  listed, never chosen: a fixed step has no error control, so nothing checks the
  tolerance; at a tolerance the explicit candidate is ``dopri5``.

Steps for accuracy, N = s(rtol) (ω_p T + :data:`TRANSIENT_RADIANS` × decades): ω_p is the
largest |λ| of the persistent modes (|Re λ| T < :data:`PERSISTENT`: they move until T and
must be resolved throughout), ``decades`` = log10 of the span from the slowest decaying
mode to the fastest (each decade of decaying modes costs a transient resolved at its own
time scale), s(rtol) = :data:`STEPS_PER_RADIAN` × (rtol / 1e-7)^(−1/:data:`ORDER`) by method.

Calibration (2 shared, loaded cores, ``benchmarks/auto_cost.py`` prints the measurements):
the damped bench rod (two 0.3 m planar sections, r = 3 cm, E = 1 MPa, μ = 5·10⁴ Pa·s, 3 s
under gravity from rest: |λ|max = 1.26·10⁵ s⁻¹, ζ = 1, one persistent pair at 4.8 rad/s,
4.3 decades of decaying modes) and the undamped PyElastica bench rod (4 planar sections,
0.2 s: |λ|max = 4.7·10³ s⁻¹, ζ = 0): at rtol 1e-7 CVODES BDF took 589 and 9866 steps (VM:
593, 9928), Adams 495,102 (ρT / 0.76: stability) and 6450, with 1.25, 1.14 (BDF) and 1.8
(Adams) evaluations per step; 0.36–0.41 ms per VM evaluation (with its Jacobians), 18–20 µs
per compiled Adams evaluation, 37–47 µs per BDF evaluation (with Jacobian and solves);
building the compiled loop 26.5–28 s (+ 1.5 s generating it), RK4's horizon function 10.6 s.
``dopri5`` (``benchmarks/auto_cost.py --rtol 1e-3 1e-5 1e-7``, atol = rtol / 100): on the
undamped rod 837, 2092 and 5460 accepted steps (109, 58, 36 rejected): at the loosest held by
stability, |λ|max T / steps = 1.13 (undamped modes on the imaginary axis, where |R(z)| of the
pair exceeds 1 from |z| ≈ 1), at the tightest 5.8 steps per radian, 2.6× more per factor 100
in rtol (order 5); 6.0–6.8 evaluations per accepted step; 0.3–0.7 ns per SX instruction and
evaluation (both rods). On the damped rod 1.13·10⁵ steps at every rtol (|λ|max T / steps =
3.3, the pair's boundary on the negative real axis: the estimate's 1.1 is 3× conservative
there). Its library built in 8–8.5 s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "CANDIDATES",
    "MethodCost",
    "spectrum_facts",
    "estimate_costs",
    "choose_by_cost",
    "PERSISTENT",
    "TRANSIENT_RADIANS",
    "STEPS_PER_RADIAN",
    "ORDER",
    "ADAMS_RADIUS",
    "DOPRI5_RADIUS",
    "ROS4_ATTEMPT_S",
    "ROS4_STEPS",
    "modal_amplitudes",
    "ros4_steps",
    "ROS4_BUILD_S",
    "LOOP_BUILD_S",
    "RK_BUILD_S",
]

#: The integrators ``auto`` chooses among.
CANDIDATES = ("cvodes", "adams", "bdf", "dopri5", "ros4", "rk4")
#: A mode is persistent when it decays by less than e^−PERSISTENT over the horizon.
PERSISTENT = 10.0
#: Radians of accuracy-resolved motion one decade of decaying modes costs (the transient).
TRANSIENT_RADIANS = 10.0
#: ros4 (:mod:`pcs_sym.rosenbrock`, its error test on q): steps = ROS4_STEPS × T × max_k ω_k
#: (a_k ω_k T / rtol)^(1/3) over the modes k of ∂q̈/∂q at x0 (:func:`modal_amplitudes`:
#: ω_k and a_k, the mode's amplitude in q over the scale of q). Fitted on the two undamped
#: bench rods (4 planar sections; 6 bending-only sections, 0.2 s) at rtol 1e-3, 1e-5, 1e-7:
#: 207, 1152, 4529 and 424, 1740, 5443 accepted steps, measured / formula 0.041–0.069.
ROS4_STEPS = 0.057
#: … attempts per accepted step (1.15 on the planar rod at rtol 1e-3, 1.16 on the other),
#: the seconds of one attempt (the Jacobian, W's inverse and three evaluations: ≈ 12 of
#: dopri5's evaluations, measured side by side on the planar rod) and the build (s: the flat
#: Jacobian; 52–78 s on the planar rod, 146 s on the bending-only one, loaded cores).
ROS4_ATTEMPTS_PER_STEP = 1.16
ROS4_ATTEMPT_S = (0.0, 12 * 0.8e-9)
ROS4_BUILD_S = 60.0
#: Steps per radian of persistent motion at rtol 1e-7, by method (BDF the VM's and compiled).
STEPS_PER_RADIAN = {"adams": 6.8, "bdf": 10.4, "cvodes": 10.4, "dopri5": 5.8}
#: The steps grow as rtol^(−1/ORDER): measured over rtol 1e-5 … 1e-9 on both rods, Adams's
#: steps grew 1.4–1.7× per factor 100 in rtol, BDF's 1.8–2.2×.
ORDER = {"adams": 9.0, "bdf": 6.0, "cvodes": 6.0, "dopri5": 5.0}
#: Adams with functional iteration: |λ|max h stays below this (measured ρT / steps = 0.76).
ADAMS_RADIUS = 0.76
#: dopri5 on undamped rods: |λ|max h stays near this (measured ρT / accepted steps = 1.13;
#: on the negative real axis its stability boundary is at 3.3, so damped rods fare better).
DOPRI5_RADIUS = 1.1
#: Evaluations of the right-hand side per step.
#: dopri5: six per attempt (FSAL), with the rejected attempts 6.0–6.8 per accepted step.
RHS_PER_STEP = {"adams": 1.8, "bdf": 1.25, "cvodes": 1.25, "dopri5": 6.8, "rk4": 4.0}
#: Seconds per evaluation: a + b × (SX instructions of fd) (the compiled BDF's carries its
#: Jacobians and solves as the factor BDF_OVERHEAD, the VM's its Jacobians).
VM_RHS_S = (300e-6, 10e-9)
COMPILED_RHS_S = (12e-6, 0.8e-9)
BDF_OVERHEAD = 2.2
RK_RHS_S = (0.0, 2.6e-9)
DOPRI5_RHS_S = (0.0, 0.8e-9)
#: Generating and compiling the closed loop (``cl_f`` and ``jac_cl_f``), and RK4's horizon
#: function on top of it, when not cached (s).
LOOP_BUILD_S = 27.5
RK_BUILD_S = 11.0
#: Safety factor on RK4's stability limit (as :data:`pcs_sym.integrators.SAFETY`).
RK_SAFETY = 0.9


@dataclass(frozen=True)
class MethodCost:
    """The estimate of one candidate: build and run seconds, steps, and rk4's step."""

    method: str
    build_s: float
    run_s: float
    steps: float
    dt: float | None = None
    available: bool = True
    why_not: str = ""

    @property
    def total_s(self) -> float:
        return self.build_s + self.run_s


def spectrum_facts(eigenvalues: np.ndarray, T: float) -> dict[str, float]:
    """|λ|max (ρ), its damping ratio ζ, ρT, the fastest persistent |λ| (ω_p) and the decades
    of decaying modes (module docstring), from the eigenvalues of A at x0."""
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    lam = lam[np.abs(lam) > 1e-9 * max(1.0, float(np.max(np.abs(lam), initial=0.0)))]
    if not len(lam):
        return {"rho": 0.0, "zeta": 0.0, "rho_T": 0.0, "omega_persistent": 0.0, "decades": 0.0}
    mag = np.abs(lam)
    i = int(np.argmax(mag))
    rho = float(mag[i])
    decay = np.maximum(-lam.real, 0.0)
    persistent = decay * T < PERSISTENT
    omega_p = float(np.max(mag[persistent], initial=0.0))
    decaying = mag[~persistent]
    decades = float(np.log10(rho / np.min(decaying))) + 1.0 if len(decaying) else 0.0
    return {
        "rho": rho,
        "zeta": float(-lam[i].real / rho),
        "rho_T": rho * T,
        "omega_persistent": omega_p,
        "decades": decades,
    }


def modal_amplitudes(
    A: np.ndarray, x0: np.ndarray, xdot0: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """(ω_k, a_k) of the modes of A_q = ∂q̈/∂q (the q̈ rows of A = ∂f/∂x at x0, x = (q, q̇, …)):
    A_q's eigenvalues −ω_k², and each mode's amplitude in q of the linearized free vibration
    from x0 about its equilibrium q0 + δ (A_q δ = −q̈0), max_i |V_ik| √(c_k² + (d_k/ω_k)²)
    with c = V⁻¹(−δ), d = V⁻¹ q̇0, over max(‖q0‖∞, ‖q0 + δ‖∞). None when A_q is singular or
    has no oscillating mode (no estimate: ros4 is then costed at |λ|max)."""
    x0, xdot0 = np.asarray(x0, dtype=float).ravel(), np.asarray(xdot0, dtype=float).ravel()
    A_q = np.asarray(A, dtype=float)[n : 2 * n, :n]
    try:
        delta = np.linalg.solve(A_q, -xdot0[n : 2 * n])
        lam, V = np.linalg.eig(A_q)
        c = np.linalg.solve(V, -delta.astype(complex))
        d = np.linalg.solve(V, x0[n : 2 * n].astype(complex))
    except np.linalg.LinAlgError:
        return None
    w = np.sqrt(np.maximum(-lam.real, 0.0))
    scale = max(float(np.max(np.abs(x0[:n]), initial=0.0)), float(np.max(np.abs(x0[:n] + delta))))
    if not np.all(np.isfinite(delta)) or scale == 0.0 or not np.any(w > 0):
        return None
    w_safe = np.where(w > 0, w, 1.0)
    amp = np.max(np.abs(V), axis=0) * np.sqrt(np.abs(c) ** 2 + np.abs(d / w_safe) ** 2) / scale
    return w, np.where(w > 0, amp, 0.0)


def ros4_steps(
    modal: tuple[np.ndarray, np.ndarray] | None, rho: float, T: float, rtol: float
) -> float:
    """ros4's accepted steps, :data:`ROS4_STEPS` × T × max_k ω_k (a_k ω_k T / rtol)^(1/3)
    (at least 1); without ``modal`` one mode at |λ|max of amplitude 1."""
    w, a = (np.array([rho]), np.array([1.0])) if modal is None else modal
    per_mode = w * np.cbrt(np.maximum(a, 0.0) * w * T / rtol)
    return max(1.0, ROS4_STEPS * T * float(np.max(per_mode, initial=0.0)))


def _affine(coef: tuple[float, float], instructions: int) -> float:
    return coef[0] + coef[1] * instructions


def estimate_costs(
    eigenvalues: np.ndarray,
    T: float,
    rtol: float,
    instructions: int,
    *,
    loop_cached: bool,
    rk_limit_s: float,
    max_fixed_steps: float = 1e7,
    embedded_cached: bool = False,
    max_adaptive_steps: float = 1e6,
    rosenbrock_cached: bool = False,
    modal: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[MethodCost]:
    """The estimate of every candidate (:data:`CANDIDATES`, in that order).

    ``instructions``: SX instructions of ``fd``; ``loop_cached``: the compiled loop is in the
    cache (no build); ``rk_limit_s``: RK4's stability limit at x0
    (:func:`pcs_sym.integrators.stability_limit`); ``embedded_cached``: dopri5's library is
    in the cache, ``rosenbrock_cached`` ros4's;
    ``modal``: :func:`modal_amplitudes` at x0 (None: every mode at |λ|max, amplitude 1).
    rk4 is estimated but never available (module docstring).
    """
    s = spectrum_facts(eigenvalues, T)
    motion = s["omega_persistent"] * T + TRANSIENT_RADIANS * s["decades"]
    build = 0.0 if loop_cached else LOOP_BUILD_S
    out = []
    for m in CANDIDATES:
        dt = None
        if m in STEPS_PER_RADIAN:
            scale = (rtol / 1e-7) ** (-1.0 / ORDER[m])
            steps = max(1.0, STEPS_PER_RADIAN[m] * scale * motion)
            if m == "adams":
                steps = max(steps, s["rho_T"] / ADAMS_RADIUS)
            if m == "dopri5":
                steps = max(steps, s["rho_T"] / DOPRI5_RADIUS)
                b = 0.0 if embedded_cached else RK_BUILD_S
                if steps * RHS_PER_STEP[m] / 6 > max_adaptive_steps:
                    why = f"{steps:.2g} steps > budget"
                    out.append(MethodCost(m, b, np.inf, steps, None, False, why))
                    continue
                out.append(
                    MethodCost(
                        m, b, steps * RHS_PER_STEP[m] * _affine(DOPRI5_RHS_S, instructions), steps
                    )
                )
                continue
            per = (
                _affine(VM_RHS_S, instructions)
                if m == "cvodes"
                else _affine(COMPILED_RHS_S, instructions) * (BDF_OVERHEAD if m == "bdf" else 1)
            )
            b = 0.0 if m == "cvodes" else build
        elif m == "ros4":
            steps = ros4_steps(modal, s["rho"], T, rtol)
            b = 0.0 if rosenbrock_cached else ROS4_BUILD_S
            if steps * ROS4_ATTEMPTS_PER_STEP > max_adaptive_steps:
                why = f"{steps:.2g} steps > budget"
                out.append(MethodCost(m, b, np.inf, steps, None, False, why))
                continue
            run = steps * ROS4_ATTEMPTS_PER_STEP * _affine(ROS4_ATTEMPT_S, instructions)
            out.append(MethodCost(m, b, run, steps))
            continue
        else:  # rk4: stability or the phase-error step, whichever is smaller
            w = s["omega_persistent"]
            h_acc = (120 * rtol / (w * T)) ** 0.25 / w if w > 0 else np.inf
            dt = float(min(RK_SAFETY * rk_limit_s, h_acc, T))
            steps = T / dt
            per = _affine(RK_RHS_S, instructions)
            b = build + RK_BUILD_S
            if steps > max_fixed_steps:
                out.append(
                    MethodCost(m, b, np.inf, steps, dt, False, f"{steps:.2g} steps > budget")
                )
                continue
        run = steps * RHS_PER_STEP[m] * per
        if m == "rk4":  # estimated for comparison, never chosen: no error control
            out.append(MethodCost(m, b, run, steps, dt, False, "a fixed step: no error control"))
            continue
        out.append(MethodCost(m, b, run, steps, dt))
    return out


def choose_by_cost(
    eigenvalues: np.ndarray, T: float, rtol: float, instructions: int, **kwargs: Any
) -> tuple[MethodCost, str, list[MethodCost]]:
    """(the cheapest candidate, why, every estimate) of :func:`estimate_costs`."""
    costs = estimate_costs(eigenvalues, T, rtol, instructions, **kwargs)
    best = min((c for c in costs if c.available), key=lambda c: c.total_s)
    s = spectrum_facts(eigenvalues, T)
    facts = (
        f"|λ|max = {s['rho']:.4g} rad/s, its damping ratio ζ = {s['zeta']:.3g}, "
        f"|λ|max·T = {s['rho_T']:.3g}, persistent |λ| ≤ {s['omega_persistent']:.3g} rad/s, "
        f"rtol {rtol:g}, compiled loop {'cached' if kwargs.get('loop_cached') else 'not cached'}, "
        f"dopri5 {'cached' if kwargs.get('embedded_cached') else 'not cached'}, "
        f"ros4 {'cached' if kwargs.get('rosenbrock_cached') else 'not cached'}"
    )
    table = ", ".join(
        f"{c.method} {c.total_s:.3g} s" + (f" (build {c.build_s:.3g} s)" if c.build_s else "")
        for c in costs
        if c.available
    )
    return best, f"{facts}: estimated {table}; {best.method} is the cheapest", costs
