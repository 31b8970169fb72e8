"""Benchmarks: pcs-sym against real time, against itself as N grows, and against its peers.

Every case reports ``seconds`` and a ``ratio = seconds / baseline_seconds`` against a
baseline measured in the same run (the machine is shared and noisy, so only ratios are
worth comparing between runs):

1. ``realtime …``: the paper's arm (b2: gravity-compensated PD, paper reading, 10 N tip
   load) simulated for 10 s (quick: 1 s) at rtol 1e-7 / atol 1e-9 with BDF and RK45, and
   with compiled dynamics when :mod:`pcs_sym.codegen` and a C compiler are there.
   Baseline: the simulated time (ratio < 1 is faster than real time).
2. ``scaling: …``: N = 1, 2, 4, 8, 16 sections (quick: 1, 2, 4) of the same 0.8 m arm,
   all six strain modes: symbolic build, per-call ``fd``, simulation, and compile time
   when code generation exists; baseline N = 1, fitted exponent p of t ∝ N^p, log-log plot.
3. ``pyelastica: …``: the same Cosserat rod (planar cantilever under tip load and gravity,
   released from rest) in PyElastica: wall time, tip-trajectory difference, and the
   static tip of each code against the elastica (inextensible, unshearable) reference.
4. ``dcm: …``: the paper's own PyTorch code (robotsorcerer/DCM, outside this repository,
   ``PCS_SYM_DCM_PATH``): one right-hand-side evaluation and a fixed-step midpoint run of
   its 4-section closed loop, against pcs-sym on the same setting (paper reading: the
   elastic forces are cancelled by the law, as DCM omits them; DCM's zero gravity).

Optional peers that are missing give a case with ``"skipped": "skipped: …"``.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import io
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from .config import RobotConfig, config_from_dict, octopus_arm
from .dynamics import PCSModel, build_model
from .simulate import ClosedLoop, closed_loop, simulate

__all__ = [
    "BenchSettings",
    "run_benchmarks",
    "realtime_cases",
    "scaling_cases",
    "pyelastica_cases",
    "dcm_cases",
    "elastica_cantilever",
    "fit_exponent",
    "time_evaluation",
    "time_per_call",
    "markdown_report",
]

#: The paper's tolerances (DESIGN.md), used by every simulation here.
RTOL, ATOL = 1e-7, 1e-9


@dataclass(frozen=True)
class PeerRod:
    """The rod simulated by both pcs-sym and PyElastica (SI units).

    A stubby rubber cantilever, L/r = 20, clamped at the origin along +x, under gravity
    along −y and a dead tip force along −y: w L³/EI = 0.78 and P L²/EI = 0.41 (the
    linear tip deflection would be 0.23 L). Its first bending period (0.36 s) is long
    enough to be worth simulating and short enough for PyElastica's explicit steps
    (axial wave speed √(E/ρ) = 100 m/s).
    """

    length: float = 0.5
    radius: float = 0.025
    density: float = 1000.0
    youngs_modulus: float = 1e7
    poisson_ratio: float = 0.45
    tip_force: float = 5.0
    gravity: float = 9.81

    @property
    def area(self) -> float:
        return float(np.pi * self.radius**2)

    @property
    def EI(self) -> float:
        return float(self.youngs_modulus * np.pi * self.radius**4 / 4)

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2 * (1 + self.poisson_ratio))

    @property
    def weight_per_length(self) -> float:
        return self.density * self.area * self.gravity


@dataclass(frozen=True)
class BenchSettings:
    """Sizes of every case; :meth:`full` and :meth:`quick` are the two the CLI runs."""

    quick: bool = False
    horizon: float = 10.0
    methods: tuple[str, ...] = ("BDF", "RK45")
    sections: tuple[int, ...] = (1, 2, 4, 8, 16)
    scaling_horizon: float = 0.2
    fd_calls: int = 200
    rod: PeerRod = field(default_factory=PeerRod)
    rod_sections: int = 8
    rod_quadrature_points: int = 3
    pyelastica_elements: int = 50
    rod_horizon: float = 0.5
    relax_time: float = 1.0
    dcm_steps: int = 25
    dcm_step: float = 4e-5
    dcm_pcs_horizon: float = 1.0
    dcm_grid_steps: int = 4
    cases: tuple[str, ...] = ("realtime", "scaling", "pyelastica", "dcm")

    @classmethod
    def full(cls) -> BenchSettings:
        """The run behind the README tables."""
        return cls()

    @classmethod
    def quick_settings(cls) -> BenchSettings:
        """``--quick``: every case, smaller (about 2–3 minutes here)."""
        return cls(
            quick=True,
            horizon=1.0,
            sections=(1, 2, 4),
            scaling_horizon=0.1,
            fd_calls=50,
            rod_sections=4,
            pyelastica_elements=20,
            rod_horizon=0.2,
            relax_time=0.6,
            dcm_steps=5,
            dcm_pcs_horizon=0.2,
            dcm_grid_steps=0,
        )


# ---------------------------------------------------------------- helpers


def _case(
    name: str, seconds: float | None, baseline: str, baseline_seconds: float | None, **details: Any
) -> dict[str, Any]:
    ok = seconds is not None and baseline_seconds is not None and baseline_seconds > 0
    ratio = float(seconds) / float(baseline_seconds) if ok else None  # type: ignore[arg-type]
    return {
        "name": name,
        "seconds": seconds,
        "ratio": ratio,
        "baseline": baseline,
        "baseline_seconds": baseline_seconds,
        **details,
    }


def _skipped(name: str, baseline: str, reason: str) -> dict[str, Any]:
    message = reason if reason.startswith("skipped: ") else f"skipped: {reason}"
    return {
        "name": name,
        "seconds": None,
        "ratio": None,
        "baseline": baseline,
        "baseline_seconds": None,
        "skipped": message,
    }


def _say(progress: bool, message: str) -> None:
    if progress:
        print(f"[bench] {message}", file=sys.stderr, flush=True)


def time_per_call(f: Callable[[], Any], calls: int = 100, rounds: int = 5) -> float:
    """Median over ``rounds`` of the mean wall time of ``calls`` calls of ``f`` (s).

    Parameters
    ----------
    f : callable
        Called with no arguments (after one warm-up call).
    calls, rounds : int
        Calls per round and rounds; the median of rounds damps a busy neighbour.

    Returns
    -------
    float
        Seconds per call.

    Examples
    --------
    >>> time_per_call(lambda: sum(range(10)), calls=10, rounds=3) > 0
    True
    """
    f()
    per_round = []
    n = max(1, calls // rounds)
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(n):
            f()
        per_round.append((time.perf_counter() - start) / n)
    return float(np.median(per_round))


def time_evaluation(
    f: ca.Function, args: Sequence[Any], calls: int = 100, rounds: int = 5
) -> float:
    """Median seconds per evaluation of a ``casadi.Function`` through ``Function.buffer``.

    The buffer call skips the conversion of Python arguments (tens of µs per call), so
    this times the evaluation itself: CasADi's virtual machine for an SX/MX Function, the
    C code for a compiled one.

    Parameters
    ----------
    f : casadi.Function
    args : sequence of array_like
        One numeric value per input.
    calls, rounds : int
        The median is over ``rounds`` batches of ``calls // rounds`` evaluations.

    Returns
    -------
    float
        Seconds per evaluation.
    """
    from .codegen import time_per_call as buffered_time_per_call

    return buffered_time_per_call(f, list(args), calls=max(1, calls // rounds), repeats=rounds)


def fit_exponent(sizes: Sequence[float], seconds: Sequence[float | None]) -> float | None:
    """Exponent p of the least-squares fit t = c N^p in log-log coordinates.

    Parameters
    ----------
    sizes, seconds : sequence of float
        N and the measured times; non-positive or missing times are dropped.

    Returns
    -------
    float or None
        p, or None with fewer than two usable points.

    Examples
    --------
    >>> round(fit_exponent([1, 2, 4, 8], [1.0, 4.0, 16.0, 64.0]), 6)
    2.0
    """
    pts = [
        (float(n), float(t))
        for n, t in zip(sizes, seconds, strict=True)
        if t is not None and np.isfinite(t) and t > 0
    ]
    if len({n for n, _ in pts}) < 2:
        return None
    x = np.log([n for n, _ in pts])
    y = np.log([t for _, t in pts])
    return float(np.polyfit(x, y, 1)[0])


def _git_commit() -> str | None:
    """The commit of the pcs-sym checkout this module runs from, if it is one."""
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        proc = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
        if proc.returncode == 0:
            return proc.stdout.strip() or None
    return None


def machine_info() -> dict[str, Any]:
    """CPU, cores, load, OS and library versions of this run, and the date."""
    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    import casadi
    import scipy

    info: dict[str, Any] = {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "os": platform.platform(),
        "python": platform.python_version(),
        "casadi": getattr(casadi, "__version__", None),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE"),
        "commit": _git_commit(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }
    return info


# ---------------------------------------------------------------- case 1: real time


def _arm_experiment(base: RobotConfig | None) -> tuple[RobotConfig, Any]:
    from .paper import EXPERIMENTS, experiment_config

    exp = EXPERIMENTS["b2"]
    return experiment_config(exp, base), exp


def _pd_loop(model: PCSModel, exp: Any, compiled: Any = None) -> ClosedLoop:
    """The b2 law (paper reading) closed around ``model``; ``compiled``: a CompiledModel."""
    from .paper import controller_for

    ctrl = controller_for(exp, model, "paper")
    if compiled is not None:
        return closed_loop(model, ctrl, compiled=compiled)  # type: ignore[call-arg]
    return closed_loop(model, ctrl)


def _compile(model: PCSModel, cache: str) -> tuple[Any, dict[str, Any]]:
    """Generate and compile ``model``'s C library into a fresh cache (a cold build)."""
    from .codegen import compile_model  # type: ignore[attr-defined]

    start = time.perf_counter()
    cm = compile_model(model, cache=cache)
    wall = time.perf_counter() - start
    facts = {
        "compile_s": float(getattr(cm, "compile_time_s", wall)),
        "generate_s": float(getattr(cm, "generate_time_s", 0.0)),
        "codegen_wall_s": wall,
    }
    return cm, facts


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def compiled_support() -> tuple[bool, str]:
    """Whether compiled dynamics can be benchmarked here, and why not.

    Needs :func:`pcs_sym.codegen.compile_model`, a C compiler on PATH, and a ``compiled``
    option of :func:`pcs_sym.simulate.closed_loop`.
    """
    try:
        codegen = importlib.import_module("pcs_sym.codegen")
    except ImportError:
        return False, "pcs_sym.codegen not available (C code generation not built yet)"
    if not hasattr(codegen, "compile_model"):
        return False, "pcs_sym.codegen has no compile_model yet"
    if not any(shutil.which(cc) for cc in ("gcc", "cc", "clang")):
        return False, "no C compiler (gcc, cc or clang) on PATH"
    if "compiled" not in inspect.signature(closed_loop).parameters:
        return False, "pcs_sym.simulate.closed_loop has no compiled option yet"
    return True, ""


