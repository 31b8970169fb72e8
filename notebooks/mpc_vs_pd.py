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
# # Nonlinear MPC of a cable-driven PCS arm, against the paper's PD and PID and an LQR
#
# The paper (Molu, Chen and Sedal) controls the octopus arm with PD and PID laws written
# for *generalized forces*: every strain has its own actuator and the actuator may push or
# pull. A real cable arm has a handful of cables that can only pull, 0 ≤ T ≤ T_max, and
# produces the generalized force B(q) T in as many directions as it has cables. This notebook
# puts the paper's laws on such an arm — mapped to tensions by least squares and clipped —
# next to a nonlinear MPC that plans in tensions directly (`ocp`), and an LQR.
#
# **The arm.** The paper's arm (4 × 0.2 m, r = 0.1 m, E = 110 kPa) with planar strains
# (kz, ex, ey per section, n = 12), the paper's 10 N tip load, and four cables at ±5 cm:
# one antagonistic pair to the tip, one to mid-length, T_max = 200 N. Under the paper's
# gravity this 50 kg arm cannot be held by cables at all (its weight needs ≈ 4 kN of tension,
# more than its axial stiffness EA ≈ 3.5 kN), so it moves in a horizontal plane: gravity is
# normal to the plane of motion and does no work in it.
#
# **The controllers.**
#
# * **MPC**: `ocp.MPCController` — horizon 10 × 0.1 s, Radau collocation (degree 2) of the
#   full PCS model in inverse-dynamics form, terminal cost from the discrete LQR
#   (`control.dlqr`) of the linearization, one Gauss–Newton real-time iteration per sample
#   (condensed QP, active set), warm-started from the shifted previous plan. Sampled at
#   10 Hz with a zero-order hold.
# * **PD / PID**: the paper's gravity-compensated laws (Kp 4, Kd 5.5, Ki 0.5; the "paper
#   reading", whose command includes K q + V q̇), mapped to tensions by least squares on
#   B(q) and clipped to [0, T_max]. They run in **continuous time**: sampled with a
#   zero-order hold they are unstable at any period we tried (see the last section).
# * **LQR**: python-control `lqr` on the linearization at the target with the MPC's
#   weights — its tip term J_pᵀ W_tip J_p included (`tasks.lqr_weights`) — tensions
#   clipped; continuous time.
#
# Every law is measured the same way: tip error RMS and max, steady-state error, effort,
# the largest bound violation of the tensions it *asked for* (before any clip) and the
# share of its samples that were clipped, and the wall time of the whole law call.
#
# The plant is the full model integrated by `pcs_sym.simulate` (BDF, exact Jacobian,
# rtol 1e-6). Set `PCS_SYM_QUICK=1` for a short run; figures go to `$PCS_SYM_FIGURES`
# (default `./figures`).

# %%
import os
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ocp  # noqa: E402
import pcs_sym  # noqa: E402
from ocp import tasks  # noqa: E402

QUICK = os.environ.get("PCS_SYM_QUICK", "0") == "1"
FIGURES = Path(os.environ.get("PCS_SYM_FIGURES", "figures"))
FIGURES.mkdir(parents=True, exist_ok=True)
SETPOINT_TIME = 3.0 if QUICK else 5.0
TRACKING_TIME = 4.0 if QUICK else 8.0
start = time.perf_counter()

model = pcs_sym.build_model(tasks.default_config())
print(f"n = {model.n} strains, {model.n_u} cables, mass {model.config.rod.mass:.1f} kg")
print("available OCP solvers:", ", ".join(ocp.available_solvers()))


