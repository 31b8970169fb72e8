"""The reference suite of ``pcs-sym validate``: named cases, each against something pcs-sym
did not compute.

Analytic cases (a planar cantilever, L = 1 m, r = 1 cm, ρ = 1000 kg/m³, ν = 0.3, clamped at
the origin along +x, 3 Gauss points per section), each solved for every N of the suite's
section counts; ``error`` is the error at the largest N, ``convergence`` lists all of them:

- ``cantilever/small-load``: tip deflection under P L²/EI = 3e-4 against Timoshenko's
  P L³/(3EI) + P L/(GA) (Euler–Bernoulli plus the shear of a PCS rod: shear factor 1);
- ``elastica/tip-load``: tip under a dead tip load P L²/EI = 3 against the inextensible
  elastica EI θ'' = −P cos θ solved by shooting
  (:func:`pcs_sym.references.elastica_tip_load_shooting`: solve_ivp + brentq);
- ``cantilever/own-weight``: tip under gravity, w L³/EI = 1.96, against the elastica under a
  uniform load (:func:`pcs_sym.references.elastica_distributed_load`, solve_bvp);
- ``frequencies/bending``: the first two bending frequencies against Euler–Bernoulli's
  (β L)² = 1.875², 4.694² (roots of cos z cosh z = −1);
- ``buckling/euler``: the first branch point of the straight column under an axial tip load
  (:func:`pcs_sym.continuation`) against Euler's π² EI / (4 L²) (E = 1 GPa).

PCS converges at second order in N on these, so each tolerance is c / N² at the largest N,
with c stated per case (above the measured constant, never fitted to one run).

Published runs of other simulators (``soromox/planar-pcs``, ``soromox/spatial-pcs``): the
rods of SoRoMoX's paper benchmark (examples/soromox_*_pcs.toml: G = E/3, generalized
damping) simulated for 3 s from rest under gravity; the tip trajectory against the ones
SoRoMoX, SoRoSim and PyElastica published (tests/fixtures/peers, written by
benchmarks/soromox_fixtures.py, SOURCE.json there says from where). ``distance_mm`` per
peer: max over the 3 s of ‖tip_pcs-sym(t) − tip_peer(t)‖; ``peer_distances_mm`` the same
between the peers. ``error`` is pcs-sym's largest distance to a peer and ``tolerance`` the
peers' own spread (their largest mutual distance): pcs-sym passes when it is no farther from
any of them than they are from each other.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import references as ref
from .errors import UsageError

__all__ = [
    "Case",
    "CaseResult",
    "CASES",
    "GROUPS",
    "PEERS",
    "DEFAULT_SECTIONS",
    "QUICK_SECTIONS",
    "select_cases",
    "run_suite",
    "peer_trajectories",
    "max_distance_mm",
]

LENGTH, RADIUS, NU, RHO, GRAVITY = 1.0, 0.01, 0.3, 1000.0, 9.81
YOUNG, YOUNG_OWN_WEIGHT, YOUNG_COLUMN = 1e6, 2e8, 1e9

#: Section counts of the analytic cases (the largest one is the one judged).
DEFAULT_SECTIONS = (4, 8, 16)
QUICK_SECTIONS = (2, 4, 8)
#: The published runs' peers, in the order the JSON lists them.
PEERS = ("soromox", "sorosim", "pyelastica")
FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "peers"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@dataclass(frozen=True)
class Settings:
    """How the cases run: section counts, the simulations' tolerances, the tolerance scale."""

    sections: tuple[int, ...] = DEFAULT_SECTIONS
    rtol: float = 1e-8
    atol: float = 1e-10
    tolerance_scale: float = 1.0


@dataclass
class CaseResult:
    """One row of the suite: the error measure against the reference and its tolerance."""

    id: str
    error: float
    tolerance: float
    reference: str
    measure: str
    convergence: list[dict[str, Any]] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.error) and self.error <= self.tolerance)

    def as_dict(self) -> dict[str, Any]:
        row: dict[str, Any] = {
            "id": self.id,
            "error": self.error,
            "tolerance": self.tolerance,
            "passed": self.passed,
            "reference": self.reference,
            "measure": self.measure,
        }
        if self.convergence:
            row["convergence"] = self.convergence
        row.update(self.extra)
        row["seconds"] = self.seconds
        return row


