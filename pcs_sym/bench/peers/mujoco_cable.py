"""Case 3b: the benchmark's rod in MuJoCo's cable plugin (an optional peer).

MuJoCo's ``mujoco.elasticity.cable`` plugin is a discrete Cosserat rod in quaternion
coordinates: rigid segments joined by ball joints, bending and twisting springs between
neighbours, no stretch and no shear. The rod of :class:`~pcs_sym.bench.settings.PeerRod`
(the PyElastica case's) is built with ``pyelastica_elements`` segments, clamped with the
half-segment offset of MuJoCo's documentation (the first joint half a segment out of the
wall), loaded by gravity and a dead tip force along −y (a site actuator expressed in a
world-fixed site's frame), and compared with pcs-sym's inextensible, unshearable model
(strain mode ``kz`` only):

- statics: MuJoCo's own generalized forces at rest, ``qfrc_passive + qfrc_actuator −
  qfrc_bias = 0``, solved for the joint rotations with scipy's ``hybr``; pcs-sym's Newton
  solve; both tips against the elastica (:func:`pcs_sym.references.reissner_cantilever`
  with EA = GA = ∞);
- dynamics: both undamped from the straight rod at rest for ``rod_horizon``; MuJoCo with
  its semi-implicit Euler at half its stability limit 2/ω_max (ω_max from the
  linearization at rest), the whole run in one ``mujoco.rollout`` call; pcs-sym with
  ``simulate``'s default method at the paper's tolerances; each code refined until its tip
  error against a Richardson-extrapolated pcs-sym reference meets a target, and timed there
  (:mod:`pcs_sym.bench.peers.mujoco_ladder`).

MuJoCo missing (or a version without the cable plugin) gives "skipped" cases; a failure
of a run or of the comparison is an "error" case.
"""

from __future__ import annotations

import importlib
import time
from typing import Any

import numpy as np

from ..common import case, failed, first_line, say, skipped
from ..settings import BenchSettings, PeerRod
from .mujoco_ladder import equal_accuracy_dynamics
from .pyelastica import _distribution_version, _peer_rod_model, elastica_cantilever

__all__ = ["mujoco_cases", "mujoco_cable_model", "mujoco_statics", "mujoco_dynamics"]

DYNAMICS_ID, STATICS_ID = "peer/mujoco-dynamics", "peer/mujoco-statics"


def _import_mujoco() -> Any:
    mj = importlib.import_module("mujoco")
    try:  # the plugin was removed in MuJoCo 4 (superseded by 1-D flexcomp)
        mj.MjModel.from_xml_string(
            '<mujoco><extension><plugin plugin="mujoco.elasticity.cable"/></extension></mujoco>'
        )
    except ValueError as exc:
        raise ImportError(f"MuJoCo {mj.__version__} has no cable plugin ({exc})") from None
    importlib.import_module("mujoco.rollout")
    return mj


def mujoco_cable_model(mj: Any, rod: PeerRod, elements: int, dt: float = 1e-4) -> tuple[Any, float]:
    """The clamped cable: a ``MjModel`` and its segment length h = L / (elements + ½).

    Segment k (k = 1…elements) spans [(k − ½) h, (k + ½) h] with mass ρ A h (a cylinder of
    the rod's radius); the clamped body B_first spans [−½ h, ½ h]; the ``tip`` site is at
    x = L. Elasticity: the plugin's ``bend`` = E and ``twist`` = G (Pa) on the cylinder's
    section. Contacts are off; ``ctrl[0]`` is the tip force (N) along −y in the world.
    """
    h = rod.length / (elements + 0.5)
    mass = rod.density * rod.area * h
    xml = f"""
<mujoco model="pcs_sym_peer_rod">
  <extension><plugin plugin="mujoco.elasticity.cable"/></extension>
  <option gravity="0 {-rod.gravity} 0" timestep="{dt}" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <site name="world_frame" pos="0 0 0"/>
    <composite prefix="rod" type="cable" curve="s" count="{elements + 2} 1 1"
               size="{rod.length + h / 2}" offset="{-h / 2} 0 0" initial="none">
      <plugin plugin="mujoco.elasticity.cable">
        <config key="twist" value="{rod.shear_modulus}"/>
        <config key="bend" value="{rod.youngs_modulus}"/>
        <config key="vmax" value="0"/>
      </plugin>
      <joint kind="main" damping="0" armature="0"/>
      <geom type="cylinder" size="{rod.radius}" mass="{mass}" contype="0" conaffinity="0"/>
    </composite>
  </worldbody>
  <actuator>
    <general name="tip_force" site="tip" refsite="world_frame" gear="0 -1 0 0 0 0"/>
  </actuator>
  <sensor><framepos name="tip_position" objtype="site" objname="tip"/></sensor>
</mujoco>
"""
    spec = mj.MjSpec.from_string(xml)
    spec.body("rodB_last").add_site(name="tip", pos=[h, 0.0, 0.0])
    return spec.compile(), h


