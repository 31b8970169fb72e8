"""``pcs-sym simulate --batch FILE.npz``: the batch read in, the rollouts written out.

Input (a ``.npz``): ``x0`` (B × 2n: initial (q, q̇), one row per rollout; or 2n for one)
and optionally ``u`` (the actuator inputs of :func:`pcs_sym.rollouts`: (n_u,), (B, n_u) or
(B, K, n_u), K the number of output intervals, held over each) and ``theta`` (the parameter
vectors Θ, layout ``theta_names`` of the model: p for all or B × p, one per rollout; the
``params`` of :func:`pcs_sym.rollouts`). Output (a ``.npz``,
written to a temporary name and renamed into place): ``t`` (K + 1), ``q``, ``dq``
(B × (K + 1) × n), ``u`` (B × K × n_u), ``tip_position`` (B × (K + 1) × 3, world, m),
``success`` (B), ``names`` (the n coordinate names), with ``theta`` in the input,
``theta`` (B × p) and ``theta_names``, and on a closed chain ``constraint_drift`` (B: each
rollout's max |Φ| over its samples, m and rad).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import save_npz
from .batch_rollouts import Rollouts
from .errors import ShapeError, UsageError

__all__ = ["BATCH_KEYS", "read_batch", "write_batch", "check_batch_out"]

#: The arrays a batch file may hold.
BATCH_KEYS = ("x0", "u", "theta")


def read_batch(
    path: Any, n: int, n_theta: int = 0, option: str = "--batch"
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(x0s (B × 2n), u or None, theta (n_theta or B × n_theta) or None) from a batch file
    (UsageError / ShapeError: exit 2; the shape of u is checked by :func:`pcs_sym.rollouts`)."""
    p = Path(str(path))
    if p.suffix.lower() != ".npz":
        raise UsageError(f"{option}: expected a .npz file, got {str(path)!r}")
    if not p.is_file():
        raise UsageError(f"{option}: no such file {p}")
    try:
        with np.load(p, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise UsageError(f"{option}: {p} is not a readable .npz ({type(exc).__name__})") from None
    unknown = sorted(set(arrays) - set(BATCH_KEYS))
    if unknown:
        raise UsageError(
            f"{option}: unknown array {unknown[0]!r}; expected x0 and optionally u, theta"
        )
    if "x0" not in arrays:
        raise UsageError(f"{option}: expected an array 'x0' (B × {2 * n}: q, q̇ per rollout)")
    x0 = arrays["x0"]
    if x0.ndim == 1:
        x0 = x0.reshape(1, -1)
    if x0.ndim != 2 or x0.shape[1] != 2 * n or x0.shape[0] < 1:
        raise ShapeError(f"{option}: x0: expected shape (B, {2 * n}), got {arrays['x0'].shape}")
    for key, a in arrays.items():
        if not np.issubdtype(a.dtype, np.number) or not np.all(np.isfinite(a)):
            raise ShapeError(f"{option}: {key}: expected finite numbers")
    u, theta = (arrays[k].astype(float) if k in arrays else None for k in ("u", "theta"))
    B = x0.shape[0]
    if theta is not None and theta.shape not in {(n_theta,), (B, n_theta)}:
        raise ShapeError(
            f"{option}: theta: expected shape ({n_theta},) or ({B}, {n_theta}) (Θ in the "
            f"layout of the model's theta_names), got {theta.shape}"
        )
    return x0.astype(float), u, theta


def check_batch_out(path: Any, option: str = "--out") -> Path:
    """``--out`` of a batch: a ``.npz`` file in an existing folder (else UsageError)."""
    if path is None:
        raise UsageError("--batch: expected --out FILE.npz for the rollouts' arrays")
    target = Path(str(path))
    if target.suffix.lower() != ".npz":
        raise UsageError(f"{option}: with --batch expected a .npz file, got {str(path)!r}")
    if target.is_dir() or not target.parent.is_dir():
        raise UsageError(f"{option}: expected a file in an existing folder, got {str(path)!r}")
    return target


def write_batch(
    r: Rollouts,
    path: Any,
    names: tuple[str, ...] | list[str],
    theta_names: tuple[str, ...] | list[str] = (),
) -> Path:
    """The rollouts' arrays (module docstring) to ``path``, atomically."""
    extra: dict[str, np.ndarray] = {}
    if r.params is not None:
        extra = {"theta": r.params, "theta_names": np.asarray(list(theta_names))}
    if r.constraint_drift is not None:
        extra["constraint_drift"] = r.constraint_drift
    return save_npz(
        path,
        t=r.t,
        q=r.q,
        dq=r.dq,
        u=r.u,
        tip_position=r.tip_position,
        success=r.success,
        names=np.asarray(list(names)),
        **extra,
    )
