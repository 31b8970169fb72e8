"""Convergence of pcs-sym towards beam theory: prints markdown tables for the README.

    python benchmarks/validation.py [--sections 1 2 4 8 16 20]

Rod: L = 1 m, r = 0.01 m, E = 1 MPa (2e8 Pa for the own-weight case, w L^3/EI = 1.96),
nu = 0.3, rho = 1000 kg/m^3, planar strain modes, 3 Gauss points per section. The
references are the independent ones of pcs_sym/references.py (numpy/scipy only):

* continuum table: relative error of the small-load tip deflection against
  Euler-Bernoulli P L^3/(3 EI) (expected deficit 1/(4 N^2) minus a 2e-4 shear term),
  tip-position error / L against the elastica for P L^2/EI = 1 and for own weight, and
  relative errors of the first two bending frequencies against Euler-Bernoulli;
* discretization table: deviation from what PCS with N sections must give exactly (the
  small-load closed form, the independent planar PCS equilibrium solver, the
  Rayleigh-Ritz model with the PCS trial space). These should be at round-off or solver
  tolerance level.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from tqdm import tqdm

import pcs_sym
from pcs_sym import references as ref
from pcs_sym.validation_suite import cantilever_model

LENGTH, RADIUS, NU, RHO, GRAVITY = 1.0, 0.01, 0.3, 1000.0, 9.81
YOUNG, YOUNG_OWN_WEIGHT = 1e6, 2e8


def properties(E):
    A, Iz = np.pi * RADIUS**2, np.pi * RADIUS**4 / 4
    return {
        "EI": E * Iz,
        "EA": E * A,
        "GA": E / (2 * (1 + NU)) * A,
        "rho_A": RHO * A,
        "rho_I": RHO * Iz,
    }


def build(N, *, E=YOUNG, gravity=(0.0, 0.0, 0.0), force=None):
    """The cantilever of ``pcs-sym validate``'s analytic cases (the same rod)."""
    return cantilever_model(N, E=E, gravity=gravity, force=force)


def tip_xy(model):
    st = pcs_sym.solve_statics(model)
    if not st.converged:
        raise RuntimeError(f"statics did not converge: {st.message}")
    return st.tip_position[:2]


def run(sections):
    p, pw = properties(YOUNG), properties(YOUNG_OWN_WEIGHT)
    P_small, P_large = 3e-4 * p["EI"] / LENGTH**2, p["EI"] / LENGTH**2
    w = pw["rho_A"] * GRAVITY
    eb = ref.euler_bernoulli_tip_deflection(P_small, LENGTH, p["EI"])
    elastica = ref.elastica_tip_load(LENGTH, p["EI"], P_large).tip
    own = ref.elastica_distributed_load(LENGTH, pw["EI"], w).tip * np.array([1.0, -1.0])
    f_eb = ref.cantilever_bending_frequencies(LENGTH, p["EI"], p["rho_A"], 2)
    rows = []
    for N in tqdm(sections, desc="sections", file=sys.stderr):
        t0 = time.perf_counter()
        ell = np.full(N, LENGTH / N)
        small = tip_xy(build(N, force=(0.0, P_small, 0.0)))[1]
        large = tip_xy(build(N, force=(0.0, P_large, 0.0)))
        weight = tip_xy(build(N, E=YOUNG_OWN_WEIGHT, gravity=(0.0, -GRAVITY, 0.0)))
        freqs = np.asarray(pcs_sym.natural_modes(build(N), count=2).frequencies_hz)
        # discretization-exact references
        small_pcs = ref.timoshenko_pcs_linear_tip_deflection(P_small, ell, p["EI"], p["GA"])
        large_pcs = ref.planar_pcs_statics(
            ell, p["EI"], p["EA"], p["GA"], tip_force=(0.0, P_large)
        ).tip
        weight_pcs = ref.planar_pcs_statics(
            ell, pw["EI"], pw["EA"], pw["GA"], distributed_force=(0.0, -w)
        ).tip
        n_bend = 2 if N > 1 else 1  # one section has a single bending mode (kz)
        ritz = ref.pcs_linear_bending_frequencies(
            ell, p["EI"], p["rho_A"], n_bend, GA=p["GA"], rho_I=p["rho_I"]
        )
        rows.append(
            {
                "N": N,
                "small_vs_eb": (small - eb) / eb,
                "quarter": -1 / (4 * N**2),
                "large": np.linalg.norm(large - elastica) / LENGTH,
                "weight": np.linalg.norm(weight - own) / LENGTH,
                "f": freqs[:n_bend] / f_eb[:n_bend] - 1,
                "d_small": abs(small / small_pcs - 1),
                "d_large": np.linalg.norm(large - large_pcs) / LENGTH,
                "d_weight": np.linalg.norm(weight - weight_pcs) / LENGTH,
                "d_f": np.max(np.abs(freqs[:n_bend] / ritz[:n_bend] - 1)),
                "seconds": time.perf_counter() - t0,
            }
        )
    return rows


def markdown(rows):
    def f2(r):
        return f"{r['f'][1]:+.2e}" if len(r["f"]) > 1 else "—"

    out = [
        "Errors against beam theory (continuum):",
        "",
        "| N | small tip load δ vs EB | −1/(4N²) | P L²/EI = 1, ‖Δtip‖/L | own weight, ‖Δtip‖/L "
        "| f₁ vs EB | f₂ vs EB |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['N']} | {r['small_vs_eb']:+.3e} | {r['quarter']:+.3e} | {r['large']:.2e} "
            f"| {r['weight']:.2e} | {r['f'][0]:+.2e} | {f2(r)} |"
        )
    out += [
        "",
        "Deviation from the discretization-exact references (what PCS with N sections must give):",
        "",
        "| N | small load, rel. | P L²/EI = 1, ‖Δtip‖/L | own weight, ‖Δtip‖/L "
        "| frequencies, rel. | time (s) |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['N']} | {r['d_small']:.1e} | {r['d_large']:.1e} | {r['d_weight']:.1e} "
            f"| {r['d_f']:.1e} | {r['seconds']:.1f} |"
        )
    return "\n".join(out)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sections", type=int, nargs="+", default=[1, 2, 4, 8, 16, 20])
    args = parser.parse_args(argv)
    print(markdown(run(args.sections)))


if __name__ == "__main__":
    main()
