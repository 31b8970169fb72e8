"""Tip error against DoF for PCS and one Legendre element on the tapered arm (docs/rods.md figure).

    python examples/rods_convergence.py [--out docs/img/rods_convergence.png]

The tapered arm of ``tests/test_rods.py`` (r = 0.03 → 0.012 m) under a small tip load, each
deflection against the unit-load integral ∫P(L−X)²/(E I(X))dX + ∫P/(G A(X))dX written in
that test file (the reference); the test asserts the values printed here to 2–5 %.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from pcs_sym.atomic import save_figure  # noqa: E402
from pcs_sym.geometry import Circle, Taper  # noqa: E402
from tests.test_rods import L, rod_config, small_load, timoshenko, tip_deflection  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/img/rods_convergence.png")
    out = Path(parser.parse_args().out)
    taper = Taper(Circle(0.03), Circle(0.012))

    def section_at(X: float):
        return taper.at(X / L)

    P = small_load(section_at)
    exact = timoshenko(section_at, P)
    rod = {"length": L, "radius": [0.03, 0.012]}
    pcs, gvs = [], []
    for N in (1, 2, 5, 10, 20):
        err = tip_deflection(rod_config({**rod, "sections": N}), P) / exact - 1
        pcs.append((3 * N, abs(err)))
        print(f"PCS, {N} sections, {3 * N} DoF: {err:+.3e}")
    for p in (1, 2, 3, 4):
        basis = {"kind": "legendre", "degree": p}
        err = tip_deflection(rod_config({**rod, "sections": 1, "strain_basis": basis}), P)
        err = err / exact - 1
        gvs.append((3 * (p + 1), abs(err)))
        print(f"Legendre p = {p}, one element, {3 * (p + 1)} DoF: {err:+.3e}")
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.loglog(*zip(*pcs, strict=True), "o-", label="PCS (N sections)")
    ax.loglog(*zip(*gvs, strict=True), "s-", label="one Legendre element (degree p)")
    ax.set_xlabel("DoF (planar: 3 per section and degree)")
    ax.set_ylabel("|relative tip error|")
    ax.set_title("tapered arm, small tip load, vs the unit-load integral", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, out, dpi=120)
    print("figure:", out)


if __name__ == "__main__":
    main()