def table(results, task_name):
    """A markdown table of the metrics of every law (the `laws` entries of `pcs-sym mpc`)."""
    head = (
        "| law | settling (s) | steady-state error | tip error RMS (mm) | max (mm) "
        "| effort RMS (N) | requested violation (N) | clipped | compute median / max (ms) |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for law, m in results.items():
        settle = m["settling_time_s"]
        settle_s = (
            "—"
            if task_name != "setpoint"
            else ("never" if not np.isfinite(settle) else f"{settle:.2f}")
        )
        ct = m["compute_ms"]
        lines.append(
            f"| {law} | {settle_s} | {m['steady_state_error']:.2g} | "
            f"{1e3 * m['tip_error_rms_m']:.1f} | {1e3 * m['tip_error_max_m']:.0f} | "
            f"{m['effort_rms_N']:.0f} | {m['requested_violation_N']:.2g} | "
            f"{100 * m['clipped_fraction']:.0f} % | {ct['median']:.3g} / {ct['max']:.3g} |"
        )
    print("\n".join(lines))
    return lines


# %% [markdown]
# ## The optimal-control problem and its solvers
#
# One OCP of the setpoint task, transcribed by Radau collocation (the MPC's choice: the
# arm's viscous stretch and shear modes reach |λ| ≈ 1e3 s⁻¹, and collocation is L-stable)
# and by RK4 multiple shooting (which needs ≈ 50 substeps per 0.1 s interval on this arm
# to stay inside RK4's stability region: `ocp.rk4_steps_for`; the two transcriptions are
# checked against each other in `tests/test_ocp.py` on a smaller arm). The collocation
# NLP is solved to convergence by IPOPT (exact, block-diagonal Hessian), by fatrop when
# available (full run only: without a user Hessian it is slow here), and by repeated
# real-time iterations — whose fixed point is the same KKT point.

# %%
task = tasks.setpoint_task(model, duration=SETPOINT_TIME)
problem = tasks.setpoint_ocp(task)
print(task.description)
print(f"RK4 substeps per interval for stability: {ocp.rk4_steps_for(problem, task.q_lin)}")
tr = ocp.transcribe(problem, "collocation", degree=2)
print(f"collocation NLP: {tr.n_w} variables, {tr.n_g} equality constraints")
refs = problem.reference(task.q_lin, u_ref=task.u_lin)
guess = tr.initial_guess(task.x0, task.u_lin)
ipopt_sol = ocp.OCPSolver(tr, "ipopt").solve(task.x0, refs, guess)
print(
    f"IPOPT : {ipopt_sol.status}, {ipopt_sol.iterations} iterations, "
    f"{ipopt_sol.solve_time_s:.2f} s, cost {ipopt_sol.cost:.6f}"
)
if "fatrop" in ocp.available_solvers() and not QUICK:
    # expand: SX instead of MX for the AD of the Hessian (≈ 1 s instead of ≈ 19 s).
    fat = ocp.OCPSolver(tr, "fatrop", options={"expand": True}).solve(task.x0, refs, guess)
    print(
        f"fatrop: status {fat.status!r} (success {fat.success}), {fat.iterations} iterations, "
        f"{fat.solve_time_s:.1f} s,"
        f" cost {fat.cost:.6f}, max |w − w_ipopt| = {np.max(np.abs(fat.w - ipopt_sol.w)):.1e}"
    )
rti = ocp.OCPSolver(tr, "rti")
w = guess
for _ in range(12):
    step = rti.solve(task.x0, refs, w)
    w = step.w
print(
    f"RTI   : 12 Gauss-Newton steps from the cold guess, max |w − w_ipopt| = "
    f"{np.max(np.abs(w - ipopt_sol.w)):.1e}; one step "
    f"{1e3 * step.solve_time_s:.1f} ms (interval Jacobians "
    f"{1e3 * step.extras['jacobians_s']:.1f} ms, to NumPy {1e3 * step.extras['to_numpy_s']:.1f}"
    f" ms, condensing {1e3 * step.extras['condensing_s']:.1f} ms, QP "
    f"{1e3 * step.extras['qp_s']:.1f} ms)"
)

# %% [markdown]
# ## Task 1: a setpoint under the tip load
#
# From rest, bent by the 10 N load (all tensions zero), to the shape that T* = (0, 100, 0,
# 50) N hold — the arm bent the other way, the tip 0.25 m from where it starts. The target
# is an equilibrium of admissible tensions, so it is reachable; two cables are slack there.

# %%
setpoint = tasks.compare(task, problem, laws=("MPC", "PD", "PID", "LQR"))
setpoint_table = table(setpoint, "setpoint")

# %%
fig, axes = plt.subplots(1, 3, figsize=(14, 3.8), constrained_layout=True)
for law, m in setpoint.items():
    run = m["run"]
    err = np.linalg.norm(run.tip_position - task.p_d(run.t), axis=1)
    axes[0].plot(run.t, 1e3 * err, label=law)
axes[0].set_xlabel("t (s)")
axes[0].set_ylabel("tip error (mm)")
axes[0].set_yscale("log")
axes[0].set_ylim(1e-2, 400)
axes[0].legend()
axes[0].set_title("setpoint: ‖p_WT − p*‖")
for law, ls in (("MPC", "-"), ("PD", "--")):
    run = setpoint[law]["run"]
    for j in range(model.n_u):
        axes[1].plot(run.t, run.u[:, j], ls, color=f"C{j}", lw=1.2, label=f"{law} T{j + 1}")
axes[1].axhline(tasks.T_MAX, color="k", lw=0.6)
axes[1].set_xlabel("t (s)")
axes[1].set_ylabel("tension (N)")
axes[1].legend(fontsize=7, ncol=2)
axes[1].set_title("tensions (T_max = 200 N)")
for law in ("MPC", "PD", "LQR"):
    run = setpoint[law]["run"]
    bb = np.asarray(model.backbone(run.q[-1]))
    axes[2].plot(bb[1], -bb[0], label=f"{law}, t = {run.t[-1]:g} s")
bb0 = np.asarray(model.backbone(task.x0[: model.n]))
bbt = np.asarray(model.backbone(task.q_lin))
axes[2].plot(bb0[1], -bb0[0], "k:", label="start")
axes[2].plot(bbt[1], -bbt[0], "k--", lw=2, alpha=0.4, label="target")
axes[2].set_aspect("equal")
axes[2].set_xlabel("world y (m)")
axes[2].set_ylabel("−world x (m)")
axes[2].legend(fontsize=7)
axes[2].set_title("shapes (plane of motion)")
fig.savefig(FIGURES / "mpc_setpoint.png", dpi=120)
plt.close(fig)

# %% [markdown]
# The MPC drives the nearest cable to T_max at once and lets it go before the arm arrives;
# the clipped PD pulls much less hard at first (its command is the paper's Kp q̃ on the
# strains, projected onto four cables) and is still converging when the run ends, and the
# PID's integral overshoots. The LQR (the MPC's own weights, continuous time) is close to
# the MPC here: the bounds bind only briefly on this task, and the MPC's advantage is the
# constraint handling and the preview, which the next task needs.
#
# ## Task 2: tracking a tip curve
#
# The tip follows the closed curve traced by the equilibria of a periodic tension sweep
# (period 4 s) — quasi-static, so every law has the strain reference, its rate and the
# tension feedforward. The MPC also sees the tip reference over its 1 s horizon.

# %%
track = tasks.tracking_task(model, duration=TRACKING_TIME)
track_problem = tasks.tracking_ocp(track)
print(track.description, f"(Fourier fit error {track.extras['fourier_fit_error']:.1e})")
tracking = tasks.compare(track, track_problem, laws=("MPC", "PD", "PID", "LQR"))
tracking_table = table(tracking, "tracking")

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 4), constrained_layout=True)
t_fine = np.linspace(0, track.extras["period"], 200)
p_ref = track.p_d(t_fine)
axes[0].plot(p_ref[:, 0], p_ref[:, 1], "k", lw=3, alpha=0.3, label="reference")
for law, m in tracking.items():
    run = m["run"]
    axes[0].plot(run.tip_position[:, 0], run.tip_position[:, 1], lw=1, label=law)
    err = np.linalg.norm(run.tip_position - track.p_d(run.t), axis=1)
    axes[1].plot(run.t, 1e3 * err, label=law)
