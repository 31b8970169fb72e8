"""Joint limits ([[joints]] ``limits``, docs/bodies.md; pcs_sym.joint_limits).

References written here: the penalty balance k (δ − ε/2) = τ of the documented C¹ penalty
in its linear branch (solved by brentq for the pendulum's gravity torque −m g c sin θ),
the energy bound of the largest overshoot, and the power of the Hunt–Crossley damper
P = −k s(δ) (max(0, 1 + c δ̇) − 1) δ̇ integrated along the swing.
"""

import json

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize

import pcs_sym
from pcs_sym import properties
from pcs_sym.cli import main
from pcs_sym.joint_limits import limits_report
from pcs_sym.simulate import simulate

from .conftest import cli_error
from .test_joints import BAD, DOWN, HANGING_ROD, G, inertia, robot

M_L, C_L, I_L = 0.5, 0.2, 2e-4
#: ε of the penalty: 0.1 × δ₀, δ₀ = 1 mrad (docs/bodies.md, joint limits)
EPS = 1e-4


def link(limits, **extra):
    """A compound pendulum (mass M_L, centre of mass C_L down its link) on a revolute joint
    on the world: θ = 0 hangs down, gravity's torque is −m g c sin θ."""
    body = {"name": "l1", "kind": "rigid", "mass": M_L, "com": [C_L, 0, 0], "inertia": inertia(I_L)}
    joint = {"parent": "world", "child": "l1", "kind": "revolute", "rotation": DOWN}
    return robot([body], [{**joint, "limits": limits, **extra}])


def penalty(delta):
    """s(δ) of docs/bodies.md: 0, δ²/(2ε), δ − ε/2."""
    d = np.asarray(delta, dtype=float)
    return np.where(d <= 0, 0.0, np.where(d < EPS, d**2 / (2 * EPS), d - EPS / 2))


@pytest.mark.parametrize("limits, side", [([0.3, 1.2], "lo"), ([-1.2, -0.3], "hi")])
def test_a_pendulum_rests_on_its_limit(limits, side):
    """Gravity presses the link (θ = 0 hanging) onto its bound b at ±0.3 rad; statics ends at
    θ = b ∓ (τ_g(θ)/k + ε/2), the balance k (δ − ε/2) = m g c |sin θ| (1e-9 rad), and the
    statics JSON reports that limit active."""
    k = 50.0
    model = pcs_sym.build_model(link(limits, limit_stiffness=k))
    st = pcs_sym.solve_statics(model)
    assert st.converged
    b = limits[0] if side == "lo" else limits[1]
    sign = 1.0 if side == "lo" else -1.0  # the limit pushes θ up at lo, down at hi
    balance = lambda th: k * (sign * (b - th) - EPS / 2) - M_L * G * C_L * abs(np.sin(th))  # noqa: E731
    ref = scipy.optimize.brentq(balance, b - sign * 0.05, b, xtol=1e-14)
    assert abs(st.q[1] - ref) <= 1e-9
    assert sign * (b - ref) > 10 * EPS  # in the penalty's linear branch
    report = limits_report(model, st.q)
    assert report == [
        {
            "joint": "joint:l1",
            "value": pytest.approx(ref, abs=1e-9),
            "lo": limits[0],
            "hi": limits[1],
            "active": True,
            "force": pytest.approx(sign * M_L * G * C_L * abs(np.sin(ref)), rel=1e-8),
        }
    ]


def test_a_slide_rests_on_its_limit_exactly():
    """A mass on a prismatic joint along gravity with a spring k_j (rest 0) and its upper
    bound hi = −0.1 m above the rest: m g − k_j d − k (d − hi − ε/2) = 0, d in closed form
    (1e-12 m; ε = 0.1 δ₀, δ₀ = 1e-3 ℓ for a slide, ℓ = 0.1 m the [rod]'s length)."""
    m_, k_j, k, lo = 0.2, 5.0, 2e4, 0.1
    body = {"name": "bob", "kind": "rigid", "mass": m_, "inertia": inertia(1e-5)}
    joint = {
        "parent": "world",
        "child": "bob",
        "kind": "prismatic",
        "axis": [0, -1, 0],  # the joint frame's −y: down in the world (J = the world)
        "stiffness": k_j,
        "limits": [-0.3, -lo],  # d ≤ −lo: it can drop at most lo − … below its rest
        "limit_stiffness": k,
    }
    model = pcs_sym.build_model(robot([body], [joint], base={"rotation": DOWN}))
    st = pcs_sym.solve_statics(model)
    assert st.converged
    eps = 1e-4 * HANGING_ROD["length"]
    d = (m_ * G + k * (-lo + eps / 2)) / (k_j + k)
    assert d + lo > eps  # in the penalty's linear branch
    assert abs(st.q[1] - d) <= 1e-12


