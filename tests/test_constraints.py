"""Closed chains (``[[constraints]]``, docs/constraints.md) against classical beam solutions.

References written here: the propped cantilever (clamped base, pinned tip) under its own
weight w carries R_tip = 3/8 w L at the pin and R_base = 5/8 w L at the clamp; the
clamped–clamped beam deflects w L⁴ / (384 EI) at midspan and each end carries w L / 2 and
the moment w L² / 12 (Euler–Bernoulli, small deflection). The rods are stiff (deflection
≈ 3e-5 L) and bending-only (kz, ex: no shear flexibility), so the PCS solution differs from
Euler–Bernoulli only by its discretization, which is second order in 1/N.
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.config import config_from_dict
from pcs_sym.render.constraint_marks import constraint_points
from pcs_sym.simulate import closed_loop, simulate

L, RADIUS, E, RHO, G0 = 0.2, 0.005, 1e9, 1000.0, 9.81
AREA, INERTIA = np.pi * RADIUS**2, np.pi * RADIUS**4 / 4
WEIGHT = RHO * AREA * L * G0
W = WEIGHT / L  # N/m


def beam(sections, constraints, modes=("kz", "ex"), **rod):
    """A horizontal rod (base frame = world, x along the rod), gravity along −y."""
    return config_from_dict(
        {
            "rod": {
                "sections": sections,
                "length": L,
                "radius": RADIUS,
                "youngs_modulus": E,
                "density": RHO,
                "strain_modes": list(modes),
                "shear_viscosity": 0.0,
                **rod,
            },
            "base": {"rotation": np.eye(3).tolist()},
            "environment": {"gravity": [0.0, -G0, 0.0]},
            "loads": [],
            "actuators": [],
            "constraints": constraints,
        }
    )


TIP_TO_WORLD = {"a": "rod", "b": {"frame": "world", "position": [L, 0.0, 0.0]}}


SUPPORTS = {  # a tip support that holds the tip's height: its vertical reaction's row
    "pin": ({"kind": "pin"}, 1),
    "roller_line": ({"kind": "point_on_line", "axis": [1.0, 0.0, 0.0]}, 1),
    "roller_plane": ({"kind": "point_on_plane", "axis": [0.0, 1.0, 0.0]}, 0),
}


@pytest.mark.parametrize("support", sorted(SUPPORTS))
def test_propped_cantilever_reactions(support):
    """A pin, or a roller (the tip on the beam's line, or on the horizontal plane): the
    support's vertical reaction → 3/8 of the weight (2e-3 at 8 sections: the PCS error is
    O(1/N²), 1.3e-3 measured); the clamp's reaction, from the beam's own bending moments
    (section means of EI κ, fitted to M(X) = M₀ + R X − w X²/2), is 5/8 of it, and the two
    sum to the weight to 1e-6."""
    N = 8
    entry, row = SUPPORTS[support]
    model = pcs_sym.build_model(beam(N, [{**entry, **TIP_TO_WORLD}]))
    st = pcs_sym.solve_statics(model)
    assert st.converged and st.residual < 1e-10
    lam = st.constraint_forces
    if support == "pin":
        assert lam.shape == (3,) and lam[2] == 0.0  # the out-of-plane row holds for every q
    tip = abs(lam[row])  # the vertical force the support exerts on the rod
    assert abs(tip / WEIGHT - 3 / 8) < 2e-3
    np.testing.assert_allclose(st.tip_position, [L, 0, 0], atol=1e-10 * L)
    # the clamp's reaction from the elastic solution alone: K_i q_i = ℓ EI κ̄_i = ∫ M dX
    ell = L / N
    kappa = model.strains(st.q)[:, 2]
    rows, rhs = [], []
    for i in range(2):
        a, b = i * ell, (i + 1) * ell
        rows.append([1.0, (a + b) / 2])
        rhs.append(E * INERTIA * kappa[i] + W / 2 * (b**3 - a**3) / (3 * ell))
    M0, R_base = np.linalg.solve(np.array(rows), np.array(rhs))
    assert abs(R_base / WEIGHT - 5 / 8) < 2e-3
    assert abs((R_base + tip) / WEIGHT - 1.0) < 1e-6


def _weld(N):
    model = pcs_sym.build_model(beam(N, [{"kind": "weld", **TIP_TO_WORLD}]))
    st = pcs_sym.solve_statics(model)
    assert st.converged and st.residual < 1e-10
    g = np.asarray(model.kinematics([L / 2])(st.q, np.zeros(model.n))[0])
    return model, st, g[1, 3]


def test_clamped_clamped_midspan_deflection_and_end_wrench():
    """Midspan deflection: the Richardson extrapolation of 8 and 16 sections equals
    −w L⁴ / (384 EI) to 1e-5 (each alone to 7e-2 and 2e-2: second order); the weld's wrench
    on the rod's tip is (moment −w L²/12 about z, force +w L/2 along y) to 1e-3."""
    reference = -W * L**4 / (384 * E * INERTIA)
    _, _, y8 = _weld(8)
    model, st, y16 = _weld(16)
    assert abs(y8 / reference - 1) < 7e-2 and abs(y16 / reference - 1) < 2e-2
    assert abs((4 * y16 - y8) / 3 / reference - 1) < 1e-5
    lam = st.constraint_forces
    np.testing.assert_allclose(lam[[0, 1, 5]], 0.0, atol=1e-14)  # out of the plane
    assert abs(lam[2] / (-W * L**2 / 12) - 1) < 1e-3
    assert abs(lam[4] / (W * L / 2) - 1) < 1e-3
    assert abs(lam[3]) < 2e-3 * WEIGHT  # membrane tension only: second order, ~EA (δ/L)²


