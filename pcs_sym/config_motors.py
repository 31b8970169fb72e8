"""Joint motors: ``[[actuators]] kind = "joint"`` on a joint with a degree of freedom.

``joint = "<child>"`` names the joint by its child body. The motor's inputs are a torque
τ about the axis of a revolute joint (N m), a force f along the axis of a prismatic joint
(N), or a spherical joint's torque τ_J (N m, three inputs, its components in the joint
frame J, which is fixed to the parent). Each input does the virtual work of an internal
pair between parent and child, so its column of B(q) lives on that joint's coordinates
only (docs/bodies.md, "Motors on joints").
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .config_values import _fail
from .errors import ConfigError

__all__ = ["MOTOR_INPUTS", "motor_joint", "input_widths"]

#: The inputs of a motor on each kind of joint with a degree of freedom.
MOTOR_INPUTS = {"revolute": 1, "prismatic": 1, "spherical": 3}


def motor_joint(name: str, joints: Sequence[Any], path: str) -> Any:
    """The joint (a :class:`~pcs_sym.config_bodies.JointConfig`) whose child is ``name``.

    Raises ConfigError (``path``) if no joint has that child or the joint is fixed.
    """
    by_child = {jt.child: jt for jt in joints}
    moving = [jt.child for jt in joints if jt.dof]
    known = ", ".join(repr(c) for c in moving) or "none"
    if name not in by_child:
        raise _fail(path, f"the child of a revolute, prismatic or spherical joint ({known})", name)
    jt = by_child[name]
    if not jt.dof:
        raise ConfigError(
            f"{path}: expected a joint with a degree of freedom ({known}), got {name!r} on a "
            "fixed joint (nothing to drive)"
        )
    return jt


def input_widths(cfg: Any, n: int) -> list[int]:
    """The number of inputs of each of ``cfg``'s actuators: n for a generalized one, 3 for
    a motor on a spherical joint, 1 otherwise (``n`` the model's coordinates)."""
    out = []
    for act in cfg.actuators:
        if act.kind == "generalized":
            out.append(n)
        elif act.kind == "joint":
            out.append(MOTOR_INPUTS[motor_joint(act.joint, cfg.joints, "actuator.joint").kind])
        else:
            out.append(1)
    return out
