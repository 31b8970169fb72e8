"""A simulated run as a file: t, q, q̇, u and the tip pose g_WT (position, rotation R_WT).

Two formats, chosen by the suffix: ``.npz`` (NumPy arrays ``t``, ``q``, ``dq``, ``u``,
``tip_position``, ``tip_rotation`` and the coordinate names ``names``; read back exactly)
and ``.csv`` (one header line naming the columns, one row per output sample, 17
significant digits, so a double reads back to the same double). CSV columns: ``t``,
``q.<name>`` and ``dq.<name>`` for each coordinate name of the model's
:class:`~pcs_sym.model.StrainLayout` ("s1.kz", …), ``u.<i>`` per actuator input,
``tip.x tip.y tip.z`` (world, m) and ``tip.R11 … tip.R33`` (R_WT row by row). Both are
written to a temporary name and renamed into place (:mod:`pcs_sym.atomic`).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import save_npz, write_text
from .errors import UsageError

__all__ = [
    "TRAJECTORY_SUFFIXES",
    "check_trajectory_path",
    "trajectory_columns",
    "write_trajectory",
    "read_trajectory",
]

TRAJECTORY_SUFFIXES = (".npz", ".csv")
_AXES = ("x", "y", "z")
_ROTATION = tuple(f"R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))


def check_trajectory_path(path: Any, option: str = "out") -> Path:
    """``path`` as a ``.npz`` or ``.csv`` file in an existing folder (else UsageError)."""
    target = Path(str(path))
    if not str(path).strip() or target.suffix.lower() not in TRAJECTORY_SUFFIXES:
        raise UsageError(f"{option}: expected a .npz or .csv file, got {str(path)!r}")
    if target.is_dir():
        raise UsageError(f"{option}: expected a file, got the folder {target}")
    if not target.parent.is_dir():
        raise UsageError(f"{option}: no such folder {target.parent}")
    return target


def trajectory_columns(names: tuple[str, ...] | list[str], n_u: int) -> list[str]:
    """The CSV header: t, q.<name>…, dq.<name>…, u.<i>…, tip.x/y/z, tip.R11…R33."""
    return [
        "t",
        *(f"q.{s}" for s in names),
        *(f"dq.{s}" for s in names),
        *(f"u.{i}" for i in range(n_u)),
        *(f"tip.{a}" for a in _AXES),
        *(f"tip.{r}" for r in _ROTATION),
    ]


def write_trajectory(traj: Any, path: Any, names: tuple[str, ...] | list[str]) -> Path:
    """Write a :class:`~pcs_sym.simulate.Trajectory` to ``path`` (.npz or .csv), atomically.

    ``names`` are the coordinate names (``model.basis.names``), one per column of ``q``.
    """
    target = check_trajectory_path(path)
    names = [str(s) for s in names]
    if len(names) != traj.q.shape[1]:
        raise UsageError(f"names: expected {traj.q.shape[1]} coordinate names, got {len(names)}")
    arrays = {
        "t": np.asarray(traj.t, dtype=float),
        "q": np.asarray(traj.q, dtype=float),
        "dq": np.asarray(traj.dq, dtype=float),
        "u": np.asarray(traj.u, dtype=float),
        "tip_position": np.asarray(traj.tip_position, dtype=float),
        "tip_rotation": np.asarray(traj.tip_rotation, dtype=float),
    }
    if target.suffix.lower() == ".npz":
        extra = {}
        if "constraint_forces" in traj.extras:  # closed chains: λ at every sample
            extra["constraint_forces"] = np.asarray(traj.extras["constraint_forces"], float)
        return save_npz(target, names=np.asarray(names, dtype=str), **arrays, **extra)
    k = len(arrays["t"])
    table = np.hstack(
        [
            arrays["t"].reshape(k, 1),
            arrays["q"],
            arrays["dq"],
            arrays["u"].reshape(k, -1),
            arrays["tip_position"].reshape(k, 3),
            arrays["tip_rotation"].reshape(k, 9),
        ]
    )
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(trajectory_columns(names, arrays["u"].reshape(k, -1).shape[1]))
    writer.writerows([[f"{v:.17g}" for v in row] for row in table])
    return write_text(target, buf.getvalue())


def read_trajectory(path: Any) -> dict[str, np.ndarray]:
    """The arrays of a file :func:`write_trajectory` wrote (``names`` among them)."""
    target = Path(str(path))
    if target.suffix.lower() == ".npz":
        with np.load(target, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    with open(target, newline="") as fh:
        header = next(csv.reader(fh))
    table = np.loadtxt(target, delimiter=",", skiprows=1, ndmin=2)

    def cols(prefix: str) -> list[int]:
        return [i for i, c in enumerate(header) if c.startswith(prefix)]

    q_cols = cols("q.")
    k = table.shape[0]
    return {
        "t": table[:, 0],
        "q": table[:, q_cols],
        "dq": table[:, cols("dq.")],
        "u": table[:, cols("u.")],
        "tip_position": table[:, [header.index(f"tip.{a}") for a in _AXES]],
        "tip_rotation": table[:, [header.index(f"tip.{r}") for r in _ROTATION]].reshape(k, 3, 3),
        "names": np.asarray([header[i][2:] for i in q_cols], dtype=str),
    }