def _run_realtime(
    name: str, model: PCSModel, loop: ClosedLoop, T: float, method: str, extra: dict[str, Any]
) -> dict[str, Any]:
    from .paper import steady_state_error

    traj = simulate(loop, T, method=method, rtol=RTOL, atol=ATOL, dt_out=1e-2)
    ref = loop.controller.reference
    return _case(
        name,
        traj.wall_time_s,
        f"simulated time ({T:g} s)",
        T,
        method=method,
        horizon_s=T,
        rtol=RTOL,
        atol=ATOL,
        success=traj.success,
        message=traj.message,
        rhs_evaluations=traj.n_rhs,
        steps=traj.n_steps,
        rhs_per_simulated_second=traj.n_rhs / T,
        steady_state_error=steady_state_error(traj, ref, rate=False) if traj.success else None,
        n=model.n,
        **extra,
    )


def realtime_cases(
    settings: BenchSettings, base: RobotConfig | None = None, progress: bool = False
) -> list[dict[str, Any]]:
    """Case 1: the arm under gravity-compensated PD, wall time over simulated time.

    Parameters
    ----------
    settings : BenchSettings
        ``horizon`` (simulated seconds) and ``methods``.
    base : RobotConfig, optional
        The arm (default: the paper's); the b2 experiment's load and actuation are added.

    Returns
    -------
    list of dict
        One case per method, then the compiled case (or its "skipped" message).
    """
    cfg, exp = _arm_experiment(base)
    start = time.perf_counter()
    model = build_model(cfg)
    loop = _pd_loop(model, exp)
    build_s = time.perf_counter() - start
    T = settings.horizon
    cases = []
    for method in settings.methods:
        _say(progress, f"realtime: {method}, {T:g} s of the {model.n}-DoF arm")
        cases.append(
            _run_realtime(f"realtime {method}", model, loop, T, method, {"build_s": build_s})
        )
    name = "realtime BDF compiled"
    ok, why = compiled_support()
    if not ok:
        cases.append(_skipped(name, f"simulated time ({T:g} s)", why))
        return cases
    _say(progress, "realtime: BDF with compiled dynamics (cold build in a fresh cache)")
    try:
        with tempfile.TemporaryDirectory(prefix="pcs-sym-bench-") as cache:
            cm, facts = _compile(model, cache)
            cloop = _pd_loop(model, exp, compiled=cm)
            case = _run_realtime(name, model, cloop, T, "BDF", facts)
    except Exception as exc:  # an optional peer: report, never crash the whole run
        cases.append(
            _skipped(name, f"simulated time ({T:g} s)", f"compiled run failed ({_first_line(exc)})")
        )
        return cases
    plain = next((c for c in cases if c["name"] == "realtime BDF"), None)
    if plain is not None and plain["seconds"]:
        case["speedup_vs_casadi_vm"] = plain["seconds"] / case["seconds"]
    cases.append(case)
    return cases


