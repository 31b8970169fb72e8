"""The benchmark harness: runs on a tiny case, reports ratios, skips missing peers cleanly.

No timing assertions (the machine is shared): only that every case has its keys, that
ratio = seconds / baseline_seconds, and that a missing optional peer (PyElastica, the
paper's DCM code, compiled dynamics) gives a "skipped: …" case instead of a crash.
"""

import json
import sys

import numpy as np
import pytest

import pcs_sym
from pcs_sym import bench
from pcs_sym.bench import BenchSettings, run_benchmarks
from pcs_sym.cli import main

from . import reference as ref

TINY = BenchSettings(
    horizon=0.02,
    methods=("BDF",),
    sections=(1, 2),
    scaling_horizon=0.02,
    fd_calls=5,
    cases=("realtime", "scaling"),
)


@pytest.fixture(scope="module")
def tiny_arm():
    """A 1-section planar arm of 0.2 m (3 strains)."""
    return pcs_sym.octopus_arm(rod={"sections": 1, "length": 0.2, "strain_modes": "planar"})


@pytest.fixture(scope="module")
def tiny_run(tiny_arm, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    return run_benchmarks(TINY, base=tiny_arm, out=out), out


def _check_case(case):
    assert {"name", "seconds", "ratio", "baseline", "baseline_seconds"} <= set(case)
    if "skipped" in case:
        assert case["skipped"].startswith("skipped: ")
        assert case["seconds"] is None and case["ratio"] is None
    else:
        assert case["seconds"] > 0 and case["baseline_seconds"] > 0
        assert case["ratio"] == pytest.approx(case["seconds"] / case["baseline_seconds"])


def test_harness_runs_and_reports_ratios(tiny_run):
    result, out = tiny_run
    names = [c["name"] for c in result["cases"]]
    assert names[:2] == ["realtime BDF", "realtime BDF compiled"]
    for case in result["cases"]:
        _check_case(case)
    realtime = result["cases"][0]
    assert realtime["success"] and realtime["baseline_seconds"] == pytest.approx(0.02)
    assert realtime["rhs_evaluations"] > 0 and realtime["n"] == 3
    fd = next(c for c in result["cases"] if c["name"] == "scaling: fd per call")
    assert [p["sections"] for p in fd["points"]] == [1, 2]
    assert [p["n"] for p in fd["points"]] == [3, 6]
    assert isinstance(fd["exponent"], float) and np.isfinite(fd["exponent"])
    assert (out / "scaling.png").stat().st_size > 0
    saved = json.loads((out / "bench.json").read_text())
    assert [c["name"] for c in saved["cases"]] == names
    assert {"cpu", "cores", "date", "casadi"} <= set(result["machine"])
    report = (out / "bench.md").read_text()
    assert "| realtime BDF |" in report and "| N | n |" in report


def test_fit_exponent_recovers_a_power_law():
    N = [1, 2, 4, 8, 16]
    assert bench.fit_exponent(N, [3.0 * n**1.5 for n in N]) == pytest.approx(1.5)
    assert bench.fit_exponent([1, 2], [1.0, None]) is None


def test_missing_codegen_is_skipped(monkeypatch, tiny_arm):
    monkeypatch.setitem(sys.modules, "pcs_sym.codegen", None)  # import raises ImportError
    ok, why = bench.compiled_support()
    assert not ok and "codegen" in why
    settings = BenchSettings(horizon=0.01, methods=(), cases=("realtime",))
    (case,) = bench.realtime_cases(settings, tiny_arm)
    assert case["name"] == "realtime BDF compiled"
    assert case["skipped"].startswith("skipped: pcs_sym.codegen not available")


def test_missing_pyelastica_is_skipped(monkeypatch):
    monkeypatch.setitem(sys.modules, "elastica", None)  # as if not installed
    (case,) = bench.pyelastica_cases(BenchSettings())
    _check_case(case)
    assert case["skipped"].startswith("skipped: PyElastica not installed")


def test_missing_dcm_is_skipped(monkeypatch, tmp_path):
    monkeypatch.delenv(bench.DCM_PATH_ENV, raising=False)
    (case,) = bench.dcm_cases(BenchSettings())
    _check_case(case)
    assert case["skipped"].startswith("skipped: DCM not available")
    monkeypatch.setenv(bench.DCM_PATH_ENV, str(tmp_path))  # a folder without DCM in it
    (case,) = bench.dcm_cases(BenchSettings())
    assert case["skipped"].startswith("skipped: DCM not available")


def test_cli_one_json_object_with_skipped_peers(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "elastica", None)
    monkeypatch.delenv(bench.DCM_PATH_ENV, raising=False)
    argv = ["bench", "--quick", "--json", "--cases", "pyelastica", "dcm", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    result = json.loads(out)
    assert [c["name"] for c in result["cases"]] == ["pyelastica: dynamics", "dcm: rhs"]
    assert all(c["skipped"].startswith("skipped: ") for c in result["cases"])


def test_cli_bad_case_group_exits_2(capsys, tmp_path):
    assert main(["bench", "--json", "--cases", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--cases" in err


@pytest.mark.parametrize("P,w", [(0.7, 0.0), (0.0, 1.3)])
def test_elastica_cantilever_matches_the_independent_reference(P, w):
    """The bench's combined-load elastica against tests/reference.py (loads mirrored to −y)."""
    L, EI = 1.0, 1.0
    tip = bench.elastica_cantilever(L, EI, P, w)
    other = (
        ref.elastica_tip_load(L, EI, P).tip if P else ref.elastica_distributed_load(L, EI, w).tip
    )
    np.testing.assert_allclose(tip, [other[0], -other[1]], atol=1e-7)


def test_pyelastica_case_runs_when_installed():
    pytest.importorskip("elastica")
    settings = BenchSettings(
        rod_sections=2,
        pyelastica_elements=10,
        rod_horizon=0.01,
        relax_time=0.02,
    )
    dynamics, statics = bench.pyelastica_cases(settings)
    for case in (dynamics, statics):
        _check_case(case)
    assert dynamics["pcs_success"] and np.isfinite(dynamics["tip_gap_max_over_L"])
    assert statics["pcs_converged"] and np.isfinite(statics["pcs_vs_elastica_over_L"])


def test_reissner_cantilever_small_load_is_timoshenko():
    """Extensible, shearable rod under a small tip load: P L³/(3 EI) + P L/(GA)."""
    L, EI, GA, P = 1.0, 1.0, 50.0, 1e-3
    tip = bench.elastica_cantilever(L, EI, P, 0.0, EA=1e9, GA=GA)
    assert tip[1] == pytest.approx(-(P * L**3 / (3 * EI) + P * L / GA), rel=1e-6)


def test_dcm_without_torch_is_skipped(monkeypatch, tmp_path):
    (tmp_path / "pde_solvers").mkdir()
    (tmp_path / "pde_solvers" / "cosserat_derivs.py").write_text("")
    monkeypatch.setenv(bench.DCM_PATH_ENV, str(tmp_path))
    monkeypatch.setenv(bench.DCM_PYTHON_ENV, str(tmp_path / "no-such-python"))
    (case,) = bench.dcm_cases(BenchSettings())
    assert case["skipped"].startswith("skipped: DCM needs PyTorch")


def test_broken_pyelastica_is_reported_not_raised(monkeypatch):
    monkeypatch.setattr(bench, "_import_pyelastica", lambda: object())  # no API at all
    (case,) = bench.pyelastica_cases(BenchSettings())
    assert case["skipped"].startswith("skipped: PyElastica run failed")
