"""A rest shape no rod can take: rest curvature or twist tighter than the cross section.

A section's rest strain ξ* bends the rod with radius of curvature 1/κ*, κ* = ‖(κ*_y, κ*_z)‖;
when κ* r > 1 (r half the section's mean width, :func:`pcs_sym.model.mean_width`) the centre
of curvature lies inside the cross section and the inner fibres would have negative length,
the surface strain r κ* that :func:`pcs_sym.statics.validity_warnings` bounds by 1 (100 %).
The same bound holds for the rest twist r |κ*_x|, and the rest stretch ε*_x must be positive.
The model still computes (the strain deviations q are measured from ξ*), so this is a warning,
not an error: a rest curvature of 1e12 1/m is almost always a unit slip.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["MAX_REST_SURFACE_STRAIN", "rest_shape_warnings"]

#: r·κ* above this (1 = 100 % surface strain) is a rest shape that folds through itself.
MAX_REST_SURFACE_STRAIN = 1.0


def rest_shape_warnings(model: Any) -> list[str]:
    """One warning per kind of impossible rest strain (empty list: a possible rest shape)."""
    from .model import mean_width, rod_config_of, section_at

    mdl = model.model
    bend, twist, stretch = [], [], []
    joints = {jt.section for jt in mdl.joints}  # a joint's rest value is no rest shape
    for i in range(len(mdl.lengths)):
        if i in joints:
            continue
        xi = np.asarray(mdl.section_rest(i), dtype=float)
        cfg = rod_config_of(model.config, mdl, i)  # a tree of rods: the section's own rod
        r = 0.5 * mean_width(section_at(cfg, float(mdl.starts[i] + 0.5 * mdl.lengths[i])))
        bend.append((r * float(np.hypot(xi[1], xi[2])), i, float(np.hypot(xi[1], xi[2])), r))
        twist.append((r * abs(float(xi[0])), i, abs(float(xi[0])), r))
        stretch.append((float(xi[3]), i))
    out = []
    for name, worst in (("curvature", max(bend, key=_first)), ("twist", max(twist, key=_first))):
        strain, i, kappa, r = worst
        if strain > MAX_REST_SURFACE_STRAIN:
            out.append(
                f"rod.rest_strain: rest {name} {kappa:.3g} 1/m of section {i} with a "
                f"cross-section radius of {r:.3g} m is a surface strain of {strain:.3g}, above "
                f"{MAX_REST_SURFACE_STRAIN:g} (100 %): the rest shape folds through itself "
                "(check the units: 1/m)"
            )
    low, i = min(stretch, key=_first)
    if low <= 0.0:
        out.append(
            f"rod.rest_strain: rest stretch {low:.3g} of section {i} is not positive (the rest "
            "shape turns back on itself)"
        )
    return out


def _first(entry: tuple[Any, ...]) -> Any:
    return entry[0]
