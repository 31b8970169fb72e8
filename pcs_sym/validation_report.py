"""The report of ``pcs-sym validate``: a summary table (report.md) and the overlay figure
(validation.png: pcs-sym's tip trajectory over the published peers' on each published case),
both written atomically."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .atomic import save_figure, write_text
from .validation_suite import PEERS, PUBLISHED, CaseResult, peer_trajectories

__all__ = ["summary_table", "write_report"]

#: What the suite does not check yet (the report says so rather than leaving it out silently).
NOT_COVERED = (
    "Not in the suite: PyElastica's own validation cases; live "
    "trajectories of PyElastica and MuJoCo (with --peers they run live on the planar rod's "
    "equilibrium; SoRoMoX runs live on both PCS trajectories)."
)

_LABELS = {"soromox": "SoRoMoX", "sorosim": "SoRoSim", "pyelastica": "PyElastica"}


def summary_table(results: Sequence[CaseResult]) -> str:
    """The markdown table of the suite: one row per case."""
    lines = [
        "| case | error | tolerance | passed | convergence in N | reference |",
        "|---|---:|---:|:---:|---|---|",
    ]
    for r in results:
        conv = ", ".join(f"{row['N']}: {row['error']:.2e}" for row in r.convergence)
        if "distance_mm" in r.extra:
            conv = ", ".join(f"{_LABELS[p]} {d:.2f} mm" for p, d in r.extra["distance_mm"].items())
        if "defaults_distance_L" in r.extra:  # a live peer: in L, with each code's defaults
            conv = f"own defaults: {r.extra['defaults_distance_L']:.2e} L"
        unit = " mm" if "distance_mm" in r.extra else (" L" if "distance_L" in r.extra else "")
        lines.append(
            f"| `{r.id}` | {r.error:.3g}{unit} | {r.tolerance:.3g}{unit} "
            f"| {'yes' if r.passed else '**no**'} | {conv} | {r.reference} |"
        )
    return "\n".join(lines)


def _peer_table(results: Sequence[CaseResult]) -> str:
    rows = [r for r in results if "distance_mm" in r.extra]
    if not rows:
        return ""
    lines = [
        "Published runs: max over the run of the tip distance (mm; in L in brackets).",
        "",
        "| case | pcs-sym–SoRoMoX | pcs-sym–SoRoSim | pcs-sym–PyElastica "
        "| SoRoMoX–SoRoSim | SoRoMoX–PyElastica | SoRoSim–PyElastica |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        mm, in_L, pairs = (
            r.extra["distance_mm"],
            r.extra["distance_L"],
            r.extra["peer_distances_mm"],
        )
        ours = [f"{mm[p]:.2f} ({in_L[p]:.1e})" if p in mm else "—" for p in PEERS]
        mutual = [
            f"{pairs[f'{a}-{b}']:.2f}" if f"{a}-{b}" in pairs else "—"
            for a, b in itertools.combinations(PEERS, 2)
        ]
        lines.append(f"| `{r.id}` | {' | '.join(ours)} | {' | '.join(mutual)} |")
    return "\n".join(lines)


def _figure(results: Sequence[CaseResult], path: Path) -> Path | None:
    rows = [r for r in results if "trajectory" in r.extra]
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(rows), figsize=(6 * len(rows), 4), squeeze=False)
    styles = {"soromox": ":", "sorosim": "--", "pyelastica": "-."}
    for ax, r in zip(axes[0], rows, strict=True):
        peers = peer_trajectories(PUBLISHED[r.id][1])
        t, tip = r.extra["trajectory"]["t"], r.extra["trajectory"]["tip"]
        for k, (coord, color) in enumerate(zip("xyz", ("C0", "C1", "C2"), strict=True)):
            if np.allclose(tip[:, k], 0.0) and all(
                np.allclose(p[:, k], 0) for _, p in peers.values()
            ):
                continue  # a planar case has no y
            ax.plot(t, tip[:, k], color=color, lw=2.5, alpha=0.5, label=f"pcs-sym {coord}")
            for peer, (tp, pp) in peers.items():
                ax.plot(
                    tp,
                    pp[:, k],
                    color=color,
                    ls=styles[peer],
                    lw=1,
                    label=f"{_LABELS[peer]} {coord}",
                )
        ax.set(title=r.id, xlabel="t (s)", ylabel="tip coordinate (m)")
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path


def write_report(
    results: Sequence[CaseResult], out_dir: Path, peers: dict[str, str] | None = None
) -> dict[str, str]:
    """report.md and (with a published case) validation.png in ``out_dir``; their paths.
    ``peers`` (with --peers): peer → version or "not installed", one line each."""
    out_dir.mkdir(parents=True, exist_ok=True)
    figure = _figure(results, out_dir / "validation.png")
    failed = [r.id for r in results if not r.passed]
    parts = [
        "# pcs-sym validate",
        "",
        f"{len(results) - len(failed)} of {len(results)} cases passed"
        + (f"; failed: {', '.join(failed)}." if failed else "."),
        "",
        summary_table(results),
        "",
        _peer_table(results),
    ]
    if figure is not None:
        parts += ["", f"![tip trajectories]({figure.name})"]
    if peers:
        parts += ["", *(f"Live peer {p}: {v}." for p, v in peers.items())]
    parts += ["", NOT_COVERED]
    report = write_text(out_dir / "report.md", "\n".join(parts).rstrip() + "\n")
    paths = {"report": str(report)}
    if figure is not None:
        paths["figure"] = str(figure)
    return paths