# ---------------------------------------------------------------- case 2: scaling


def _scaling_point(
    N: int, settings: BenchSettings, base: RobotConfig | None, compiled: bool, rng: Any
) -> dict[str, Any]:
    base_cfg = base if base is not None else octopus_arm()
    arm = config_from_dict(
        {"rod": {"sections": N, "length": base_cfg.rod.length}, "loads": []}, base=base_cfg
    )
    cfg, exp = _arm_experiment(arm)
    start = time.perf_counter()
    model = build_model(cfg)
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    loop = _pd_loop(model, exp)
    loop_s = time.perf_counter() - start
    q = 0.05 * rng.standard_normal(model.n)
    dq = 0.05 * rng.standard_normal(model.n)
    u = np.zeros(model.n_u)
    fd = model.fd
    fd_s = time_per_call(lambda: fd(q, dq, u), calls=settings.fd_calls)
    fd_vm_s = time_evaluation(ca.Function(fd), [q, dq, u], calls=10 * settings.fd_calls)
    traj = simulate(loop, settings.scaling_horizon, method="BDF", rtol=RTOL, atol=ATOL)
    point: dict[str, Any] = {
        "sections": N,
        "n": model.n,
        "build_s": build_s,
        "closed_loop_build_s": loop_s,
        "symbolic_s": build_s + loop_s,
        "fd_s": fd_s,
        "fd_vm_s": fd_vm_s,
        "fd_instructions": int(fd.n_instructions()),
        "simulate_s": traj.wall_time_s if traj.success else None,
        "simulate_rhs": traj.n_rhs,
        "simulate_success": traj.success,
    }
    if compiled:
        try:
            with tempfile.TemporaryDirectory(prefix="pcs-sym-bench-") as cache:
                cm, facts = _compile(model, cache)
                point.update(facts)
                point["fd_compiled_s"] = time_evaluation(
                    cm.fd, [q, dq, u], calls=10 * settings.fd_calls
                )
        except Exception as exc:  # keep the symbolic numbers of this N
            point["compile_error"] = _first_line(exc)
    return point