axes[0].set_xlabel("world x (m)")
axes[0].set_ylabel("world y (m)")
axes[0].legend(fontsize=8)
axes[0].set_title("tip path (axes not to scale)")
axes[1].set_xlabel("t (s)")
axes[1].set_ylabel("tip error (mm)")
axes[1].legend(fontsize=8)
axes[1].set_title("tracking error")
fig.savefig(FIGURES / "mpc_tracking.png", dpi=120)
plt.close(fig)

# %% [markdown]
# ## Computation delay
#
# A real-time iteration takes tens of milliseconds, so its input cannot act at the instant
# its state was measured. With `delay=True` the input computed from x(t_k) is applied over
# [t_{k+1}, t_{k+2}) and the MPC plans for it (its first interval's input is fixed to the
# one already sent, and it returns the second). The continuous-time baselines are not
# delayed (their ≈ 0.03 ms call is not modelled). `pcs-sym mpc --delay` runs the same.

# %%
setpoint_delay = tasks.compare(task, problem, laws=("MPC",), delay=True)
tracking_delay = tasks.compare(track, track_problem, laws=("MPC",), delay=True)
delay_table = table(
    {
        "MPC setpoint": setpoint["MPC"],
        "MPC setpoint, delay": setpoint_delay["MPC"],
        "MPC tracking": tracking["MPC"],
        "MPC tracking, delay": tracking_delay["MPC"],
    },
    "delay",
)

