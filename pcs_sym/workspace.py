"""The workspace: where a point (the tip by default) can be held, sampled over the
actuators' box.

Inputs u are drawn from the box [u_min, u_max] by a scrambled Sobol sequence
(``scipy.stats.qmc``); each equilibrium is solved by :func:`pcs_sym.solve_statics`,
starting from the equilibrium of the nearest sample already solved (continuation in u),
so most samples need one or two Newton steps. On a closed chain the statics carries the
multipliers (docs/constraints.md); a sample is reachable when its statics converged and
every constraint holds to ``tol`` (m or rad); the others are reported with the reason.
The point drawn is any body point (:mod:`pcs_sym.body_point`): g_WP(q) at each equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import qmc

from .atomic import save_figure, save_npz
from .body_point import BodyPoint, body_point_pose
from .errors import UsageError
from .functions import PCSModel
from .input_bounds import input_bounds
from .statics import solve_statics
from .validate import vector

__all__ = ["WorkspaceResult", "sample_workspace", "plot_workspace"]


@dataclass
class WorkspaceResult:
    """Samples u (S, n_u), equilibria q (S, n), world tip points (S, 3), reachable (S,).

    ``converged``: the statics converged and every constraint holds (reachable);
    ``positions``: the world points of ``target`` (S, 3; the tip when None);
    ``violation``: the largest constraint violation of each solved sample (m or rad; 0
    without ``[[constraints]]``, NaN where statics failed); ``reasons``: "" where
    reachable, else why not.
    """

    u: np.ndarray
    q: np.ndarray
    tip_positions: np.ndarray
    converged: np.ndarray
    positions: np.ndarray | None = None
    violation: np.ndarray | None = None
    reasons: list[str] | None = None
    target: BodyPoint | None = None

    def __post_init__(self) -> None:
        if self.positions is None:
            self.positions = self.tip_positions
        if self.violation is None:
            self.violation = np.where(self.converged, 0.0, np.nan)
        if self.reasons is None:
            self.reasons = ["" if ok else "not solved" for ok in self.converged]

    @property
    def points(self) -> np.ndarray:
        """The world points of ``target`` (S, 3): the tip's without one."""
        assert self.positions is not None
        return self.positions

    def failures(self) -> list[dict[str, Any]]:
        """The samples not reachable: ``sample`` (index), ``u``, ``reason``."""
        assert self.reasons is not None
        return [
            {"sample": int(k), "u": self.u[k].tolist(), "reason": self.reasons[k]}
            for k in np.flatnonzero(~self.converged)
        ]

    @property
    def reachable_fraction(self) -> float:
        """Fraction of the sampled inputs whose equilibrium was found."""
        return float(np.mean(self.converged)) if self.converged.size else 0.0

    @property
    def planar(self) -> bool:
        """Whether the tip points lie in one plane (the smallest spread ≤ 1e-9 of the largest)."""
        pts = self.points[self.converged]
        if len(pts) < 3:
            return True
        s = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        return bool(s[-1] <= 1e-9 * max(s[0], 1e-300))

    def save(self, path: str | Path) -> Path:
        """Write the cloud as ``.npz`` (u, q, tip_positions, converged, positions,
        violation), atomically."""
        return save_npz(
            path,
            u=self.u,
            q=self.q,
            tip_positions=self.tip_positions,
            converged=self.converged,
            positions=self.points,
            violation=np.asarray(self.violation),
        )