def test_weld_equals_the_cantilever_under_its_reaction():
    """Independent path: the unconstrained cantilever under the weld's multipliers as a
    dead tip wrench (the existing tip-load statics) reaches the weld's equilibrium (q to
    1e-8 relative) and its tip sits at the welded pose (1e-10 L, 1e-9 rad)."""
    model, st, _ = _weld(8)
    free = pcs_sym.build_model(beam(8, []))
    lam = st.constraint_forces
    st_free = pcs_sym.solve_statics(free, tip_force=lam[3:], tip_moment=lam[:3], frame="world")
    assert st_free.converged
    np.testing.assert_allclose(st_free.q, st.q, rtol=0, atol=1e-8 * np.max(np.abs(st.q)))
    np.testing.assert_allclose(st_free.tip_position, [L, 0, 0], atol=1e-10 * L)
    np.testing.assert_allclose(st_free.tip_rotation, np.eye(3), atol=1e-9)


SWING = [{"kind": "pin", "a": "rod", "b": {"frame": "world", "position": [L, 0.0, 0.0]}}]


@pytest.fixture(scope="module")
def swinging():
    """A soft rod (3 sections, bending and stretch) released straight with its tip pinned where it
    rests: it swings under gravity between its clamp and its pin, without damping."""
    cfg = beam(3, SWING, modes=("kz", "ex"), radius=0.01, youngs_modulus=2e5)
    return pcs_sym.build_model(cfg)


def test_pinned_rod_swinging_drift_and_energy(swinging):
    """5 s of the Baumgarte ODE (CVODES, rtol 1e-10): drift max |Φ| ≤ 1e-8 m, and the
    energy T + U_e + U_g conserved to 1e-7 of the largest kinetic energy (constraint forces
    do no work); λ reported at every sample."""
    model = swinging
    tr = simulate(model, 5.0, method="cvodes", rtol=1e-10, atol=1e-12, dt_out=0.01)
    assert tr.success
    assert tr.extras["constraint_drift"] <= 1e-8
    k = len(tr.t)
    energy = np.asarray(model.energy.map(k)(tr.q.T, tr.dq.T)[0]).ravel()
    kinetic = np.asarray(model.energy.map(k)(tr.q.T, tr.dq.T)[1]).ravel()
    assert kinetic.max() > 1e-4  # it does swing (≈ 2.5 mJ)
    assert np.max(np.abs(energy - energy[0])) <= 1e-7 * kinetic.max()
    assert tr.extras["constraint_forces"].shape == (k, 3)


def test_dae_agrees_with_baumgarte(swinging):
    """IDAS on the index-1 DAE (λ algebraic) and the Baumgarte ODE agree on q to 1e-6 and
    on λ to 1e-5 of the weight over 0.5 s; the DAE's drift ≤ 1e-8 m."""
    model = swinging
    kw = dict(rtol=1e-10, atol=1e-12, dt_out=0.01)
    ode = simulate(model, 0.5, method="cvodes", **kw)
    dae = simulate(model, 0.5, method="cvodes", constraints="dae", **kw)
    assert ode.success and dae.success and dae.extras["method_chosen"] == "idas-constrained"
    assert dae.extras["constraint_drift"] <= 1e-8
    np.testing.assert_allclose(dae.q, ode.q, atol=1e-6)
    weight = RHO * np.pi * 0.01**2 * L * G0
    lam_dae, lam_ode = dae.extras["constraint_forces"], ode.extras["constraint_forces"]
    assert np.max(np.abs(lam_dae - lam_ode)) < 1e-5 * weight


