"""``pcs-sym info``, ``statics`` and ``modes``: the model, its equilibrium and its modes."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..constraints import constraint_labels
from ..contact import contact_report
from ..errors import SolverError
from ..joint_limits import limits_report
from .common import UsageError, cli_config, cli_model

__all__ = ["register"]


def cmd_info(args: argparse.Namespace) -> dict[str, Any]:
    cfg = cli_config(args)
    model = cli_model(args, positive_mass=False)
    return {
        "name": cfg.name,
        "n": model.n,
        "n_u": model.n_u,
        "sections": cfg.rod.sections,
        "strain_modes": list(cfg.rod.strain_modes),
        "length": cfg.rod.length,
        "mass": cfg.rod.mass if cfg.rod.is_uniform else model.model.mass,
        "section_lengths": list(cfg.rod.section_lengths),
        "quadrature": f"{cfg.rod.quadrature} ({cfg.rod.quadrature_points} points per section)",
        "basis": cfg.rod.basis_label,
        "dof_per_section": [sl.stop - sl.start for sl in model.basis.slices],
        "cross_section": [seg.describe() for seg in cfg.rod.segment_configs],
        "loads": [
            f"{ld.kind} at {ld.at:g} m"
            + (f" on {ld.rod}" if ld.rod != "rod" else "")
            + f", force {list(ld.force)} N, frame {ld.frame}"
            for ld in cfg.loads
        ],
        "actuators": [a.kind for a in cfg.actuators],
        **({"bodies": _body_lines(model)} if cfg.bodies else {}),
        **({"constraints": constraint_labels(cfg.constraints)} if cfg.constraints else {}),
        "instructions": {
            name: int(model.function(name).n_instructions()) for name in ("M", "bias", "fd", "Y")
        },
    }


def _body_lines(model: Any) -> list[str]:
    """One line per body of ``[[bodies]]``: a rigid body's mass and arc length, a rod
    body's sections, length and start (docs/bodies.md)."""
    joint = {jt.child: jt for jt in model.config.joints}
    rigid = {b.name: b for b in model.model.bodies}
    static = {b.name for b in model.model.static_bodies}
    lines = []
    for b in model.config.bodies:
        if b.name in static:
            lines.append(f"{b.name}: rigid, {b.mass:g} kg, fixed to the world (static)")
            continue
        jt = joint[b.name]
        on_joint = {j.section: j.name for j in model.model.joints}
        if b.name in rigid:
            body = rigid[b.name]
            where = f"at {body.X:g} m"
            if body.section in on_joint:  # riding on a joint with a degree of freedom
                where = f"on {on_joint[body.section]}"
            lines.append(f"{b.name}: rigid, {body.mass:g} kg {where}")
            continue
        where = "the world" if jt.at is None else f"{jt.parent!r} at {jt.at:g} m"
        if jt.dof:
            where = f"{jt.parent!r} by a {jt.kind} joint"
        elif jt.parent not in ("world", "rod") and jt.at is None:
            where = f"{jt.parent!r}"
        lines.append(f"{b.name}: rod, {b.rod.sections} sections, {b.rod.length:g} m, on {where}")
    return lines


def cmd_statics(args: argparse.Namespace) -> dict[str, Any]:
    from ..statics import solve_statics

    force = args.tip_force
    if args.frame == "body" and force is not None:
        raise UsageError(
            "--frame: a body-frame (follower) tip force belongs in the config's [[loads]]"
        )
    model = cli_model(args)
    u = None
    if args.u is not None:
        if len(args.u) != model.n_u:
            raise UsageError(
                f"--u: expected {model.n_u} values (the config's inputs), got {len(args.u)}"
            )
        u = np.asarray(args.u, dtype=float)
    start = time.perf_counter()
    st = solve_statics(model, u=u, tip_force=force, frame=args.frame)
    out = st.as_dict()
    out["wall_time_s"] = time.perf_counter() - start
    out["strains"] = model.strains(st.q).tolist()
    out["q_final"] = out["q"]
    if model.config.obstacles:
        out["contact"] = contact_report(model, st.q)
    if model.has_limits:
        out["joint_limits"] = limits_report(model, st.q)
    if not st.converged:  # exit 1, the JSON of the state reached still printed
        raise SolverError(f"statics did not converge: {st.message}", state=out)
    return out