def sample_workspace(
    model: PCSModel,
    samples: int = 256,
    *,
    seed: int = 0,
    progress: bool = False,
    bounds: tuple[Any, Any] | None = None,
    target: BodyPoint | None = None,
    tol: float = 1e-9,
) -> WorkspaceResult:
    """Equilibria of ``samples`` Sobol points of the actuator box.

    Parameters
    ----------
    model : PCSModel
        With actuators whose bounds are all finite (``min``/``max`` in ``[[actuators]]``).
    samples : int
        Number of inputs (a power of two keeps the Sobol points balanced).
    seed : int
        Seed of the scrambling.
    bounds : (u_min, u_max), optional
        The box to sample instead of the actuators' bounds (finite, inside them; used by
        :func:`pcs_sym.inverse_statics` for its warm starts when a bound is infinite).
    target : BodyPoint, optional
        The point whose world positions are recorded (:func:`pcs_sym.body_point.body_point`;
        default the ``[rod]``'s tip).
    tol : float
        The statics' Newton tolerance (:func:`pcs_sym.solve_statics`), and the largest
        constraint violation (m or rad) of a reachable sample.

    Returns
    -------
    WorkspaceResult

    Examples
    --------
    >>> import pcs_sym
    >>> from pcs_sym.workspace import sample_workspace
    >>> cable = {"kind": "cable", "offset": [0, 0.01, 0], "max": 2.0}
    >>> cfg = pcs_sym.octopus_arm(
    ...     rod={"sections": 1, "length": 0.4, "radius": 0.02, "strain_modes": "planar"},
    ...     environment={"gravity": [0, 0, 0]}, loads=[], actuators=[cable])
    >>> ws = sample_workspace(pcs_sym.build_model(cfg), samples=8)
    >>> ws.reachable_fraction, ws.planar
    (1.0, True)
    """
    if model.n_u == 0:
        raise UsageError("actuators: the workspace needs at least one actuator ([[actuators]])")
    if not (isinstance(samples, int) and samples >= 1):
        raise UsageError(f"--samples: expected a positive integer, got {samples!r}")
    lo, hi = input_bounds(model)
    if bounds is not None:
        lo = vector(bounds[0], model.n_u, "bounds[0]")
        hi = vector(bounds[1], model.n_u, "bounds[1]")
    unbounded = np.flatnonzero(~(np.isfinite(lo) & np.isfinite(hi)))
    if unbounded.size:
        raise UsageError(
            f"actuators: the workspace samples the input box; input {int(unbounded[0])} needs "
            "finite min and max"
        )
    unit = qmc.Sobol(d=model.n_u, scramble=True, seed=seed).random(samples)
    U = lo + unit * (hi - lo)
    Q = np.full((samples, model.n), np.nan)
    P = np.full((samples, 3), np.nan)
    X = np.full((samples, 3), np.nan)
    vio = np.full(samples, np.nan)
    reasons = [""] * samples
    ok = np.zeros(samples, dtype=bool)
    pose = None if target is None else body_point_pose(model, target)
    scale = np.where(hi > lo, hi - lo, 1.0)
    order = np.argsort(np.linalg.norm((U - lo) / scale, axis=1))  # from the box's low corner
    iterator: Any = order
    if progress:
        from tqdm import tqdm

        iterator = tqdm(order, desc="workspace", unit="sample")
    for k in iterator:
        solved = np.flatnonzero(ok)
        q0 = None
        if solved.size:
            near = solved[np.argmin(np.linalg.norm((U[solved] - U[k]) / scale, axis=1))]
            q0 = Q[near]
        st = solve_statics(model, u=U[k], q0=q0, tol=tol)
        if not st.converged and q0 is not None:  # retry from the rest shape
            st = solve_statics(model, u=U[k], tol=tol)
        if not st.converged:
            reasons[k] = f"statics did not converge: {st.message}"
            continue
        vio[k] = max((c["violation"] for c in st.constraints or []), default=0.0)
        if not vio[k] <= tol:
            reasons[k] = f"a constraint is violated by {vio[k]:.3g} (m or rad), above {tol:g}"
            continue
        Q[k], P[k], ok[k] = st.q, st.tip_position, True
        X[k] = st.tip_position if pose is None else np.asarray(pose(st.q))[0:3, 3]
    return WorkspaceResult(
        u=U,
        q=Q,
        tip_positions=P,
        converged=ok,
        positions=X,
        violation=vio,
        reasons=reasons,
        target=target,
    )