def _scaling_plot(points: list[dict[str, Any]], fits: dict[str, float | None], path: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    labels = {
        "symbolic_s": "symbolic build (model + closed loop)",
        "fd_s": "fd(q, dq, u), one call from NumPy",
        "fd_vm_s": "fd, CasADi VM evaluation (Function.buffer)",
        "simulate_s": "simulate (BDF)",
        "compile_s": "compile (gcc)",
        "fd_compiled_s": "fd, compiled C evaluation (Function.buffer)",
    }
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    N = np.array([p["sections"] for p in points], dtype=float)
    for key, label in labels.items():
        t = np.array([p.get(key) or np.nan for p in points], dtype=float)
        if not np.any(np.isfinite(t)):
            continue
        p = fits.get(key)
        ax.loglog(
            N, t, "o-", label=f"{label}: $\\propto N^{{{p:.2f}}}$" if p is not None else label
        )
    ax.set_xlabel("sections N")
    ax.set_ylabel("seconds")
    ax.set_xticks(N, [str(int(n)) for n in N])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    ax.set_title("pcs-sym scaling with the number of sections")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def scaling_cases(
    settings: BenchSettings,
    base: RobotConfig | None = None,
    out: Path | None = None,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Case 2: build, fd, simulation (and compile) time against N, with fitted exponents.

    Parameters
    ----------
    settings : BenchSettings
        ``sections`` (N values), ``scaling_horizon`` (simulated seconds), ``fd_calls``.
    base : RobotConfig, optional
        The arm whose length is split into N sections (default: the paper's).
    out : Path, optional
        Folder for ``scaling.png``.

    Returns
    -------
    list of dict
        One case per timed quantity: seconds at the largest N, ratio to N = smallest,
        ``exponent`` p of t ∝ N^p fitted over all N, and every point.
    """
    compiled, why = compiled_support()
    rng = np.random.default_rng(7)
    points = []
    for N in settings.sections:
        _say(progress, f"scaling: N = {N}")
        points.append(_scaling_point(N, settings, base, compiled, rng))
    sizes = [p["sections"] for p in points]
    keys = ["symbolic_s", "fd_s", "fd_vm_s", "simulate_s"]
    if compiled and all("compile_s" in p for p in points):
        keys += ["compile_s", "fd_compiled_s"]
    fits = {k: fit_exponent(sizes, [p.get(k) for p in points]) for k in keys}
    plot = _scaling_plot(points, fits, out / "scaling.png") if out is not None else None
    first, last = points[0], points[-1]
    baseline = f"N = {first['sections']}"
    cases = []
    titles = {
        "symbolic_s": "scaling: symbolic build",
        "fd_s": "scaling: fd per call",
        "fd_vm_s": "scaling: fd evaluation",
        "simulate_s": f"scaling: simulate {settings.scaling_horizon:g} s",
        "compile_s": "scaling: compile",
        "fd_compiled_s": "scaling: fd compiled evaluation",
    }
    for key in keys:
        cases.append(
            _case(
                titles[key],
                last.get(key),
                baseline,
                first.get(key),
                sections=last["sections"],
                exponent=fits[key],
                points=[
                    {"sections": p["sections"], "n": p["n"], "seconds": p.get(key)} for p in points
                ],
                plot=plot,
            )
        )
    cases[0]["details"] = points
    if "compile_s" not in keys:
        errors = [p["compile_error"] for p in points if "compile_error" in p]
        reason = why if not compiled else f"compile failed ({errors[0] if errors else '?'})"
        cases.append(_skipped("scaling: compile", baseline, reason))
    return cases


# ---------------------------------------------------------------- case 3: PyElastica


def elastica_cantilever(
    L: float,
    EI: float,
    P: float,
    w: float,
    *,
    EA: float = np.inf,
    GA: float = np.inf,
    n: int = 401,
    tol: float = 1e-10,
) -> np.ndarray:
    """Tip (x, y) of a planar cantilever under a dead tip force and its weight.

    Both loads act along −y: P (N) at the tip, w (N/m) along the rod, so the internal
    force at s is n = (0, −V), V = P + w (L − s). With θ the section angle, the strains
    are ε = n·t/EA (stretch) and γ = n·ν/GA (shear), t = (cos θ, sin θ), ν = (−sin θ,
    cos θ), the centreline r' = (1 + ε) t + γ ν, and the moment balance gives
    EI θ'' = V x'. θ(0) = 0, θ'(L) = 0, r(0) = 0. With EA = GA = ∞ (the default) this is
    the elastica (inextensible, unshearable: EI θ'' = V cos θ); with finite EA and GA it
    is Reissner's planar rod, the continuum model that PCS and PyElastica discretize.
    Solved by ``scipy.integrate.solve_bvp`` with continuation in the load, as the
    elastica of tests/reference.py.

    Parameters
    ----------
    L, EI : float
        Length (m) and bending stiffness (N m²).
    P, w : float
        Tip force (N) and load per length (N/m), magnitudes along −y.
    EA, GA : float, optional
        Axial and shear stiffness (N); infinite by default.

    Returns
    -------
    ndarray, shape (2,)
        The tip position, clamp at the origin, rod along +x.

    Examples
    --------
    >>> tip = elastica_cantilever(1.0, 1.0, 1e-4, 0.0)
    >>> bool(abs(tip[1] + 1e-4 / 3) < 1e-8)
    True
    """
    from scipy.integrate import solve_bvp

    s = np.linspace(0.0, L, n)
    guess = np.zeros((4, n))
    guess[2] = s
    steps = int(max(1, np.ceil((abs(P) * L**2 + abs(w) * L**3) / EI / 0.5)))
    sol = None
    for lam in np.linspace(0.0, 1.0, steps + 1)[1:]:

        def rhs(si: np.ndarray, z: np.ndarray, lam: float = lam) -> np.ndarray:
            V = lam * (P + w * (L - si))
            c, sn = np.cos(z[0]), np.sin(z[0])
            eps, gam = -V * sn / EA, -V * c / GA
            dx = (1 + eps) * c - gam * sn
            dy = (1 + eps) * sn + gam * c
            return np.vstack([z[1], V * dx / EI, dx, dy])

        def bc(ya: np.ndarray, yb: np.ndarray) -> np.ndarray:
            return np.array([ya[0], yb[1], ya[2], ya[3]])

        sol = solve_bvp(rhs, bc, s, guess, tol=tol, max_nodes=200_000)
        if not sol.success:
            raise RuntimeError(f"elastica: solve_bvp failed at load fraction {lam:.3f}")
        guess = sol.sol(s)
    assert sol is not None
    z = sol.sol(L)
    return np.array([z[2], z[3]])


def _peer_rod_model(rod: PeerRod, sections: int, points: int) -> PCSModel:
    cfg = config_from_dict(
        {
            "name": "peer_rod",
            "rod": {
                "sections": sections,
                "length": rod.length,
                "radius": rod.radius,
                "youngs_modulus": rod.youngs_modulus,
                "poisson_ratio": rod.poisson_ratio,
                "density": rod.density,
                "shear_viscosity": 0.0,
                "strain_modes": "planar",
                "quadrature": "gauss",
                "quadrature_points": points,
            },
            "base": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "position": [0, 0, 0]},
            "environment": {"gravity": [0.0, -rod.gravity, 0.0], "fluid_density": 0.0},
            "loads": [
                {
                    "kind": "tip_wrench",
                    "force": [0.0, -rod.tip_force, 0.0],
                    "moment": [0.0, 0.0, 0.0],
                    "frame": "world",
                }
            ],
            "actuators": [],
        }
    )
    return build_model(cfg)


def _pyelastica_run(
    ea: Any, rod: PeerRod, n_elements: int, T: float, damping: float = 0.0
) -> dict[str, Any]:
    """One PyElastica run (position Verlet) from rest; tip every millisecond."""
    c = np.sqrt(rod.youngs_modulus / rod.density)
    dt = 0.25 * (rod.length / n_elements) / c  # a quarter of the axial-wave CFL limit
    steps = int(np.ceil(T / dt))
    dt = T / steps
    every = max(1, int(round(1e-3 / dt)))

    class TipForce(ea.NoForces):  # a constant dead force on the last node
        def __init__(self, force: np.ndarray) -> None:
            super().__init__()
            self.force = np.asarray(force, dtype=float)

        def apply_forces(self, system: Any, time: float = 0.0) -> None:
            system.external_forces[:, -1] += self.force

    class TipRecorder(ea.CallBackBaseClass):
        def __init__(self, every: int, out: list[Any]) -> None:
            super().__init__()
            self.every, self.out = every, out

        def make_callback(self, system: Any, time: float, current_step: int) -> None:
            if current_step % self.every == 0:
                self.out.append((float(time), system.position_collection[:, -1].copy()))

    class Simulator(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping, ea.CallBacks):
        pass

    sim = Simulator()
    # alpha_c = 27/28 multiplies PyElastica's shear modulus: divide it out to get G A.
    cr = ea.CosseratRod.straight_rod(
        n_elements,
        np.zeros(3),
        np.array([1.0, 0.0, 0.0]),
        np.array([0.0, 0.0, 1.0]),
        rod.length,
        rod.radius,
        rod.density,
        youngs_modulus=rod.youngs_modulus,
        shear_modulus=rod.shear_modulus * 28.0 / 27.0,
    )
    sim.append(cr)
    sim.constrain(cr).using(
        ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,)
    )
    sim.add_forcing_to(cr).using(ea.GravityForces, acc_gravity=np.array([0.0, -rod.gravity, 0.0]))
    sim.add_forcing_to(cr).using(TipForce, force=np.array([0.0, -rod.tip_force, 0.0]))
    if damping > 0:
        sim.dampen(cr).using(
            ea.AnalyticalLinearDamper, uniform_damping_constant=damping, time_step=dt
        )
    record: list[Any] = []
    sim.collect_diagnostics(cr).using(TipRecorder, every=every, out=record)
    sim.finalize()
    with contextlib.redirect_stdout(io.StringIO()):  # integrate() prints the final time
        start = time.perf_counter()
        ea.integrate(ea.PositionVerlet(), sim, T, steps, progress_bar=False)
        wall = time.perf_counter() - start
    t = np.array([r[0] for r in record])
    tips = np.array([r[1] for r in record])
    return {
        "wall_s": wall,
        "steps": steps,
        "dt": dt,
        "t": t,
        "tip": tips,
        "final_tip": cr.position_collection[:, -1].copy(),
        "final_tip_speed": float(np.linalg.norm(cr.velocity_collection[:, -1])),
    }


def _distribution_version(name: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _import_pyelastica() -> Any:
    return importlib.import_module("elastica")


def pyelastica_cases(settings: BenchSettings, progress: bool = False) -> list[dict[str, Any]]:
    """Case 3: the same rod in pcs-sym and PyElastica (dynamics from rest, then statics).

    Dynamics: both undamped (pcs-sym without Kelvin–Voigt viscosity, PyElastica without
    a damper) from the straight rod at rest to ``rod_horizon``; pcs-sym with CVODES (BDF
    in C, the fastest of its integrators on this undamped rod; scipy's BDF and a looser
    tolerance are reported too) at the paper's tolerances, PyElastica with position Verlet
    at a quarter of its axial CFL step. Statics: pcs-sym's Newton solve; PyElastica relaxed
    with its analytical linear damper (constant 2ω₁) for ``relax_time``; both against the
    elastica, and again with twice the sections and twice the elements.

    Returns
    -------
    list of dict
        ``pyelastica: dynamics`` and ``pyelastica: statics`` (seconds: pcs-sym; baseline:
        PyElastica), or one "skipped: PyElastica not installed" case.
    """
    try:
        ea = _import_pyelastica()
    except ImportError:
        return [
            _skipped(
                "pyelastica: dynamics",
                "PyElastica",
                "PyElastica not installed (pip install 'pcs-sym[bench]')",
            )
        ]
    try:
        return _pyelastica_compare(ea, settings, progress)
    except Exception as exc:  # another PyElastica version, say: report it, never crash the run
        reason = f"PyElastica run failed ({_first_line(exc)})"
        return [_skipped("pyelastica: dynamics", "PyElastica", reason)]


def _pyelastica_compare(ea: Any, settings: BenchSettings, progress: bool) -> list[dict[str, Any]]:
    """The two PyElastica cases (see :func:`pyelastica_cases`)."""
    from .statics import solve_statics

    rod = settings.rod
    L = rod.length
    T = settings.rod_horizon
    describe = {
        "rod": {
            **asdict(rod),
            "EI": rod.EI,
            "load_parameters": {
                "P L^2/EI": rod.tip_force * L**2 / rod.EI,
                "w L^3/EI": rod.weight_per_length * L**3 / rod.EI,
            },
        },
        "pcs_sections": settings.rod_sections,
        "pcs_strain_modes": "planar (kz, ex, ey)",
        "pyelastica_elements": settings.pyelastica_elements,
        "pyelastica_version": _distribution_version("pyelastica"),
    }
    _say(progress, "pyelastica: numba warm-up (not timed)")
    start = time.perf_counter()
    _pyelastica_run(ea, rod, 10, 1e-3)
    warmup = time.perf_counter() - start

    _say(progress, f"pyelastica: {T:g} s of dynamics in both codes")
    start = time.perf_counter()
    model = _peer_rod_model(rod, settings.rod_sections, settings.rod_quadrature_points)
    build_s = time.perf_counter() - start
    loop = closed_loop(model)
    traj = simulate(loop, T, method="cvodes", rtol=RTOL, atol=ATOL, dt_out=1e-3)
    bdf = simulate(loop, T, method="BDF", rtol=RTOL, atol=ATOL, dt_out=1e-3)
    loose = simulate(loop, T, method="cvodes", rtol=1e-4, atol=1e-6, dt_out=1e-3)
    pe = _pyelastica_run(ea, rod, settings.pyelastica_elements, T)
    tip_pe = np.column_stack([np.interp(traj.t, pe["t"], pe["tip"][:, k]) for k in range(3)])
    gap = np.linalg.norm(traj.tip_position - tip_pe, axis=1) / L
    swing = np.linalg.norm(traj.tip_position - traj.tip_position[0], axis=1) / L
    dynamics = _case(
        "pyelastica: dynamics",
        traj.wall_time_s,
        "PyElastica",
        pe["wall_s"],
        horizon_s=T,
        pcs_method="cvodes",
        pcs_success=traj.success,
        pcs_rhs_evaluations=traj.n_rhs,
        pcs_build_s=build_s,
        pcs_bdf_seconds=bdf.wall_time_s,
        pcs_bdf_rhs_evaluations=bdf.n_rhs,
        pcs_bdf_vs_cvodes_tip_over_L=float(
            np.max(np.linalg.norm(bdf.tip_position - traj.tip_position, axis=1)) / L
        ),
        pcs_loose_seconds=loose.wall_time_s,
        pcs_loose_tolerances=[1e-4, 1e-6],
        pcs_loose_vs_tight_tip_over_L=float(
            np.max(np.linalg.norm(loose.tip_position - traj.tip_position, axis=1)) / L
        ),
        pyelastica_steps=pe["steps"],
        pyelastica_dt=pe["dt"],
        pyelastica_jit_warmup_s=warmup,
        tip_gap_max_over_L=float(np.max(gap)),
        tip_gap_rms_over_L=float(np.sqrt(np.mean(gap**2))),
        tip_gap_final_over_L=float(gap[-1]),
        tip_swing_max_over_L=float(np.max(swing)),
        **describe,
    )

    _say(progress, "pyelastica: statics against the elastica")
    ref = elastica_cantilever(L, rod.EI, rod.tip_force, rod.weight_per_length)
    EA, GA = rod.youngs_modulus * rod.area, rod.shear_modulus * rod.area
    cosserat = elastica_cantilever(L, rod.EI, rod.tip_force, rod.weight_per_length, EA=EA, GA=GA)
    start = time.perf_counter()
    st = solve_statics(model)
    static_s = time.perf_counter() - start
    omega1 = 1.8751**2 * np.sqrt(rod.EI / (rod.density * rod.area * L**4))
    relax = _pyelastica_run(
        ea, rod, settings.pyelastica_elements, settings.relax_time, damping=2 * omega1
    )
    tip_pcs = np.asarray(st.tip_position)[:2]
    tip_rel = relax["final_tip"][:2]
    _say(progress, "pyelastica: statics with twice the sections and twice the elements")
    fine_model = _peer_rod_model(rod, 2 * settings.rod_sections, settings.rod_quadrature_points)
    tip_pcs_2 = np.asarray(solve_statics(fine_model).tip_position)[:2]
    relax_2 = _pyelastica_run(
        ea, rod, 2 * settings.pyelastica_elements, settings.relax_time, damping=2 * omega1
    )
    tip_rel_2 = relax_2["final_tip"][:2]
    statics = _case(
        "pyelastica: statics",
        static_s,
        "PyElastica (damped relaxation)",
        relax["wall_s"],
        pcs_converged=st.converged,
        pyelastica_relax_time_s=settings.relax_time,
        pyelastica_damping_constant=2 * omega1,
        pyelastica_final_tip_speed=relax["final_tip_speed"],
        elastica_tip=ref.tolist(),
        pcs_tip=tip_pcs.tolist(),
        pyelastica_tip=tip_rel.tolist(),
        pcs_vs_elastica_over_L=float(np.linalg.norm(tip_pcs - ref) / L),
        pyelastica_vs_elastica_over_L=float(np.linalg.norm(tip_rel - ref) / L),
        pcs_vs_pyelastica_over_L=float(np.linalg.norm(tip_pcs - tip_rel) / L),
        pcs_2N_vs_elastica_over_L=float(np.linalg.norm(tip_pcs_2 - ref) / L),
        pyelastica_2n_vs_elastica_over_L=float(np.linalg.norm(tip_rel_2 - ref) / L),
        pyelastica_2n_relax_s=relax_2["wall_s"],
        reissner_tip=cosserat.tolist(),
        reissner_vs_elastica_over_L=float(np.linalg.norm(cosserat - ref) / L),
        pcs_vs_reissner_over_L=float(np.linalg.norm(tip_pcs - cosserat) / L),
        pcs_2N_vs_reissner_over_L=float(np.linalg.norm(tip_pcs_2 - cosserat) / L),
        pyelastica_vs_reissner_over_L=float(np.linalg.norm(tip_rel - cosserat) / L),
        pyelastica_2n_vs_reissner_over_L=float(np.linalg.norm(tip_rel_2 - cosserat) / L),
        deflection_over_L=float(abs(ref[1]) / L),
        **describe,
    )
    return [dynamics, statics]


# ---------------------------------------------------------------- case 4: the paper's code

DCM_PATH_ENV = "PCS_SYM_DCM_PATH"
DCM_PYTHON_ENV = "PCS_SYM_DCM_PYTHON"


def _dcm_location() -> tuple[str | None, str]:
    """(DCM's python/ folder, interpreter) from the environment, or (None, reason)."""
    raw = os.environ.get(DCM_PATH_ENV)
    if not raw:
        return None, f"DCM not available (set {DCM_PATH_ENV} to a checkout's python/ folder)"
    path = Path(raw).expanduser()
    if (path / "python" / "pde_solvers").is_dir():
        path = path / "python"
    if not (path / "pde_solvers" / "cosserat_derivs.py").is_file():
        return None, f"DCM not available ({DCM_PATH_ENV}={raw} has no pde_solvers/)"
    python = os.environ.get(DCM_PYTHON_ENV, sys.executable)
    try:
        probe = subprocess.run(
            [python, "-c", "import torch, absl"], capture_output=True, text=True, timeout=300
        )
        failed = probe.returncode != 0
    except (OSError, subprocess.SubprocessError):
        failed = True
    if failed:
        return None, (
            f"DCM needs PyTorch and absl-py: set {DCM_PYTHON_ENV} to an interpreter that has them"
        )
    return str(path), python


def _dcm_setting(sections: int = 4) -> tuple[PCSModel, ClosedLoop]:
    """pcs-sym on DCM's setting: sections of 0.2 m, 41 uniform microsolids each, no gravity,
    10 N tip load along base +y, cable-driven PD (cancels F) towards ξ_y = 0.5, Kp 4, Kd 5.5,
    paper reading (the law cancels K q + V q̇, as DCM's closed loop leaves them out)."""
    base = octopus_arm(
        rod={
            "sections": sections,
            "length": 0.2 * sections,
            "quadrature": "uniform",
            "quadrature_points": 41,
        },
        environment={"gravity": [0.0, 0.0, 0.0]},
    )
    cfg, exp = _arm_experiment(base)
    model = build_model(cfg)
    return model, _pd_loop(model, exp)


def _run_dcm_driver(python: str, path: str, spec: dict[str, Any]) -> dict[str, Any]:
    """Run :mod:`pcs_sym._dcm_driver` with DCM's interpreter; its JSON as a dict."""
    driver = Path(__file__).with_name("_dcm_driver.py")
    try:
        proc = subprocess.run(
            [python, str(driver), path, json.dumps(spec)],
            capture_output=True,
            text=True,
            timeout=3600,
            cwd=path,
        )
    except (OSError, subprocess.SubprocessError) as exc:
        raise RuntimeError(f"DCM driver failed: {_first_line(exc)}") from exc
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"DCM driver failed: {tail}")
    return dict(json.loads(lines[-1]))


def _midpoint(loop: ClosedLoop, x0: np.ndarray, h: float, steps: int) -> tuple[np.ndarray, float]:
    """The explicit midpoint rule, as DCM's fixed-grid ``midpoint`` (wall time included)."""
    f = loop.f
    x = x0.copy()
    start = time.perf_counter()
    for k in range(steps):
        t = k * h
        k1 = np.asarray(f(t, x)).ravel()
        x = x + h * np.asarray(f(t + 0.5 * h, x + 0.5 * h * k1)).ravel()
    return x, time.perf_counter() - start


def dcm_cases(
    settings: BenchSettings, progress: bool = False, location: tuple[str | None, str] | None = None
) -> list[dict[str, Any]]:
    """Case 4: the paper's PyTorch code against pcs-sym on the same setting.

    ``dcm: rhs``: one right-hand-side evaluation (pcs-sym: the closed-loop CasADi
    Function with 41 uniform points per section, as DCM; also reported with 5 Gauss
    points). ``dcm: run``: wall time per simulated second, DCM's fixed-step midpoint
    (``dcm_steps`` steps of ``dcm_step``, stable: h |λ_max| ≈ 1) against pcs-sym's BDF
    over ``dcm_pcs_horizon``; the final strains of DCM are compared with pcs-sym's
    midpoint run with the same steps and with its BDF run to the same time.
    """
    path, python_or_reason = location if location is not None else _dcm_location()
    if path is None:
        return [_skipped("dcm: rhs", "DCM (PyTorch)", python_or_reason)]
    python = python_or_reason
    h, steps = settings.dcm_step, settings.dcm_steps
    spec = {
        "sections": 4,
        "steps": steps,
        "step": h,
        "tip_load": 10.0,
        "desired_strain": 0.5,
        "Kp": 4.0,
        "Kd": 5.5,
        "threads": 1,
        "rhs_repeats": 3,
        "grid_steps": settings.dcm_grid_steps,
    }
    _say(progress, f"dcm: one RHS and {steps} midpoint steps of the paper's code")
    try:
        dcm = _run_dcm_driver(python, path, spec)
        one = _run_dcm_driver(python, path, {**spec, "sections": 1, "steps": 0, "grid_steps": 0})
    except RuntimeError as exc:
        return [_skipped("dcm: rhs", "DCM (PyTorch)", str(exc))]

    _say(progress, "dcm: pcs-sym on the same setting")
    start = time.perf_counter()
    model, loop = _dcm_setting()
    build_s = time.perf_counter() - start
    x0 = np.zeros(loop.nx)
    f = loop.f
    rhs_s = time_per_call(lambda: f(0.0, x0), calls=40)
    gauss_model = build_model(_arm_experiment(octopus_arm(environment={"gravity": [0, 0, 0]}))[0])
    gauss_loop = _pd_loop(gauss_model, _arm_experiment(None)[1])
    rhs_gauss_s = time_per_call(lambda: gauss_loop.f(0.0, x0), calls=100)
    xdot = np.asarray(f(0.0, x0)).ravel()
    dcm_xdot = np.asarray(dcm["rhs_at_rest"], dtype=float)
    rhs_gap = float(np.linalg.norm(dcm_xdot - xdot) / np.linalg.norm(xdot))
    _, loop_1 = _dcm_setting(1)
    xdot_1 = np.asarray(loop_1.f(0.0, np.zeros(loop_1.nx))).ravel()
    gap_1 = np.linalg.norm(np.asarray(one["rhs_at_rest"]) - xdot_1) / np.linalg.norm(xdot_1)
    rhs = _case(
        "dcm: rhs",
        rhs_s,
        "DCM (PyTorch), one RHS",
        dcm["rhs_seconds"],
        pcs_quadrature="uniform, 41 points per section (DCM's microsolids)",
        pcs_seconds_gauss5=rhs_gauss_s,
        ratio_gauss5=rhs_gauss_s / dcm["rhs_seconds"],
        dcm_rhs_seconds_all=dcm["rhs_seconds_all"],
        dcm_torch=dcm["torch"],
        dcm_threads=dcm["threads"],
        pcs_build_s=build_s,
        rhs_at_rest_relative_difference=rhs_gap,
        rhs_at_rest_relative_difference_1_section=float(gap_1),
        dcm_rhs_seconds_1_section=one["rhs_seconds"],
    )

    t_end = steps * h
    x_mid, mid_s = _midpoint(loop, x0, h, steps)
    T = settings.dcm_pcs_horizon
    traj = simulate(loop, T, method="BDF", rtol=RTOL, atol=ATOL, dt_out=1e-2)
    short = simulate(loop, t_end, method="BDF", rtol=RTOL, atol=ATOL, dt_out=t_end)
    n = model.n
    q_dcm = np.asarray(dcm["final_strain_deviation"], dtype=float).reshape(n)
    q_mid, q_bdf = x_mid[:n], short.q[-1]
    lam = np.max(np.abs(np.linalg.eigvals(np.asarray(loop.jac(0.0, x0)))))
    run = _case(
        "dcm: run",
        traj.wall_time_s / T,
        "DCM (PyTorch), fixed-step midpoint, per simulated second",
        dcm["run_seconds"] / dcm["run_time"],
        unit="wall seconds per simulated second",
        pcs_method="BDF",
        pcs_horizon_s=T,
        pcs_success=traj.success,
        pcs_rhs_per_simulated_second=traj.n_rhs / T,
        dcm_steps=steps,
        dcm_step=h,
        dcm_simulated_s=dcm["run_time"],
        dcm_wall_s=dcm["run_seconds"],
        dcm_final_finite=dcm["final_finite"],
        step_times_lambda_max=h * lam,
        pcs_midpoint_per_simulated_second=mid_s / t_end,
        final_strain_max_abs_difference_vs_pcs_midpoint=float(np.max(np.abs(q_dcm - q_mid))),
        final_strain_relative_difference_vs_pcs_midpoint=float(
            np.linalg.norm(q_dcm - q_mid) / np.linalg.norm(q_mid)
        ),
        final_strain_relative_difference_vs_pcs_bdf=float(
            np.linalg.norm(q_dcm - q_bdf) / np.linalg.norm(q_bdf)
        ),
        pcs_midpoint_vs_bdf_relative=float(np.linalg.norm(q_mid - q_bdf) / np.linalg.norm(q_bdf)),
        dcm_grid_1ms_steps=dcm.get("grid_steps"),
        dcm_grid_1ms_seconds=dcm.get("grid_seconds"),
        dcm_grid_1ms_max_abs_strain=dcm.get("grid_max_abs_strain"),
        dcm_grid_1ms_step_times_lambda_max=1e-3 * lam,
    )
    return [rhs, run]


# ---------------------------------------------------------------- the whole run

CASE_GROUPS = ("realtime", "scaling", "pyelastica", "dcm")


def run_benchmarks(
    settings: BenchSettings | None = None,
    *,
    base: RobotConfig | None = None,
    out: str | Path | None = "bench_out",
    progress: bool = False,
    command: str = "",
) -> dict[str, Any]:
    """Run the benchmark cases; return ``{"cases": [...], "machine": ..., ...}``.

    Parameters
    ----------
    settings : BenchSettings, optional
        Sizes (default :meth:`BenchSettings.full`); ``settings.cases`` picks the groups.
    base : RobotConfig, optional
        The arm of cases 1–2 (default: the paper's).
    out : str or Path, optional
        Folder for the scaling plot and ``bench.json`` (None: write nothing).
    progress : bool
        One line per step on stderr.
    command : str
        The command line, recorded in the result.

    Returns
    -------
    dict
        ``cases`` (each with name, seconds, ratio, baseline), ``machine``, ``settings``,
        ``command``, ``total_s``.

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.bench import BenchSettings, run_benchmarks
    >>> arm = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"})
    >>> s = BenchSettings(horizon=0.01, methods=("BDF",), cases=("realtime",))
    >>> [c["name"] for c in run_benchmarks(s, base=arm, out=None)["cases"]][0]
    'realtime BDF'
    """
    settings = settings or BenchSettings.full()
    unknown = set(settings.cases) - set(CASE_GROUPS)
    if unknown:
        raise ValueError(f"cases: expected some of {', '.join(CASE_GROUPS)}, got {sorted(unknown)}")
    out_dir = Path(out) if out is not None else None
    machine = machine_info()
    start = time.perf_counter()
    cases: list[dict[str, Any]] = []
    if "realtime" in settings.cases:
        cases += realtime_cases(settings, base, progress)
    if "scaling" in settings.cases:
        cases += scaling_cases(settings, base, out_dir, progress)
    if "pyelastica" in settings.cases:
        cases += pyelastica_cases(settings, progress)
    if "dcm" in settings.cases:
        cases += dcm_cases(settings, progress)
    machine["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    result = {
        "cases": cases,
        "machine": machine,
        "settings": _settings_dict(settings),
        "command": command,
        "total_s": time.perf_counter() - start,
    }
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "bench.json").write_text(json.dumps(_jsonable(result), indent=2))
        (out_dir / "bench.md").write_text(markdown_report(result))
    return result


def _settings_dict(settings: BenchSettings) -> dict[str, Any]:
    return asdict(settings)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


# ---------------------------------------------------------------- report


def _g(x: Any, spec: str = ".3g") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, float, np.floating)):
        return format(float(x), spec) if np.isfinite(x) else "—"
    return str(x)


