"""Joint limits: a stiff one-sided penalty with Hunt–Crossley damping outside [lo, hi].

A revolute or prismatic joint (each axis of a universal joint) with ``limits = [lo, hi]``
has the joint value θ = θ* + q (rad or m; θ* its ``rest``, q its coordinate). Beyond a
bound it penetrates by δ_lo = lo − θ or δ_hi = θ − hi, and the limit's generalized force
on q is, with the C¹ penalty s of the obstacles (:func:`pcs_sym.contact.penalty`,
smoothing ε),

    Q_l = k s(δ_lo) max(0, 1 − c θ̇) − k s(δ_hi) max(0, 1 + c θ̇)      (Hunt & Crossley 1975)

(k ``limit_stiffness``, c ``limit_damping``). Its potential k (U(δ_lo) + U(δ_hi)),
U = :func:`pcs_sym.contact.penalty_potential`, enters the energy; the damper only removes
energy: q̇ (Q_l + ∂U/∂q) = k s(δ) (max(0, 1 ± c θ̇) − 1) (∓θ̇) ≤ 0. In the linear branch
(δ ≥ ε) a static torque τ pushing into a bound holds the joint at δ = τ/k + ε/2.

The default k carries the model's whole weight (rods and rigid bodies, plus the load
forces; the force scale of the obstacles' default) at the model's reach ℓ (every rod's
length plus every joint offset's and centre of mass's distance) with a penetration of
δ₀ = 1 mrad (revolute) or δ₀ = 1e-3 ℓ (prismatic): k = F ℓ / δ₀ or F / δ₀, and at least
1000 times the joint's own stiffness; ε = 0.1 δ₀.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "LIMIT_PENETRATION",
    "LIMIT_SMOOTHING",
    "LIMIT_STIFFNESS_RATIO",
    "JointLimit",
    "default_limit_stiffness",
    "joint_limit",
    "limits_report",
]

#: δ₀: the penetration (rad; m as a fraction of the reach for a slide) of the default
#: stiffness under the model's whole weight at its reach.
LIMIT_PENETRATION = 1e-3
#: ε of the penalty's smoothing as a fraction of δ₀.
LIMIT_SMOOTHING = 0.1
#: The default stiffness is at least this many times the joint's own stiffness.
LIMIT_STIFFNESS_RATIO = 1e3


@dataclass(frozen=True)
class JointLimit:
    """The bounds ``lo`` < ``hi`` of a joint value θ = ``rest`` + q (rad or m), the
    penalty's ``stiffness`` k (N m/rad or N/m), Hunt–Crossley ``damping`` c (s/rad or s/m)
    and ``smoothing`` ε (rad or m)."""

    lo: float
    hi: float
    rest: float
    stiffness: float
    damping: float
    smoothing: float


def _penetration_scale(kind: str, reach: float) -> float:
    """δ₀ (rad for a turn, m for a slide)."""
    return LIMIT_PENETRATION * (reach if kind == "prismatic" else 1.0)


def default_limit_stiffness(kind: str, force: float, reach: float, stiffness: float) -> float:
    """k = F ℓ / δ₀ (a turn, N m/rad) or F / δ₀ (a slide, N/m), at least
    :data:`LIMIT_STIFFNESS_RATIO` times the joint's own ``stiffness``.

    >>> default_limit_stiffness("revolute", 2.0, 0.5, 0.0)
    1000.0
    """
    delta = _penetration_scale(kind, reach)
    k = force * (1.0 if kind == "prismatic" else reach) / delta
    return float(max(k, LIMIT_STIFFNESS_RATIO * stiffness))


def joint_limit(part: Any, force: float, reach: float) -> JointLimit | None:
    """The :class:`JointLimit` of one joint section (``part``: a joint and its axis, with
    ``value(key)`` per axis), None without ``limits``; ``force``, ``reach``: F and ℓ."""
    bounds = part.value("limits")
    if bounds is None:
        return None
    kind = part.joint.kind
    k = part.value("limit_stiffness")
    if k is None:
        k = default_limit_stiffness(kind, force, reach, float(part.value("stiffness")))
    return JointLimit(
        lo=float(bounds[0]),
        hi=float(bounds[1]),
        rest=float(part.value("rest")),
        stiffness=float(k),
        damping=float(part.value("limit_damping")),
        smoothing=LIMIT_SMOOTHING * _penetration_scale(kind, reach),
    )


def limits_report(model: Any, q: Any) -> list[dict[str, Any]]:
    """``joint_limits`` of the JSON outputs: per limited joint section its ``joint`` (the
    section's name), ``value`` θ, ``lo``, ``hi``, ``active`` (beyond a bound) and the
    limit's generalized ``force`` at (q, q̇ = 0) (N m or N).

    >>> import pcs_sym
    >>> cfg = pcs_sym.config_from_dict({"rod": {"sections": 1}, "bodies": [{"name": "b",
    ...     "kind": "rigid", "mass": 0.1, "inertia": [[1e-5, 0, 0], [0, 1e-5, 0], [0, 0, 1e-5]]}],
    ...     "joints": [{"parent": "world", "child": "b", "kind": "revolute",
    ...     "limits": [0.1, 0.5]}]})
    >>> model = pcs_sym.build_model(cfg)  # θ = 0 lies below lo
    >>> [(r["joint"], r["active"]) for r in limits_report(model, [0.0] * model.n)]
    [('joint:b', True)]
    """
    q = np.asarray(q, dtype=float).reshape(-1)
    out: list[dict[str, Any]] = []
    limited = [jt for jt in model.model.joints if jt.limit is not None]
    if not limited:
        return out
    Q = np.asarray(model.limits(q, np.zeros(model.n)), dtype=float).ravel()
    for jt in limited:
        i = model.basis.slices[jt.section].start
        lim = jt.limit
        value = lim.rest + float(q[i])
        out.append(
            {
                "joint": jt.name,
                "value": value,
                "lo": lim.lo,
                "hi": lim.hi,
                "active": bool(value < lim.lo or value > lim.hi),
                "force": float(Q[i]),
            }
        )
    return out
