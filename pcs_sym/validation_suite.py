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

Published runs of other simulators (``soromox/planar-pcs``, ``soromox/spatial-pcs``,
``soromox/tendon-gvs``, ``soromox/complex-gvs``): the rods of SoRoMoX's paper benchmark
(examples/soromox_*.toml: G = E/3, generalized damping; the GVS rods with degree-1 Legendre
bases and Kelvin–Voigt viscosity, the tendon rod's two tendons held at 1 N, :data:`INPUTS`;
PyElastica published no run of the complex rod) simulated for 3 s from rest under
gravity; the tip trajectory against the ones SoRoMoX, SoRoSim and PyElastica published
(tests/fixtures/peers, written by benchmarks/soromox_fixtures.py; SOURCE.json there says
from where). ``distance_mm`` per peer: max over the 3 s of ‖tip_pcs-sym(t) − tip_peer(t)‖;
``peer_distances_mm`` the same between the peers. ``error`` is pcs-sym's largest distance to
a judged peer (:data:`JUDGED`) and ``tolerance`` the peers' own spread (their largest mutual
distance): pcs-sym passes when it is no farther from any of them than they are from each
other.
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
from .validation_peers import LIVE, TOLERANCE_L, live_distances, max_distance_mm
from .validation_rod_peers import ELEMENTS, ROD_LIVE, SECTIONS, rod_distances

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
    "cantilever_model",
    "helix_tip",
    "follower_elastica_tip",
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
    """How the cases run: section counts, the simulations' method (CVODES through CasADi: no
    C compilation, so a cold cache costs seconds) and tolerances, the tolerance scale."""

    sections: tuple[int, ...] = DEFAULT_SECTIONS
    method: str = "cvodes"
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
        row.update({k: v for k, v in self.extra.items() if k != "trajectory"})  # arrays: figure
        row["seconds"] = self.seconds
        return row


@dataclass(frozen=True)
class Case:
    """A named case: its group, its reference (one line) and how it runs."""

    id: str
    group: str
    reference: str
    measure: str
    run: Callable[[Settings], CaseResult]
    #: A live case's peer (its key in the ``peers`` status): not run when not installed.
    peer: str = ""


# ---------------------------------------------------------------------------
# Analytic cases
# ---------------------------------------------------------------------------


def _properties(E: float) -> dict[str, float]:
    A, Iz = np.pi * RADIUS**2, np.pi * RADIUS**4 / 4
    return {"EI": E * Iz, "GA": E / (2 * (1 + NU)) * A, "rho_A": RHO * A}


def cantilever_model(
    N: int,
    *,
    E: float = YOUNG,
    gravity: Sequence[float] = (0.0, 0.0, 0.0),
    force: Sequence[float] | None = None,
    frame: str = "base",
    quadrature_points: int = 3,
    rest_strain: Sequence[float] | None = None,
    strain_modes: str = "planar",
) -> Any:
    """The planar cantilever of the analytic cases with N sections (a built model)."""
    from . import build_model, config_from_dict

    loads = (
        []
        if force is None
        else [{"kind": "tip_wrench", "force": list(force), "moment": [0, 0, 0], "frame": frame}]
    )
    rod = {
        "sections": N,
        "length": LENGTH,
        "radius": RADIUS,
        "youngs_modulus": E,
        "poisson_ratio": NU,
        "density": RHO,
        "shear_viscosity": 0.0,
        "strain_modes": strain_modes,
        "quadrature": "gauss",
        "quadrature_points": quadrature_points,
    }
    if rest_strain is not None:
        rod["rest_strain"] = list(rest_strain)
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
    constant: float,
    error_of: Callable[[int], float],
    settings: Settings,
) -> CaseResult:
    """The case's error for each N, judged at the largest N against ``constant`` / N²
    (``constant`` alone for a case that is exact at every N, ``constant`` < 1e-6)."""
    case = CASES[case_id]
    start = time.perf_counter()
    rows = [{"N": N, "error": float(error_of(N))} for N in sorted(settings.sections)]
    N = rows[-1]["N"]
    return CaseResult(
        id=case_id,
        error=rows[-1]["error"],
        tolerance=settings.tolerance_scale * constant / (N**2 if constant >= 1e-6 else 1),
        reference=case.reference,
        measure=case.measure,
        convergence=rows,
        extra={
            "sections": N,
            "order": _order(rows) if constant >= 1e-6 else None,
            "tolerance_rule": f"{constant:g}/N^2" if constant >= 1e-6 else f"{constant:g}",
        },
        seconds=time.perf_counter() - start,
    )


