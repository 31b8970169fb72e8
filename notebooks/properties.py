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
# # The structural properties of the PCS model, checked numerically
#
# The paper ("Lagrangian Properties and Control of Soft Robots Modeled with Discrete
# Cosserat Rods", Section *Structural Properties of the PCS Model*) states four
# properties of the dynamics
#
# $$M(q)\ddot q + [C_1 + C_2]\dot q + D\dot q + Kq + V\dot q
#   = Bu + F + N\,\mathrm{Ad}^{-1}_{g_r}\mathcal{G}$$
#
# and proves them on paper:
#
# 1. $M(q)$ is symmetric positive definite;
# 2. $M(q) \ge m I$ for a positive constant $m$;
# 3. $\dot M - 2(C_1 + C_2)$ is skew-symmetric;
# 4. the dynamics are linear in a parameter vector, $\tau = Y(q, \dot q, \ddot q)\,\Theta$.
#
# This notebook measures each one on the paper's octopus arm (4 sections, 24 strain
# coordinates) with `pcs_sym.properties` and `pcs_sym.regressor`, and says which hold in
# which form. Every number below is a residual that could fail.
#
# Set `PCS_SYM_QUICK=1` for a short run (fewer samples, shorter trajectories); figures are
# written to `$PCS_SYM_FIGURES` (default `./figures`).

# %%
import os
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import pcs_sym  # noqa: E402
from pcs_sym import identification, properties  # noqa: E402

QUICK = os.environ.get("PCS_SYM_QUICK", "0") == "1"
FIGURES = Path(os.environ.get("PCS_SYM_FIGURES", "figures"))
FIGURES.mkdir(parents=True, exist_ok=True)
SAMPLES = 8 if QUICK else 50
ID_TIME = 0.5 if QUICK else 1.0
ID_SAMPLES = 500 if QUICK else 1000
NOISE_LEVELS = [1e-4] if QUICK else [1e-5, 1e-4, 1e-3]
start = time.perf_counter()

model = pcs_sym.build_model(pcs_sym.octopus_arm())
print(f"n = {model.n} strain coordinates, {len(model.theta_names)} parameters in Θ")


def arr(x):
    return np.asarray(x, dtype=float)


# %% [markdown]
# ## The check in one call
#
# `check_properties` draws seeded random states — every coordinate of $q$ uniform in
# $[-1, 1]$ (1/m for curvatures, dimensionless for stretch and shear), $\dot q \in [-1, 1]$,
# $\ddot q \in [-10, 10]$ — and adds the static equilibrium under the arm's own weight and
# its 10 N tip load. The same report is what `pcs-sym check --json` prints.

# %%
report = properties.check_properties(model, samples=SAMPLES, seed=0)
print(f"passed: {report.passed}   ({report.wall_time_s:.1f} s, {SAMPLES} samples)")
rows = [
    ("mass_symmetry", report.mass_symmetry),
    ("mass_min_eig", report.mass_min_eig),
    ("mass_max_eig", report.mass_max_eig),
    *[(f"skew[{k}]", v) for k, v in report.skew.items()],
    *[(f"mdot_identity[{k}]", v) for k, v in report.mdot_identity.items()],
    ("regressor_residual", report.regressor_residual),
    ("slotine_li_residual", report.slotine_li_residual),
    ("energy_balance", report.energy_balance),
]
for name, value in rows:
    claim = properties.PAPER_CLAIMS[name.split("[")[0]]
    print(f"{name:<26} {value:10.3e}   {claim}")
properties.plot_report(report, str(FIGURES / "properties_residuals.png"))

# %% [markdown]
# ## Properties 1 and 2: M symmetric, positive definite, bounded
#
# $M = \sum_k w_k J_k^\top \mathcal{M}_a J_k$ is symmetric to rounding and its smallest
# eigenvalue is positive at every sample. But Property 2 says more: a *uniform* bound
# $m > 0$ for all $q$. Scanning along rays of the strain space shows that this holds on
# bounded strain sets only: $\lambda_{\min}(M)$ decays as the curvature grows (the tangent
# operator of exp shrinks in the bending plane as the angle grows), and $\lambda_{\max}(M)$ grows
# with the stretch (a longer rod carries its mass farther). A section of zero length
# ($e_x = -1$) is *not* a singular point: its material points keep the velocities
# $X\dot e$, only their positions coincide.