def test_the_default_stiffness_carries_the_whole_weight():
    """Without ``limit_stiffness``: k = F ℓ / δ₀ with F the whole weight (the [rod]'s and the
    link's), ℓ the [rod]'s length plus the centre of mass's distance, δ₀ = 1 mrad (1e-12);
    the link resting on its bound then penetrates less than δ₀ + ε/2."""
    model = pcs_sym.build_model(link([0.3, 1.2]))
    rod = HANGING_ROD
    rod_mass = rod["density"] * np.pi * rod["radius"] ** 2 * rod["length"]
    F = (rod_mass + M_L) * G
    ell = rod["length"] + C_L
    k = model.model.joints[0].limit.stiffness
    assert abs(k - F * ell / 1e-3) <= 1e-12 * k
    st = pcs_sym.solve_statics(model)
    assert st.converged and 0 < 0.3 - st.q[1] < 1e-3 + EPS / 2


def swing(damping, k=500.0, T=1.2):
    """The link released at rest from θ = −0.9 rad swings into its upper bound 0.5 rad."""
    model = pcs_sym.build_model(link([-1.5, 0.5], limit_stiffness=k, limit_damping=damping))
    x0 = np.array([0.0, -0.9, 0.0, 0.0])
    traj = simulate(model, T, x0, method="DOP853", rtol=1e-12, atol=1e-14, dt_out=1e-4)
    assert traj.success
    E = np.array([float(model.energy(q, dq)[0]) for q, dq in zip(traj.q, traj.dq, strict=True)])
    return model, traj, E


@pytest.mark.parametrize("damping", [0.0, 0.05])
def test_a_swing_into_the_limit(damping):
    """From rest at θ₀ = −0.9 rad into the bound hi = 0.5 rad (k = 500 N m/rad): the overshoot
    stays below ε/2 + √(2 m g c (cos hi − cos θ₀)/k) (the penalty holding all the energy
    the fall gave); without damping E is constant to 1e-8 of that energy; with c = 0.05 s/rad
    E stays constant (1e-8) between the impacts and E(t) + ∫ P dt is constant, P the damper's
    power −k s(δ) (max(0, 1 + c θ̇) − 1) θ̇ (trapezoid on 0.1 ms samples: 2e-4 of the energy
    lost, which is above 1 % of the fall's)."""
    k, hi, th0 = 500.0, 0.5, -0.9
    model, traj, E = swing(damping, k)
    theta, rate = traj.q[:, 1], traj.dq[:, 1]
    fall = M_L * G * C_L * (np.cos(hi) - np.cos(th0))
    overshoot = theta.max() - hi
    assert 0 < overshoot <= EPS / 2 + np.sqrt(2 * fall / k)
    assert np.count_nonzero(np.diff((theta > hi).astype(int)) == 1) >= 2  # two impacts
    if damping == 0.0:
        assert np.abs(E - E[0]).max() <= 1e-8 * fall
        return
    # between the impacts (every run of samples inside the bounds) E does not change
    inside = theta <= hi
    runs = np.split(np.arange(theta.size), np.flatnonzero(np.diff(inside.astype(int))) + 1)
    for run in (r for r in runs if inside[r[0]]):
        assert np.ptp(E[run]) <= 1e-8 * fall
    power = -k * penalty(theta - hi) * (np.maximum(0.0, 1 + damping * rate) - 1) * rate
    lost = scipy.integrate.cumulative_trapezoid(-power, traj.t, initial=0.0)
    assert lost[-1] > 0.01 * fall
    assert np.abs(E - E[0] + lost).max() <= 2e-4 * lost[-1]


