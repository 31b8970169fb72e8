"""The paper's structural properties, checked numerically (and shown to be able to fail)."""

import json

import numpy as np
import pytest

import pcs_sym
from pcs_sym import properties
from pcs_sym.cli import main


def arr(x):
    return np.asarray(x, dtype=float)


@pytest.fixture(scope="module")
def rod1():
    return pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))


@pytest.fixture(scope="module")
def wet():
    """Under water with a follower tip load and a dead moment: F has a non-conservative part."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": 2},
        environment={"fluid_density": 997.0, "added_mass": True, "axial_drag_coefficient": 0.3},
        loads=[
            {"kind": "tip_wrench", "force": [0, 2, 1], "moment": [0, 0, 0.1], "frame": "body"},
            {
                "kind": "point_wrench",
                "at": 0.5,
                "force": [1, -2, 3],
                "moment": [0.3, 0.1, -0.2],
                "frame": "world",
            },
        ],
    )
    return pcs_sym.build_model(cfg)


@pytest.fixture(scope="module")
def reports(request):
    cache = {}

    def get(name):
        if name not in cache:
            model = request.getfixturevalue(name)
            cache[name] = properties.check_properties(model, samples=10, seed=1)
        return cache[name]

    return get


@pytest.mark.parametrize("name", ["arm", "planar2", "rod1", "wet"])
def test_every_property_holds_in_the_forms_that_should(name, reports):
    r = reports(name)
    assert r.passed, r.failures
    assert r.mass_symmetry < 1e-12
    assert r.mass_min_eig > 0 and r.mass_max_eig > r.mass_min_eig and r.singular_samples == 0
    assert r.skew["C_bar"] < 1e-9 and r.skew["christoffel"] < 1e-9
    assert r.mdot_identity["C_bar"] < 1e-9 and r.mdot_identity["christoffel"] < 1e-9
    # the paper's literal C1 + C2 (true J̇) is not a skew factorization: O(1) residual
    assert r.skew["C_paper"] > 0.1 and r.mdot_identity["C_paper"] > 0.1
    # ... though it gives the same C q̇
    assert max(r.coriolis_consistency.values()) < 1e-10
    # the remark "Ṁ = 2 (C1 + C2)" holds for no form (C is not symmetric)
    assert min(r.mdot_equals_2C.values()) > 0.1
    assert r.regressor_residual < 1e-10 and r.slotine_li_residual < 1e-10
    assert r.energy_balance < 1e-9
    eq = r.equilibrium
    assert eq["converged"] and eq["skew_C_bar"] < 1e-9 and eq["skew_christoffel"] < 1e-9
    assert eq["mass_min_eig"] > 0 and eq["regressor_residual"] < 1e-10


def test_mass_eigenvalues_match_an_independent_bound(rod1):
    # λ_max(M) ≥ the kinetic energy of a rigid translation (all points move with v):
    # q̇ = stretch rate, at q = 0: v(X) = X ė; eᵀ M e = ∫ ρA X² dX = ρA L³/3
    cfg = rod1.config
    q = np.zeros(rod1.n)
    e = np.zeros(rod1.n)
    e[3] = 1.0
    M = arr(rod1.M(q))
    expected = cfg.rod.density * cfg.rod.area * cfg.rod.length**3 / 3
    assert e @ M @ e == pytest.approx(expected, rel=1e-12)
    eig = np.linalg.eigvalsh(M)
    assert eig[0] <= expected <= eig[-1]


def test_mdot_by_jtimes_agrees_with_finite_differences(planar2):
    rng = np.random.default_rng(2)
    q, dq = rng.uniform(-1, 1, (2, planar2.n))
    h = 1e-6
    fd = (arr(planar2.M(q + h * dq)) - arr(planar2.M(q - h * dq))) / (2 * h)
    Mdot = arr(planar2.M_dot(q, dq))
    assert np.linalg.norm(Mdot - fd) < 1e-7 * np.linalg.norm(Mdot)


def test_a_wrong_coriolis_form_makes_the_check_fail(planar2):
    def flipped(q, dq):
        # C̄ with the sign of its 𝕄 ad_η term flipped: 2 (C1 + C2) − C̄. It gives the same
        # C q̇ (ad_η η = 0), so only the skew test can catch it.
        return 2 * arr(planar2.C_paper(q, dq)) - arr(planar2.C(q, dq))

    def negated(q, dq):
        return -arr(planar2.C(q, dq))

    r = properties.check_properties(
        planar2, samples=4, extra_forms={"flipped": flipped, "negated": negated}
    )
    assert not r.passed
    assert r.skew["flipped"] > 0.1 and r.coriolis_consistency["flipped"] < 1e-12
    assert r.skew["negated"] > 0.1 and r.coriolis_consistency["negated"] > 1.0
    assert any("not skew for flipped" in f for f in r.failures)
    assert any("not skew for negated" in f for f in r.failures)
    # the correct forms still pass in the same report
    assert r.skew["C_bar"] < 1e-9 and r.skew["christoffel"] < 1e-9
    # requiring the paper's form makes the check fail too
    r = properties.check_properties(
        planar2, samples=2, equilibrium=False, required_forms=("C_paper",)
    )
    assert not r.passed and any("C_paper" in f for f in r.failures)


def test_energy_balance_needs_the_nonconservative_load_power(wet):
    # dE/dt by central differences of model.energy along the motion (independent of AD),
    # against q̇ᵀ(B u + F_nc − D q̇ − V q̇) with F_nc = F + ∂U_load/∂q
    rng = np.random.default_rng(3)
    q, dq = rng.uniform(-0.5, 0.5, (2, wet.n))
    u = rng.uniform(-1, 1, wet.n_u)
    ddq = arr(wet.fd(q, dq, u)).ravel()
    h = 1e-6

    def E(t):
        return float(wet.energy(q + t * dq + 0.5 * t * t * ddq, dq + t * ddq)[0])

    dE = (E(h) - E(-h)) / (2 * h)
    rate, f_nc = properties._energy_rate_function(wet)(q, dq, ddq)
    assert float(rate) == pytest.approx(dE, rel=1e-6)
    dissipation = dq @ (arr(wet.D(q, dq)) + wet.V_matrix) @ dq
    power = dq @ (arr(wet.B(q)) @ u + arr(f_nc).ravel()) - dissipation
    assert abs(dE - power) < 1e-6 * abs(dissipation)
    # leaving out the follower load and the dead moments breaks the balance
    naive = dq @ arr(wet.B(q)) @ u - dissipation
    assert abs(dE - naive) > 1e-3 * abs(dissipation)
    assert (
        properties.evaluate_state(wet, q, dq, ddq, u, properties.coriolis_forms(wet))[
            "energy_balance"
        ]
        < 1e-12
    )


def test_property_2_is_not_uniform_in_the_strains(rod1):
    # λ_min(M) → 0 as the curvature grows (J ~ 1/κ in the bent directions): the constant m of
    # Property 2 exists on bounded strain sets only. λ_max grows with stretch (longer rod).
    kappa = properties.mass_bounds_scan(rod1, [0.0, 10.0, 100.0, 1000.0])
    assert np.all(np.diff(kappa[:, 0]) < 0) and kappa[-1, 0] < 1e-4 * kappa[0, 0]
    stretch = properties.mass_bounds_scan(rod1, [-1.0, 0.0, 10.0, 100.0], modes="stretch")
    assert np.all(np.diff(stretch[:, 1]) > 0) and stretch[-1, 1] > 100 * stretch[1, 1]
    # a section of zero length (ex = −1) still has a positive definite M: the material
    # points keep their velocities X ė, only their positions coincide
    assert stretch[0, 0] > 0.1 * stretch[1, 0]


def test_singular_strain_range_is_reported_not_raised(rod1):
    r = properties.check_properties(rod1, samples=4, strain_range=1e9, equilibrium=False)
    assert not r.passed and r.singular_samples >= 1
    assert any("singular" in f for f in r.failures)
    json.dumps(pcs_sym.cli.common.to_jsonable(r.as_dict()))  # still a reportable result


def test_bad_input(rod1):
    with pytest.raises(ValueError, match=r"^samples: expected a positive integer, got 0$"):
        properties.check_properties(rod1, samples=0)
    with pytest.raises(ValueError, match="^samples"):
        properties.check_properties(rod1, samples=-3)
    with pytest.raises(ValueError, match="^strain_range"):
        properties.check_properties(rod1, samples=2, strain_range=float("nan"))
    with pytest.raises(ValueError, match="^required_forms"):
        properties.check_properties(rod1, samples=2, required_forms=("nope",))


def test_cli_check_default_arm(capsys):
    assert main(["check", "--json", "--samples", "20", "--seed", "0"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("mass_symmetry", "mass_min_eig", "skew", "regressor_residual", "passed"):
        assert key in out, key
    assert out["passed"] is True and out["n"] == 24
    assert set(out["skew"]) == {"C_bar", "C_paper", "christoffel"}
    assert out["skew"]["C_bar"] < 1e-9 and out["skew"]["christoffel"] < 1e-9
    assert out["skew"]["C_paper"] > 0.1
    assert out["claims"]["skew"].startswith("Property 3")
    # docs/validation.md's table ("The paper's structural properties"), from this same command:
    # O(1) values to 2 % of the printed digits, round-off values as the stated bounds
    assert out["mass_symmetry"] < 1e-15
    assert out["mass_min_eig"] == pytest.approx(1.3e-4, rel=0.05)
    assert out["mass_max_eig"] == pytest.approx(4.3, rel=0.02)
    assert out["skew"]["C_paper"] == pytest.approx(1.63, rel=0.02)
    assert out["skew"]["C_bar"] < 1e-15 and out["skew"]["christoffel"] < 1e-15
    twice = out["mdot_equals_2C"]
    assert twice["C_paper"] == pytest.approx(3.0, rel=0.02)
    assert twice["C_bar"] == pytest.approx(6.2, rel=0.02)
    assert twice["christoffel"] == pytest.approx(2.2, rel=0.02)
    assert out["mdot_identity"]["C_bar"] < 1e-14 and out["mdot_identity"]["christoffel"] < 1e-14
    assert out["regressor_residual"] < 1e-15 and out["slotine_li_residual"] < 1e-15


def test_property_2_bound_at_large_curvature_is_the_readme(arm):
    # docs/validation.md: λ_min(M) = 2.4e-8 at κ = 1000 1/m on the default arm
    # (notebooks/properties.py)
    lam = properties.mass_bounds_scan(arm, [1000.0])
    assert lam[0, 0] == pytest.approx(2.4e-8, rel=0.05)


@pytest.fixture
def rod_toml(tmp_path):
    path = tmp_path / "rod.toml"
    path.write_text("[rod]\nsections = 1\n")
    return path


def test_cli_check_table_and_plot(rod_toml, tmp_path, capsys):
    figure = tmp_path / "residuals.png"
    assert main(["check", "--config", str(rod_toml), "--samples", "3", "--plot", str(figure)]) == 0
    text = capsys.readouterr().out
    assert "passed" in text and "C_paper" in text
    assert figure.stat().st_size > 10_000 and figure.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--samples", "0"], "--samples: expected a positive integer"),
        (["--strain-range", "-1"], "--strain-range: expected a positive number"),
        (["--plot", "/nonexistent/dir/x.png"], "--plot: cannot write"),
    ],
)
def test_cli_check_bad_input(rod_toml, capsys, extra, message):
    assert main(["check", "--config", str(rod_toml), "--samples", "2", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