@dataclass(frozen=True)
class Case:
    """A named case: its group, its reference (one line) and how it runs."""

    id: str
    group: str
    reference: str
    run: Callable[[Settings], CaseResult]


# ---------------------------------------------------------------------------
# Analytic cases
# ---------------------------------------------------------------------------


def _properties(E: float) -> dict[str, float]:
    A, Iz = np.pi * RADIUS**2, np.pi * RADIUS**4 / 4
    return {"EI": E * Iz, "GA": E / (2 * (1 + NU)) * A, "rho_A": RHO * A}


def _cantilever(
    N: int,
    *,
    E: float = YOUNG,
    gravity: Sequence[float] = (0.0, 0.0, 0.0),
    force: Sequence[float] | None = None,
    quadrature_points: int = 3,
) -> Any:
    """The planar cantilever of the analytic cases with N sections (a built model)."""
    from . import build_model, config_from_dict

    loads = (
        []
        if force is None
        else [{"kind": "tip_wrench", "force": list(force), "moment": [0, 0, 0], "frame": "base"}]
    )
    rod = {
        "sections": N,
        "length": LENGTH,
        "radius": RADIUS,
        "youngs_modulus": E,
        "poisson_ratio": NU,
        "density": RHO,
        "shear_viscosity": 0.0,
        "strain_modes": "planar",
        "quadrature": "gauss",
        "quadrature_points": quadrature_points,
    }
    return build_model(
        config_from_dict(
            {
                "rod": rod,
                "base": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "position": [0, 0, 0]},
                "environment": {"gravity": list(gravity), "fluid_density": 0.0},
                "loads": loads,
                "actuators": [],
            }
        )
    )


def _tip_xy(model: Any) -> np.ndarray:
    from .errors import SolverError
    from .statics import solve_statics

    st = solve_statics(model)
    if not st.converged:
        raise SolverError(f"statics did not converge: {st.message}")
    return np.asarray(st.tip_position, float)[:2]


def _order(rows: list[dict[str, Any]]) -> float | None:
    """Observed order of convergence between the two largest N (None if not measurable)."""
    if len(rows) < 2 or not (rows[-1]["error"] > 0 and rows[-2]["error"] > 0):
        return None
    return float(
        np.log(rows[-2]["error"] / rows[-1]["error"]) / np.log(rows[-1]["N"] / rows[-2]["N"])
    )


def _converging(
    case_id: str,
    reference: str,
    measure: str,
    constant: float,
    error_of: Callable[[int], float],
    settings: Settings,
) -> CaseResult:
    start = time.perf_counter()
    rows = [{"N": N, "error": float(error_of(N))} for N in sorted(settings.sections)]
    N = rows[-1]["N"]
    return CaseResult(
        id=case_id,
        error=rows[-1]["error"],
        tolerance=settings.tolerance_scale * constant / N**2,
        reference=reference,
        measure=measure,
        convergence=rows,
        extra={"sections": N, "order": _order(rows), "tolerance_rule": f"{constant:g}/N^2"},
        seconds=time.perf_counter() - start,
    )


def small_load(settings: Settings) -> CaseResult:
    """Tip deflection under a small tip load against Euler–Bernoulli + Timoshenko shear."""
    p = _properties(YOUNG)
    P = 3e-4 * p["EI"] / LENGTH**2
    exact = ref.euler_bernoulli_tip_deflection(P, LENGTH, p["EI"]) + P * LENGTH / p["GA"]

    def error(N: int) -> float:
        return abs(_tip_xy(_cantilever(N, force=(0.0, P, 0.0)))[1] / exact - 1)

    return _converging(
        "cantilever/small-load",
        "Timoshenko: P L^3/(3 EI) + P L/(G A), P L^2/EI = 3e-4",
        "|delta/delta_ref - 1|",
        0.3,
        error,
        settings,
    )


