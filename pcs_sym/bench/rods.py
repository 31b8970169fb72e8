"""The rods of the ``simulate/…`` and ``rollouts/…`` bench cases (and of the tests of ``auto``).

- :func:`damped_rod`: the stiff one of issue 26, two planar 0.3 m sections, r = 3 cm,
  E = 1 MPa, μ = 5·10⁴ Pa·s, ρ = 1000 kg/m³, under gravity from rest (the paper's base
  rotation and gravity), no load: its fastest mode is real (ζ = 1) at |λ| ≈ 1.3·10⁵ s⁻¹;
  6 DoF, so also the rod of ``simulate/first-result`` and ``rollouts/threads``.
- the undamped PyElastica rod (``_peer_rod_model`` of :mod:`pcs_sym.bench.peers.pyelastica`):
  eigenvalues on the imaginary axis, non-stiff.
"""

from __future__ import annotations

from ..config import RobotConfig, config_from_dict
from ..functions import PCSModel, build_model

__all__ = ["DAMPED_HORIZON", "damped_rod_config", "damped_rod"]

#: Seconds simulated on the damped rod.
DAMPED_HORIZON = 3.0


def damped_rod_config() -> RobotConfig:
    """The damped 6-DoF rod (module docstring)."""
    return config_from_dict(
        {
            "name": "damped_rod",
            "rod": {
                "sections": 2,
                "length": 0.6,
                "radius": 0.03,
                "youngs_modulus": 1e6,
                "shear_viscosity": 5e4,
                "density": 1000.0,
                "strain_modes": "planar",
            },
            "loads": [],
            "actuators": [],
        }
    )


def damped_rod() -> PCSModel:
    """:func:`damped_rod_config` built."""
    return build_model(damped_rod_config())
