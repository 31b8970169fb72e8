"""A compiled loop built in the background while the VM answers (``simulate(...,
background_build=True)``, ``pcs-sym simulate --background-build``).

When ``auto`` runs CasADi's CVODES in the VM because the compiled loop is not cached (its
build would cost more than it saves on this run), but a compiled candidate would run this
horizon faster once built, a forked child process builds the loop into the cache
(:func:`pcs_sym.integrators.compile_loop`: under the entry's lock, its library verified when
it is loaded) and exits; the run goes on in the VM without waiting, and a later run finds the
loop cached. Only where ``os.fork`` exists; the child's output goes to ``os.devnull``.
"""

from __future__ import annotations

import os
from typing import Any

__all__ = ["COMPILED_CANDIDATES", "worth_building", "start"]

#: The compiled candidates of ``auto`` a background build serves.
COMPILED_CANDIDATES = ("adams", "bdf", "rk4")


def worth_building(best: Any, costs: list[Any], cached: bool) -> str | None:
    """Why to build the loop now (the VM answers, a compiled candidate would run faster), or
    None: ``best`` and ``costs`` are :func:`pcs_sym.integrators.choose_auto`'s."""
    if cached or best.method != "cvodes":
        return None
    faster = [
        c for c in costs if c.available and c.method in COMPILED_CANDIDATES and c.run_s < best.run_s
    ]
    if not faster:
        return None
    top = min(faster, key=lambda c: c.run_s)
    return (
        f"the compiled {top.method} would run in {top.run_s:.3g} s against the VM's "
        f"{best.run_s:.3g} s once its {top.build_s:.3g} s build is cached"
    )


def start(loop: Any) -> int | None:
    """Fork a child that compiles ``loop`` into the cache and exits; its pid (None without
    ``os.fork``). The parent does not wait."""
    if not hasattr(os, "fork"):
        return None
    pid = os.fork()
    if pid:
        return pid
    code = 1
    try:  # the child: no output, no return into the caller's code
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        from .integrators import compile_loop

        compile_loop(loop)
        code = 0
    finally:
        os._exit(code)