def test_limits_are_a_known_force_in_the_regressor_and_the_energy_balance():
    """Pressed 0.02 rad into its bound and moving: Y Θ = id + F + Q_l (Q_l outside Θ) and
    dE/dt = q̇ᵀ (B u + F_nc − D q̇ − V q̇), F_nc carrying the limit's damper (1e-10)."""
    model = pcs_sym.build_model(link([0.3, 1.2], limit_stiffness=50.0, limit_damping=0.3))
    q, dq, ddq = np.array([0.01, 0.28]), np.array([0.3, -0.7]), np.array([1.0, 2.0])
    assert limits_report(model, q)[0]["active"]
    assert abs(float(np.asarray(model.limits(q, dq))[1, 0])) > 0.5  # N m
    r = properties.evaluate_state(model, q, dq, ddq, np.zeros(0), properties.coriolis_forms(model))
    assert r["regressor"] <= 1e-10
    assert r["energy_balance"] <= 1e-10


def test_rk4_stability_limit_counts_the_limit_stiffness():
    """rk4's step bound at rest inside the bounds is that of the limit pressed in (as the
    contacts'): 2√2 / ω, ω² = (k + m g c) / (m c² + I) of the link on its bound (1e-8)."""
    k = 500.0
    model = pcs_sym.build_model(link([-1.5, 0.5], limit_stiffness=k))
    traj = simulate(model, 0.01, None, method="rk4")
    omega = np.sqrt((k + M_L * G * C_L) / (M_L * C_L**2 + I_L))
    limit = traj.summary()["stability"]["dt_limit_contact_s"]
    assert abs(limit - 2 * np.sqrt(2) / omega) <= 1e-8 * limit


LIMIT_TOML = """
[rod]
sections = 1
length = 0.1
radius = 0.005
youngs_modulus = 1e6
density = 1000.0
strain_modes = ["kz"]
[environment]
gravity = [0, 0, -9.81]
[[bodies]]
name = "bob"
kind = "rigid"
mass = 0.2
com = [0.15, 0.0, 0.0]
inertia = [[1e-5, 0, 0], [0, 2e-4, 0], [0, 0, 2e-4]]
[[joints]]
parent = "rod"
child = "bob"
kind = "revolute"
axis = [0, 1, 0]
stiffness = 0.05
limits = [-0.2, 0.2]
limit_damping = 0.5
"""


def test_statics_json_reports_the_joint_limits(tmp_path, capsys):
    """`statics --json`: ``joint_limits`` with the active bound (the body on the [rod]'s tip
    falls about the rod's y axis onto +0.2 rad or −0.2 rad), exit 0; `check` passes."""
    cfg = tmp_path / "l.toml"
    cfg.write_text(LIMIT_TOML)
    assert main(["statics", "--config", str(cfg), "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["joint_limits"]
    assert row["joint"] == "joint:bob" and row["active"] is True
    assert min(abs(row["value"] - row["lo"]), abs(row["value"] - row["hi"])) < 2e-3
    assert main(["check", "--samples", "2", "--config", str(cfg), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True


@pytest.mark.parametrize(
    "extra, word",
    [
        ('kind = "revolute"\nlimits = [1.0, 1.0]', "limits"),
        ('kind = "revolute"\nlimits = [1.0, -1.0]', "limits"),
        ('kind = "revolute"\nlimits = [1.0]', "limits"),
        ('kind = "revolute"\nlimits = []', "limits"),
        ('kind = "universal"\nlimits = [[-1, 1], [-1, 1], [-1, 1]]', "limits"),
        ('kind = "universal"\nlimits = [[-1, 1], [2, 1]]', "limits[1]"),
        ('kind = "fixed"\nlimits = [-1.0, 1.0]', "limits"),
        ('kind = "spherical"\nlimits = [-1.0, 1.0]', "limits"),
        ('kind = "revolute"\nlimit_stiffness = 10.0', "limit_stiffness"),
        ('kind = "revolute"\nlimits = [-1, 1]\nlimit_stiffness = 0.0', "limit_stiffness"),
        ('kind = "revolute"\nlimits = [-1, 1]\nlimit_damping = -1.0', "limit_damping"),
    ],
)
def test_bad_limits_exit_2(tmp_path, capsys, extra, word):
    code, err = cli_error(main, tmp_path, capsys, BAD.format(parent="rod", extra=extra))
    assert code == 2
    assert len(err.splitlines()) == 1 and word in err
