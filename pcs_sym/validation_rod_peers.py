"""Live discrete-rod peers of ``pcs-sym validate --peers``: PyElastica and MuJoCo's cable.

Neither is a PCS model, so neither can match pcs-sym to round-off: PyElastica is a
discretized Cosserat rod (n straight elements, strains at the elements and curvatures at the
interior nodes, explicit position Verlet), MuJoCo's ``elasticity.cable`` a chain of rigid
segments with bending and twisting springs (inextensible, unshearable). Each case puts pcs-sym
and the peer on the planar rod of SoRoMoX's benchmark (examples/soromox_planar_pcs.toml: the
same E, G, ρ, r, L), turned into the adapters' frame (clamped along +x, gravity −y: the same
physics rotated), at rest under its own weight (w L³/EI = 9.4, the tip droops by 0.69 L).
Equilibria only: the rod's generalized damping does not change them, and an undamped
3 s release costs pcs-sym minutes at N = 16 (its stretch and shear modes are stiff).

- ``peer/pyelastica-planar-statics``: PyElastica relaxed for :data:`RELAX_S` with its
  analytical linear damper (constant 2ω₁) at n = :data:`ELEMENTS`, via the benchmark's
  adapter (:mod:`pcs_sym.bench.peers.pyelastica`), against pcs-sym's planar rod
  (κ_z, σ_x, σ_y) at N = :data:`SECTIONS`; both against Reissner's rod with the same EA, GA;
- ``peer/mujoco-planar-statics``: MuJoCo's equilibrium (its own generalized forces, scipy
  ``hybr``; :mod:`pcs_sym.bench.peers.mujoco_cable`) against pcs-sym's inextensible,
  unshearable rod (κ_z only: the cable's continuum); both against the elastica.

``error`` = ‖tip_peer(n_max) − tip_pcs(N_max)‖ / L. ``tolerance`` = the sum of each code's last
change under halving its mesh, ‖tip(n_max) − tip(n_max/2)‖ / L: when a code converges at first
order or faster that change bounds its remaining discretization error (Richardson), so two
converging codes on the same continuum are no farther apart than the two changes together.
``convergence`` lists the peer's distance, for each n, to pcs-sym's Richardson-extrapolated tip
(4 tip(16) − tip(8)) / 3 (PCS converges at second order: the analytic cases), so it falls
with n until the peer's own error is reached; ``continuum_distance_L`` puts each code's tips
against the continuum solution (:func:`pcs_sym.references.reissner_cantilever`), which
neither code computed.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import tomllib
from typing import Any

import numpy as np

__all__ = ["ROD_LIVE", "ELEMENTS", "SECTIONS", "RELAX_S", "rod_peer_status", "rod_distances"]

#: Live case id → the peer it runs.
ROD_LIVE = {
    "peer/pyelastica-planar-statics": "pyelastica",
    "peer/mujoco-planar-statics": "mujoco",
}
#: The peers' element counts and pcs-sym's section counts (the largest of each is judged).
ELEMENTS, SECTIONS = (25, 50, 100), (8, 16)
#: PyElastica's relaxation time (s): the tip moves < 1e-8 L between 2 s and 4 s.
RELAX_S = 2.5


def _import(peer: str) -> Any:
    if peer == "pyelastica":
        from .bench.peers.pyelastica import _import_pyelastica

        return _import_pyelastica()
    from .bench.peers.mujoco_cable import _import_mujoco

    return _import_mujoco()


def rod_peer_status() -> dict[str, str]:
    """peer → its installed version, or ``"not installed"`` (its import failing; MuJoCo ≥ 4
    has no cable plugin: "not installed" too)."""
    status = {}
    for peer, dist in (("pyelastica", "pyelastica"), ("mujoco", "mujoco")):
        try:
            _import(peer)
        except ImportError:
            status[peer] = "not installed"
        else:
            status[peer] = importlib.metadata.version(dist)
    return status


def _peer_rod(data: dict[str, Any]) -> Any:
    """The adapters' :class:`~pcs_sym.bench.settings.PeerRod` with the TOML rod's values
    (ν from G: E/(2G) − 1), unloaded but for gravity."""
    from .bench.settings import PeerRod

    rod = data["rod"]
    E, G = float(rod["youngs_modulus"]), float(rod["shear_modulus"])
    return PeerRod(
        length=float(sum(rod["section_lengths"])),
        radius=float(rod["radius"]),
        density=float(rod["density"]),
        youngs_modulus=E,
        poisson_ratio=E / (2 * G) - 1,
        tip_force=0.0,
        gravity=float(np.linalg.norm(data["environment"]["gravity"])),
    )


def _pcs_tip(data: dict[str, Any], sections: int, modes: Any) -> np.ndarray:
    """pcs-sym's equilibrium tip of the TOML rod with ``sections`` equal sections, clamped
    along +x under gravity −y (the adapters' frame)."""
    from . import build_model, config_from_dict
    from .errors import SolverError
    from .statics import solve_statics

    rod = {k: v for k, v in data["rod"].items() if k != "section_lengths"}
    length = float(sum(data["rod"]["section_lengths"]))
    g = float(np.linalg.norm(data["environment"]["gravity"]))
    cfg = {
        **data,
        "rod": {**rod, "sections": sections, "length": length, "strain_modes": modes},
        "base": {"rotation": np.eye(3).tolist(), "position": [0.0, 0.0, 0.0]},
        "environment": {**data["environment"], "gravity": [0.0, -g, 0.0]},
    }
    st = solve_statics(build_model(config_from_dict(cfg)))
    if not st.converged:
        raise SolverError(f"pcs-sym statics did not converge ({sections} sections)")
    return np.asarray(st.tip_position, float)


def _peer_tip(module: Any, peer: str, rod: Any, elements: int) -> tuple[np.ndarray, float]:
    """(equilibrium tip, residual) of the peer: PyElastica's tip speed at the end of the
    damped relaxation (m/s), MuJoCo's largest generalized-force residual."""
    from .errors import SolverError

    if peer == "pyelastica":
        from .bench.peers.pyelastica import _pyelastica_run

        omega1 = 1.8751**2 * np.sqrt(rod.EI / (rod.density * rod.area * rod.length**4))
        run = _pyelastica_run(module, rod, elements, RELAX_S, damping=2 * omega1)
        return np.asarray(run["final_tip"], float), run["final_tip_speed"]
    from .bench.peers.mujoco_cable import mujoco_statics

    st = mujoco_statics(module, rod, elements)
    if not st["success"]:
        raise SolverError(f"MuJoCo's equilibrium not found ({elements} elements)")
    return np.asarray(st["tip"], float), st["residual_max"]


def rod_distances(example: Any, peer: str) -> dict[str, Any]:
    """The live comparison of ``peer`` ("pyelastica" or "mujoco") with pcs-sym on the rod of
    the TOML file ``example``; distances in L (see the module docstring)."""
    from .bench.peers.pyelastica import elastica_cantilever

    with open(example, "rb") as fh:
        data = tomllib.load(fh)
    module, rod = _import(peer), _peer_rod(data)
    L = rod.length
    modes = "planar" if peer == "pyelastica" else ["kz"]
    ours = {N: _pcs_tip(data, N, modes) for N in SECTIONS}
    theirs = {n: _peer_tip(module, peer, rod, n) for n in ELEMENTS}
    EA, GA = rod.youngs_modulus * rod.area, rod.shear_modulus * rod.area
    stiff = {"EA": EA, "GA": GA} if peer == "pyelastica" else {}
    continuum = elastica_cantilever(L, rod.EI, 0.0, rod.weight_per_length, **stiff)
    best, half = ours[SECTIONS[-1]], ours[SECTIONS[-2]]
    peer_best, peer_half = theirs[ELEMENTS[-1]][0], theirs[ELEMENTS[-2]][0]

    extrapolated = (4 * best - half) / 3

    def dist(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm(a[:2] - b[:2]) / L)

    convergence = [{"N": n, "error": dist(tip, extrapolated)} for n, (tip, _) in theirs.items()]
    return {
        "distance_L": dist(peer_best, best),
        "tolerance_L": dist(peer_best, peer_half) + dist(best, half),
        "convergence": convergence,
        "order": float(np.log2(convergence[-2]["error"] / convergence[-1]["error"])),
        "elements": list(ELEMENTS),
        "pcs_sections": list(SECTIONS),
        "pcs_strain_modes": "planar (kz, ex, ey)" if peer == "pyelastica" else "kz",
        "continuum": "Reissner (same EA, GA)" if peer == "pyelastica" else "elastica",
        "continuum_distance_L": {
            "pcs_sym": {str(N): dist(tip, continuum) for N, tip in ours.items()}
            | {"extrapolated": dist(extrapolated, continuum)},
            peer: {str(n): dist(tip, continuum) for n, (tip, _) in theirs.items()},
        },
        "peer_residual": theirs[ELEMENTS[-1]][1],
        "inextensible_gap_L": dist(
            elastica_cantilever(L, rod.EI, 0.0, rod.weight_per_length),
            elastica_cantilever(L, rod.EI, 0.0, rod.weight_per_length, EA=EA, GA=GA),
        ),
        "peer_version": importlib.metadata.version(peer),
    }