def test_every_vm_method_runs_the_baumgarte_ode(swinging):
    """The scipy methods and CasADi's idas integrate the constrained fd: over 0.1 s at rtol
    1e-9 each matches CVODES at rtol 1e-11 within 1e-7 (1.1e-8 worst measured, BDF) and
    keeps the drift below 1e-10 m."""
    model = swinging
    loop = closed_loop(model)  # one loop: its Jacobian is built once for the implicit methods
    ref = simulate(loop, 0.1, method="cvodes", rtol=1e-11, atol=1e-13, dt_out=0.01)
    for method in ("RK45", "DOP853", "Radau", "BDF", "LSODA", "idas"):
        tr = simulate(loop, 0.1, method=method, rtol=1e-9, atol=1e-11, dt_out=0.01)
        assert tr.success, method
        assert np.max(np.abs(tr.q - ref.q)) < 1e-7, method
        assert tr.extras["constraint_drift"] < 1e-10, method


def test_constraint_jacobian_against_finite_differences():
    """A = ∂Φ/∂q (CasADi) against central differences of Φ at a random q (1e-7), and Ȧ q̇
    against central differences of A along q̇ (1e-6)."""
    model = pcs_sym.build_model(beam(3, [{"kind": "weld", **TIP_TO_WORLD}], modes=("kz", "ex")))
    q = np.random.default_rng(3).uniform(-0.5, 0.5, model.n)
    z = np.zeros(model.n)
    A = np.asarray(model.constraint_state(q, z)[2])
    keep = model.constraint_terms.keep
    h = 1e-6
    fd = np.column_stack(
        [
            (
                np.asarray(model.constraint_state(q + h * e, z)[0])
                - np.asarray(model.constraint_state(q - h * e, z)[0])
            ).ravel()[keep]
            / (2 * h)
            for e in np.eye(model.n)
        ]
    )
    np.testing.assert_allclose(A, fd, atol=1e-7)
    # Ȧ q̇ against central differences of A along q̇
    dq = np.random.default_rng(4).uniform(-1, 1, model.n)
    terms = model.constraint_terms
    Adot_dq = ca.Function("Adq", [model.q, model.dq], [terms.Adot_dq])(q, dq)

    def A_of(x):
        return np.asarray(model.constraint_state(x, z)[2])

    fd_rate = (A_of(q + h * dq) - A_of(q - h * dq)) / (2 * h) @ dq
    np.testing.assert_allclose(np.asarray(Adot_dq).ravel(), fd_rate, atol=1e-6)


