"""``pcs-sym info``, ``statics`` and ``modes``: the model, its equilibrium and its modes."""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from .common import UsageError, cli_config, cli_model

__all__ = ["register"]


def cmd_info(args: argparse.Namespace) -> dict[str, Any]:
    cfg = cli_config(args)
    model = cli_model(args)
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
            f"{ld.kind} at {ld.at:g} m, force {list(ld.force)} N, frame {ld.frame}"
            for ld in cfg.loads
        ],
        "actuators": [a.kind for a in cfg.actuators],
        "instructions": {
            name: int(model.function(name).n_instructions()) for name in ("M", "bias", "fd", "Y")
        },
    }


def cmd_statics(args: argparse.Namespace) -> dict[str, Any]:
    from ..statics import solve_statics

    model = cli_model(args)
    force = args.tip_force
    if args.frame == "body" and force is not None:
        raise UsageError(
            "--frame: a body-frame (follower) tip force belongs in the config's [[loads]]"
        )
    start = time.perf_counter()
    st = solve_statics(model, tip_force=force, frame=args.frame)
    out = st.as_dict()
    out["wall_time_s"] = time.perf_counter() - start
    out["strains"] = model.strains(st.q).tolist()
    return out


def cmd_modes(args: argparse.Namespace) -> dict[str, Any]:
    from ..modal import natural_modes

    if args.count is not None and args.count < 1:
        raise UsageError(f"--count: expected a positive integer, got {args.count}")
    model = cli_model(args)
    md = natural_modes(model, count=args.count)
    return {
        "frequencies_hz": md.frequencies_hz.tolist(),
        "stable": md.stable,
        "about": "static equilibrium under the config's loads" if np.any(md.q) else "straight rod",
    }


def register(sub: Any, common: argparse.ArgumentParser) -> dict[str, Any]:
    """Add ``info``, ``statics`` and ``modes``."""
    sub.add_parser("info", parents=[common], help="model size and configuration")
    p = sub.add_parser(
        "statics", parents=[common], help="static equilibrium under the config's loads"
    )
    p.add_argument(
        "--tip-force", nargs=3, type=float, metavar=("FX", "FY", "FZ"), help="extra tip force, N"
    )
    p.add_argument(
        "--frame", choices=["base", "world", "body"], default="base", help="frame of --tip-force"
    )
    p = sub.add_parser("modes", parents=[common], help="natural frequencies about the equilibrium")
    p.add_argument("--count", type=int, default=None, help="how many (ascending)")
    return {"info": cmd_info, "statics": cmd_statics, "modes": cmd_modes}
