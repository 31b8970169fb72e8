"""statics' validity warnings measure the material strain with the local section.

The surface strain of a bending curvature κ about z is (half-height along y)·κ: a section's
own size, not the base circle's radius (references: the sections' dimensions given here).
"""

import numpy as np

import pcs_sym
from pcs_sym.statics import validity_warnings


def planar(rod):
    cfg = pcs_sym.octopus_arm(rod={"strain_modes": "planar", **rod}, loads=[], actuators=[])
    return pcs_sym.build_model(cfg)


def test_rectangle_uses_its_half_height():
    """3 × 1 cm: the surface strain of kz is 5 mm · κ (the config's radius, 0.1 m, is unused)."""
    m = planar({"sections": 1, "cross_section": "rectangle", "width": 0.03, "height": 0.01})
    assert validity_warnings(m, np.array([150.0, 0.0, 0.0])) == []  # 0.75
    (warning,) = validity_warnings(m, np.array([250.0, 0.0, 0.0]))  # 1.25
    assert warning.startswith("material strain 1.25 (kz of section 0)")


def test_taper_uses_the_sections_own_radius():
    """r = 0.1 → 0.01 m over 0.8 m, two sections: the tip section's largest radius is 0.055 m."""
    m = planar({"sections": 2, "radius": [0.1, 0.01]})
    assert validity_warnings(m, np.array([0.0, 0.0, 0.0, 15.0, 0.0, 0.0])) == []  # 0.825
    (warning,) = validity_warnings(m, np.array([0.0, 0.0, 0.0, 20.0, 0.0, 0.0]))  # 1.1
    assert warning.startswith("material strain 1.1 (kz of section 1)")


def test_the_cached_strain_map_is_the_models_strains():
    """The check's affine map of the section strains (built once per model) gives
    ``model.strains(q)`` at random q of a 3-D, 3-section rod with a Legendre basis (1e-12),
    and a model's later calls reuse it: a stretch of −1.5 (ex of section 2) is reported."""
    basis = {"kind": "legendre", "degree": 1}
    cfg = pcs_sym.octopus_arm(rod={"sections": 3, "strain_basis": basis}, loads=[], actuators=[])
    m = pcs_sym.build_model(cfg)
    from pcs_sym.statics import _material_map

    rest, cols, _, _ = _material_map(m)
    for q in np.random.default_rng(2).standard_normal((3, m.n)):
        np.testing.assert_allclose(rest + cols @ q, m.strains(q), rtol=0, atol=1e-12)
    q = np.zeros(m.n)
    q[m.basis.index(2, "ex", 0)] = -1.5  # ε_x − 1 = −1.5: the axial stretch is negative
    (warning,) = validity_warnings(m, q)
    assert "the axial stretch is not positive" in warning and "section 2" in warning
    assert "material_map" in m._cache
