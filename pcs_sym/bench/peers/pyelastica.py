"""Case 3: the same Cosserat rod in pcs-sym and in PyElastica (an optional peer).

A planar cantilever under its weight and a dead tip load, released from rest: wall time
and tip-trajectory difference of the two codes, then the static tip of each against the
elastica and Reissner references of :mod:`pcs_sym.references`. PyElastica missing gives
a "skipped" case; a failure of either run or of the comparison is an "error" case.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import time
from dataclasses import asdict
from typing import Any

import numpy as np

from ...config import config_from_dict
from ...functions import PCSModel, build_model
from ...references import reissner_cantilever
from ...simulate import closed_loop, simulate
from ..common import best_of, case, failed, first_line, say, skipped
from ..default_path import default_run
from ..settings import ATOL, PEER_ATOL, PEER_RTOL, RTOL, BenchSettings, PeerRod

__all__ = ["pyelastica_cases", "elastica_cantilever"]

DYNAMICS_ID, STATICS_ID = "peer/pyelastica-dynamics", "peer/pyelastica-statics"
#: Tolerances of the tight reference run (pcs-sym, ``reference_sections`` sections).
REFERENCE_RTOL, REFERENCE_ATOL = 1e-10, 1e-12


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
    """Tip (x, y) of the benchmark's cantilever: loads along −y, clamp at the origin.

    :func:`pcs_sym.references.reissner_cantilever` (the one elastica/Reissner solver of
    the code base) mirrored to loads along −y: P (N) at the tip, w (N/m) along the rod;
    the elastica with EA = GA = ∞ (the default), Reissner's extensible, shearable rod
    with finite EA and GA (N).

    Examples
    --------
    >>> tip = elastica_cantilever(1.0, 1.0, 1e-4, 0.0)
    >>> bool(abs(tip[1] + 1e-4 / 3) < 1e-8)
    True
    """
    tip = reissner_cantilever(L, EI, P=P, w=w, EA=EA, GA=GA, n=n, tol=tol).tip
    return np.array([tip[0], -tip[1]])


def _peer_rod_model(
    rod: PeerRod, sections: int, points: int, modes: tuple[str, ...] | str = "planar"
) -> PCSModel:
    """The benchmark rod in pcs-sym: ``modes`` "planar" (kz, ex, ey) or ("kz",) (inextensible)."""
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
                "strain_modes": modes if isinstance(modes, str) else list(modes),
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


def _tip_error(t: np.ndarray, tip: np.ndarray, ref_t: np.ndarray, ref_tip: np.ndarray) -> float:
    """Largest |tip(t) − reference(t)| (m) over the reference's grid (tips interpolated)."""
    on_grid = np.column_stack([np.interp(ref_t, t, tip[:, k]) for k in range(3)])
    return float(np.max(np.linalg.norm(on_grid - ref_tip, axis=1)))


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
    at a quarter of its axial CFL step, each timed as its best of ``repeats`` runs.
    Statics: pcs-sym's Newton solve; PyElastica relaxed
    with its analytical linear damper (constant 2ω₁) for ``relax_time``; both against the
    elastica, and again with twice the sections and twice the elements.

    Returns
    -------
    list of dict
        ``pyelastica: dynamics`` and ``pyelastica: statics`` (seconds: pcs-sym; baseline:
        PyElastica); one "skipped: PyElastica not installed" case when it is missing;
        one "error" case when a run or the comparison fails (another PyElastica API, a
        failed simulation or statics solve).
    """
    try:
        ea = _import_pyelastica()
    except ImportError:
        why = "PyElastica not installed (pip install 'pcs-sym[bench]')"
        return [
            skipped("pyelastica: dynamics", "PyElastica", why, case_id=DYNAMICS_ID),
            skipped("pyelastica: statics", "PyElastica", why, case_id=STATICS_ID),
        ]
    try:
        return _pyelastica_compare(ea, settings, progress)
    except Exception as exc:  # installed but the comparison failed: an error, not a skip
        reason = f"PyElastica comparison failed ({first_line(exc)})"
        return [failed("pyelastica: dynamics", "PyElastica", reason, case_id=DYNAMICS_ID)]


def _pyelastica_compare(ea: Any, settings: BenchSettings, progress: bool) -> list[dict[str, Any]]:
    """The two PyElastica cases (see :func:`pyelastica_cases`)."""
    from ...statics import solve_statics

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
    say(progress, "pyelastica: numba warm-up (not timed)")
    start = time.perf_counter()
    _pyelastica_run(ea, rod, 10, 1e-3)
    warmup = time.perf_counter() - start

    say(progress, f"pyelastica: {T:g} s of dynamics in both codes")
    start = time.perf_counter()
    model = _peer_rod_model(rod, settings.rod_sections, settings.rod_quadrature_points)
    build_s = time.perf_counter() - start
    loop = closed_loop(model)
    traj, path = default_run(loop, T, rtol=PEER_RTOL, atol=PEER_ATOL)
    # the compiled methods beside the default, at its tolerances (all built by default_run)
    others = {
        m: simulate(loop, T, method=m, rtol=PEER_RTOL, atol=PEER_ATOL, dt_out=1e-3)
        for m in ("adams", "bdf", "dopri5", "ros4")
    }
    vm = simulate(loop, T, method="cvodes", rtol=RTOL, atol=ATOL, dt_out=1e-3)
    bdf = simulate(loop, T, method="BDF", rtol=RTOL, atol=ATOL, dt_out=1e-3)
    loose = simulate(loop, T, method="cvodes", rtol=1e-4, atol=1e-6, dt_out=1e-3)
    pe = _pyelastica_run(ea, rod, settings.pyelastica_elements, T)
    # each code's best of ``repeats`` runs (as peer/mujoco-dynamics): a shared machine's noise
    method = path["pcs_default_method"]
    pcs_seconds = best_of(
        lambda: simulate(loop, T, method=method, rtol=PEER_RTOL, atol=PEER_ATOL).wall_time_s,
        settings.repeats,
        traj.wall_time_s,
    )
    pe_seconds = best_of(
        lambda: float(_pyelastica_run(ea, rod, settings.pyelastica_elements, T)["wall_s"]),
        settings.repeats,
        pe["wall_s"],
    )
    say(progress, f"pyelastica: the tight reference ({settings.reference_sections} sections)")
    reference_model = _peer_rod_model(
        rod, settings.reference_sections, settings.rod_quadrature_points
    )
    fine_loop = closed_loop(reference_model)
    tight = simulate(
        fine_loop, T, method="cvodes", rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL, dt_out=1e-3
    )
    tip_pe = np.column_stack([np.interp(traj.t, pe["t"], pe["tip"][:, k]) for k in range(3)])
    gap = np.linalg.norm(traj.tip_position - tip_pe, axis=1) / L
    swing = np.linalg.norm(traj.tip_position - traj.tip_position[0], axis=1) / L
    dynamics = case(
        "pyelastica: dynamics",
        pcs_seconds,
        "PyElastica",
        pe_seconds,
        case_id=DYNAMICS_ID,
        timing=f"each code's best of {settings.repeats} runs",
        pcs_first_timed_s=traj.wall_time_s,
        tip_error_L={
            "pcs_sym": _tip_error(traj.t, traj.tip_position, tight.t, tight.tip_position) / L,
            "peer": _tip_error(pe["t"], pe["tip"], tight.t, tight.tip_position) / L,
        },
        tip_error_reference=(
            f"pcs-sym, planar strains, {settings.reference_sections} sections, "
            f"CVODES rtol {REFERENCE_RTOL:g} atol {REFERENCE_ATOL:g}"
        ),
        reference_seconds=tight.wall_time_s,
        horizon_s=T,
        **path,
        pcs_success=traj.success,
        pcs_rhs_evaluations=traj.n_rhs,
        pcs_steps=traj.n_steps,
        pcs_rejected_steps=traj.extras.get("rejected_steps"),
        pcs_methods_seconds={m: t.wall_time_s for m, t in others.items()},
        pcs_methods_tip_error_L={
            m: _tip_error(t.t, t.tip_position, tight.t, tight.tip_position) / L
            for m, t in others.items()
        },
        pcs_build_s=build_s,
        pcs_cvodes_seconds=vm.wall_time_s,
        pcs_cvodes_vs_default_tip_over_L=float(
            np.max(np.linalg.norm(vm.tip_position - traj.tip_position, axis=1)) / L
        ),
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

    say(progress, "pyelastica: statics against the elastica")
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
    say(progress, "pyelastica: statics with twice the sections and twice the elements")
    fine_model = _peer_rod_model(rod, 2 * settings.rod_sections, settings.rod_quadrature_points)
    tip_pcs_2 = np.asarray(solve_statics(fine_model).tip_position)[:2]
    relax_2 = _pyelastica_run(
        ea, rod, 2 * settings.pyelastica_elements, settings.relax_time, damping=2 * omega1
    )
    tip_rel_2 = relax_2["final_tip"][:2]
    tip_reference = np.asarray(solve_statics(reference_model).tip_position)[:2]
    dynamics["reference_statics_error_L"] = float(np.linalg.norm(tip_reference - cosserat) / L)
    statics = case(
        "pyelastica: statics",
        static_s,
        "PyElastica (damped relaxation)",
        relax["wall_s"],
        case_id=STATICS_ID,
        tip_error_L={
            "pcs_sym": float(np.linalg.norm(tip_pcs - cosserat) / L),
            "peer": float(np.linalg.norm(tip_rel - cosserat) / L),
        },
        tip_error_reference="Reissner's extensible, shearable rod (the same EA, GA)",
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
    # pcs-sym's own runs failing is an error of the case, never a skip
    runs = (("cvodes", traj), ("BDF", bdf), ("loose", loose), ("reference", tight))
    bad = [label for label, t in runs if not t.success]
    if bad:
        dynamics["error"] = f"pcs-sym simulation failed ({', '.join(bad)}): {traj.message}"
    if not st.converged:
        statics["error"] = "pcs-sym statics did not converge"
    return [dynamics, statics]
