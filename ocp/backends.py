"""The registry of OCP back-ends: name → :class:`ocp.backend.Backend` subclass.

:data:`ocp.solve.SOLVERS`, :class:`ocp.OCPSolver`, ``pcs-sym mpc --solver`` and the docs
read this one dict. A new back-end is one file (a :class:`~ocp.backend.Backend`, or an
:class:`~ocp.backend.NLPBackend` for another ``nlpsol`` plugin) and one line here.
"""

from __future__ import annotations

from .backend import Backend
from .fatrop_backend import FatropBackend
from .ipopt_backend import IpoptBackend
from .rti import RTIBackend

__all__ = ["BACKENDS", "available_backends"]

BACKENDS: dict[str, type[Backend]] = {
    "ipopt": IpoptBackend,
    "fatrop": FatropBackend,
    "rti": RTIBackend,
}


def available_backends() -> tuple[str, ...]:
    """The names of :data:`BACKENDS` this CasADi build provides."""
    return tuple(name for name, cls in BACKENDS.items() if cls.available())