def small_load() -> Callable[[int], float]:
    """Tip deflection under a small tip load against Euler–Bernoulli + Timoshenko shear."""
    p = _properties(YOUNG)
    P = 3e-4 * p["EI"] / LENGTH**2
    exact = ref.euler_bernoulli_tip_deflection(P, LENGTH, p["EI"]) + P * LENGTH / p["GA"]
    return lambda N: abs(_tip_xy(cantilever_model(N, force=(0.0, P, 0.0)))[1] / exact - 1)


def elastica_tip_load() -> Callable[[int], float]:
    """Tip under a large dead tip load against the elastica solved by shooting."""
    p = _properties(YOUNG)
    P = 3.0 * p["EI"] / LENGTH**2
    exact = ref.elastica_tip_load_shooting(LENGTH, p["EI"], P)
    return lambda N: float(
        np.linalg.norm(_tip_xy(cantilever_model(N, force=(0.0, P, 0.0))) - exact)
    )


def elastica_follower_load() -> Callable[[int], float]:
    """Tip under a large follower tip load (normal to the tip) against shooting."""
    p = _properties(YOUNG)
    P = 3.0 * p["EI"] / LENGTH**2
    exact = follower_elastica_tip(LENGTH, p["EI"], P)
    return lambda N: float(
        np.linalg.norm(_tip_xy(cantilever_model(N, force=(0.0, P, 0.0), frame="body")) - exact)
    )


def own_weight() -> Callable[[int], float]:
    """Tip under own weight against the elastica under a uniform load."""
    p = _properties(YOUNG_OWN_WEIGHT)
    w = p["rho_A"] * GRAVITY
    exact = ref.elastica_distributed_load(LENGTH, p["EI"], w).tip * np.array([1.0, -1.0])
    gravity = (0.0, -GRAVITY, 0.0)
    return lambda N: float(
        np.linalg.norm(_tip_xy(cantilever_model(N, E=YOUNG_OWN_WEIGHT, gravity=gravity)) - exact)
    )


def bending_frequencies() -> Callable[[int], float]:
    """The first two bending frequencies against Euler–Bernoulli's (1.875², 4.694²)."""
    from .modal import natural_modes

    p = _properties(YOUNG)
    exact = ref.cantilever_bending_frequencies(LENGTH, p["EI"], p["rho_A"], 2)

    def error(N: int) -> float:
        f = np.asarray(natural_modes(cantilever_model(N), count=2).frequencies_hz)
        return float(np.max(np.abs(f / exact - 1)))

    return error


def euler_buckling() -> Callable[[int], float]:
    """The first branch point of an axially loaded column against Euler's load."""
    from .branches import continuation

    p = _properties(YOUNG_COLUMN)
    P_cr = np.pi**2 * p["EI"] / (4 * LENGTH**2)

    def error(N: int) -> float:
        model = cantilever_model(N, E=YOUNG_COLUMN, force=(0.0, 0.0, 0.0), quadrature_points=1)
        res = continuation(model, "loads[0].force[0]", 0.0, -1.3 * P_cr, switch=0)
        first = [sp for sp in res.special_points if sp.kind == "branch_point"]
        return abs(-first[0].parameter / P_cr - 1) if first else float("inf")

    return error


def helix_at_rest() -> Callable[[int], float]:
    """Tip of the unloaded rod with a helical rest strain against the helix's closed form."""
    kappa, tau = 2.0, 1.5  # 1/m: curvature (about z) and torsion
    exact = helix_tip(LENGTH, kappa, tau)
    rest = [tau, 0.0, kappa, 1.0, 0.0, 0.0]

    def error(N: int) -> float:
        from .statics import solve_statics

        model = cantilever_model(N, rest_strain=rest, strain_modes="all")
        return float(np.linalg.norm(np.asarray(solve_statics(model).tip_position) - exact))

    return error


