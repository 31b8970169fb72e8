"""`pcs-sym paper`: the headline table of docs/control.md, every figure, the animations, the report.

One full run (25 s horizons, as in docs/control.md; ≈ 75 s of CPU) is shared by the tests. The
docs/control.md values below are those of "The paper's experiments"; each test states its factor.
"""

import json

import numpy as np
import pytest

from pcs_sym.cli import main
from pcs_sym.paper import EXPERIMENTS, run_experiment, settings_for

# docs/control.md, "The paper's experiments": the theorem's setting of each experiment
README = {
    "a1": 7.1e-5,
    "a2": 0.19,
    "a3": 0.18,
    "a4": 1.2e-4,
    "b1": 28.0,
    "b2": 1.1e-8,
    "c1": 7.2e-3,
    "c2": 7.1e-5,
}
# docs/control.md, the extra settings (label -> value)
README_EXTRAS = {
    ("a1", "gravity_uncompensated"): 0.094,
    ("a2", "gravity_uncompensated"): 3.4,
    ("a3", "gravity_uncompensated"): 2.3,
    ("a4", "gravity_uncompensated"): 8.0e-3,
    ("b1", "gravity_off"): 1.1e-8,
    ("b1", "physical"): 3.7,
    ("b1", "gravity_off_physical"): 0.98,
    ("b2", "physical"): 0.98,
    ("c1", "physical"): 0.94,
}
# docs/control.md prints two significant digits; values at the integrator's tolerance (rtol 1e-7)
# are only meaningful to a factor of 10
FACTOR = 1.1
FACTOR_AT_TOLERANCE = 10.0


def within(value, readme):
    factor = FACTOR_AT_TOLERANCE if readme < 1e-6 else FACTOR
    return readme / factor <= value <= readme * factor


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["paper", "--out", str(out), "--json"]) == 0
    return out, json.loads(buf.getvalue())


def test_headline_table_is_the_readme(paper):
    _, result = paper
    exps = result["experiments"]
    assert set(exps) == {"a1", "a2", "a3", "a4", "b1", "b2", "c1", "c2"} == set(EXPERIMENTS)
    for key, readme in README.items():
        e = exps[key]
        assert e["success"], key
        assert within(e["steady_state_error"], readme), (key, e["steady_state_error"], readme)
    # the acceptance: converging below 1e-2, the lightly damped below 0.5, b1 above 5 %
    for key in ("a1", "a4", "b2", "c1", "c2"):
        assert exps[key]["steady_state_error"] < 1e-2, key
    for key in ("a2", "a3"):
        assert exps[key]["steady_state_error"] < 0.5, key
    assert exps["b1"]["steady_state_error"] > 0.05
    # each in its theorem's setting: a1–a4 without gravity, b1, b2, c1, c2 with it
    for key in ("a1", "a2", "a3", "a4"):
        assert exps[key]["gravity"] == [0.0, 0.0, 0.0], key
    for key in ("b1", "b2", "c1", "c2"):
        assert exps[key]["gravity"] == [-9.81, 0.0, 0.0], key
    assert exps["b1"]["hypotheses_hold"] is False
    assert all(exps[k]["hypotheses_hold"] for k in ("a1", "a2", "a3", "a4", "b2", "c1", "c2"))


def test_extra_settings_are_the_readme(paper):
    _, result = paper
    exps = result["experiments"]
    for (key, label), readme in README_EXTRAS.items():
        value = exps[key]["extras"][label]["steady_state_error"]
        assert within(value, readme), (key, label, value, readme)
    labels = {k: set(e["extras"]) for k, e in exps.items()}
    assert labels == {
        k: {s.label for s in settings_for(EXPERIMENTS[k])} - {"theorem"} for k in EXPERIMENTS
    }
    # b1 without gravity is Theorem 2's setting: it converges like the compensated b2
    assert exps["b1"]["extras"]["gravity_off"]["steady_state_error"] < 1e-6
    assert exps["b1"]["extras"]["physical"]["steady_state_error"] > 1.0
    assert "physical_reading_steady_state_error" in exps["b1"]


def test_compensation_is_exact_in_the_paper_reading(paper):
    # in the paper reading, compensating 𝒢 exactly is the same closed loop as no gravity:
    # c2 (compensated twist) = a1 (twist without gravity), b2 = b1 with gravity off
    exps = paper[1]["experiments"]
    c2, a1 = exps["c2"]["steady_state_error"], exps["a1"]["steady_state_error"]
    assert c2 == pytest.approx(a1, rel=1e-6)
    b2, b1_off = exps["b2"]["steady_state_error"], exps["b1"]["extras"]["gravity_off"]
    assert b2 == pytest.approx(b1_off["steady_state_error"], rel=1e-3)


