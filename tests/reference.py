"""The independent reference solutions of the physics tests (re-exported).

They live in :mod:`pcs_sym.references` (numpy/scipy only, nothing else from pcs_sym),
so that the tests, ``benchmarks/validation.py`` and the PyElastica benchmark share one
elastica/Reissner solver; ``tests/test_reference.py`` checks them against shooting, the
elliptic-integral solution and tabulated values. Import as ``import reference as ref``
(with ``tests/`` on the path) or ``from . import reference as ref``.
"""

from pcs_sym.references import *  # noqa: F403
from pcs_sym.references import __all__  # noqa: F401