def elastica_tip_load(settings: Settings) -> CaseResult:
    """Tip under a large dead tip load against the elastica solved by shooting."""
    p = _properties(YOUNG)
    P = 3.0 * p["EI"] / LENGTH**2
    exact = ref.elastica_tip_load_shooting(LENGTH, p["EI"], P)

    def error(N: int) -> float:
        return float(np.linalg.norm(_tip_xy(_cantilever(N, force=(0.0, P, 0.0))) - exact))

    return _converging(
        "elastica/tip-load",
        "elastica EI theta'' = -P cos(theta), P L^2/EI = 3, by shooting (solve_ivp + brentq)",
        "|tip - tip_ref| / L",
        0.15,
        error,
        settings,
    )


def own_weight(settings: Settings) -> CaseResult:
    """Tip under own weight against the elastica under a uniform load."""
    p = _properties(YOUNG_OWN_WEIGHT)
    w = p["rho_A"] * GRAVITY
    exact = ref.elastica_distributed_load(LENGTH, p["EI"], w).tip * np.array([1.0, -1.0])

    def error(N: int) -> float:
        model = _cantilever(N, E=YOUNG_OWN_WEIGHT, gravity=(0.0, -GRAVITY, 0.0))
        return float(np.linalg.norm(_tip_xy(model) - exact))

    return _converging(
        "cantilever/own-weight",
        "elastica EI theta'' = -w (L - s) cos(theta), w L^3/EI = 1.96 (solve_bvp)",
        "|tip - tip_ref| / L",
        0.1,
        error,
        settings,
    )


def bending_frequencies(settings: Settings) -> CaseResult:
    """The first two bending frequencies against Euler–Bernoulli's (1.875², 4.694²)."""
    from .modal import natural_modes

    p = _properties(YOUNG)
    exact = ref.cantilever_bending_frequencies(LENGTH, p["EI"], p["rho_A"], 2)

    def error(N: int) -> float:
        f = np.asarray(natural_modes(_cantilever(N), count=2).frequencies_hz)
        return float(np.max(np.abs(f / exact - 1)))

    return _converging(
        "frequencies/bending",
        "Euler-Bernoulli f_k = (beta_k L)^2/(2 pi L^2) sqrt(EI/(rho A)), beta L = 1.875, 4.694",
        "max_k |f_k/f_k,ref - 1|, k = 1, 2",
        2.0,
        error,
        settings,
    )


def euler_buckling(settings: Settings) -> CaseResult:
    """The first branch point of an axially loaded column against Euler's load."""
    from .branches import continuation

    p = _properties(YOUNG_COLUMN)
    P_cr = np.pi**2 * p["EI"] / (4 * LENGTH**2)

    def error(N: int) -> float:
        model = _cantilever(N, E=YOUNG_COLUMN, force=(0.0, 0.0, 0.0), quadrature_points=1)
        res = continuation(model, "loads[0].force[0]", 0.0, -1.3 * P_cr, switch=0)
        first = [sp for sp in res.special_points if sp.kind == "branch_point"]
        return abs(-first[0].parameter / P_cr - 1) if first else float("inf")

    return _converging(
        "buckling/euler",
        "Euler: P_cr = pi^2 EI/(4 L^2) (clamped-free), first branch point of pcs_sym.continuation",
        "|P_bp/P_cr - 1|",
        0.3,
        error,
        settings,
    )


# ---------------------------------------------------------------------------
# Published runs of other simulators
# ---------------------------------------------------------------------------

#: The published cases: example config, fixture, and pcs-sym's world → the peers' frame.
PUBLISHED = {
    "soromox/planar-pcs": (
        "soromox_planar_pcs.toml",
        "planar_pcs.npz",
        np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
    ),
    "soromox/spatial-pcs": ("soromox_spatial_pcs.toml", "spatial_pcs.npz", np.eye(3)),
}