# %% [markdown]
# ## Robustness: the real arm is 10 % stiffer
#
# The plant's Young's modulus (every stiffness, bending to shear) is 10 % above the
# model's; every controller keeps the nominal model. Nothing integrates the error in the MPC
# (it has no disturbance model), so it keeps a steady-state offset — below the PD's, but
# not below the LQR's, whose higher feedback gain on the strains rejects more of it.

# %%
mismatch = tasks.compare(task, problem, laws=("MPC", "PD", "LQR"), stiffness_error=0.1)
mismatch_table = table(mismatch, "setpoint")

# %% [markdown]
# ## Why the PD runs in continuous time
#
# In the paper reading the PD's command contains K q + V q̇, which cancels the viscous
# damping of the stiff stretch and shear modes in the actuated directions. Linearized at the
# target (with the unclipped least-squares map), the continuous closed loop is stable but
# has eigenvalues of modulus ≈ 1e4 s⁻¹; a zero-order hold of period Δ is stable only if
# every eigenvalue of the sampled loop lies in the unit disc, which fails for every Δ from
# 1 ms to 100 ms.

# %%
import casadi as ca  # noqa: E402

from ocp.baselines import CableMappedPD, generalized_twin  # noqa: E402
from pcs_sym.modal import linearize  # noqa: E402

twin = generalized_twin(model)
pd = CableMappedPD(
    model,
    twin,
    Kp=4.0,
    Kd=5.5,
    reference=task.strain_reference,
    u_min=np.zeros(4),
    u_max=np.full(4, np.inf),
)
qs, dqs = ca.SX.sym("q", model.n), ca.SX.sym("dq", model.n)
u_gen, _ = pd.generalized_command(0.0, qs, dqs, ca.SX(0, 1))
B = model.B(qs)
T_ls = ca.solve(ca.mtimes(B.T, B), ca.mtimes(B.T, u_gen))
K_T = ca.Function("KT", [qs, dqs], [ca.jacobian(T_ls, ca.vertcat(qs, dqs))])
x_star = np.concatenate([task.q_lin, np.zeros(model.n)])
KT = -np.asarray(K_T(task.q_lin, np.zeros(model.n)))
A, Bl = linearize(model, task.q_lin, task.u_lin)
ev = np.linalg.eigvals(A - Bl @ KT)
print(f"continuous PD loop: max Re λ = {ev.real.max():.3f} /s, max |λ| = {np.abs(ev).max():.0f} /s")
periods = [1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1]
radii = []
for dt in periods:
    Ad, Bd = ocp.discretize(A, Bl, dt)
    radii.append(np.max(np.abs(np.linalg.eigvals(Ad - Bd @ KT))))
    print(f"  ZOH period {1e3 * dt:5.0f} ms: spectral radius {radii[-1]:.3f}")
fig, ax = plt.subplots(figsize=(5, 3.4), constrained_layout=True)
ax.semilogx(1e3 * np.array(periods), radii, "o-")
ax.axhline(1.0, color="k", lw=0.6)
ax.set_xlabel("sample period (ms)")
ax.set_ylabel("spectral radius of the sampled PD loop")
fig.savefig(FIGURES / "mpc_sampled_pd.png", dpi=120)
plt.close(fig)

# %% [markdown]
# ## Summary
#
# On both tasks the MPC tracks better than the paper's PD and PID mapped to cables, and
# keeps the tensions it asks for in [0, T_max] (the others ask for tensions far outside and
# are clipped), with every step computed within the 0.1 s sample time. The LQR with the same
# weights is competitive on the setpoint and has about twice the MPC's tip error on the
# trajectory, where the MPC's preview and nonlinear prediction pay off. Applying each input
# one sample late costs the delay-aware MPC little.

# %%
print(f"notebook ran in {time.perf_counter() - start:.0f} s (quick = {QUICK})")
for name, res in (("setpoint", setpoint), ("tracking", tracking)):
    mpc_err, pd_err = res["MPC"]["tip_error_rms_m"], res["PD"]["tip_error_rms_m"]
    assert mpc_err < pd_err, f"{name}: MPC {mpc_err:.4f} m vs PD {pd_err:.4f} m"
    assert res["MPC"]["requested_violation_N"] <= 1e-6
    assert res["MPC"]["failed_steps"] == 0
for res in (setpoint_delay, tracking_delay):
    assert res["MPC"]["requested_violation_N"] <= 1e-6 and res["MPC"]["failed_steps"] == 0