# %%
kappas = np.logspace(-1, 3, 9 if QUICK else 25)
stretches = np.linspace(-1.0, 10.0, 12 if QUICK else 45)
bend = properties.mass_bounds_scan(model, kappas, modes="curvature")
grow = properties.mass_bounds_scan(model, stretches, modes="stretch")
print(f"λ_min at κ = {kappas[0]:g}: {bend[0, 0]:.3e};  at κ = {kappas[-1]:g}: {bend[-1, 0]:.3e}")
print(f"λ_max at ex = 0: {np.interp(0, stretches, grow[:, 1]):.3g};  at ex = 10: {grow[-1, 1]:.3g}")
print(f"λ_min at ex = -1 (zero-length sections): {grow[0, 0]:.3e} > 0")

fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
a.loglog(kappas, bend[:, 0], "o-", label="λ_min(M)")
a.loglog(kappas, bend[:, 1], "s-", label="λ_max(M)")
a.set_xlabel("every curvature coordinate κ (1/m)")
a.set_ylabel("eigenvalue of M (SI)")
a.set_title("no uniform lower bound")
a.legend(fontsize=8)
b.semilogy(stretches, grow[:, 0], "o-", label="λ_min(M)")
b.semilogy(stretches, grow[:, 1], "s-", label="λ_max(M)")
b.set_xlabel("every stretch coordinate e_x")
b.set_title("no uniform upper bound")
b.legend(fontsize=8)
fig.tight_layout()
fig.savefig(FIGURES / "properties_mass_bounds.png", dpi=120)
plt.close(fig)

# %% [markdown]
# ## Property 3: which C makes Ṁ − 2C skew-symmetric?
#
# $C$ is not unique; three factorizations give the same $C\dot q$:
#
# * the paper's literal
#   $C_1 + C_2 = \int J^\top(\mathrm{ad}^*_\eta \mathcal{M} J + \mathcal{M}\dot J)\,dX$
#   (`model.C_paper`),
# * $\bar C = \int J^\top(\mathrm{ad}^*_\eta\mathcal{M} + \mathcal{M}\,\mathrm{ad}_\eta)J
#   + J^\top\mathcal{M}\dot J\,dX$ (`model.C`; the extra term vanishes on $\dot q$
#   because $\mathrm{ad}_\eta\eta = 0$),
# * the Christoffel form $\tfrac12(\dot M + Z - Z^\top)$, $Z = \partial(M\dot q)/\partial q$.
#
# $\dot M$ is `jtimes` of $M$ along $\dot q$ (exact), checked here against central
# differences of $M$.

# %%
rng = np.random.default_rng(1)
q, dq = rng.uniform(-1, 1, (2, model.n))
h = 1e-6
Mdot = arr(model.M_dot(q, dq))
Mdot_fd = (arr(model.M(q + h * dq)) - arr(model.M(q - h * dq))) / (2 * h)
mdot_error = np.linalg.norm(Mdot - Mdot_fd) / np.linalg.norm(Mdot)
print(f"‖Ṁ(jtimes) − Ṁ(central differences)‖/‖Ṁ‖ = {mdot_error:.1e}")
bias = arr(model.bias(q, dq)).ravel()
for name, fn in properties.coriolis_forms(model).items():
    C = arr(fn(q, dq))
    S = Mdot - 2 * C
    print(
        f"{name:<12} ‖S+Sᵀ‖/‖S‖ = {np.linalg.norm(S + S.T) / np.linalg.norm(S):.2e}   "
        f"‖Cq̇ − bias‖/‖bias‖ = {np.linalg.norm(C @ dq - bias) / np.linalg.norm(bias):.1e}"
    )

# %% [markdown]
# The paper's proof of Property 3 treats $J^\top \mathcal{M}\dot J$ and
# $\dot J^\top\mathcal{M}J$ as if they cancelled in $S + S^\top$; with the true $\dot J$
# they do not, and the literal $C_1 + C_2$ fails by a residual of order one. $\bar C$ and
# the Christoffel form pass to rounding. The remark after Property 3 also concludes
# $\dot M = 2(C_1 + C_2)$, which would need $C$ symmetric; it holds for none of the forms:

# %%
for name, value in report.mdot_equals_2C.items():
    print(f"‖Ṁ − 2C‖/‖Ṁ‖ for {name:<12} = {value:.2f}")

skew = {k: report.per_sample[f"skew.{k}"] for k in report.skew}
fig, ax = plt.subplots(figsize=(6.5, 3.8))
for i, values in enumerate(skew.values()):
    ax.semilogy(np.full(values.size, i) + rng.uniform(-0.15, 0.15, values.size), values, "o", ms=4)
ax.axhline(properties.TOLERANCES["skew"], color="k", ls="--", lw=0.8, label="tolerance 1e-9")
ax.set_xticks(range(len(skew)), list(skew))
ax.set_ylabel("‖S + Sᵀ‖ / ‖S‖,  S = Ṁ − 2C")
ax.set_title(f"Property 3 over {SAMPLES} random states")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(FIGURES / "properties_skew.png", dpi=120)
plt.close(fig)

