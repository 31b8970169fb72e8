"""Stability of static equilibria (`pcs_sym.stability`) against Greenhill's column.

A clamped-free column standing upright under its own weight q = ρ A g per length buckles at
q L³ / EI = 7.837 (Greenhill 1881; Timoshenko & Gere, Theory of Elastic Stability, § 2.10):
below that length its straight equilibrium is stable, above it unstable.
"""

import numpy as np
import pytest

import pcs_sym
from pcs_sym.stability import equilibrium_stability

#: The rod's axis (body x) along world +z, against gravity.
UPRIGHT = {"rotation": [[0, 0, -1], [0, 1, 0], [1, 0, 0]], "position": [0, 0, 0]}
E, RADIUS, RHO, G = 1.1e5, 0.01, 2000.0, 9.81


def greenhill_length():
    """L_c = (7.837 EI / (ρ A g))^(1/3), m."""
    inertia, area = np.pi * RADIUS**4 / 4, np.pi * RADIUS**2
    return (7.837 * E * inertia / (RHO * area * G)) ** (1 / 3)


@pytest.mark.parametrize(("fraction", "stable"), [(0.95, True), (1.05, False)])
def test_upright_column_buckles_at_greenhills_length(fraction, stable):
    """4 planar sections: the straight equilibrium is stable at 0.95 L_c, unstable at 1.05 L_c."""
    cfg = pcs_sym.octopus_arm(
        rod={
            "sections": 4,
            "length": fraction * greenhill_length(),
            "radius": RADIUS,
            "youngs_modulus": E,
            "density": RHO,
            "strain_modes": "planar",
        },
        base=UPRIGHT,
        loads=[],
        actuators=[],
        environment={"gravity": [0.0, 0.0, -G]},
    )
    model = pcs_sym.build_model(cfg)
    st = pcs_sym.solve_statics(model)
    assert st.converged
    assert np.max(np.abs(st.tip_position[:2])) <= 1e-12  # straight: only compressed
    res = equilibrium_stability(model, st.q)
    assert res.stable is stable
    assert (res.min_eigenvalue > 0) is stable
