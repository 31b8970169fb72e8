"""Plot the tip deflection of ``examples/sweep/stiffness.toml`` against E and radius.

    pcs-sym sweep examples/sweep/stiffness.toml --out sweep-out
    python examples/sweep/plot_stiffness.py sweep-out --out docs/img/sweep_stiffness.png

The straight arm points along world +y (the paper's base rotation); the tip load and
gravity push it along world -x, so the deflection is -x of the tip (m).
"""

from __future__ import annotations

import argparse

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pcs_sym.atomic import save_figure  # noqa: E402
from pcs_sym.sweep import find_table, read_metadata, read_table  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="the sweep's --out folder")
    parser.add_argument("--out", default="stiffness.png", help="figure file")
    args = parser.parse_args()
    table = find_table(args.results)
    rows = [r for r in read_table(table) if r["status"] == "done"]
    E = np.array([r["rod.youngs_modulus"] for r in rows])
    radius = np.array([r["rod.radius"] for r in rows])
    deflection = np.array([-r["tip_position[0]"] for r in rows])
    fig, (ax_E, ax_r) = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    for r in np.unique(radius):
        sel = radius == r
        ax_E.semilogx(E[sel], deflection[sel], "o-", label=f"r = {r:g} m")
    ax_E.set(xlabel="Young's modulus E (Pa)", ylabel="tip deflection (m)")
    ax_E.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax_E.legend()
    for e in np.unique(E):
        sel = E == e
        ax_r.plot(radius[sel], deflection[sel], "o-", label=f"E = {e:.3g} Pa")
    ax_r.set(xlabel="radius r (m)", ylabel="tip deflection (m)")
    ax_r.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.0, 0.5))
    name = read_metadata(table)["spec"].get("name", "sweep")
    fig.suptitle(f"pcs-sym sweep {name}.toml: {len(rows)} static equilibria")
    save_figure(fig, args.out, dpi=110)
    print(args.out)


if __name__ == "__main__":
    main()
