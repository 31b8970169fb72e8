"""Shared small models (built once per session: symbolic builds take seconds)."""

import numpy as np
import pytest

import pcs_sym

IDENTITY_BASE = {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "position": [0, 0, 0]}


def small_config(**overrides):
    """A 3-section rod, unequal sections, all six modes, gravity and a tip load."""
    data = {
        "rod": {
            "section_lengths": [0.2, 0.15, 0.25],
            "strain_modes": "all",
            "quadrature_points": 4,
        },
    }
    data.update(overrides)
    return pcs_sym.config_from_dict(data)


@pytest.fixture(scope="session")
def arm():
    """The paper's arm (4 sections, 24 DoF, Gauss 5)."""
    return pcs_sym.build_model(pcs_sym.octopus_arm())


@pytest.fixture(scope="session")
def rod3():
    return pcs_sym.build_model(small_config())


@pytest.fixture(scope="session")
def planar2():
    cfg = pcs_sym.octopus_arm(rod={"sections": 2, "length": 0.4, "strain_modes": "planar"})
    return pcs_sym.build_model(cfg)


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(20261213)
