# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # The arm in do-mpc, next to `ocp`'s MPC, on the same task
#
# `pcs_sym.interop.to_do_mpc(model)` hands the PCS model to [do-mpc](https://www.do-mpc.com):
# states (q, q̇), the cable tensions as inputs, ẋ = (q̇, fd(q, q̇, u)) from the symbolic
# forward dynamics, and the tip position as an auxiliary expression. This notebook runs
# do-mpc's MPC (orthogonal collocation, IPOPT with exact Hessians, one full solve per sample)
# on the setpoint task of `ocp.tasks` — the planar 4-section arm with four cables,
# 0 ≤ T ≤ 200 N, the paper's 10 N tip load, in a horizontal plane — next to `ocp`'s MPC
# (Radau collocation, one real-time iteration per sample, LQR terminal cost) on the same task,
# horizon and sample time, and compares cost, solve time and tracking with `ocp`'s own
# metrics. do-mpc's stage cost is `ocp`'s setpoint cost, Q_q ‖q − q*‖² + Q_dq ‖q̇‖²
# + R ‖T − T*‖²; its terminal cost is 10× the state part (no LQR tail).
#
# The plant for do-mpc is its own simulator (CVODES, rtol 1e-6) on the same model, with
# five output samples per control period as `ocp` records. Set `PCS_SYM_QUICK=1` for a
# short run; figures go to `$PCS_SYM_FIGURES` (default `./figures`).

# %%
import os
import time
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import casadi as ca  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

warnings.filterwarnings("ignore", module="do_mpc")  # its optional-feature notices
import do_mpc  # noqa: E402

import pcs_sym  # noqa: E402
from ocp import tasks  # noqa: E402
from pcs_sym.interop import apply_actuator_bounds, to_do_mpc  # noqa: E402
from pcs_sym.render import render  # noqa: E402
from pcs_sym.simulate import Trajectory  # noqa: E402

QUICK = os.environ.get("PCS_SYM_QUICK", "0") == "1"
FIGURES = Path(os.environ.get("PCS_SYM_FIGURES", "figures"))
FIGURES.mkdir(parents=True, exist_ok=True)
DURATION = 0.4 if QUICK else 3.0
HORIZON = 4 if QUICK else 10
SAMPLE = 0.1
OUTPUTS = 5  # plant samples per control period
start = time.perf_counter()


def show(path):
    """Display a saved figure inline when run as a notebook (a no-op as a script)."""
    try:
        from IPython import get_ipython
        from IPython.display import Image, display
    except ImportError:
        return
    if get_ipython() is not None:
        display(Image(filename=str(path)))


model = pcs_sym.build_model(tasks.default_config())
task = tasks.setpoint_task(model, duration=DURATION)
print(task.description)
print(f"n = {model.n}, {model.n_u} cables, horizon {HORIZON} × {SAMPLE} s, run {DURATION} s")

# %% [markdown]
# ## `ocp`'s MPC

# %%
problem = tasks.setpoint_ocp(task, horizon=HORIZON, sample_time=SAMPLE)
ocp_result = tasks.compare(task, problem, laws=("MPC",), outputs_per_sample=OUTPUTS)["MPC"]
print({k: v for k, v in ocp_result.items() if k != "run"})

# %% [markdown]
# ## do-mpc's MPC on `to_do_mpc(model)`

# %%
w = tasks.SETPOINT_WEIGHTS
q_star, T_star = task.q_lin, task.u_lin
dm = to_do_mpc(model)
q, dq, u = dm.x["q"], dm.x["dq"], dm.u["u"]
state_cost = w["Q_q"] * ca.sumsqr(q - q_star) + w["Q_dq"] * ca.sumsqr(dq)
mpc = do_mpc.controller.MPC(dm)
mpc.set_param(
    n_horizon=HORIZON,
    t_step=SAMPLE,
    state_discretization="collocation",
    collocation_type="radau",
    collocation_deg=2,
    collocation_ni=1,
    nlpsol_opts={"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"},
)
mpc.set_objective(lterm=state_cost + w["R"] * ca.sumsqr(u - T_star), mterm=10 * state_cost)
apply_actuator_bounds(mpc, model)  # cables pull: T ≥ 0
mpc.bounds["upper", "_u", "u"] = task.u_max
t0 = time.perf_counter()
mpc.setup()
setup_s = time.perf_counter() - t0
print(f"do-mpc NLP set up in {setup_s:.1f} s")

