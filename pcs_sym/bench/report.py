"""What people read: the markdown tables of a run and the scaling plot.

``python -m pcs_sym.bench.tables FILE.json`` prints the page of a stored result
(:mod:`pcs_sym.bench.tables`); for ``pcs-sym bench``'s JSON that is :func:`markdown_report`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import save_figure

__all__ = ["REPORT_COMMAND", "header", "markdown_report", "scaling_plot"]

#: The command that prints a stored result's page (followed by the JSON's path).
REPORT_COMMAND = "python -m pcs_sym.bench.tables"


def scaling_plot(points: list[dict[str, Any]], fits: dict[str, float | None], path: Path) -> str:
    """Log-log plot of every timed quantity against N, with the fitted exponents (PNG).

    Written under a temporary name and renamed into place; returns the path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    labels = {
        "symbolic_s": "symbolic build (model + closed loop)",
        "fd_s": "fd(q, dq, u), one call from NumPy",
        "fd_vm_s": "fd, CasADi VM evaluation (Function.buffer)",
        "simulate_s": "simulate (BDF)",
        "compile_s": "compile (gcc)",
        "fd_compiled_s": "fd, compiled C evaluation (Function.buffer)",
    }
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    N = np.array([p["sections"] for p in points], dtype=float)
    for key, label in labels.items():
        t = np.array([p.get(key) or np.nan for p in points], dtype=float)
        if not np.any(np.isfinite(t)):
            continue
        p = fits.get(key)
        ax.loglog(
            N, t, "o-", label=f"{label}: $\\propto N^{{{p:.2f}}}$" if p is not None else label
        )
    ax.set_xlabel("sections N")
    ax.set_ylabel("seconds")
    ax.set_xticks(N, [str(int(n)) for n in N])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    ax.set_title("pcs-sym scaling with the number of sections")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return str(path)


_TITLES = {
    "bench": "`pcs-sym bench`: every case against a baseline of the same run",
    "sweep": "Sweep throughput: serial, Dask workers and a process pool",
    "kernels": "Kernel library: kernels inlined in the loop's C file vs compiled once and linked",
    "codegen-options": "Generated code by variant and flags: sizes, compile and per-call times",
    "jac-fd-profile": "Where the compiled `jac_fd` spends its time: its pieces compiled alone",
    "targets": "Speed targets: the first stored run and the latest of each case",
}


def header(source: str, what: str) -> str:
    """The lines above a generated table: its title and the command that prints it."""
    return (
        f"## {_TITLES[what]}\n\n"
        f"Generated from `{source}` by `{REPORT_COMMAND} {source}` (do not edit: rerun it).\n"
    )


def _g(x: Any, spec: str = ".3g") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, float, np.floating)):
        return format(float(x), spec) if np.isfinite(x) else "—"
    return str(x)