def peer_trajectories(fixture: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """peer → (t, tip (n, 3)) of a stored fixture (tests/fixtures/peers)."""
    with np.load(FIXTURES / fixture) as data:
        return {peer: (data[f"{peer}_t"], data[f"{peer}_tip"]) for peer in PEERS}


def max_distance_mm(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """max over a's samples (within b's span) of ‖tip_a(t) − tip_b(t)‖ in mm, b interpolated."""
    (ta, pa), (tb, pb) = a, b
    inside = (ta >= tb[0] - 1e-9) & (ta <= tb[-1] + 1e-9)
    pb_at = np.column_stack([np.interp(ta[inside], tb, pb[:, k]) for k in range(3)])
    return float(1e3 * np.max(np.linalg.norm(pa[inside] - pb_at, axis=1)))


def _published(case_id: str) -> Callable[[Settings], CaseResult]:
    toml, fixture, to_peer = PUBLISHED[case_id]

    def run(settings: Settings) -> CaseResult:
        from . import build_model, load_config
        from .errors import SolverError
        from .simulate import simulate

        start = time.perf_counter()
        peers = peer_trajectories(fixture)
        model = build_model(load_config(EXAMPLES / toml))
        horizon = float(min(t[-1] for t, _ in peers.values()))
        traj = simulate(
            model, horizon, method="auto", rtol=settings.rtol, atol=settings.atol, dt_out=2e-3
        )
        ours = (traj.t, np.asarray(traj.tip_position) @ to_peer.T)
        distance = {peer: max_distance_mm(ours, peers[peer]) for peer in PEERS}
        mutual = {
            f"{a}-{b}": max_distance_mm(peers[a], peers[b])
            for a, b in itertools.combinations(PEERS, 2)
        }
        length = float(np.linalg.norm(peers["soromox"][1][0]))  # the straight rod's tip: L
        result = CaseResult(
            id=case_id,
            error=max(distance.values()),
            tolerance=settings.tolerance_scale * max(mutual.values()),
            reference="tip trajectories published by SoRoMoX, SoRoSim and PyElastica "
            "(tud-phi/soromox, paper_results/secIVa_benchmarking_sequential_cpu, MIT)",
            measure="max over peers of max_t |tip(t) - tip_peer(t)| (mm); tolerance: the "
            "peers' largest mutual distance",
            extra={
                "distance_mm": distance,
                "distance_L": {k: v * 1e-3 / length for k, v in distance.items()},
                "peer_distances_mm": mutual,
                "horizon_s": horizon,
                "method": traj.extras.get("method_chosen", traj.method),
                "trajectory": {"t": ours[0], "tip": ours[1]},
            },
            seconds=time.perf_counter() - start,
        )
        if not traj.success:
            raise SolverError(
                f"{case_id}: simulation failed: {traj.message}", state=result.as_dict()
            )
        return result

    return run


CASES: dict[str, Case] = {
    c.id: c
    for c in [
        Case("cantilever/small-load", "analytic", "Euler-Bernoulli + Timoshenko shear", small_load),
        Case("elastica/tip-load", "analytic", "elastica by shooting", elastica_tip_load),
        Case("cantilever/own-weight", "analytic", "elastica, uniform load", own_weight),
        Case("frequencies/bending", "analytic", "Euler-Bernoulli frequencies", bending_frequencies),
        Case("buckling/euler", "analytic", "Euler's buckling load", euler_buckling),
        *(
            Case(case_id, "published", "SoRoMoX, SoRoSim, PyElastica runs", _published(case_id))
            for case_id in PUBLISHED
        ),
    ]
}
#: Group names accepted by ``--cases`` beside case ids.
GROUPS = ("analytic", "published")


def select_cases(names: Sequence[str] | None) -> list[Case]:
    """The cases named (ids or group names, in the registry's order); all when None."""
    if not names:
        return list(CASES.values())
    unknown = [n for n in names if n not in CASES and n not in GROUPS]
    if unknown:
        raise UsageError(
            f"--cases: unknown case {unknown[0]!r}; expected one of {', '.join(CASES)} "
            f"or a group ({', '.join(GROUPS)})"
        )
    wanted = set(names)
    return [c for c in CASES.values() if c.id in wanted or c.group in wanted]


def run_suite(
    cases: Sequence[Case],
    settings: Settings = Settings(),
    progress: Callable[[str], None] | None = None,
) -> list[CaseResult]:
    """Run ``cases`` in order (``progress(id)`` before each)."""
    results = []
    for case in cases:
        if progress is not None:
            progress(case.id)
        results.append(case.run(settings))
    return results
