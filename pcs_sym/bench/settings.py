"""The sizes of every benchmark case (:class:`BenchSettings`) and the PyElastica rod."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["RTOL", "ATOL", "PEER_RTOL", "PEER_ATOL", "CASE_GROUPS", "PeerRod", "BenchSettings"]

#: The paper's tolerances, used by the simulations of the benchmarks unless a case says …
RTOL, ATOL = 1e-7, 1e-9
#: … as ``peer/pyelastica-dynamics`` does: its pcs-sym run as a user runs it, at rtol 1e-3,
#: atol 1e-5. The 4-section rod's time-stepping error there (4e-7 L against the same rod at
#: rtol 1e-10) is 10⁴ times below its sections' error against the 8-section reference
#: (9e-3 L), itself below PyElastica's (5e-2 L).
PEER_RTOL, PEER_ATOL = 1e-3, 1e-5
#: The case groups, in the order :func:`pcs_sym.bench.run_benchmarks` runs them.
CASE_GROUPS = (
    "realtime",
    "scaling",
    "pyelastica",
    "mujoco",
    "dcm",
    "mpc",
    "mpc24",
    "simulate",
    "rollouts",
)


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
    reference_sections: int = 16
    mujoco_target_error_L: float = 3e-3
    mujoco_pcs_ladder: tuple[int, ...] = (4, 5, 6, 8, 10, 12, 14)
    mujoco_ladder: tuple[int, ...] = (5, 7, 10, 14, 20, 28, 40, 56, 80)
    mujoco_pcs_rtols: tuple[float, ...] = (1e-1, 1e-2, 1e-3, 1e-5, 1e-7)
    mpc_time: float = 5.0
    repeats: int = 3
    rollouts_runs: int = 256
    rollouts_horizon: float = 1.0
    cases: tuple[str, ...] = CASE_GROUPS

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
            reference_sections=8,
            mujoco_target_error_L=1e-2,
            mujoco_pcs_ladder=(2, 3, 4, 5, 6),
            mujoco_ladder=(5, 7, 10, 14, 20, 28, 40),
            mpc_time=1.0,
            repeats=2,
            dcm_steps=5,
            dcm_pcs_horizon=0.2,
            dcm_grid_steps=0,
        )
