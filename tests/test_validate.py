"""``pcs-sym validate`` (pcs_sym.validation_suite): the analytic cases pass at their stated
tolerances and converge at second order in N; the published runs' fixtures are what
SoRoMoX's repository holds (shape, grid, rest tip) and give the distances docs/validation.md
quotes; the exit codes 0/1/2; every JSON key has a row in docs/cli.md; docs/validation.md's
tables are the command's own output."""

import io
import json
import re
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pcs_sym.cli import main
from pcs_sym.errors import SolverError
from pcs_sym.references import elastica_tip_load_shooting
from pcs_sym.validation_report import NOT_COVERED, _peer_table, summary_table, write_report
from pcs_sym.validation_suite import (
    CASES,
    DEFAULT_SECTIONS,
    PEERS,
    PUBLISHED,
    QUICK_SECTIONS,
    Case,
    Settings,
    follower_elastica_tip,
    helix_tip,
    max_distance_mm,
    peer_trajectories,
    run_suite,
    select_cases,
)

DOCS = Path(__file__).resolve().parents[1] / "docs"
QUICK_SIM = {"rtol": 1e-6, "atol": 1e-8}  # the --quick simulation tolerances


def _cli(*argv: str) -> tuple[int, dict, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(["validate", *argv, "--json"])
    return code, (json.loads(out.getvalue()) if out.getvalue() else {}), err.getvalue()


@pytest.fixture(scope="module")
def analytic():
    return run_suite(select_cases(["analytic"]), Settings(sections=DEFAULT_SECTIONS))


@pytest.fixture(scope="module")
def published():
    return run_suite(select_cases(["published"]), Settings(**QUICK_SIM))


def test_analytic_cases_pass_at_quick_settings():
    results = run_suite(select_cases(["analytic"]), Settings(sections=QUICK_SECTIONS))
    assert [r.id for r in results if not r.passed] == []
    for r in results:
        rule = r.extra["tolerance_rule"]
        c = float(rule.split("/")[0])
        assert r.tolerance == pytest.approx(c / 64 if rule.endswith("/N^2") else c)


def test_analytic_cases_pass_and_converge_at_second_order(analytic):
    assert len(analytic) == 7
    for r in analytic:
        assert r.passed, r.as_dict()
        if r.id == "helix/rest":  # constant strain: exact at every N, round-off only
            assert r.extra["order"] is None and r.error < 1e-12
            continue
        errors = [row["error"] for row in r.convergence]
        assert np.all(np.diff(errors) < 0), r.id  # monotone in N
        assert 1.8 < r.extra["order"] < 2.6, r.id  # PCS: O(1/N^2)
    small = next(r for r in analytic if r.id == "cantilever/small-load")
    # the bending deficit of PCS is exactly 1/(4 N^2) of the Euler-Bernoulli part
    assert small.error == pytest.approx(0.25 / 16**2, rel=0.02)


def test_closed_forms_of_the_new_references():
    """The helix against integrating the Frenet-Serret frame; the follower elastica's small-load
    limit against Euler-Bernoulli P L^3/(3EI) (a follower and a dead load agree to first order)."""
    kappa, tau = 2.0, 1.5

    def frenet(_s, z):
        T, N, B = z[3:6], z[6:9], z[9:12]
        return np.r_[T, kappa * N, -kappa * T + tau * B, -tau * N]

    z0 = np.r_[0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1]
    end = solve_ivp(frenet, (0, 1.0), z0, rtol=1e-12, atol=1e-14).y[:3, -1]
    np.testing.assert_allclose(helix_tip(1.0, kappa, tau), end, atol=1e-10)
    P, EI = 1e-4, 1.0
    assert follower_elastica_tip(1.0, EI, P)[1] == pytest.approx(P / (3 * EI), rel=1e-3)
    # large load: the follower bends the rod more than the dead load (its arm never shrinks)
    dead = elastica_tip_load_shooting(1.0, EI, 3.0)[1]
    assert follower_elastica_tip(1.0, EI, 3.0)[1] > dead


def test_fixtures_hold_the_published_runs():
    for _, fixture, _ in PUBLISHED.values():
        peers = peer_trajectories(fixture)
        for peer, (t, tip) in peers.items():
            # the tendon rod: SoRoMoX saved every 10 ms; PyElastica's run ends at 2.9999 s
            step = 1e-2 if (fixture, peer) == ("tendon_gvs.npz", "soromox") else 2e-3
            assert len(t) in (round(3 / step), round(3 / step) + 1) and tip.shape == (len(t), 3)
            assert t[0] == 0.0 and t[-1] == pytest.approx(3.0, abs=2.1e-3)
            np.testing.assert_allclose(np.diff(t), step, atol=1e-9)
            np.testing.assert_allclose(tip[0], [0, 0, 0.6], atol=1e-12)  # straight, L = 0.6 m
    size = sum(p.stat().st_size for p in (DOCS.parent / "tests/fixtures/peers").iterdir())
    assert size < 1_000_000


def test_distance_is_symmetric_and_zero_on_itself():
    peers = peer_trajectories("planar_pcs.npz")
    a, b = peers["soromox"], peers["sorosim"]
    assert max_distance_mm(a, a) == 0.0
    assert max_distance_mm(a, b) == pytest.approx(max_distance_mm(b, a), rel=1e-12)


def test_published_cases_sit_among_the_peers(published):
    planar, spatial, tendon, complex_gvs = published
    # the two PCS peers (the same model as pcs-sym) are within 16 mm (2.7 % of L)
    for r in published:
        assert r.passed
        assert max(r.extra["distance_mm"][p] for p in ("soromox", "sorosim")) < 16.0
        published_by = set(PEERS) - ({"pyelastica"} if r is complex_gvs else set())
        assert set(r.extra["distance_mm"]) == published_by
        assert ("PyElastica published none" in r.reference) == (r is complex_gvs)
    # measured by another developer from the same files: 2.55 / 5.37 mm and 15.7 / 4.96 mm
    assert planar.extra["distance_mm"]["soromox"] == pytest.approx(2.55, abs=0.01)
    assert planar.extra["distance_mm"]["sorosim"] == pytest.approx(5.37, abs=0.01)
    assert spatial.extra["distance_mm"]["soromox"] == pytest.approx(15.7, abs=0.05)
    assert spatial.extra["distance_mm"]["sorosim"] == pytest.approx(4.96, abs=0.01)
    # the tendon-driven GVS rod: on SoRoSim's run to 0.07 mm, 10.4 mm from SoRoMoX's
    assert tendon.extra["distance_mm"]["sorosim"] == pytest.approx(0.07, abs=0.01)
    assert tendon.extra["distance_mm"]["soromox"] == pytest.approx(10.36, abs=0.02)
    assert tendon.extra["judged_peers"] == ["soromox", "sorosim"]
    assert tendon.error == max(tendon.extra["distance_mm"][p] for p in ("soromox", "sorosim"))
    # the complex GVS rod (no PyElastica run): 0.09 mm from SoRoSim, 1.74 mm from SoRoMoX
    assert complex_gvs.extra["distance_mm"]["sorosim"] == pytest.approx(0.09, abs=0.01)
    assert complex_gvs.extra["distance_mm"]["soromox"] == pytest.approx(1.74, abs=0.01)
    assert complex_gvs.tolerance == pytest.approx(1.82, abs=0.01)


def test_docs_validation_tables_are_the_commands_output(analytic, published):
    text = (DOCS / "validation.md").read_text(encoding="utf-8")
    results = [*analytic, *published]
    for line in summary_table(results).splitlines()[2:]:
        assert line in text, f"docs/validation.md: row not current: {line}"
    for line in _peer_table(results).splitlines()[4:]:
        assert line in text, f"docs/validation.md: row not current: {line}"


def test_report_and_figure_are_written_atomically(analytic, published, tmp_path):
    paths = write_report([*analytic, *published], tmp_path / "out")
    report = Path(paths["report"]).read_text(encoding="utf-8")
    assert "11 of 11 cases passed." in report and NOT_COVERED in report
    assert "| `soromox/planar-pcs` | 2.55 (4.3e-03) | 5.37 (9.0e-03) |" in report
    assert Path(paths["figure"]).stat().st_size > 10_000
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["report.md", "validation.png"]


def test_exit_0_and_every_json_key_documented(tmp_path):
    code, result, _ = _cli("--cases", "cantilever/small-load", "--quick", "--out", str(tmp_path))
    assert code == 0 and result["passed"] and result["failed"] == []
    (row,) = result["cases"]
    assert {"id", "error", "tolerance", "passed", "reference"} <= set(row)
    assert (tmp_path / "report.md").exists() and not list(tmp_path.glob("*.tmp*"))
    section = re.split(r"^## ", (DOCS / "cli.md").read_text(encoding="utf-8"), flags=re.M)
    (validate,) = [s for s in section if s.startswith("`validate`")]
    documented = set(re.findall(r"`([a-z_A-Z0-9]+)`", validate))
    keys = set(result) | set(row) | {"distance_mm", "distance_L", "peer_distances_mm"}
    keys |= {"horizon_s", "method", "failing", "figure", "N", "message", "judged_peers"}
    assert sorted(keys - documented) == []


def test_exit_1_with_the_failing_rows():
    code, result, err = _cli("--cases", "buckling/euler", "--quick", "--tolerance-scale", "0.01")
    assert code == 1 and not result["passed"] and result["failed"] == ["buckling/euler"]
    (row,) = result["failing"]
    assert row["id"] == "buckling/euler" and row["error"] > row["tolerance"]
    assert "1 case(s) failed: buckling/euler" in err


def test_a_failed_computation_is_a_failed_row_and_the_rest_run(monkeypatch):
    def diverge(settings):
        raise SolverError("statics did not converge: forced here")

    case = CASES["cantilever/own-weight"]
    monkeypatch.setitem(CASES, case.id, Case(case.id, case.group, "r", "m", diverge))
    code, result, _ = _cli("--cases", "cantilever/own-weight", "helix/rest", "--quick")
    assert code == 1 and result["failed"] == ["cantilever/own-weight"]
    failed, helix = result["cases"]
    assert failed["error"] is None and failed["passed"] is False
    assert failed["message"] == "statics did not converge: forced here"
    assert helix["passed"] is True


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--cases", "nope"], "--cases: unknown case 'nope'"),
        (["--tolerance-scale", "0"], "--tolerance-scale: expected a positive number"),
        (["--sections", "0"], "--sections: expected positive integers"),
    ],
)
def test_exit_2_on_bad_input(argv, message):
    code, result, err = _cli(*argv)
    assert code == 2 and result == {}
    assert err.count("\n") == 1 and message in err


def test_out_is_a_file_is_bad_input(tmp_path):
    path = tmp_path / "file"
    path.write_text("x")
    code, _, err = _cli("--cases", "analytic", "--out", str(path))
    assert code == 2 and "--out" in err


def test_every_case_has_a_documented_row():
    text = (DOCS / "validation.md").read_text(encoding="utf-8")
    for case_id in CASES:
        assert f"`{case_id}`" in text
