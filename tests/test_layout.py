"""q's layout belongs to the strain basis (issue 24): references, controllers' targets and
reports ask it; the quadrature follows the basis (issue 29: degree 7 gave a singular M)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.polynomial import legendre

import pcs_sym
from pcs_sym.bases import KINDS, REGISTRY, StrainBasis, strain_basis
from pcs_sym.model import resolve
from pcs_sym.paper import Experiment, reference_for

ROOT = Path(__file__).resolve().parents[1]
PD_GRAVITY = Experiment("cli", "pd-gravity", "position", True, 0.0, 4.0, 5.5,
                        compensate_gravity=True)  # fmt: skip


def test_every_registered_basis_is_one_class_with_its_layout() -> None:
    assert KINDS == tuple(REGISTRY) and "chebyshev" in KINDS
    for kind, cls in REGISTRY.items():
        assert issubclass(cls, StrainBasis) and cls.kind == kind
    b = strain_basis("chebyshev", 3)
    assert b.index(2, 1) == 2 * 4 + 1 and b.names(["kz", "ey"])[5] == "ey.1"
    np.testing.assert_allclose(b.values(np.linspace(0, 1, 7)) @ b.constant(0.5), 0.5)
    # ∫₀¹ T_k(2s − 1) ds = (1 + (−1)^k) / (2 (1 − k²)) for k ≠ 1, 0 for k = 1
    expected = [1.0, 0.0, -1.0 / 3.0, 0.0]
    np.testing.assert_allclose(b.means, expected, atol=1e-15)


def test_index_follows_the_mode_major_order_of_the_names() -> None:
    model = pcs_sym.build_model(
        pcs_sym.octopus_arm(
            rod={
                "sections": 2,
                "strain_modes": "planar",
                "strain_basis": {"kind": "legendre", "degree": 2},
            },
        )  # fmt: skip
    )
    layout = model.basis
    for i in range(2):
        for mode in ("kz", "ex", "ey"):
            for k in range(3):
                assert layout.names[layout.index(i, mode, k)] == f"s{i + 1}.{mode}.{k}"
    assert layout.columns("ey") == [6, 15]
    assert layout.coordinate_modes[layout.index(1, "ex", 2)] == "ex"
    with pytest.raises(ValueError, match="ky"):
        layout.index(0, "ky")
    # ξ(X) (the renderer's colours) and the section means, against numpy.polynomial
    q = np.random.default_rng(3).normal(size=model.n)
    X = np.array([0.05, 0.3, 0.55, 0.75])
    xi = model.strain_at(q, X)
    for x, row in zip(X, xi, strict=True):
        i, s = (0, x / 0.4) if x <= 0.4 else (1, (x - 0.4) / 0.4)
        ey = legendre.legval(2 * s - 1, q[[layout.index(i, "ey", k) for k in range(3)]])
        assert abs(row[4] - ey) < 1e-12
    np.testing.assert_allclose(layout.section_means(q, "ey"), q[layout.columns("ey")], atol=1e-15)


def test_the_legendre_arm_default_setpoint_is_on_ey() -> None:
    """examples/legendre_octopus_arm.toml (6 modes, p = 2): ξ_y = 0.5 on each section."""
    cfg = pcs_sym.config_from_dict(
        {"actuators": [{"kind": "generalized"}]},
        base=pcs_sym.load_config(ROOT / "examples" / "legendre_octopus_arm.toml"),
    )
    model = pcs_sym.build_model(cfg)
    q_d = reference_for(PD_GRAVITY, model).q_d
    set_names = [name for name, v in zip(model.basis.names, q_d, strict=True) if v != 0.0]
    assert set_names == ["s1.ey.0", "s2.ey.0", "s3.ey.0", "s4.ey.0"]
    np.testing.assert_allclose(model.strain_at(q_d, np.linspace(0, 0.8, 17))[:, 4], 0.5)


def _pd_gravity_q_final(config: Path) -> np.ndarray:
    """q at the end of ``pcs-sym simulate --controller pd-gravity --time 3`` on ``config``."""
    run = subprocess.run(
        [sys.executable, "-m", "pcs_sym.cli", "simulate", "--json", "--controller",
         "pd-gravity", "--time", "3", "--config", str(config)],
        capture_output=True, text=True, check=False, cwd=ROOT,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    return np.asarray(json.loads(run.stdout)["q_final"])


def test_pd_gravity_regulates_q_ey0_of_a_linear_legendre_section(tmp_path: Path) -> None:
    """One planar Legendre p = 1 section: 3 s of ``pcs-sym simulate --controller pd-gravity``
    approach q_ey,0 = 0.5 and leave the other coordinates near 0 (main: q_ey,0 = 0.000,
    q_ex,0 = 0.444, q_ey,1 = 0.444: the setpoint landed on the wrong coordinates)."""
    toml = tmp_path / "linear.toml"
    toml.write_text(
        '[rod]\nsections = 1\nstrain_modes = "planar"\n'
        'strain_basis = { kind = "legendre", degree = 1 }\n'
    )
    layout = resolve(pcs_sym.load_config(toml)).basis
    ey0 = layout.index(0, "ey", 0)
    assert layout.names[ey0] == "s1.ey.0"
    q = _pd_gravity_q_final(toml)
    named = dict(zip(layout.names, q, strict=True))
    assert 0.35 < q[ey0] < 0.6 and np.abs(np.delete(q, ey0)).max() < 0.05, named


@pytest.mark.slow
def test_pd_gravity_regulates_the_ey_coordinates_of_the_legendre_arm() -> None:
    """``pcs-sym simulate --config examples/legendre_octopus_arm.toml --controller pd-gravity``
    (72 coordinates, p = 2): after 3 s each section's q_ey,0 is near its 0.5 target (measured
    0.489, 0.483, 0.471, 0.454 from base to tip) and every other coordinate stays below 0.05
    (measured ≤ 0.02); main put the setpoint on s1.ky.1, s1.ex.1, s1.ez.1, …"""
    config = ROOT / "examples" / "legendre_octopus_arm.toml"
    q = _pd_gravity_q_final(config)
    layout = resolve(pcs_sym.load_config(config)).basis  # the layout alone: no Functions
    ey0 = [layout.index(i, "ey", 0) for i in range(4)]
    assert [layout.names[j] for j in ey0] == ["s1.ey.0", "s2.ey.0", "s3.ey.0", "s4.ey.0"]
    named = dict(zip(layout.names, q, strict=True))
    assert np.all((q[ey0] > 0.42) & (q[ey0] < 0.55)), named
    assert np.abs(np.delete(q, ey0)).max() < 0.05, named


def test_degree_7_gets_the_quadrature_it_needs_and_modes_works(tmp_path: Path) -> None:
    """Legendre p = 7 needs p + 2 = 9 Gauss points; 5 made M singular (a modes traceback)."""
    basis = {"kind": "legendre", "degree": 7}
    cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar", "strain_basis": basis})
    assert cfg.rod.quadrature_points == 9
    toml = tmp_path / "degree7.toml"
    toml.write_text(
        'loads = []\n[rod]\nsections = 1\nstrain_modes = "planar"\n'
        'strain_basis = { kind = "legendre", degree = 7 }\n[environment]\ngravity = [0, 0, 0]\n'
    )
    run = subprocess.run(
        [sys.executable, "-m", "pcs_sym.cli", "modes", "--json", "--count", "3", "--config",
         str(toml)],
        capture_output=True, text=True, check=False, cwd=ROOT,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    freqs = json.loads(run.stdout)["frequencies_hz"]  # eigh(K, M) needs M positive definite
    assert len(freqs) == 3 and 0.0 < freqs[0] <= freqs[1] <= freqs[2]
    # Euler–Bernoulli cantilever, (1.8751² / 2π L²) √(EI / ρA): shear and rotary inertia
    # (r/L = 1/8, Timoshenko) lower it by a few per cent
    rod = cfg.rod
    EI, rhoA = rod.youngs_modulus * np.pi * rod.radius**4 / 4, rod.density * np.pi * rod.radius**2
    f_eb = 1.8751041**2 / (2 * np.pi * rod.length**2) * np.sqrt(EI / rhoA)
    assert 0.9 * f_eb < freqs[0] < f_eb, (freqs[0], f_eb)


def test_a_degree_beyond_the_quadrature_limit_is_a_config_error() -> None:
    from pcs_sym.errors import ConfigError

    with pytest.raises(ConfigError, match=r"rod\.strain_basis\.degree: expected at most 198"):
        pcs_sym.octopus_arm(rod={"strain_basis": {"kind": "monomial", "degree": 200}})
    explicit = pcs_sym.octopus_arm(
        rod={"quadrature_points": 12, "strain_basis": {"kind": "legendre", "degree": 3}}
    )
    assert explicit.rod.quadrature_points == 12  # more than p + 2 is kept