def _generalized_force(mj: Any, model: Any, data: Any, q0: np.ndarray, force: float) -> Any:
    """δ ↦ qfrc_passive + qfrc_actuator − qfrc_bias at q0 ⊕ δ, at rest (MuJoCo's forces)."""

    def residual(delta: np.ndarray) -> np.ndarray:
        data.qpos[:] = q0
        mj.mj_integratePos(model, data.qpos, delta, 1.0)
        data.qvel[:] = 0.0
        data.ctrl[0] = force
        mj.mj_forward(model, data)
        return np.asarray(data.qfrc_passive + data.qfrc_actuator - data.qfrc_bias)

    return residual


def mujoco_statics(mj: Any, rod: PeerRod, elements: int) -> dict[str, Any]:
    """MuJoCo's equilibrium of the loaded cable: tip, residual and wall time."""
    from scipy.optimize import root

    model, _ = mujoco_cable_model(mj, rod, elements)
    data = mj.MjData(model)
    residual = _generalized_force(mj, model, data, data.qpos.copy(), rod.tip_force)
    start = time.perf_counter()
    sol = root(residual, np.zeros(model.nv), method="hybr", tol=1e-12)
    wall = time.perf_counter() - start
    r = residual(sol.x)
    return {
        "wall_s": wall,
        "success": bool(sol.success),
        "residual_max": float(np.max(np.abs(r))),
        "evaluations": int(sol.nfev),
        "tip": np.asarray(data.sensordata[:3]).copy(),
        "nv": int(model.nv),
    }


def _omega_max(mj: Any, model: Any) -> float:
    """Largest natural frequency (rad/s) of the unloaded cable linearized at rest."""
    data = mj.MjData(model)
    residual = _generalized_force(mj, model, data, data.qpos.copy(), 0.0)
    f0, eps = residual(np.zeros(model.nv)), 1e-7
    K = np.empty((model.nv, model.nv))
    for j in range(model.nv):
        e = np.zeros(model.nv)
        e[j] = eps
        K[:, j] = -(residual(e) - f0) / eps
    M = np.empty((model.nv, model.nv))
    try:  # MuJoCo ≥ 3.3: mj_fullM(m, d, dst); before: mj_fullM(m, dst, d.qM)
        mj.mj_fullM(model, data, M)
    except TypeError:
        mj.mj_fullM(model, M, data.qM)
    lam = np.linalg.eigvals(np.linalg.solve(M, 0.5 * (K + K.T)))
    return float(np.sqrt(np.max(np.abs(lam))))


def mujoco_dynamics(
    mj: Any, rod: PeerRod, elements: int, T: float, dt_factor: float = 1.0
) -> dict[str, Any]:
    """Undamped release from rest: the tip every step, wall time of the rollout.

    The step is ``dt_factor`` / ω_max (1: half the semi-implicit Euler limit 2/ω_max).
    """
    from mujoco import rollout

    model, _ = mujoco_cable_model(mj, rod, elements)
    omega = _omega_max(mj, model)
    steps = int(np.ceil(T * omega / dt_factor))
    dt = T / steps
    model.opt.timestep = dt
    data = mj.MjData(model)
    kind = mj.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mj.mj_stateSize(model, kind))
    mj.mj_getState(model, data, state, kind)
    ctrl = np.full((1, steps, model.nu), rod.tip_force)
    start = time.perf_counter()
    _, sensors = rollout.rollout(model, data, state[None, :], ctrl)
    wall = time.perf_counter() - start
    tip = np.vstack([np.array([[rod.length, 0.0, 0.0]]), sensors[0, :, :3]])
    return {
        "wall_s": wall,
        "t": dt * np.arange(steps + 1),
        "tip": tip,
        "dt": dt,
        "steps": steps,
        "omega_max": omega,
        "finite": bool(np.all(np.isfinite(tip))),
    }


