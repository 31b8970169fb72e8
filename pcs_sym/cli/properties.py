"""``pcs-sym check`` (the paper's structural properties) and ``identify`` (parameters)."""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..identification import check_data, identify, simulate_excitation, validate
from ..properties import DEFAULT_STRAIN_RANGE, check_properties, plot_report
from .common import UsageError, cli_model

__all__ = ["register"]


def cmd_check(args: argparse.Namespace) -> dict[str, Any]:

    if args.samples <= 0:
        raise UsageError(f"--samples: expected a positive integer, got {args.samples}")
    if not (np.isfinite(args.strain_range) and args.strain_range > 0):
        raise UsageError(f"--strain-range: expected a positive number, got {args.strain_range}")
    plot = _plot_path(args.plot) if args.plot else None
    model = cli_model(args, positive_mass=False)  # mass_min_eig reports it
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


def _load_trajectory(path: str, option: str, model: Any) -> tuple[np.ndarray, ...]:
    """(t, q, u) from an .npz file with arrays t (T,), q (T, n), u (T, n_u), checked.

    Every problem (not an .npz archive, a missing array, text instead of numbers, the wrong
    n) is one line naming ``option`` and the file, before any computation.
    """
    expected = f"expected arrays t (T,), q (T, {model.n}), u (T, {model.n_u}) saved by numpy.savez"
    try:
        loaded = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):  # EOFError: an empty file
        if not os.path.isfile(path):
            what = "not a readable file" if os.path.exists(path) else "no such file"
            raise UsageError(f"{option}: {path}: {what} ({expected})") from None
        raise UsageError(f"{option}: {path} is not an .npz archive ({expected})") from None
    if not isinstance(loaded, np.lib.npyio.NpzFile):  # a single .npy array
        raise UsageError(f"{option}: {path} is one array, not an .npz archive ({expected})")
    try:
        with loaded as data:
            missing = [k for k in ("t", "q", "u") if k not in data.files]
            if missing:
                raise UsageError(
                    f"{option}: {path} lacks array(s) {', '.join(missing)} ({expected})"
                )
            arrays = data["t"], data["q"], data["u"]
    except (OSError, ValueError) as exc:  # a damaged member, an object array
        if isinstance(exc, UsageError):
            raise
        raise UsageError(f"{option}: cannot read {path} as .npz: {exc}".splitlines()[0]) from None
    try:
        return check_data(model, *arrays)
    except UsageError as exc:
        raise UsageError(f"{option}: {path}: {exc}") from None


def cmd_identify(args: argparse.Namespace) -> dict[str, Any]:
    """Identify Θ from (t, q, u): a file (``--data``) or the built-in simulated demo."""
    if not (np.isfinite(args.noise) and args.noise >= 0):
        raise UsageError(f"--noise: expected a non-negative number, got {args.noise}")
    if not (np.isfinite(args.time) and args.time > 0):
        raise UsageError(f"--time: expected a positive number of seconds, got {args.time}")
    if args.samples <= 0:
        raise UsageError(f"--samples: expected a positive integer, got {args.samples}")
    if args.cutoff is not None and not (np.isfinite(args.cutoff) and args.cutoff > 0):
        raise UsageError(f"--cutoff: expected a positive frequency (Hz), got {args.cutoff}")
    model = cli_model(args)
    start = time.perf_counter()
    opts: dict[str, Any] = {"window": args.window, "polyorder": args.polyorder}
    if args.cutoff is not None:
        opts["cutoff_hz"] = args.cutoff
    out: dict[str, Any]
    if args.data:  # both files checked before the identification runs
        t, q, u = _load_trajectory(args.data, "--data", model)
        held_out = _load_trajectory(args.validate, "--validate", model) if args.validate else None
        result = identify(model, t, q, u, **opts)
        out = {"data": args.data}
    else:
        if args.validate:
            raise UsageError("--validate: needs --data (the demo validates on its own trajectory)")
        kw = {"time": args.time, "samples": args.samples, "noise": args.noise}
        data = simulate_excitation(model, seed=args.seed, **kw)
        other = simulate_excitation(model, seed=args.seed + 1, **kw)
        result = identify(model, data.t, data.q, data.u, theta_true=model.theta_nominal, **opts)
        held_out = (other.t, other.q, other.u)
        out = {
            "demo": "simulated (model integrator, CVODES), q only, noise on q",
            "noise": args.noise,
            "noise_model": "Gaussian on q, std = noise (q's units)",
            "simulation_success": data.success and other.success,
            "rhs_evaluations": data.rhs_evaluations,
        }
    out.update(result.as_dict())
    if held_out is not None:
        out["validation"] = validate(model, result, *held_out)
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
        "identify",
        parents=[common],
        help="identify the parameters from (t, q, u) data (or a simulated demo)",
    )
    p.add_argument("--data", metavar="FILE.npz", help="arrays t (T,), q (T, n), u (T, n_u)")
    p.add_argument("--validate", metavar="FILE2.npz", help="held-out trajectory, same arrays")
    p.add_argument("--window", type=int, default=None, help="Savitzky-Golay window (samples)")
    p.add_argument("--polyorder", type=int, default=6, help="Savitzky-Golay degree (default 6)")
    p.add_argument("--cutoff", type=float, default=None, help="low-pass cut-off, Hz")
    p.add_argument(
        "--noise",
        type=float,
        default=1e-4,
        metavar="STD",
        help="demo: Gaussian noise on q, in q's units (default 1e-4)",
    )
    p.add_argument("--seed", type=int, default=0, help="demo: seed of the input phases and noise")
    p.add_argument("--time", type=float, default=1.0, metavar="T", help="demo: seconds (default 1)")
    p.add_argument("--samples", type=int, default=1000, help="demo: samples (default 1000)")
    return {"check": cmd_check, "identify": cmd_identify}
