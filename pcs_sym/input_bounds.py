"""The inputs' bounds (u_min, u_max) from the config's ``[[actuators]]``: inverse statics,
the workspace sampler and the OCP's input box all read them here."""

from __future__ import annotations

import numpy as np

from .config_motors import input_widths
from .functions import PCSModel

__all__ = ["input_bounds"]


def input_bounds(model: PCSModel) -> tuple[np.ndarray, np.ndarray]:
    """(u_min, u_max), one entry per input, from the config's ``[[actuators]]`` min/max.

    A generalized actuator contributes n inputs with its bounds, a motor on a spherical
    joint 3; cables default to [0, inf), the others to (-inf, inf).

    Examples
    --------
    >>> import pcs_sym
    >>> cable = {"kind": "cable", "offset": [0, 0.05, 0], "max": 50.0}
    >>> cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}, actuators=[cable])
    >>> input_bounds(pcs_sym.build_model(cfg))
    (array([0.]), array([50.]))
    """
    lo: list[float] = []
    hi: list[float] = []
    for act, count in zip(model.config.actuators, input_widths(model.config, model.n), strict=True):
        low, high = act.bounds
        lo.extend([low] * count)
        hi.extend([high] * count)
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
