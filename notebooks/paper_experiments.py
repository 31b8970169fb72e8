# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # The paper's experiments with pcs-sym
#
# Molu, Chen and Sedal regulate the strains of a 4-section octopus arm under a
# constant tip load with PD/PID laws. This notebook builds the arm, runs two of
# the experiments (b1: position control without gravity compensation, b2: with
# it) in both readings of the paper's control input, and compares the
# simulated offset with the equilibrium the closed loop must settle to.
# `pcs-sym paper --out DIR` runs all eight.
#
# Set `PCS_SYM_QUICK=1` for a short horizon (the tests do).

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

import pcs_sym
from pcs_sym.paper import EXPERIMENTS, experiment_config, run_experiment, steady_state_error
from pcs_sym.plotting import plot_strains

QUICK = os.environ.get("PCS_SYM_QUICK") == "1"
T = 3.0 if QUICK else 25.0
model = pcs_sym.build_model(experiment_config(EXPERIMENTS["b2"]))
print(f"n = {model.n} strain coordinates, mass {model.config.rod.mass:.2f} kg")

# %% [markdown]
# ## Gravity-compensated position control (b2)
# u = −Kp q̃ − K_D q̇ − F(q) − N(q) Ad⁻¹_{g_r} 𝒢, with the commanded u replacing the
# internal forces τ(q) (the paper's reading).

# %%
traj, metrics, model, ref = run_experiment("b2", T=T, model=model)
print({k: metrics[k] for k in ("steady_state_error", "wall_time_s", "rhs_evaluations", "success")})
fig = plot_strains(traj, model, reference=0.5, title=EXPERIMENTS["b2"].title)
fig.savefig("paper_b2.png", dpi=100)
plt.close(fig)

# %% [markdown]
# ## Without gravity compensation (b1), both readings
# The closed loop at rest solves F + G + B u(q, 0) − K q = 0; its root is the
# offset the simulation must approach.

# %%
rows = []
for reading in ("paper", "physical"):
    tr, m, _, r = run_experiment("b1", T=T, reading=reading, model=model)
    rows.append((reading, steady_state_error(tr, r, rate=False), m["wall_time_s"]))
for reading, err, wall in rows:
    print(f"b1 {reading:>8}: relative steady-state error {err:8.3f}   ({wall:.1f} s wall)")

# %% [markdown]
# Both readings leave offsets far above the paper's ~20 %: the arm weighs
# ≈ 490 N (616 N per metre) against Kp = 4 per unit strain, so uncompensated
# gravity dominates. The paper's own code ran with gravity switched off (see
# docs/control.md).

# %%
assert traj.success and np.isfinite(metrics["steady_state_error"])