def _plane_axes(points: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Two in-plane directions (2 × 3) of a planar point set, and their axis labels.

    World axes when the plane is a coordinate plane (the usual case), else principal axes.
    """
    _, _, vt = np.linalg.svd(points - points.mean(axis=0))
    normal = np.abs(vt[2])
    k = int(np.argmax(normal))
    if normal[k] > 1 - 1e-9:
        keep = [i for i in range(3) if i != k]
        return np.eye(3)[keep], [f"{'xyz'[i]} (world, m)" for i in keep]
    return vt[:2], ["in-plane axis 1 (m)", "in-plane axis 2 (m)"]


def _filled_triangles(xy: np.ndarray) -> np.ndarray:
    """Delaunay triangles of a 2-D cloud without the long edges that bridge its concavities."""
    from scipy.spatial import Delaunay, QhullError, cKDTree

    try:
        tri = Delaunay(xy).simplices
    except QhullError:  # collinear points (one input): a curve, nothing to fill
        return np.zeros((0, 3), dtype=int)
    spacing = np.median(cKDTree(xy).query(xy, k=2)[0][:, 1])
    edges = np.stack(
        [
            np.linalg.norm(xy[tri[:, a]] - xy[tri[:, b]], axis=1)
            for a, b in ((0, 1), (1, 2), (2, 0))
        ],
        axis=1,
    )
    return tri[np.max(edges, axis=1) <= 4.0 * spacing]


def _rod_curves(model: PCSModel, q: np.ndarray) -> list[np.ndarray]:
    """World points (k × 3) along every rod of the tree (``[rod]`` first) at q: g_WF(q) of
    :func:`pcs_sym.frames.frame_pose_world` at 17 arc lengths per rod."""
    import casadi as ca

    from .config_bodies import rod_lengths
    from .frames import frame_pose_world

    lengths = rod_lengths(model.config.rod.length, model.config.bodies)

    def build() -> ca.Function:
        qs = ca.SX.sym("q", model.n)
        pts = [
            frame_pose_world(model.model, qs, name, float(X), np.eye(4))[0:3, 3]
            for name, length in lengths.items()
            for X in np.linspace(0.0, length, 17)
        ]
        return ca.Function("rod_curves", [qs], [ca.horzcat(*pts)])

    P = np.asarray(model.cached("workspace_rod_curves", build)(q), dtype=float).T
    return [P[17 * i : 17 * (i + 1)] for i in range(len(lengths))]


def _title(ws: WorkspaceResult) -> str:
    """ "<point> workspace: N equilibria" (and how many samples are not reachable)."""
    t = ws.target
    name = "tip" if t is None else t.body + ("" if t.at is None else f" at {t.at:g} m")
    if t is not None and any(t.point):
        name += " + (" + ", ".join(f"{v:g}" for v in t.point) + ")"
    failed = int((~ws.converged).sum())
    return f"{name} workspace: {int(ws.converged.sum())} equilibria" + (
        f", {failed} samples not reachable" if failed else ""
    )


def plot_workspace(
    ws: WorkspaceResult,
    path: str | Path,
    *,
    model: PCSModel | None = None,
    reach: Any = None,
    target: Any = None,
) -> Path:
    """Figure of the workspace: the filled region (planar) or a 3-D cloud with its hull, of
    the reachable samples only (the title counts the others).

    With ``reach`` (an :class:`~pcs_sym.inverse_statics.InverseStaticsResult`, and its
    ``model``), the rods of the inverse-statics solution (every rod of a tree) and the
    target are drawn over it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = ws.points[ws.converged]
    if len(pts) == 0:
        raise UsageError("workspace: no sample converged; nothing to draw")
    arms = [] if reach is None or model is None else _rod_curves(model, reach.q)
    if ws.planar and len(pts) >= 3:
        axes, labels = _plane_axes(pts)
        xy = pts @ axes.T
        fig, ax = plt.subplots(figsize=(6, 5))
        tri = _filled_triangles(xy) if len(pts) >= 4 else np.zeros((0, 3), dtype=int)
        if len(tri):
            from matplotlib.tri import Triangulation

            mesh = Triangulation(xy[:, 0], xy[:, 1], tri)
            ax.tripcolor(mesh, np.zeros(len(tri)), cmap="Blues", vmin=-1, vmax=1.5)
        ax.plot(xy[:, 0], xy[:, 1], ".", ms=2, color="tab:blue", label="sampled equilibria")
        for i, arm in enumerate(arms):
            a = arm @ axes.T
            label = "reach solution" if i == 0 else None
            ax.plot(a[:, 0], a[:, 1], "-", lw=3, color="tab:orange", label=label)
        if target is not None:
            t = np.asarray(target, dtype=float) @ axes.T
            ax.plot(t[0], t[1], "x", ms=10, mew=2, color="tab:red", label="target")
        ax.set_aspect("equal")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_title(_title(ws))
        ax.legend(loc="best", fontsize=8)
    else:
        fig = plt.figure(figsize=(6, 5))
        ax = fig.add_subplot(projection="3d")
        ax.scatter(*pts.T, s=3, color="tab:blue", label="sampled equilibria")
        if len(pts) >= 4:
            from scipy.spatial import ConvexHull

            hull = ConvexHull(pts)
            ax.plot_trisurf(*pts.T, triangles=hull.simplices, alpha=0.15, color="tab:blue")
        for i, arm in enumerate(arms):
            label = "reach solution" if i == 0 else None
            ax.plot(*arm.T, "-", lw=3, color="tab:orange", label=label)
        if target is not None:
            ax.scatter(*np.asarray(target, dtype=float), marker="x", s=60, color="tab:red")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(_title(ws))
    fig.tight_layout()
    out = save_figure(fig, path, dpi=120)
    plt.close(fig)
    return out