def markdown_report(result: dict[str, Any], source: str | None = None) -> str:
    """Markdown tables of a :func:`run_benchmarks` result (what the README shows).

    Parameters
    ----------
    result : dict
        The return value of :func:`run_benchmarks` (or its JSON).
    source : str, optional
        The path of the stored JSON: the page then starts with its title and the command
        that prints it (``python -m pcs_sym.bench.tables SOURCE``).

    Returns
    -------
    str
        One table per case group, with the machine and the command.
    """
    cases = {c["name"]: c for c in result["cases"]}
    m = result.get("machine", {})
    lines = [] if source is None else [header(source, "bench")]
    lines += [
        f"Measured {m.get('date', '?')} by `{result.get('command') or 'pcs-sym bench'}` on "
        f"{m.get('cpu', '?')} ({m.get('cores', '?')} cores, load average "
        f"{_g((m.get('load_average') or [None])[0], '.2f')} at the start), "
        f"Python {m.get('python', '?')}, CasADi {m.get('casadi', '?')}, "
        f"NumPy {m.get('numpy', '?')}; total {_g(result.get('total_s'), '.0f')} s.",
        "",
        "| id | case | seconds | baseline | baseline seconds | ratio | notes |",
        "|---|---|---:|---|---:|---:|---|",
    ]
    for c in result["cases"]:
        cid, note = c.get("id", ""), ""
        if "error" in c:
            note = f"**error**: {c['error']}"
        elif "skipped" in c:
            note = c["skipped"]
        elif cid == "realtime/arm-b2":
            note = f"fastest: {c['fastest']}"
        elif cid == "derivatives/jac-over-fd":
            note = f"n = {c['n']}; in CasADi's VM: {_g(c.get('ratio_vm'), '.1f')}×"
        elif cid.startswith("mpc/rti-step"):
            note = (
                f"median {_g(c['median_ms'], '.1f')} ms, max {_g(c['max_ms'], '.1f')} ms "
                f"over {c['steps']} steps"
            )
            if "cpu_ms" in c:  # runs since issue 26: CPU time and the parts of a step
                cpu, parts = c["cpu_ms"], c.get("breakdown_ms", {})
                note += (
                    f"; CPU median {_g(cpu['median'], '.2f')} ms, max {_g(cpu['max'], '.2f')} ms"
                    f"; {'generated C' if c.get('rti_compiled') else 'CasADi VM'}"
                )
                if parts:
                    note += "; parts (median wall ms): " + ", ".join(
                        f"{k} {_g(v, '.2f')}" for k, v in parts.items() if k != "to_numpy"
                    )
        elif cid.startswith("build/"):
            note = "symbolic build" + (" + cold compile" if c["includes_compile"] else "")
        elif "target_tip_error_L" in c:  # peer/mujoco-dynamics: both refined to a target
            err = c["tip_error_L"]
            met = "met" if c["equal_accuracy"] else "**not met**"
            note = (
                f"tip error / L ≤ {c['target_tip_error_L']:.0e} {met}"
                + (
                    f" (pcs-sym ≤ MuJoCo's, {c['pcs_target_tip_error_L']:.1e})"
                    if "pcs_target_tip_error_L" in c
                    else ""
                )
                + f": pcs-sym {c['pcs_sections']} sections {_g(err['pcs_sym'], '.1e')}, MuJoCo "
                f"{c['mujoco_elements']} segments {_g(err['peer'], '.1e')} (vs {c['reference']}, "
                f"its error estimates {_g(c['reference_error_estimate_L'], '.0e')}, "
                f"{_g(c.get('reference_extrapolation_change_L'), '.0e')})"
            )
        elif "tip_error_L" in c:
            err = c["tip_error_L"]
            note = (
                f"tip error / L: pcs-sym {_g(err['pcs_sym'], '.1e')}, peer "
                f"{_g(err['peer'], '.1e')} (vs {c.get('tip_error_reference', c.get('reference'))})"
            )
        elif c["name"].startswith("realtime"):
            note = (
                f"{c['rhs_evaluations']} RHS ({_g(c['rhs_per_simulated_second'], '.0f')}/s), "
                f"ss error {_g(c.get('steady_state_error'), '.1e')}"
            )
            if "compile_s" in c:
                note += f", compile {_g(c['compile_s'], '.1f')} s"
        elif cid == "rollouts/threads" and "cpu_s" in c:
            cpu, oth, call = c["cpu_s"], c["others_cores"], c["call_seconds"]
            note = (
                f"speedup {_g(c['speedup'], '.2f')}; CPU s 1 / 2 threads "
                f"{_g(cpu['1_thread'], '.3g')} / {_g(cpu['2_threads'], '.3g')}; other "
                f"processes' cores {_g(oth['1_thread'], '.2f')} / {_g(oth['2_threads'], '.2f')}; "
                f"whole call {_g(call['1_thread'], '.3g')} / {_g(call['2_threads'], '.3g')} s"
            )
            if "speedup_free_cores" in c:
                waits = [w[1] for w in c["workers_2_threads"]]
                note += (
                    f"; on free cores {_g(c['speedup_free_cores'], '.2f')} (CPU s of the 2 "
                    f"workers "
                    + ", ".join(_g(w[0], ".3g") for w in c["workers_2_threads"])
                    + f", each waiting up to {_g(max(waits, default=None), '.3g')} s for a core)"
                )
        elif c["name"].startswith("scaling"):
            note = f"t ∝ N^{_g(c.get('exponent'), '.2f')} (fit over N = " + ", ".join(
                str(p["sections"]) for p in c["points"]
            )
            note += ")"
        measured = "error" not in c and "skipped" not in c
        if cid == "peer/pyelastica-dynamics" and measured:
            note += (
                f"; max ‖Δtip‖/L between the codes {_g(c['tip_gap_max_over_L'], '.2e')} "
                f"(swing {_g(c['tip_swing_max_over_L'], '.2f')} L)"
            )
        elif cid == "peer/pyelastica-statics" and measured:
            note += "; " + (
                f"‖tip − elastica‖/L: pcs-sym {_g(c['pcs_vs_elastica_over_L'], '.1e')}, "
                f"PyElastica {_g(c['pyelastica_vs_elastica_over_L'], '.1e')}; "
                f"‖tip − Reissner‖/L: pcs-sym {_g(c['pcs_vs_reissner_over_L'], '.1e')} "
                f"({_g(c['pcs_2N_vs_reissner_over_L'], '.1e')} with 2N), PyElastica "
                f"{_g(c['pyelastica_vs_reissner_over_L'], '.1e')} "
                f"({_g(c['pyelastica_2n_vs_reissner_over_L'], '.1e')} with 2n)"
            )
        if c["name"] == "dcm: rhs" and measured:
            note = (
                f"Gauss-5 pcs-sym: ratio {_g(c['ratio_gauss5'], '.2e')}; "
                f"RHS at rest differs by {_g(c['rhs_at_rest_relative_difference'], '.2f')}"
            )
        elif c["name"] == "dcm: run" and measured:
            note = (
                f"final strains vs pcs-sym midpoint: "
                f"{_g(c['final_strain_relative_difference_vs_pcs_midpoint'], '.2e')} (relative)"
            )
        lines.append(
            f"| {cid} | {c['name']} | {_g(c['seconds'])} | {c['baseline']} | "
            f"{_g(c['baseline_seconds'])} | {_g(c['ratio'])} | {note} |"
        )
    details = cases.get("scaling: symbolic build", {}).get("details")
    if details:
        lines += [
            "",
            "| N | n | build (s) | closed loop + Jacobian (s) | fd per call (ms) | "
            "fd evaluation (ms) | fd instructions | simulate (s) | RHS |"
            + (" compile (s) | fd compiled (ms) |" if "compile_s" in details[0] else ""),
            "|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
            + ("---:|---:|" if "compile_s" in details[0] else ""),
        ]
        for p in details:
            row = (
                f"| {p['sections']} | {p['n']} | {_g(p['build_s'])} | "
                f"{_g(p['closed_loop_build_s'])} | {_g(1e3 * p['fd_s'])} | "
                f"{_g(1e3 * p['fd_vm_s'])} | {p['fd_instructions']} | "
                f"{_g(p['simulate_s'])} | {p['simulate_rhs']} |"
            )
            if "compile_s" in details[0]:
                fdc = p.get("fd_compiled_s")
                row += f" {_g(p.get('compile_s'))} | {_g(1e3 * fdc if fdc else None)} |"
            lines.append(row)
    return "\n".join(lines) + "\n"