def markdown_report(result: dict[str, Any]) -> str:
    """Markdown tables of a :func:`run_benchmarks` result (what the README shows).

    Parameters
    ----------
    result : dict
        The return value of :func:`run_benchmarks` (or its JSON).

    Returns
    -------
    str
        One table per case group, with the machine and the command.
    """
    cases = {c["name"]: c for c in result["cases"]}
    m = result.get("machine", {})
    lines = [
        f"Measured {m.get('date', '?')} by `{result.get('command') or 'pcs-sym bench'}` on "
        f"{m.get('cpu', '?')} ({m.get('cores', '?')} cores, load average "
        f"{_g((m.get('load_average') or [None])[0], '.2f')} at the start), "
        f"Python {m.get('python', '?')}, CasADi {m.get('casadi', '?')}, "
        f"NumPy {m.get('numpy', '?')}; total {_g(result.get('total_s'), '.0f')} s.",
        "",
        "| case | seconds | baseline | baseline seconds | ratio | notes |",
        "|---|---:|---|---:|---:|---|",
    ]
    for c in result["cases"]:
        if "skipped" in c:
            note = c["skipped"]
        elif c["name"].startswith("realtime"):
            note = (
                f"{c['rhs_evaluations']} RHS ({_g(c['rhs_per_simulated_second'], '.0f')}/s), "
                f"ss error {_g(c.get('steady_state_error'), '.1e')}"
            )
            if "compile_s" in c:
                note += f", compile {_g(c['compile_s'], '.1f')} s"
        elif c["name"].startswith("scaling"):
            note = f"t ∝ N^{_g(c.get('exponent'), '.2f')} (fit over N = " + ", ".join(
                str(p["sections"]) for p in c["points"]
            )
            note += ")"
        elif c["name"] == "pyelastica: dynamics":
            note = (
                f"max ‖Δtip‖/L {_g(c['tip_gap_max_over_L'], '.2e')} "
                f"(swing {_g(c['tip_swing_max_over_L'], '.2f')} L)"
            )
        elif c["name"] == "pyelastica: statics":
            note = (
                f"‖tip − elastica‖/L: pcs-sym {_g(c['pcs_vs_elastica_over_L'], '.1e')}, "
                f"PyElastica {_g(c['pyelastica_vs_elastica_over_L'], '.1e')}; "
                f"‖tip − Reissner‖/L: pcs-sym {_g(c['pcs_vs_reissner_over_L'], '.1e')} "
                f"({_g(c['pcs_2N_vs_reissner_over_L'], '.1e')} with 2N), PyElastica "
                f"{_g(c['pyelastica_vs_reissner_over_L'], '.1e')} "
                f"({_g(c['pyelastica_2n_vs_reissner_over_L'], '.1e')} with 2n)"
            )
        elif c["name"] == "dcm: rhs":
            note = (
                f"Gauss-5 pcs-sym: ratio {_g(c['ratio_gauss5'], '.2e')}; "
                f"RHS at rest differs by {_g(c['rhs_at_rest_relative_difference'], '.2f')}"
            )
        elif c["name"] == "dcm: run":
            note = (
                f"final strains vs pcs-sym midpoint: "
                f"{_g(c['final_strain_relative_difference_vs_pcs_midpoint'], '.2e')} (relative)"
            )
        else:
            note = ""
        lines.append(
            f"| {c['name']} | {_g(c['seconds'])} | {c['baseline']} | "
            f"{_g(c['baseline_seconds'])} | {_g(c['ratio'])} | {note} |"
        )
    details = cases.get("scaling: symbolic build", {}).get("details")
    if details:
        lines += [
            "",
            "| N | n | build (s) | closed loop + Jacobian (s) | fd per call (ms) | "
            "fd evaluation (ms) | fd instructions | simulate (s) | RHS |"
            + (" compile (s) | fd compiled (ms) |" if "compile_s" in details[0] else ""),
            "|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
            + ("---:|---:|" if "compile_s" in details[0] else ""),
        ]
        for p in details:
            row = (
                f"| {p['sections']} | {p['n']} | {_g(p['build_s'])} | "
                f"{_g(p['closed_loop_build_s'])} | {_g(1e3 * p['fd_s'])} | "
                f"{_g(1e3 * p['fd_vm_s'])} | {p['fd_instructions']} | "
                f"{_g(p['simulate_s'])} | {p['simulate_rhs']} |"
            )
            if "compile_s" in details[0]:
                fdc = p.get("fd_compiled_s")
                row += f" {_g(p.get('compile_s'))} | {_g(1e3 * fdc if fdc else None)} |"
            lines.append(row)
    return "\n".join(lines) + "\n"