def test_unsettled_experiments_report_their_slowest_mode(paper):
    exps = paper[1]["experiments"]
    for key in ("a2", "a3"):
        mode = exps[key]["slowest_mode"]
        # a lightly damped oscillation: 0.01 < sigma < 0.2 1/s, so not settled in 25 s
        assert 0.01 < mode["decay_rate_per_s"] < 0.2, key
        assert mode["frequency_hz"] > 0, key
        assert 25.0 < exps[key]["horizon_needed_s"] < 1000.0, key
    for key in ("a1", "a4", "b2", "c2"):
        assert exps[key]["slowest_mode"]["decay_rate_per_s"] > 0, key
        assert exps[key]["horizon_needed_s"] is None, key


def test_slowest_mode_predicts_the_longer_run():
    # independent check of the linearization: from its error at 25 s, a2's slowest mode
    # predicts the error at 60 s as err(25) exp(-sigma 35); the simulation gives 0.93 of it.
    # Tolerance: a factor 2 (sigma drifts as the reference shears the arm).
    _, m25, model, _ = run_experiment("a2", T=25.0)
    _, m60, _, _ = run_experiment("a2", T=60.0, model=model)
    sigma = m25["slowest_mode"]["decay_rate_per_s"]
    predicted = m25["steady_state_error"] * np.exp(-sigma * 35.0)
    assert 0.5 < m60["steady_state_error"] / predicted < 2.0


def test_twist_reference_shears_the_arm_twelve_fold(paper):
    exps = paper[1]["experiments"]
    # q_d = 0.5 t: xi_y = 12.5 at 25 s in every section (the report says so next to the figures)
    assert exps["a1"]["max_shear_at_end"] == pytest.approx(12.5, rel=1e-3)
    assert 15.0 < exps["b1"]["max_shear_at_end"] < 30.0
    report = (paper[0] / "report.md").read_text()
    assert "sheared 12.5-fold" in report


def test_files_figures_and_animations(paper):
    out, result = paper
    for key, entry in result["experiments"].items():
        png = out / f"{key}.png"
        assert entry["figure"] == str(png)
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", key
        for label, extra in entry["extras"].items():
            assert (out / f"{key}_{label}.png").read_bytes()[:4] == b"\x89PNG", (key, label)
            assert extra["figure"] == str(out / f"{key}_{label}.png")
    for key in ("a1", "b1", "b2"):
        gif = out / f"{key}_shape.gif"
        assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a"), key
        assert result["experiments"][key]["animation"] == str(gif)
    report = (out / "report.md").read_text()
    assert all(f"| **{k}** |" in report for k in EXPERIMENTS)
    assert "Theorem 2" in report and "Corollary 1" in report and "Theorem 3" in report
    saved = json.loads((out / "results.json").read_text())
    assert saved["quick"] is False and saved["horizon_s"] == 25.0


def test_paper_bad_input(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["paper", "--out", str(target)]) == 2
    assert main(["paper", "--out", str(tmp_path / "o"), "--method", "euler"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and err.startswith("pcs-sym: error:")


def test_bdf_gives_the_rk45_trajectory():
    # docs/control.md, "Stiffness": default BDF (rtol 1e-7, exact Jacobian) gives the trajectory of
    # explicit RK45 on the paper's closed loop; measured over 0.5 s of b2: 1.7e-8 of max |q|
    # against RK45 at rtol 1e-10 (which is 2.8e-12 from RK45 at 1e-7). Tolerance 3e-8.
    from pcs_sym.paper import controller_for, experiment_model
    from pcs_sym.simulate import closed_loop, simulate

    exp = EXPERIMENTS["b2"]
    model = experiment_model(exp, True)
    loop = closed_loop(model, controller_for(exp, model))
    bdf = simulate(loop, 0.2, method="BDF", dt_out=1e-2)
    rk45 = simulate(loop, 0.2, method="RK45", rtol=1e-10, atol=1e-12, dt_out=1e-2)
    assert bdf.success and rk45.success
    assert np.abs(bdf.q - rk45.q).max() < 3e-8 * np.abs(rk45.q).max()
    assert rk45.n_rhs > 20 * bdf.n_rhs  # the stiffness docs/control.md describes


# ------------------------------------------- issue 29: report.md from the run (rel-io)


def test_report_has_no_template_left_and_the_runs_decay_rate(paper):
    import copy

    from pcs_sym.paper import _report_markdown

    out, result = paper
    report = (out / "report.md").read_text()
    assert "{" not in report and "}" not in report  # no f-string left unformatted
    sigma = result["experiments"]["a2"]["slowest_mode"]["decay_rate_per_s"]
    assert f"a2 in this run: σ = {sigma:.2g} 1/s at 25 s" in report
    # another run (a --quick one, say): the text follows its numbers, none measured once
    other = copy.deepcopy(json.loads((out / "results.json").read_text())["experiments"])
    other["a2"]["slowest_mode"].update(decay_rate_per_s=0.123, at_time_s=5.0)
    quick = _report_markdown(other, 5.0, True, "BDF")
    assert "a2 in this run: σ = 0.12 1/s at 5 s" in quick
    assert "0.040" not in quick and "0.017" not in quick
