"""Figures of docs/contact.md (inverse statics, workspace and contact).

    python examples/reach_and_contact.py [--out docs/img]

1. `reach_workspace.png`: the tip workspace of a two-cable planar arm (256 Sobol samples of
   the tensions in [0, 5] N) with the least-effort reach solution for one target drawn on it.
2. `contact_sphere.png`: a cantilever resting on a sphere under its tip (side view), with the
   support force against the propped-cantilever value of beam theory.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import pcs_sym
from pcs_sym.atomic import save_figure
from pcs_sym.contact import contact_report
from pcs_sym.workspace import plot_workspace, sample_workspace


def reach_figure(out: Path) -> dict:
    cables = [
        {"kind": "cable", "offset": [0, 0.01, 0], "max": 5.0},
        {"kind": "cable", "offset": [0, -0.01, 0], "max": 5.0},
    ]
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2, "length": 0.4, "radius": 0.02, "strain_modes": "planar"},
        environment={"gravity": [0, 0, 0]},
        loads=[],
        actuators=cables,
    )
    model = pcs_sym.build_model(cfg)
    ws = sample_workspace(model, 256, seed=0)
    target = np.array([-0.05, 0.38, 0.0])
    res = pcs_sym.inverse_statics(model, target)
    plot_workspace(ws, out / "reach_workspace.png", model=model, reach=res, target=target)
    return {"u": res.u.tolist(), "tip_error": res.tip_error, "reachable": res.reachable}


def contact_figure(out: Path) -> dict:
    R, L, E, rho, nu = 0.01, 0.5, 1e9, 1000.0, 0.45
    I, A, G = np.pi * R**4 / 4, np.pi * R**2, E / (2 * (1 + nu))
    w = rho * A * 9.81
    free = w * L**4 / (8 * E * I) + w * L**2 / (2 * G * A)
    radius, top = 0.05, -0.4 * free
    sphere = {"kind": "sphere", "center": [L, 0, top - R - radius], "radius": radius}
    rod = {"sections": 10, "length": L, "radius": R, "youngs_modulus": E, "density": rho}
    rod.update(poisson_ratio=nu, strain_modes="planar", quadrature_points=3)
    cfg = pcs_sym.octopus_arm(
        rod=rod,
        base={"rotation": [[1, 0, 0], [0, 0, -1], [0, 1, 0]]},
        environment={"gravity": [0, 0, -9.81]},
        loads=[],
        actuators=[],
        obstacles=[sphere],
    )
    model = pcs_sym.build_model(cfg)
    st = pcs_sym.solve_statics(model)
    rep = contact_report(model, st.q)
    free_model = pcs_sym.build_model(pcs_sym.config_from_dict({"obstacles": []}, base=cfg))
    st_free = pcs_sym.solve_statics(free_model)
    P_ref = (free + st.tip_position[2]) / (L**3 / (3 * E * I) + L / (G * A))
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for m, s, style, label in (
        (free_model, st_free, "--", "without the sphere"),
        (model, st, "-", "resting on the sphere"),
    ):
        bb = np.asarray(m.backbone(s.q)).T
        line = ax.plot(bb[:, 0], 1e3 * bb[:, 2], style, lw=1.5, label=f"{label} (backbone)")[0]
        z_mm = 1e3 * bb[:, 2]
        ax.fill_between(bb[:, 0], z_mm - 1e3 * R, z_mm + 1e3 * R, color=line.get_color(), alpha=0.2)
    c = np.asarray(sphere["center"])
    phi = np.linspace(0, 2 * np.pi, 400)
    ax.fill(c[0] + radius * np.cos(phi), 1e3 * (c[2] + radius * np.sin(phi)), color="0.85")
    ax.set_ylim(1e3 * (top - 3 * R), 1e3 * R)
    ax.set_xlim(0, L + 0.06)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (mm; vertical exaggerated)")
    ax.text(0.01, 1e3 * (top - 2.5 * R), "bands: the rod's surface (±r)", fontsize=8)
    force = float(np.linalg.norm(rep["total_normal_force"]))
    ax.set_title(
        f"support force {force:.4f} N (beam theory {P_ref:.4f} N), "
        f"penetration {rep['max_penetration'] / R:.2%} of r",
        fontsize=9,
    )
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, out / "contact_sphere.png", dpi=120)
    plt.close(fig)
    return {"force": force, "reference": P_ref, "penetration_over_r": rep["max_penetration"] / R}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/img")
    out = Path(parser.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    print("reach:", reach_figure(out))
    print("contact:", contact_figure(out))


if __name__ == "__main__":
    main()