def _read_q(path: str, n: int) -> np.ndarray:
    """q from a file: JSON (a list, or an object with ``q`` or ``q_final``, e.g. the output
    of ``statics --json``), ``.npy``, or whitespace-separated numbers."""
    from ..validate import vector

    try:
        if path.endswith(".npy"):
            data: Any = np.load(path)
        else:
            text = Path(path).read_text()
            try:
                data = json.loads(text)
            except json.JSONDecodeError:
                data = [float(v) for v in text.split()]
    except OSError as exc:
        raise UsageError(f"--about-q: cannot read {path}: {exc.strerror}") from None
    except ValueError as exc:
        raise UsageError(f"--about-q: {path}: expected numbers ({exc})") from None
    if isinstance(data, dict):
        key = "q" if "q" in data else "q_final"
        if key not in data:
            raise UsageError(f"--about-q: {path}: a JSON object needs a 'q' or 'q_final' key")
        data = data[key]
    try:
        return vector(data, n, f"--about-q ({path})")
    except UsageError as exc:
        raise UsageError(str(exc)) from None


def cmd_modes(args: argparse.Namespace) -> dict[str, Any]:
    from ..modal import natural_modes
    from ..statics import statics_residual

    if args.count is not None and args.count < 1:
        raise UsageError(f"--count: expected a positive integer, got {args.count}")
    model = cli_model(args)
    warnings: list[str] = []
    if args.count is not None and args.count > model.n:
        warnings.append(f"--count {args.count} is above n = {model.n}: all {model.n} modes")
    q = None if args.about_q is None else _read_q(args.about_q, model.n)
    md = natural_modes(model, q=q, count=args.count)  # SolverError if the equilibrium fails
    out: dict[str, Any] = {
        "frequencies_hz": md.frequencies_hz.tolist(),
        "stable": md.stable,
        "about": md.about,
    }
    if args.about_q is not None:
        u0 = np.zeros(model.n_u)
        residual = np.asarray(statics_residual(model)(md.q, 1.0, u0, np.zeros(6)))
        out["static_residual"] = float(np.max(np.abs(residual))) if model.n else 0.0
        out["about"] = (
            f"the q of {args.about_q} (given; not an equilibrium unless static_residual ≈ 0: "
            f"{out['static_residual']:.3g} N)"
        )
    out["warnings"] = warnings
    return out


def register(sub: Any, common: argparse.ArgumentParser) -> dict[str, Any]:
    """Add ``info``, ``statics`` and ``modes``."""
    force_help = (
        "build a model even when its estimated build time is above the size guard's limit (600 s)"
    )
    p = sub.add_parser("info", parents=[common], help="model size and configuration")
    p.add_argument("--force", action="store_true", help=force_help)
    p = sub.add_parser(
        "statics", parents=[common], help="static equilibrium under the config's loads"
    )
    p.add_argument(
        "--tip-force", nargs=3, type=float, metavar=("FX", "FY", "FZ"), help="extra tip force, N"
    )
    p.add_argument(
        "--frame", choices=["base", "world", "body"], default="base", help="frame of --tip-force"
    )
    p.add_argument(
        "--u",
        nargs="+",
        type=float,
        metavar="U",
        help="constant actuator inputs (n_u values: tensions, pressures, generalized forces; "
        "default 0)",
    )
    p.add_argument("--force", action="store_true", help=force_help)
    p = sub.add_parser("modes", parents=[common], help="natural frequencies about the equilibrium")
    p.add_argument("--count", type=int, default=None, help="how many (ascending)")
    p.add_argument(
        "--about-q",
        metavar="FILE",
        help="linearize about this q (JSON list or object with 'q', .npy, or numbers) instead "
        "of the equilibrium; needed when the equilibrium does not converge",
    )
    p.add_argument("--force", action="store_true", help=force_help)
    return {"info": cmd_info, "statics": cmd_statics, "modes": cmd_modes}