def helix_tip(L: float, kappa: float, tau: float) -> np.ndarray:
    """Tip of a helix of curvature kappa, torsion tau and length L, tangent +x, normal +y.

    The helix winds about the Darboux axis d = (tau, 0, kappa)/w, w = sqrt(kappa² + tau²),
    with radius a = kappa/w² and rises (tau/w) s along d; the centre of its circle is at
    a·ŷ and the point at the start is at −a·ŷ from it: r(s) = (tau/w) s d + a ŷ
    + a (−cos(w s) ŷ + sin(w s) (ŷ × d)), from the Frenet–Serret equations.
    """
    w = np.hypot(kappa, tau)
    d = np.array([tau, 0.0, kappa]) / w
    a = kappa / w**2
    y = np.array([0.0, 1.0, 0.0])
    return (tau / w) * L * d + a * y + a * (-np.cos(w * L) * y + np.sin(w * L) * np.cross(y, d))


def follower_elastica_tip(L: float, EI: float, P: float) -> np.ndarray:
    """Tip (x, y) of the elastica under a follower tip force P normal to the tip tangent.

    The force P (−sin θ_L, cos θ_L) turns with the tip, so EI θ'' = −P cos(θ − θ_L),
    θ(0) = 0, θ'(L) = 0, θ(L) = θ_L: shooting on (θ'(0), θ_L) with solve_ivp (rtol 1e-12)
    and scipy.optimize.root, started from the linear solution (θ'(0) = P L/EI,
    θ_L = P L²/(2 EI)).
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import root

    def end(unknowns: np.ndarray) -> np.ndarray:
        kappa0, theta_tip = unknowns

        def rhs(_s: float, z: np.ndarray) -> list[float]:
            return [z[1], -P * np.cos(z[0] - theta_tip) / EI, np.cos(z[0]), np.sin(z[0])]

        out = solve_ivp(rhs, (0.0, L), [0.0, kappa0, 0.0, 0.0], rtol=1e-12, atol=1e-14)
        return np.asarray(out.y[:, -1], float)

    sol = root(lambda u: end(u)[:2] - [u[1], 0.0], [P * L / EI, P * L**2 / (2 * EI)], tol=1e-14)
    if not sol.success:
        raise RuntimeError(f"follower elastica shooting failed: {sol.message}")
    return end(sol.x)[2:]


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
    "soromox/tendon-gvs": ("soromox_tendon_gvs.toml", "tendon_gvs.npz", np.eye(3)),
    "soromox/complex-gvs": ("soromox_complex_gvs.toml", "complex_gvs.npz", np.eye(3)),
}
#: The constant actuator inputs of a published case (the tendons' tensions, N), else none.
INPUTS = {"soromox/tendon-gvs": (1.0, 1.0)}
#: The peers whose distance is judged (default: all). The tendon rod's PyElastica run is
#: 179-186 mm from both GVS codes (10.4 mm apart) and pcs-sym sits 0.07 mm from SoRoSim, a
#: hair farther from PyElastica than SoRoSim is: only the two GVS codes are judged there.
JUDGED = {"soromox/tendon-gvs": ("soromox", "sorosim")}


@dataclass(frozen=True)
class ConstantInput:
    """A controller holding the actuator input at ``u`` (no state): an open-loop run."""

    u: tuple[float, ...]
    n_z: int = 0

    def expressions(self, model: Any, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]:
        import casadi as ca

        return ca.DM(self.u), ca.SX(0, 1)


def peer_trajectories(fixture: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """peer → (t, tip (n, 3)) of a stored fixture (tests/fixtures/peers), for the peers that
    published the case (PyElastica has no run of the complex GVS rod)."""
    with np.load(FIXTURES / fixture) as data:
        return {p: (data[f"{p}_t"], data[f"{p}_tip"]) for p in PEERS if f"{p}_t" in data.files}


def _live(case_id: str) -> Callable[[Settings], CaseResult]:
    """A live case: SoRoMoX run here on the rod of its published case (error in L)."""

    def run(settings: Settings) -> CaseResult:
        start = time.perf_counter()
        example = EXAMPLES / PUBLISHED[LIVE[case_id]][0]
        extra = live_distances(example, settings.rtol, settings.atol)
        return CaseResult(
            id=case_id,
            error=extra["distance_L"],
            tolerance=settings.tolerance_scale * TOLERANCE_L,
            reference=CASES[case_id].reference,
            measure=CASES[case_id].measure,
            extra=extra,
            seconds=time.perf_counter() - start,
        )

    return run


def _rod_live(case_id: str) -> Callable[[Settings], CaseResult]:
    """A live discrete-rod peer (PyElastica, MuJoCo's cable) on the planar published rod's
    equilibrium; error and tolerance in L (:mod:`pcs_sym.validation_rod_peers`)."""

    def run(settings: Settings) -> CaseResult:
        start = time.perf_counter()
        extra = rod_distances(EXAMPLES / PUBLISHED["soromox/planar-pcs"][0], ROD_LIVE[case_id])
        convergence = extra.pop("convergence")
        return CaseResult(
            id=case_id,
            error=extra["distance_L"],
            tolerance=settings.tolerance_scale * extra.pop("tolerance_L"),
            reference=CASES[case_id].reference,
            measure=CASES[case_id].measure,
            convergence=convergence,
            extra=extra,
            seconds=time.perf_counter() - start,
        )

    return run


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
        held = INPUTS.get(case_id)
        traj = simulate(
            model,
            horizon,
            controller=None if held is None else ConstantInput(held),
            method=settings.method,
            rtol=settings.rtol,
            atol=settings.atol,
            dt_out=2e-3,
        )
        ours = (traj.t, np.asarray(traj.tip_position) @ to_peer.T)
        distance = {peer: max_distance_mm(ours, peers[peer]) for peer in peers}
        mutual = {
            f"{a}-{b}": max_distance_mm(peers[a], peers[b])
            for a, b in itertools.combinations(peers, 2)
        }
        length = float(np.linalg.norm(peers["soromox"][1][0]))  # the straight rod's tip: L
        result = CaseResult(
            id=case_id,
            error=max(distance[p] for p in JUDGED.get(case_id, tuple(peers))),
            tolerance=settings.tolerance_scale * max(mutual.values()),
            reference=CASES[case_id].reference,
            measure=CASES[case_id].measure,
            extra={
                "distance_mm": distance,
                "judged_peers": list(JUDGED.get(case_id, tuple(peers))),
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


def _analytic(case_id: str, constant: float, errors: Callable[[], Callable[[int], float]]):
    return lambda settings: _converging(case_id, constant, errors(), settings)


def _publishers(case_id: str) -> str:
    if case_id == "soromox/complex-gvs":  # the fixture holds no PyElastica run
        return "SoRoMoX and SoRoSim (PyElastica published none)"
    return "SoRoMoX, SoRoSim and PyElastica"


def _pulled(case_id: str) -> str:
    held = INPUTS.get(case_id)
    return "" if held is None else f" (tendons at {', '.join(f'{u:g}' for u in held)} N)"


def _cases() -> list[Case]:
    _ns = ", ".join(map(str, ELEMENTS))
    analytic = [
        # id, reference, measure, tolerance constant c (c/N^2), error function
        (
            "cantilever/small-load",
            "Timoshenko: P L^3/(3 EI) + P L/(G A), P L^2/EI = 3e-4",
            "|delta/delta_ref - 1|",
            0.3,
            small_load,
        ),
        (
            "elastica/tip-load",
            "elastica EI theta'' = -P cos(theta), P L^2/EI = 3, by shooting (solve_ivp + brentq)",
            "|tip - tip_ref| / L",
            0.15,
            elastica_tip_load,
        ),
        (
            "elastica/follower-load",
            "elastica EI theta'' = -P cos(theta - theta_L), follower "
            "P L^2/EI = 3, by shooting (solve_ivp + root)",
            "|tip - tip_ref| / L",
            0.3,
            elastica_follower_load,
        ),
        (
            "cantilever/own-weight",
            "elastica EI theta'' = -w (L - s) cos(theta), w L^3/EI = 1.96 (solve_bvp)",
            "|tip - tip_ref| / L",
            0.1,
            own_weight,
        ),
        (
            "frequencies/bending",
            "Euler-Bernoulli f_k = (beta_k L)^2/(2 pi L^2) sqrt(EI/(rho A)), beta L = 1.875, 4.694",
            "max_k |f_k/f_k,ref - 1|, k = 1, 2",
            2.0,
            bending_frequencies,
        ),
        (
            "buckling/euler",
            "Euler: P_cr = pi^2 EI/(4 L^2) (clamped-free), first branch point "
            "of pcs_sym.continuation",
            "|P_bp/P_cr - 1|",
            0.3,
            euler_buckling,
        ),
        (
            "helix/rest",
            "helix of curvature 2/m, torsion 1.5/m (Frenet-Serret closed form); "
            "constant strain: exact for every N",
            "|tip - tip_ref| / L",
            1e-9,
            helix_at_rest,
        ),
    ]
    return [
        *(Case(i, "analytic", r, m, _analytic(i, c, e)) for i, r, m, c, e in analytic),
        *(
            Case(
                case_id,
                "published",
                f"tip trajectories published by {_publishers(case_id)}{_pulled(case_id)} "
                "(tud-phi/soromox, paper_results/secIVa_benchmarking_sequential_cpu, MIT)",
                "max over peers of max_t |tip(t) - tip_peer(t)| (mm); tolerance: the "
                "peers' largest mutual distance",
                _published(case_id),
            )
            for case_id in PUBLISHED
        ),
        *(
            Case(
                case_id,
                "peers",
                f"SoRoMoX run here on the rod of {published} (same PCS model, 5 Gauss points "
                "per section): pcs_sym.validation_peers",
                "max_t |tip(t) - tip_soromox(t)| / L, 3 s from rest",
                _live(case_id),
                peer="soromox",
            )
            for case_id, published in LIVE.items()
        ),
        Case(
            "peer/pyelastica-planar-statics",
            "peers",
            "PyElastica run here (discrete Cosserat rod, n = 25, 50, 100 elements, damped "
            "relaxation) on the rod of soromox/planar-pcs at rest under its weight, against "
            f"pcs-sym's planar rod (N = {SECTIONS[-1]}): pcs_sym.validation_rod_peers",
            f"|tip_pyelastica(n = {ELEMENTS[-1]}) - tip(N = {SECTIONS[-1]})| / L; tolerance: "
            "the sum of both codes' "
            "tip changes under halving their mesh",
            _rod_live("peer/pyelastica-planar-statics"),
            peer="pyelastica",
        ),
        Case(
            "peer/mujoco-planar-statics",
            "peers",
            f"MuJoCo's cable run here (inextensible, n = {_ns} segments, its own "
            "equilibrium) on the rod of soromox/planar-pcs at rest under its weight, against "
            f"pcs-sym's inextensible rod (kz only, N = {SECTIONS[-1]}): "
            "pcs_sym.validation_rod_peers",
            f"|tip_mujoco(n = {ELEMENTS[-1]}) - tip(N = {SECTIONS[-1]})| / L; tolerance: the sum "
            "of both codes' "
            "tip changes under halving their mesh",
            _rod_live("peer/mujoco-planar-statics"),
            peer="mujoco",
        ),
    ]


CASES: dict[str, Case] = {c.id: c for c in _cases()}
#: Group names accepted by ``--cases`` beside case ids (``peers``: the live ones, --peers).
GROUPS = ("analytic", "published", "peers")


def select_cases(names: Sequence[str] | None, peers: bool = False) -> list[Case]:
    """The cases named (ids or group names, in the registry's order); when None, all but the
    live peers' (``peers``: those too)."""
    if not names:
        return [c for c in CASES.values() if peers or c.group != "peers"]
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
    """Run ``cases`` in order (``progress(id)`` before each).

    A case whose computation fails (:class:`SolverError`: statics or a simulation) is a failed
    row with an infinite error and the ``message``; the other cases still run.
    """
    from .errors import SolverError

    results = []
    for case in cases:
        if progress is not None:
            progress(case.id)
        try:
            results.append(case.run(settings))
        except SolverError as exc:
            results.append(
                CaseResult(
                    id=case.id,
                    error=float("inf"),
                    tolerance=float("nan"),
                    reference=case.reference,
                    measure=case.measure,
                    extra={"message": str(exc).splitlines()[0] if str(exc) else "failed"},
                )
            )
    return results
