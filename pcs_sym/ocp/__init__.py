"""``pcs_sym.ocp``: the optimal-control package under the pcs-sym namespace.

The same objects as the top-level :mod:`ocp` (a generic name that can collide in a
user's environment): ``from pcs_sym.ocp import declare_ocp`` and
``import pcs_sym.ocp.problem`` give :mod:`ocp`'s functions and modules themselves, so
``isinstance`` checks and module state agree between the two spellings. The code still
lives in ``ocp/``; ``import ocp`` keeps working.

>>> import ocp, pcs_sym.ocp
>>> pcs_sym.ocp.declare_ocp is ocp.declare_ocp
True
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import ocp as _ocp
from ocp import *  # noqa: F403  (the re-export is the point)

__all__ = list(_ocp.__all__)

# each submodule of ocp under this name too, the module object itself (not a second copy)
for _info in pkgutil.iter_modules(_ocp.__path__):
    if not _info.name.startswith("_"):
        sys.modules[f"{__name__}.{_info.name}"] = importlib.import_module(f"ocp.{_info.name}")
        globals()[_info.name] = sys.modules[f"{__name__}.{_info.name}"]