sim = do_mpc.simulator.Simulator(dm)
sim.set_param(t_step=SAMPLE / OUTPUTS, integration_tool="cvodes", abstol=1e-8, reltol=1e-6)
sim.setup()
x = task.x0.reshape(-1, 1)
sim.x0, mpc.x0 = x, x
mpc.set_initial_guess()
ts, xs, us, solve_s, statuses = [0.0], [x.ravel()], [], [], []
for k in range(int(round(DURATION / SAMPLE))):
    t0 = time.perf_counter()
    u_k = mpc.make_step(x)
    solve_s.append(time.perf_counter() - t0)
    statuses.append(mpc.solver_stats["return_status"])
    for j in range(OUTPUTS):
        us.append(u_k.ravel())
        x = sim.make_step(u_k)
        ts.append(k * SAMPLE + (j + 1) * SAMPLE / OUTPUTS)
        xs.append(np.asarray(x).ravel())
us.append(us[-1])
X, U = np.array(xs), np.array(us)
n = model.n
tips = np.array([np.asarray(model.tip_pose(xk[:n]))[:3, 3] for xk in X])
ok = all(s in ("Solve_Succeeded", "Solved_To_Acceptable_Level") for s in statuses)
run = Trajectory(
    t=np.array(ts),
    q=X[:, :n],
    dq=X[:, n:],
    z=np.zeros((len(ts), 0)),
    u=U,
    tip_position=tips,
    n_rhs=0,
    n_steps=len(solve_s),
    wall_time_s=float(np.sum(solve_s)),
    success=ok,
    message=", ".join(sorted(set(statuses))),
    method="do-mpc",
    extras={"law_eval_s": float(np.median(solve_s))},
)
do_mpc_result = tasks.metrics(task, run)
do_mpc_result["compute_time_ms"] = {
    "median": 1e3 * float(np.median(solve_s)),
    "max": 1e3 * float(np.max(solve_s)),
}
print({k: v for k, v in do_mpc_result.items()})

# %% [markdown]
# ## Cost, solve time and tracking
#
# The cost is the same integral for both runs, ∫ Q_q ‖q − q*‖² + Q_dq ‖q̇‖² + R ‖T − T*‖² dt
# over the plant samples (trapezoid rule); tracking is `ocp.tasks.metrics`' RMS tip error.


# %%
def run_cost(r):
    stage = (
        w["Q_q"] * np.sum((r.q - q_star) ** 2, axis=1)
        + w["Q_dq"] * np.sum(r.dq**2, axis=1)
        + w["R"] * np.sum((r.u - T_star) ** 2, axis=1)
    )
    return float(np.sum(0.5 * (stage[1:] + stage[:-1]) * np.diff(r.t)))


lines = [
    "| MPC | cost | tip error RMS (mm) | final (mm) | solve median / max (ms) | violation (N) |",
    "|---|---|---|---|---|---|",
]
for name, res in (("ocp (RTI)", ocp_result), ("do-mpc (IPOPT)", do_mpc_result)):
    r = res["run"] if "run" in res else run
    ct = res["compute_time_ms"]
    lines.append(
        f"| {name} | {run_cost(r):.4g} | {1e3 * res['tracking_error']:.1f} | "
        f"{1e3 * res['final_tip_error']:.1f} | {ct['median']:.3g} / {ct['max']:.3g} | "
        f"{res['constraint_violation']:.1g} |"
    )
print("\n".join(lines))
# IPOPT may relax a bound by 1e-8 relative (its bound_relax_factor): 2e-6 N at 200 N
assert run.success and np.all(U >= -1e-5) and np.all(U <= task.u_max + 1e-5)

# %% [markdown]
# ## The runs, and the arm at the end of do-mpc's run in 3-D

# %%
fig, ax = plt.subplots(figsize=(6.5, 3.2), constrained_layout=True)
for name, r in (("ocp (RTI)", ocp_result["run"]), ("do-mpc (IPOPT)", run)):
    err = np.linalg.norm(r.tip_position - task.p_d(r.t), axis=1)
    ax.plot(r.t, 1e3 * err, label=name)
ax.set_xlabel("time (s)")
ax.set_ylabel("tip error (mm)")
ax.grid(alpha=0.3)
ax.legend()
fig.savefig(FIGURES / "do_mpc_vs_ocp.png", dpi=110)
plt.close(fig)
show(FIGURES / "do_mpc_vs_ocp.png")
render(
    model,
    run.q[-1],
    path=FIGURES / "do_mpc_final.png",
    color="curvature",
    title=f"do-mpc, t = {run.t[-1]:.1f} s",
)
show(FIGURES / "do_mpc_final.png")
print(f"notebook ran in {time.perf_counter() - start:.0f} s (quick = {QUICK})")
