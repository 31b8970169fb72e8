"""Which Function a pass calls for a kernel: the kernel itself, or a compiled stand-in.

The passes (:mod:`~pcs_sym.algorithms.rnea`, :mod:`~pcs_sym.algorithms.crba`, …, the dual
passes of :mod:`~pcs_sym.algorithms.dual`) call their section kernels through :func:`linked`. By
default that is the kernel (an SX or MX Function, inlined into any generated C). Inside
``with resolving(r):`` it is ``r(kernel)``: :class:`pcs_sym.kernel_library.KernelLibrary`
returns the kernel's compiled library there, so the skeleton generated from the pass calls an
``extern`` symbol instead of carrying the kernel's code.
"""

from __future__ import annotations

import contextlib
import itertools
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from typing import Any

import casadi as ca

__all__ = ["linked", "resolving", "generation"]

Resolver = Callable[[ca.Function], ca.Function]

_RESOLVER: ContextVar[Resolver | None] = ContextVar("pcs_sym_kernel_resolver", default=None)
_GENERATION: ContextVar[int] = ContextVar("pcs_sym_kernel_generation", default=0)
_COUNT = itertools.count(1)


def linked(f: ca.Function) -> Any:
    """``f``, or (while resolving) a callable that calls what the resolver returns for it on
    MX or numeric arguments and ``f`` itself on SX ones (an SX graph cannot call a compiled
    library: e.g. a model's flat Function built lazily inside the block)."""
    r = _RESOLVER.get()
    return f if r is None else _Resolved(f, r)


class _Resolved:
    """A kernel call that goes to ``resolver(kernel)`` unless an argument is SX."""

    def __init__(self, kernel: ca.Function, resolver: Resolver) -> None:
        self.kernel, self.resolver = kernel, resolver

    def _target(self, args: Any) -> ca.Function:
        values = args.values() if isinstance(args, dict) else args
        if any(isinstance(a, ca.SX) for a in values):
            return self.kernel
        return self.resolver(self.kernel)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self._target([*args, *kwargs.values()])(*args, **kwargs)

    def call(self, args: Any, *rest: Any) -> Any:
        return self._target(args).call(args, *rest)


def generation() -> int:
    """0 outside :func:`resolving`, else a number unique to the block: graphs memoized
    under another generation call other Functions and must not be reused."""
    return _GENERATION.get()


@contextlib.contextmanager
def resolving(resolver: Resolver) -> Iterator[None]:
    """Route every :func:`linked` kernel call of the block through ``resolver``."""
    token, gen = _RESOLVER.set(resolver), _GENERATION.set(next(_COUNT))
    try:
        yield
    finally:
        _GENERATION.reset(gen)
        _RESOLVER.reset(token)