@pytest.mark.parametrize(
    "entry, message",
    [
        ({"kind": "hinge", "a": "rod", "b": "world"}, "constraints[0].kind"),
        ({"kind": "pin", "a": "rod"}, "constraints[0].b: missing"),
        ({"kind": "pin", "a": "rod", "b": "nowhere"}, "constraints[0].b.frame"),
        ({"kind": "pin", "a": {"frame": "rod", "at": 9.0}, "b": "world"}, "constraints[0].a.at"),
        ({"kind": "pin", "a": "rod", "b": "world", "axis": [1, 0, 0]}, "constraints[0].axis"),
    ],
)
def test_bad_constraints_exit_2_with_one_line(tmp_path, capsys, entry, message):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"constraints": [entry]}))
    toml = tmp_path / "bad.toml"
    toml.write_text(_toml(entry))
    code = main(["info", "--config", str(toml), "--json"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and message in err


def _toml(entry):
    def value(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + "}"
        return json.dumps(v)

    return "[[constraints]]\n" + "".join(f"{k} = {value(v)}\n" for k, v in entry.items())


def test_pinned_arm_example_through_the_cli(tmp_path, capsys, cli_json):
    """examples/pinned_arm.toml through info, statics, simulate (both ways), check, render."""
    config = ["--config", "examples/pinned_arm.toml", "--json"]

    def run(*args):
        return cli_json(*args, *config)

    code, info = run("info")
    assert code == 0 and info["constraints"] == ["pin rod@0.2 to world"]
    code, st = run("statics")
    assert code == 0 and st["converged"]
    assert st["constraints"][0]["violation"] < 1e-9
    weight = RHO * np.pi * 0.01**2 * L * G0
    assert 0.3 * weight < st["constraint_forces"][1] < 0.45 * weight  # ≈ 3/8 (soft, large)
    for extra in ([], ["--constraints", "dae"]):
        out = tmp_path / "run.npz"
        args = ("simulate", "--controller", "none", "--time", "0.2", "--out", str(out))
        code, sim = run(*args, *extra)
        assert code == 0 and sim["success"] and sim["constraint_drift"] < 1e-8
        assert len(sim["constraint_forces"]) == 3
        with np.load(out) as data:
            assert data["constraint_forces"].shape == (21, 3)
            np.testing.assert_allclose(data["constraint_forces"][-1], sim["constraint_forces"])
    code, chk = run("check", "--samples", "3")
    assert code == 0 and chk["passed"] and chk["constraints"]["drift"] < 1e-8
    code, fig = run("render", "--statics", "--out", str(tmp_path / "pinned.png"))
    assert code == 0 and (tmp_path / "pinned.png").stat().st_size > 0


def test_modes_on_the_constraint_manifold():
    """Without gravity, the first bending frequencies of the clamped–pinned and
    clamped–clamped beams, ω = (β L)² √(EI / ρA) / L² with β L = 3.926602 and 4.730041
    (Euler–Bernoulli): within 5e-3 and 1e-2 at 16 sections (1.7e-2 and 3.3e-2 at 8: second
    order), the Richardson extrapolation of 8 and 16 within 2e-3."""

    def first(kind, N):
        cfg = beam(N, [{"kind": kind, **TIP_TO_WORLD}])
        cfg = config_from_dict({**cfg.to_dict(), "environment": {"gravity": [0.0, 0.0, 0.0]}})
        return pcs_sym.natural_modes(pcs_sym.build_model(cfg), count=1).frequencies_hz[0]

    scale = np.sqrt(E * INERTIA / (RHO * AREA)) / L**2 / (2 * np.pi)
    pin8, pin16 = first("pin", 8), first("pin", 16)
    assert abs(pin16 / (3.926602**2 * scale) - 1) < 5e-3
    assert abs((4 * pin16 - pin8) / 3 / (3.926602**2 * scale) - 1) < 2e-3
    assert abs(first("weld", 16) / (4.730041**2 * scale) - 1) < 1e-2


def test_commands_without_constraints_refuse_a_closed_chain(capsys):
    """paper (the paper's experiments on its single rod) does not carry constraints: exit 2
    with one line."""
    config = ["--config", "examples/pinned_arm.toml"]
    for args in (["paper", "--out", "paper-out"],):
        code = main([*args, *config])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and "closed chains" in err


def test_frames_of_bodies_and_rod_offsets_agree_and_configs_keep_their_hash():
    """A pin on a payload's frame (fixed 1 cm above the tip) equals the pin on the rod's tip
    frame with the same offset (q to 1e-12); a config without constraints serializes
    without the key (same hash as before), and a constrained one round-trips."""
    payload = {
        "bodies": [
            {
                "name": "p",
                "kind": "rigid",
                "mass": 0.01,
                "inertia": [[1e-7, 0, 0], [0, 1e-7, 0], [0, 0, 1e-7]],
            }
        ],
        "joints": [{"parent": "rod", "child": "p", "kind": "fixed", "position": [0, 0.01, 0]}],
    }
    b = {"frame": "world", "position": [L, 0.01, 0.0]}
    solutions = []
    for a in ("p", {"frame": "rod", "position": [0.0, 0.01, 0.0]}):
        constraints = [{"kind": "pin", "a": a, "b": b}]
        cfg = config_from_dict({**beam(4, []).to_dict(), **payload, "constraints": constraints})
        st = pcs_sym.solve_statics(pcs_sym.build_model(cfg))
        assert st.converged
        solutions.append(st)
    np.testing.assert_allclose(solutions[0].q, solutions[1].q, atol=1e-12)
    np.testing.assert_allclose(
        solutions[0].constraint_forces, solutions[1].constraint_forces, atol=1e-12
    )
    assert "constraints" not in beam(4, []).to_dict()
    cfg = beam(4, [{"kind": "weld", **TIP_TO_WORLD}])
    assert config_from_dict(cfg.to_dict()) == cfg


def test_a_loop_open_at_the_start_is_assembled():
    """A pin 3 cm in and 6 cm up from the soft rod's unloaded tip: the statics homotopy
    Φ(q) = (1 − s) Φ(q₀) closes it (|Φ| ≤ 1e-12 m), and the cantilever under the pin's
    force as a dead tip load puts its tip on the pin (1e-9 L)."""
    target = [0.17, 0.06, 0.0]
    pin = [{"kind": "pin", "a": "rod", "b": {"frame": "world", "position": target}}]
    soft = {"radius": 0.01, "youngs_modulus": 2e5}
    model = pcs_sym.build_model(beam(4, pin, modes=("kz", "ex"), **soft))
    st = pcs_sym.solve_statics(model)
    assert st.converged and st.constraints[0]["violation"] <= 1e-12
    # what render marks: the frames' origins, apart at q = 0 and together at the solution
    ((kind, p_A, p_B),) = constraint_points(model, model.zeros())
    assert kind == "pin" and np.allclose(p_A, [L, 0, 0]) and np.allclose(p_B, target)
    ((_, p_A, p_B),) = constraint_points(model, st.q)
    np.testing.assert_allclose(p_A, p_B, atol=1e-12)
    free = pcs_sym.build_model(beam(4, [], modes=("kz", "ex"), **soft))
    st_free = pcs_sym.solve_statics(free, tip_force=st.constraint_forces, frame="world")
    assert st_free.converged
    np.testing.assert_allclose(st_free.tip_position, target, atol=1e-9 * L)