# %% [markdown]
# A check that cannot fail proves nothing: flipping the sign of the
# $\mathcal{M}\,\mathrm{ad}_\eta$ term of $\bar C$ keeps $C\dot q$ exactly (so simulations
# would not notice) but must break the skew test.

# %%
wrong = properties.check_properties(
    model,
    samples=3,
    equilibrium=False,
    extra_forms={"flipped": lambda q, dq: 2 * arr(model.C_paper(q, dq)) - arr(model.C(q, dq))},
)
print(f"passed with the flipped form: {wrong.passed};  skew residual {wrong.skew['flipped']:.2f}")
print(f"same C q̇ as the model: {wrong.coriolis_consistency['flipped']:.1e}")

# %% [markdown]
# ## Property 4: linearity in the parameters
#
# Θ holds, per section, the diagonal of $\mathcal{M}_a$ (ρIx, ρIy, ρIz, ρA ×3, with added
# fluid mass under water), of Σ (GIx, EIy, EIz, EA, GA, GA), of Υ (μIx, 3μIy, 3μIz, 3μA,
# μA, μA) and the buoyant weight per length $w = (\rho - \rho_f)A$; then the drag
# coefficients $C_d$, $C_{ax}$. $Y = \partial\tau/\partial\Theta$ is taken symbolically from
# the same assembly that builds the model and contains no Θ (`depends_on`).

# %%
for name, value in list(zip(model.theta_names, model.theta_nominal, strict=True))[:19]:
    print(f"{name:<12} {value:12.5g}")
q, dq, ddq = rng.uniform(-1, 1, (3, model.n))
Y = arr(model.Y(q, dq, ddq))
tau = arr(model.id(q, dq, ddq)).ravel() + arr(model.F(q)).ravel()
print(f"Y: {Y.shape}, {np.count_nonzero(Y)} nonzeros")
print(f"‖YΘ − τ‖/‖τ‖ = {np.linalg.norm(Y @ model.theta_nominal - tau) / np.linalg.norm(tau):.1e}")

fig, ax = plt.subplots(figsize=(9, 3.4))
ax.spy(Y, markersize=2.5, aspect="auto")
ax.set_xlabel("parameter (19 per section, then C_d, C_ax)")
ax.set_ylabel("equation (strain coordinate)")
ax.set_title("sparsity of Y(q, q̇, q̈): a section's parameters act on it and the sections before")
fig.tight_layout()
fig.savefig(FIGURES / "properties_regressor_sparsity.png", dpi=120)
plt.close(fig)

# %% [markdown]
# ## Base parameters
#
# QR with column pivoting of Y stacked over random states gives the identifiable
# combinations. Unlike a rigid arm — where many link parameters only appear in
# combinations — every parameter of the PCS arm that acts at all is identifiable on its
# own: the only unidentifiable ones in air are the drag coefficients (no fluid, the
# columns vanish).

# %%
base = identification.base_parameters(model)
print(f"rank {base.rank} of {len(model.theta_names)};  unidentifiable: {base.unidentifiable}")
print(f"condition number of the column-scaled base regressor: {base.condition:.1f}")
fig, ax = plt.subplots(figsize=(6.5, 3.5))
ax.semilogy(base.singular_values / base.singular_values[0], "o", ms=4)
ax.set_xlabel("index")
ax.set_ylabel("σ_k / σ_1 (column-scaled stacked Y)")
ax.set_title(f"rank {base.rank}: the last {len(model.theta_names) - base.rank} columns are zero")
fig.tight_layout()
fig.savefig(FIGURES / "properties_singular_values.png", dpi=120)
plt.close(fig)

# %% [markdown]
# ## Identification from sampled q, as on a robot
#
# A sum of seven sines (0.35–9.1 Hz, random phases) of generalized forces scaled by the
# stiffness drives the arm from its equilibrium; the model's integrator (CVODES) produces
# the "measurement", of which only t, q and u are kept (`identification.simulate_excitation`).
# `pcs_sym.identify` estimates q̇ and q̈ from q (Savitzky–Golay), filters Y and τ = B u + F
# alike (Butterworth, zero phase, 20 Hz), and solves weighted least squares on the base
# parameters. Noise: Gaussian on q only, standard deviation *level* in q's units. A second
# run with other phases is held out: torque NRMSE and the NRMSE of q when the identified
# model is simulated under the held-out u (`identification.validate`). On the planar
# 2-section arm (20 base parameters), so that it runs in seconds; docs/identification.md
# quotes these.

# %%

id_model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 2, "strain_modes": "planar"}))

