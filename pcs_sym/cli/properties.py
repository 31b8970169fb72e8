"""``pcs-sym check`` (the paper's structural properties) and ``identify`` (parameters)."""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..properties import DEFAULT_STRAIN_RANGE, check_properties, plot_report
from ..regressor import identify, simulate_excitation
from .common import UsageError, cli_model

__all__ = ["register"]


def cmd_check(args: argparse.Namespace) -> dict[str, Any]:

    if args.samples <= 0:
        raise UsageError(f"--samples: expected a positive integer, got {args.samples}")
    if not (np.isfinite(args.strain_range) and args.strain_range > 0):
        raise UsageError(f"--strain-range: expected a positive number, got {args.strain_range}")
    plot = _plot_path(args.plot) if args.plot else None
    model = cli_model(args)
    report = check_properties(
        model, samples=args.samples, seed=args.seed, strain_range=args.strain_range
    )
    out = report.as_dict()
    if plot:
        try:
            out["figure"] = plot_report(report, plot)
        except OSError as exc:
            raise UsageError(f"--plot: cannot write {plot}: {exc.strerror}") from None
    return out


def _plot_path(plot: str) -> str:
    """The file ``check --plot`` writes, checked before the computation.

    A folder gets ``properties.png`` inside it; a name without extension gets ``.png``; the
    extension must be one matplotlib writes.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if os.path.isdir(plot):
        plot = os.path.join(plot, "properties.png")
    stem, ext = os.path.splitext(plot)
    if not ext:
        plot = stem + ".png"
    formats = FigureCanvasAgg.get_supported_filetypes()
    if ext and ext[1:].lower() not in formats:
        raise UsageError(
            f"--plot: cannot write {plot}: unknown figure format {ext!r} "
            f"(expected one of {', '.join('.' + f for f in sorted(formats))})"
        )
    folder = os.path.dirname(os.path.abspath(plot))
    if not os.path.isdir(folder):
        raise UsageError(f"--plot: cannot write {plot}: no directory {folder}")
    if not os.access(folder, os.W_OK):
        raise UsageError(f"--plot: cannot write {plot}: {folder} is not writable")
    return plot


def cmd_identify(args: argparse.Namespace) -> dict[str, Any]:

    if not (np.isfinite(args.noise) and args.noise >= 0):
        raise UsageError(f"--noise: expected a non-negative number, got {args.noise}")
    if not (np.isfinite(args.time) and args.time > 0):
        raise UsageError(f"--time: expected a positive number of seconds, got {args.time}")
    if args.samples <= 0:
        raise UsageError(f"--samples: expected a positive integer, got {args.samples}")
    model = cli_model(args)
    start = time.perf_counter()
    data = simulate_excitation(model, time=args.time, samples=args.samples, seed=args.seed)
    exact = identify(model, data)
    out = exact.as_dict()
    out["simulation_success"] = data.success
    out["rhs_evaluations"] = data.rhs_evaluations
    if args.noise > 0:
        noisy = identify(model, data, noise=args.noise, seed=args.seed, base=exact.base)
        ident = exact.base.identifiable
        out["noise"] = args.noise
        out["noise_model"] = "Gaussian, std = noise x RMS of each channel of q, qdot, qddot"
        out["relative_error_noisy"] = noisy.relative_error
        out["median_relative_error_noisy"] = float(np.median(noisy.relative_errors[ident]))
        out["theta_estimate_noisy"] = noisy.theta_estimate.tolist()
        out["condition_number_noisy"] = noisy.condition_number
    out["wall_time_s"] = time.perf_counter() - start
    return out


def register(
    sub: argparse._SubParsersAction, common: argparse.ArgumentParser
) -> dict[str, Callable[[argparse.Namespace], dict[str, Any]]]:
    """Add ``check`` and ``identify`` to the ``pcs-sym`` command line.

    Returns
    -------
    dict
        ``{"check": fn, "identify": fn}``, each ``fn(args) -> dict``.
    """
    p = sub.add_parser(
        "check", parents=[common], help="verify the paper's structural properties numerically"
    )
    p.add_argument("--samples", type=int, default=20, help="random states (default 20)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--strain-range",
        type=float,
        default=DEFAULT_STRAIN_RANGE,
        metavar="R",
        help=f"q uniform in [-R, R] per coordinate (default {DEFAULT_STRAIN_RANGE:g})",
    )
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="save a figure of the residuals over samples (a folder: FILE/properties.png)",
    )
    p.add_argument(
        "--force", action="store_true", help="build even above the size guard's limit (600 s)"
    )
    p = sub.add_parser(
        "identify", parents=[common], help="identify the parameters from a simulated trajectory"
    )
    p.add_argument(
        "--noise",
        type=float,
        default=1e-3,
        metavar="LEVEL",
        help="relative measurement noise on q, qdot, qddot (default 1e-3; 0 = exact only)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the input phases and the noise")
    p.add_argument("--time", type=float, default=1.0, metavar="T", help="seconds (default 1)")
    p.add_argument("--samples", type=int, default=200, help="sampled states (default 200)")
    return {"check": cmd_check, "identify": cmd_identify}
