"""The rod's surface as a tube mesh swept along the backbone g(X).

Rings of the cross-section outline are placed at abscissae X sampled finely inside
every section (``per_section`` intervals, plus the actuator ends and load points), each
ring in the body y–z plane of g_W(X) = g_r g(X): vertex = p_W(X) + R_W(X) (0, y, z).
Consecutive rings are joined by two triangles per outline edge. Fields for colouring and
export are given per ring (the value at a section boundary is that of the section it
ends, as in :mod:`pcs_sym.algorithms.kinematics`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import STRAIN_NAMES
from ..model import XI0, rod_config_of
from .adapter import world_poses_function
from .tendons import guide_abscissae

__all__ = ["TubeMesh", "Tube", "section_outline", "FIELDS", "sample_abscissae"]

#: Fields a tube can be coloured by (strain components are deviations ξ − ξ0;
#: internal_force / internal_moment: ‖f‖, ‖m‖ of the constitutive stress resultant).
FIELDS = ("section", "curvature", "speed", "internal_force", "internal_moment", *STRAIN_NAMES)


def section_outline(rod: Any, X: float, count: int, config: Any = None) -> np.ndarray:
    """The cross-section outline at abscissa X: ``count`` points (y, z) in the body frame.

    The outer contour of the section at X (circle, tube, rectangle, ellipse; tapered), from
    :func:`pcs_sym.model.section_at` when ``config`` is given, resampled to ``count`` points
    equally spaced in the polar angle about body x (counter-clockwise, first on body +y), so
    rings of different shapes and sizes connect point to point. Without ``config``: the
    circle of radius ``rod.radius``.
    """
    theta = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    if config is None:
        r = float(rod.radius)
        return np.column_stack([r * np.cos(theta), r * np.sin(theta)])
    from ..model import section_at

    outer = np.asarray(section_at(config, X).outline(512)[0], dtype=float)
    angle = np.unwrap(np.arctan2(outer[:, 1], outer[:, 0]))
    if angle[-1] < angle[0]:  # make it counter-clockwise
        outer, angle = outer[::-1], angle[::-1]
    radius = np.hypot(outer[:, 0], outer[:, 1])
    a = np.mod(angle - angle[0], 2 * np.pi) + angle[0]
    order = np.argsort(a)
    a, radius = a[order], radius[order]
    r_theta = np.interp(theta, a, radius, period=2 * np.pi)  # star-shaped about the centre
    return np.column_stack([r_theta * np.cos(theta), r_theta * np.sin(theta)])


def sample_abscissae(model: Any, per_section: int) -> np.ndarray:
    """Ascending X: ``per_section`` equal intervals in each section, actuator ends, loads."""
    rod = model.config.rod
    lengths = np.asarray(rod.section_lengths, dtype=float)
    starts = np.cumsum(lengths) - lengths
    X = [
        s + ell * np.linspace(0.0, 1.0, per_section + 1)
        for s, ell in zip(starts, lengths, strict=True)
    ]
    extra = [
        a.until
        for a in model.config.actuators
        if a.kind not in ("generalized", "joint") and a.rod == "rod"
    ]
    extra += guide_abscissae(model)
    extra += [ld.at for ld in model.config.loads if ld.rod == "rod"]
    X_all = np.concatenate([*X, np.asarray(extra, dtype=float)])
    X_all = np.unique(np.round(X_all, 15))
    # merge points closer than a round-off of the length (a load exactly at a grid point)
    keep = np.concatenate([[True], np.diff(X_all) > 1e-12 * rod.length])
    return X_all[keep]


def _section_index(X: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    ends = np.cumsum(lengths)
    idx = np.searchsorted(ends, X - 1e-12 * ends[-1], side="left")
    return np.minimum(idx, len(lengths) - 1)


@dataclass
class TubeMesh:
    """One configuration's tube: rings (P of them, K points each) and triangles.

    ``points`` (P·K × 3, world), ``triangles`` (2K(P−1) × 3 vertex indices), ``X`` (P,),
    ``section`` (P,), ``p_W`` (P × 3, the centreline), ``R_W`` (P × 3 × 3), ``v_W``
    (P × 3, centreline velocity), ``fields`` (name → (P,) or (P, k) arrays), ``q`` (the
    configuration).
    """

    points: np.ndarray
    triangles: np.ndarray
    X: np.ndarray
    section: np.ndarray
    p_W: np.ndarray
    R_W: np.ndarray
    v_W: np.ndarray
    ring_size: int
    #: the configuration (n,) the mesh was built at
    q: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)

    def face_values(self, name: str) -> np.ndarray:
        """Per-triangle value of a ring field: that of the ring ending the segment."""
        ring = np.asarray(self.fields[name])
        seg = ring[1:]  # the segment (k, k+1) lies in the section of ring k+1
        return np.repeat(seg, 2 * self.ring_size, axis=0)


class Tube:
    """Builds :class:`TubeMesh` es of one model (the pose Function is formed once).

    Parameters
    ----------
    model : PCSModel
    per_section : int
        Intervals per section along X (rings = sections · per_section + 1 + extras).
    points_around : int
        Points of the cross-section outline.

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.render import Tube
    >>> m = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"}))
    >>> mesh = Tube(m, per_section=4, points_around=8).mesh(m.zeros())
    >>> mesh.points.shape, mesh.triangles.shape
    ((72, 3), (128, 3))
    """

    def __init__(
        self, model: Any, *, per_section: int = 16, points_around: int = 24, rod: int = 0
    ) -> None:
        if per_section < 1 or points_around < 3:
            raise ValueError("per_section >= 1 and points_around >= 3 expected")
        self.model = model
        self.points_around = points_around
        self.where: list[tuple[int, float]] | None = None
        if rod == 0:  # the [rod]
            self.X = sample_abscissae(model, per_section)
            lengths = np.asarray(model.config.rod.section_lengths, dtype=float)
            self.section = _section_index(self.X, lengths)
            self.poses = world_poses_function(model, self.X)
            rod_cfg, view = model.config.rod, model.config
        else:  # a rod body of a tree (docs/bodies.md): its own sections, from its start
            part = model.model.rods[rod]
            view = rod_config_of(model.config, model.model, part.first)
            rod_cfg = view.rod
            lengths = np.asarray(rod_cfg.section_lengths, dtype=float)
            starts = np.cumsum(lengths) - lengths
            grid = [
                st + ell * np.linspace(0.0, 1.0, per_section + 1)
                for st, ell in zip(starts, lengths, strict=True)
            ]
            self.X = np.unique(np.round(np.concatenate(grid), 15))
            idx = _section_index(self.X, lengths)
            self.section = idx + part.first
            self.where = [
                (int(i) + part.first, float(x - starts[i]))
                for i, x in zip(idx, self.X, strict=True)
            ]
            self.poses = world_poses_function(model, self.X, where=self.where)
        self.outlines = [section_outline(rod_cfg, x, points_around, view) for x in self.X]
        P, K = len(self.X), points_around
        k = np.arange(K)
        tris = []
        for i in range(P - 1):
            a, b = i * K + k, i * K + (k + 1) % K
            c, d = a + K, b + K
            tris.append(np.column_stack([a, b, d]))
            tris.append(np.column_stack([a, d, c]))
        self.triangles = np.vstack(tris).astype(np.int64)

    def mesh(self, q: Any, dq: Any = None) -> TubeMesh:
        """The tube at configuration q (rates q̇ for the velocity fields; default 0)."""
        model = self.model
        q = np.asarray(q, dtype=float).reshape(model.n)
        dq = np.zeros(model.n) if dq is None else np.asarray(dq, dtype=float).reshape(model.n)
        g, p, v = self.poses(q, dq)
        P = len(self.X)
        G = np.asarray(g).reshape(4, P, 4).transpose(1, 0, 2)  # P × 4 × 4
        R_W = G[:, :3, :3]
        p_W = np.asarray(p).T
        v_W = np.asarray(v).T
        rings = [
            p_W[i] + outline[:, 0:1] * R_W[i, :, 1] + outline[:, 1:2] * R_W[i, :, 2]
            for i, outline in enumerate(self.outlines)
        ]
        where = self.where
        xi = model.strain_at(q, self.X, where)  # rings × 6: ξ(X) from the strain basis
        dxi = model.strain_at(dq, self.X, where) - model.strain_at(model.zeros(), self.X, where)
        dev = xi - XI0
        fields: dict[str, np.ndarray] = {
            "section": self.section.astype(float) + 1.0,
            "curvature": np.linalg.norm(xi[:, 0:3], axis=1),
            "speed": np.linalg.norm(v_W, axis=1),
            "strain": dev,
            "velocity": v_W,
            "internal_wrench": _constitutive_wrench(model, dev, dxi, self.section),
        }
        fields["internal_moment"] = np.linalg.norm(fields["internal_wrench"][:, 0:3], axis=1)
        fields["internal_force"] = np.linalg.norm(fields["internal_wrench"][:, 3:6], axis=1)
        for j, name in enumerate(STRAIN_NAMES):
            fields[name] = dev[:, j]
        return TubeMesh(
            points=np.vstack(rings),
            triangles=self.triangles,
            X=self.X,
            section=self.section,
            p_W=p_W,
            R_W=R_W,
            v_W=v_W,
            ring_size=self.points_around,
            fields=fields,
            q=q,
        )


def _constitutive_wrench(
    model: Any, dev: np.ndarray, rate: np.ndarray, section: np.ndarray
) -> np.ndarray:
    """Λ_i = Σ (ξ_i − ξ0) + Υ ξ̇_i (body frame, (m, f)): the elastic and viscous stress
    resultant of each section's constitutive law (docs/math.md, cross-section matrices;
    on a tree of rods, each rod's own at its sections' first points)."""
    if not model.model.is_tree:
        Sigma = np.asarray(model.matrices["stiffness"])
        Upsilon = np.asarray(model.matrices["viscosity"])
        return dev @ Sigma.T + rate @ Upsilon.T
    mdl = model.model
    first = [int(mdl.section_points(int(i))[0]) for i in section]
    Sig, Ups = mdl.stiffness[first], mdl.viscosity[first]
    return np.einsum("pij,pj->pi", Sig, dev) + np.einsum("pij,pj->pi", Ups, rate)
