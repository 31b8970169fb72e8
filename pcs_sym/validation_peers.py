"""Live peers of ``pcs-sym validate --peers``: SoRoMoX run here on the same PCS rod.

SoRoMoX (``tud-phi/soromox``, the PyPI package ``soromox``, JAX on CPU in double precision)
discretizes the rod as pcs-sym does: constant strain per section, the same generalized
coordinates (strain minus rest strain, in the order (κ_z, σ_x, σ_y) planar and
(κ, σ) spatial), ``M = ∫ Jᵀ 𝕄 J``, ``K = ℓ Σ``, ``D = ℓ diag(d)`` and gravity integrated by
Gauss–Legendre on each section. Each case builds both from the same example TOML
(examples/soromox_*_pcs.toml), runs 3 s from rest, and measures max_t ‖tip_pcs-sym(t) −
tip_SoRoMoX(t)‖ / L:

- ``distance_L`` (judged, ≤ 1e-8): the same model and quadrature, 5 Gauss points on both
  sides with the exact nodes and weights (:func:`pcs_sym.model.quadrature_rule` put into
  SoRoMoX's model), both integrators tight (CVODES rtol 1e-12; Dopri8 rtol 1e-10);
- ``quadrature_distance_L``: the same, with SoRoMoX's own nodes: its Newton iteration for
  the Legendre roots stops once the next update is below float32's epsilon (1.2e-7), so its
  5 nodes are off by 2.8e-8 and its weights sum to 1 + 5.2e-8; M and the weight move by ~6e-8
  relative, the tip by ~1e-7 L;
- ``defaults_distance_L``: each code's own defaults (SoRoMoX's nodes and its ``rollout_to``
  default, Tsit5 at a fixed 1e-4 s step; pcs-sym at the suite's CVODES tolerances).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import tomllib
from typing import Any

import numpy as np

__all__ = [
    "LIVE",
    "TOLERANCE_L",
    "peer_status",
    "soromox_tip",
    "pcs_tip",
    "live_distances",
    "max_distance_mm",
]

#: Live case id → the published case whose example rod it runs.
LIVE = {
    "peer/soromox-planar-live": "soromox/planar-pcs",
    "peer/soromox-spatial-live": "soromox/spatial-pcs",
}
#: The judged distance (same model and quadrature): the same equations, so round-off level.
TOLERANCE_L = 1e-8
HORIZON, DT_OUT, POINTS = 3.0, 2e-3, 5
#: The modules a live SoRoMoX run imports (a missing one: "not installed").
_MODULES = ("jax", "diffrax", "equinox", "soromox")


def peer_status() -> dict[str, str]:
    """peer → its installed version, or ``"not installed"`` (any of its imports failing)."""
    try:
        for name in _MODULES:
            importlib.import_module(name)
    except ImportError:
        return {"soromox": "not installed"}
    return {"soromox": importlib.metadata.version("soromox")}


def _quaternion_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w), scalar last as SoRoMoX takes it, of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(R).as_quat(), float)


def soromox_tip(
    data: dict[str, Any], *, exact_nodes: bool, tight: bool
) -> tuple[np.ndarray, np.ndarray]:
    """(t, tip (n, 3) in pcs-sym's world) of SoRoMoX on the rod of a config mapping ``data``.

    ``exact_nodes``: SoRoMoX's Gauss nodes and weights replaced by the exact 5-point rule;
    ``tight``: Dopri8 with rtol 1e-10, atol 1e-12 (else its default, Tsit5 at 1e-4 s).
    """
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    from diffrax import Dopri8, PIDController
    from soromox.systems import PCS, LinkSpec, PlanarPCS, SystemState
    from soromox.systems.pcs.structures import PCSStructure, PlanarPCSStructure

    from .model import quadrature_rule

    rod, R = data["rod"], np.asarray(data["base"]["rotation"], float)
    g, d = np.asarray(data["environment"]["gravity"], float), np.asarray(rod["damping"], float)
    planar = rod["strain_modes"] == "planar"
    rest, damp = ([0.0, 1.0, 0.0], d[2:5]) if planar else ([0, 0, 0, 1.0, 0, 0], d)
    links = [
        LinkSpec.circular(
            length=float(ell),
            radius=float(rod["radius"]),
            density=float(rod["density"]),
            reference_strain=rest,
            young_modulus=float(rod["youngs_modulus"]),
            shear_modulus=float(rod["shear_modulus"]),
            damping=jnp.diag(jnp.asarray(ell * damp)),
        )
        for ell in rod["section_lengths"]
    ]
    if planar:
        robot: Any = PlanarPCS.from_links(
            links,
            structure=PlanarPCSStructure(num_gauss_points=POINTS),
            gravity=jnp.asarray(g[:2]),
            base_pose=jnp.array([np.arctan2(R[1, 0], R[0, 0]), *data["base"]["position"][:2]]),
        )
    else:
        robot = PCS.from_links(
            links,
            structure=PCSStructure(num_gauss_points=POINTS),
            gravity=jnp.asarray(g),
            base_pose=jnp.array([*_quaternion_xyzw(R), *data["base"]["position"]]),
        )
    if exact_nodes:  # the same rule as pcs-sym's, with SoRoMoX's zero-weight end nodes
        x, w = quadrature_rule("gauss", POINTS)
        robot = eqx.tree_at(
            lambda m: (m.integration_points, m.integration_weights),
            robot,
            (jnp.asarray(np.r_[0.0, x, 1.0]), jnp.asarray(np.r_[0.0, w, 0.0])),
        )
    n = robot.num_strains if hasattr(robot, "num_strains") else 3 * len(links)
    options: dict[str, Any] = {"solver_dt": 1e-4}
    if tight:
        options |= {
            "solver": Dopri8(),
            "stepsize_controller": PIDController(rtol=1e-10, atol=1e-12),
            "max_steps": 10**7,
        }
    out = robot.rollout_to(
        initial_state=SystemState(t=0.0, y=jnp.zeros(2 * n)),
        t1=HORIZON,
        save_dt=DT_OUT,
        **options,
    )
    length = float(sum(rod["section_lengths"]))
    fk = jax.jit(jax.vmap(lambda q: robot.forward_kinematics(q, s=length)))
    pose = np.asarray(fk(jnp.asarray(np.asarray(out.y)[:, :n])))
    tip = np.column_stack([pose[:, 1:3], np.zeros(len(pose))]) if planar else pose[:, :3, 3]
    return np.asarray(out.t, float), tip


def pcs_tip(data: dict[str, Any], rtol: float, atol: float) -> tuple[np.ndarray, np.ndarray]:
    """(t, tip (n, 3)) of pcs-sym on the rod of ``data`` with 5 Gauss points, CVODES."""
    from . import build_model, config_from_dict
    from .errors import SolverError
    from .simulate import simulate

    rod = {**data["rod"], "quadrature": "gauss", "quadrature_points": POINTS}
    model = build_model(config_from_dict({**data, "rod": rod}))
    traj = simulate(model, HORIZON, method="cvodes", rtol=rtol, atol=atol, dt_out=DT_OUT)
    if not traj.success:
        raise SolverError(f"pcs-sym simulation failed: {traj.message}")
    return np.asarray(traj.t, float), np.asarray(traj.tip_position, float)


def max_distance_mm(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """max over a's samples (within b's span) of ‖tip_a(t) − tip_b(t)‖ in mm, b interpolated."""
    (ta, pa), (tb, pb) = a, b
    inside = (ta >= tb[0] - 1e-9) & (ta <= tb[-1] + 1e-9)
    pb_at = np.column_stack([np.interp(ta[inside], tb, pb[:, k]) for k in range(3)])
    return float(1e3 * np.max(np.linalg.norm(pa[inside] - pb_at, axis=1)))


def _distance_L(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    return max_distance_mm(a, b) * 1e-3


def live_distances(example: Any, rtol: float, atol: float) -> dict[str, Any]:
    """The live comparison on the rod of the TOML file ``example``: max_t ‖Δtip‖ / L with the
    same model and quadrature (``distance_L``, the judged one), with SoRoMoX's own Gauss nodes
    (``quadrature_distance_L``) and with each code's defaults (``defaults_distance_L``;
    pcs-sym at ``rtol``/``atol``), the horizon and SoRoMoX's version."""
    with open(example, "rb") as fh:
        data = tomllib.load(fh)
    length = float(sum(data["rod"]["section_lengths"]))
    ours = pcs_tip(data, 1e-12, 1e-14)
    same = _distance_L(ours, soromox_tip(data, exact_nodes=True, tight=True)) / length
    nodes = _distance_L(ours, soromox_tip(data, exact_nodes=False, tight=True)) / length
    own = pcs_tip(data, rtol, atol)
    defaults = _distance_L(own, soromox_tip(data, exact_nodes=False, tight=False)) / length
    return {
        "distance_L": same,
        "quadrature_distance_L": nodes,
        "defaults_distance_L": defaults,
        "horizon_s": HORIZON,
        "peer_version": peer_status()["soromox"],
    }
