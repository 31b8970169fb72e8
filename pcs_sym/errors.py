"""The exceptions of pcs-sym: one hierarchy, each a subclass of a built-in.

``except ValueError`` still catches bad input; the command line maps

- :class:`UsageError` (and its subclasses :class:`ConfigError`, :class:`ShapeError`,
  :class:`CodegenError`) to one line on stderr and exit status 2;
- :class:`SolverError` (a computation that ran and failed: non-convergence,
  divergence, an infeasible problem) to exit status 1, with the JSON of the state
  reached when the error carries one (``exc.state``).

>>> from pcs_sym.errors import ConfigError, UsageError
>>> issubclass(ConfigError, UsageError) and issubclass(ConfigError, ValueError)
True
>>> str(ConfigError("rod.radius: expected a positive number,\\n got -1"))
'rod.radius: expected a positive number, got -1'
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "PcsSymError",
    "UsageError",
    "ConfigError",
    "ShapeError",
    "CodegenError",
    "SolverError",
]


class PcsSymError(Exception):
    """Base class of every error pcs-sym raises on purpose."""


class UsageError(PcsSymError, ValueError):
    """Bad input (a command-line value, an API argument): one line, exit status 2."""

    def __init__(self, message: str = "") -> None:
        super().__init__(" ".join(str(message).split()))


class ConfigError(UsageError):
    """Invalid configuration; the message is one line naming the key and what was expected."""


class ShapeError(UsageError):
    """A numeric argument has the wrong shape or is not finite.

    ``q: expected shape (24,), got (12,)``
    """


class CodegenError(UsageError):
    """Code generation, compilation or loading failed before any result (one line; exit 2)."""


class SolverError(PcsSymError, RuntimeError):
    """A computation ran and failed (exit status 1); ``state`` is the JSON-able state reached."""

    def __init__(self, message: str, state: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.state: dict[str, Any] = dict(state or {})