runs = [
    identification.simulate_excitation(id_model, time=ID_TIME, samples=ID_SAMPLES, seed=s)
    for s in (0, 1)
]
data, held = runs
print(f"simulated 2 × {ID_TIME} s at {ID_SAMPLES / ID_TIME:g} Hz, success {data.success}")
exact = pcs_sym.identify(id_model, data.t, data.q, data.u, theta_true=id_model.theta_nominal)
print(f"noise-free: max relative error over the base parameters {exact.base_error:.1e}")
print(f"condition number {exact.condition_number:.1f}, {exact.equations} equations")
ident = exact.base.identifiable
rng = np.random.default_rng(0)
median, worst, torque = [], [], []
for level in NOISE_LEVELS:
    q_meas = [r.q + level * rng.standard_normal(r.q.shape) for r in runs]
    noisy = pcs_sym.identify(id_model, data.t, q_meas[0], data.u, theta_true=id_model.theta_nominal)
    median.append(np.median(noisy.relative_errors[ident]))
    worst.append(noisy.relative_errors[ident].max())
    val = identification.validate(id_model, noisy, held.t, q_meas[1], held.u, simulate=False)
    torque.append(val["torque_nrmse"])
    print(
        f"noise {level:7.0e}: median error {median[-1]:.2e}, worst {worst[-1]:.2e}, "
        f"held-out torque NRMSE {torque[-1]:.2e}"
    )

fig, ax = plt.subplots(figsize=(6.5, 3.8))
ax.loglog(NOISE_LEVELS, median, "o-", label="median over identifiable Θ")
ax.loglog(NOISE_LEVELS, worst, "s-", label="worst parameter")
ax.loglog(NOISE_LEVELS, torque, "^-", label="held-out torque NRMSE")
ax.axhline(exact.base_error, color="k", ls=":", label="noise-free")
ax.set_xlabel("noise on q (std, q's units)")
ax.set_ylabel("relative error")
ax.set_title("identification from sampled q")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(FIGURES / "properties_identification.png", dpi=120)
plt.close(fig)

# %% [markdown]
# Simulating the model identified at noise 1e-4 under the held-out input:

# %%
level = 1e-4
q_meas = [r.q + level * rng.standard_normal(r.q.shape) for r in runs]
noisy = pcs_sym.identify(id_model, data.t, q_meas[0], data.u, theta_true=id_model.theta_nominal)
val = identification.validate(id_model, noisy, held.t, q_meas[1], held.u)
print(f"noise {level:g}: torque NRMSE {val['torque_nrmse']:.2e}", end=", ")
print(f"q NRMSE {val['simulation_nrmse']:.2e}")

# %% [markdown]
# ## Energy balance
#
# With $E$ = kinetic + elastic + gravity/buoyancy + potential of the dead point forces
# (`model.energy`), $\dot E = \dot q^\top(Bu + F_{nc} - D\dot q - V\dot q)$, where $F_{nc}$
# is the part of the point loads without a potential (follower loads and dead moments).
# It is the skew property in disguise: it needs $\dot q^\top(\tfrac12\dot M - C)\dot q = 0$.

# %%
print(f"worst |dE/dt − power| / (sum of |power terms|): {report.energy_balance:.1e}")

# %% [markdown]
# ## Summary
#
# | paper's claim | holds? |
# |---|---|
# | 1. M symmetric positive definite | yes |
# | 2. M ≥ m I, m constant | on bounded strain sets only (λ_min → 0 as κ → ∞) |
# | 3. Ṁ − 2(C₁+C₂) skew | not for the literal C₁+C₂; yes for C̄ and the Christoffel form |
# | Remark: Ṁ = 2(C₁+C₂) | no, for any form (C is not symmetric) |
# | 4. τ = Y Θ | yes, with Y independent of Θ; all parameters that act are identifiable |

# %%
summary = [
    ("1. ‖M − Mᵀ‖/‖M‖", report.mass_symmetry),
    ("1./2. min λ(M) over the samples", report.mass_min_eig),
    (f"2. λ_min(M) at κ = {kappas[-1]:g} 1/m", bend[-1, 0]),
    ("3. skew residual, C̄", report.skew["C_bar"]),
    ("3. skew residual, Christoffel", report.skew["christoffel"]),
    ("3. skew residual, paper's C₁+C₂", report.skew["C_paper"]),
    ("4. ‖YΘ − τ‖/‖τ‖", report.regressor_residual),
    ("4. identification error, no noise", exact.base_error),
    ("energy balance", report.energy_balance),
]
for label, value in summary:
    print(f"{label:<36} {value:10.3e}")
print(f"notebook ran in {time.perf_counter() - start:.1f} s (quick = {QUICK})")