def mujoco_cases(settings: BenchSettings, progress: bool = False) -> list[dict[str, Any]]:
    """``peer/mujoco-dynamics`` and ``peer/mujoco-statics`` (see the module docstring).

    Returns
    -------
    list of dict
        Both cases (seconds: pcs-sym; baseline: MuJoCo; ``tip_error_L`` = {"pcs_sym",
        "peer"}: each code's largest tip error against the same reference, over L);
        "skipped" cases without MuJoCo or its cable plugin; one "error" case when a run
        or the comparison fails.
    """
    try:
        mj = _import_mujoco()
    except ImportError as exc:
        why = f"MuJoCo with its cable plugin not installed (pip install 'pcs-sym[bench]'): {exc}"
        return [
            skipped("mujoco: dynamics", "MuJoCo cable", why, case_id=DYNAMICS_ID),
            skipped("mujoco: statics", "MuJoCo cable", why, case_id=STATICS_ID),
        ]
    try:
        return _mujoco_compare(mj, settings, progress)
    except Exception as exc:  # installed but the comparison failed: an error, not a skip
        reason = f"MuJoCo comparison failed ({first_line(exc)})"
        return [failed("mujoco: dynamics", "MuJoCo cable", reason, case_id=DYNAMICS_ID)]


def _mujoco_compare(mj: Any, settings: BenchSettings, progress: bool) -> list[dict[str, Any]]:
    from ...statics import solve_statics

    rod, L, T = settings.rod, settings.rod.length, settings.rod_horizon
    n_el, N, points = (
        settings.pyelastica_elements,
        settings.rod_sections,
        settings.rod_quadrature_points,
    )
    describe = {
        "mujoco_version": _distribution_version("mujoco"),
        "mujoco_elements": n_el,
        "pcs_sections": N,
        "pcs_strain_modes": "kz (inextensible, unshearable)",
    }
    say(progress, "mujoco: statics against the elastica")
    ref = elastica_cantilever(L, rod.EI, rod.tip_force, rod.weight_per_length)
    model = _peer_rod_model(rod, N, points, modes=("kz",))
    start = time.perf_counter()
    st = solve_statics(model)
    static_s = time.perf_counter() - start
    mst = mujoco_statics(mj, rod, n_el)
    tip_pcs, tip_mj = np.asarray(st.tip_position)[:2], mst["tip"][:2]
    statics = case(
        "mujoco: statics",
        static_s,
        "MuJoCo cable (its equilibrium, scipy hybr)",
        mst["wall_s"],
        case_id=STATICS_ID,
        tip_error_L={
            "pcs_sym": float(np.linalg.norm(tip_pcs - ref) / L),
            "peer": float(np.linalg.norm(tip_mj - ref) / L),
        },
        tip_error_reference="elastica (EA = GA = ∞)",
        elastica_tip=ref.tolist(),
        pcs_tip=tip_pcs.tolist(),
        mujoco_tip=tip_mj.tolist(),
        pcs_converged=st.converged,
        mujoco_success=mst["success"],
        mujoco_residual_max=mst["residual_max"],
        mujoco_force_evaluations=mst["evaluations"],
        deflection_over_L=float(abs(ref[1]) / L),
        **describe,
    )

    say(progress, f"mujoco: {T:g} s of dynamics, both codes refined to equal accuracy")
    facts = equal_accuracy_dynamics(mj, settings, progress, mujoco_dynamics)
    errors = facts.pop("errors")
    seconds, baseline_s = facts.pop("seconds"), facts.pop("baseline_seconds")
    # the reference's recipe checked on statics against the elastica (a classical solution)
    half, full = (
        np.asarray(solve_statics(_peer_rod_model(rod, n, points, ("kz",))).tip_position)[:2]
        for n in facts["reference_sections"][1:]
    )
    tip_fine = full + (full - half) / 3.0
    dynamics = case(
        "mujoco: dynamics",
        seconds,
        "MuJoCo cable (semi-implicit Euler, one rollout)",
        baseline_s,
        case_id=DYNAMICS_ID,
        **facts,
        reference_statics_error_L=float(np.linalg.norm(tip_fine - ref) / L),
        mujoco_version=describe["mujoco_version"],
        pcs_strain_modes=describe["pcs_strain_modes"],
    )
    if errors:
        dynamics["error"] = "; ".join(errors)
    if not st.converged:
        statics["error"] = "pcs-sym statics did not converge"
    if not mst["success"]:
        statics["error"] = "MuJoCo equilibrium not found"
    return [dynamics, statics]
