"""The benchmark harness: runs on a tiny case, reports ratios, skips only missing peers.

No timing assertions (the machine is shared): only that every case has its keys, that
ratio = seconds / baseline_seconds, that a missing optional peer (PyElastica, the
paper's DCM code, a C compiler) gives a "skipped: …" case instead of a crash, and that a
failure of pcs-sym's own case or of the comparison code is an "error" case, a
SolverError with the cases measured so far, and exit status 1 from the CLI. The
PyElastica side-by-side case runs at a small size whenever PyElastica is installed (it
is in the ``test`` extra).
"""

import json
import os
import sys

import numpy as np
import pytest

import pcs_sym
from pcs_sym import bench
from pcs_sym.bench import BenchSettings, run_benchmarks
from pcs_sym.bench.peers import pyelastica as pe_peer
from pcs_sym.cli import main
from pcs_sym.errors import SolverError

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
    assert "error" not in case, case["error"]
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


def test_missing_compiler_is_skipped(monkeypatch, tmp_path, tiny_arm):
    monkeypatch.setenv("PATH", str(tmp_path))  # no gcc: the one optional part of case 1
    ok, why = bench.compiled_support()
    assert not ok and why == "no C compiler (gcc) on PATH"
    settings = BenchSettings(horizon=0.01, methods=(), cases=("realtime",))
    (case,) = bench.realtime_cases(settings, tiny_arm)
    assert case["name"] == "realtime BDF compiled"
    assert case["skipped"] == "skipped: no C compiler (gcc) on PATH"
    settings = BenchSettings(sections=(1,), scaling_horizon=0.01, fd_calls=5, cases=("scaling",))
    names = [c["name"] for c in run_benchmarks(settings, base=tiny_arm, out=None)["cases"]]
    assert names[-1] == "scaling: compile" and "scaling: fd compiled evaluation" not in names


def test_failed_compile_is_an_error(monkeypatch, tiny_arm):
    # gcc is there but the build fails: pcs-sym's own case, so an error and not a skip
    from pcs_sym.bench import realtime

    def broken(model, cache):
        raise RuntimeError("compile: gcc failed: out of memory")

    monkeypatch.setattr(realtime, "_compile", broken)
    settings = BenchSettings(horizon=0.01, methods=(), cases=("realtime",))
    (case,) = bench.realtime_cases(settings, tiny_arm)
    assert "skipped" not in case and "gcc failed: out of memory" in case["error"]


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


@pytest.mark.parametrize("P,w", [(0.7, 0.0), (0.0, 1.3), (0.7, 1.3)])
def test_bench_uses_the_one_reference_solver_mirrored(P, w):
    """The bench's tip (loads along −y) is pcs_sym.references' (loads along +y), mirrored.

    The solver itself is checked against shooting and the elliptic-integral solution in
    tests/test_reference.py.
    """
    L, EI = 1.0, 1.0
    tip = bench.elastica_cantilever(L, EI, P, w)
    other = ref.reissner_cantilever(L, EI, P=P, w=w, tol=1e-10).tip
    np.testing.assert_allclose(tip, [other[0], -other[1]], atol=1e-12)
    if not (P and w):
        single = (
            ref.elastica_tip_load(L, EI, P).tip
            if P
            else ref.elastica_distributed_load(L, EI, w).tip
        )
        np.testing.assert_allclose(tip, [single[0], -single[1]], atol=1e-7)


def test_pyelastica_case_runs_when_installed():
    # skipped only where PyElastica is absent; the test extra installs it, so CI runs it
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
        assert "skipped" not in case
    assert dynamics["pcs_success"] and np.isfinite(dynamics["tip_gap_max_over_L"])
    assert statics["pcs_converged"] and np.isfinite(statics["pcs_vs_elastica_over_L"])
    # 10 ms after release from rest both codes have barely moved the tip: they agree to
    # well under a millimetre, i.e. 2e-3 L (the swing itself is below 1e-2 L)
    assert dynamics["tip_gap_max_over_L"] < 2e-3 and dynamics["tip_swing_max_over_L"] < 1e-2
    # the static tips: pcs-sym (2 sections) within 5 % of L of Reissner's solution
    assert statics["pcs_vs_reissner_over_L"] < 5e-2


def test_dcm_without_torch_is_skipped(monkeypatch, tmp_path):
    (tmp_path / "pde_solvers").mkdir()
    (tmp_path / "pde_solvers" / "cosserat_derivs.py").write_text("")
    monkeypatch.setenv(bench.DCM_PATH_ENV, str(tmp_path))
    monkeypatch.setenv(bench.DCM_PYTHON_ENV, str(tmp_path / "no-such-python"))
    (case,) = bench.dcm_cases(BenchSettings())
    assert case["skipped"].startswith("skipped: DCM needs PyTorch")


def test_broken_pyelastica_is_an_error_not_a_skip(monkeypatch):
    # installed but the comparison fails (another API): an error, not "skipped"
    monkeypatch.setattr(pe_peer, "_import_pyelastica", lambda: object())  # no API at all
    (case,) = bench.pyelastica_cases(BenchSettings())
    assert "skipped" not in case and case["seconds"] is None
    assert case["error"].startswith("PyElastica comparison failed (AttributeError")
    with pytest.raises(SolverError, match="^bench: pyelastica: dynamics: PyElastica") as exc:
        run_benchmarks(BenchSettings(cases=("pyelastica",)), out=None)
    assert [c["name"] for c in exc.value.state["cases"]] == ["pyelastica: dynamics"]


def test_own_case_failure_is_an_error_and_exit_1(monkeypatch, capsys, tmp_path, tiny_arm):
    # issue 11 §3: a failure of pcs-sym's own case was reported like a missing peer (exit 0)
    from pcs_sym.bench import realtime

    def broken(*args, **kwargs):
        raise RuntimeError("integrator exploded")

    monkeypatch.setattr(realtime, "simulate", broken)
    cfg = tmp_path / "tiny.toml"
    cfg.write_text('[rod]\nsections = 1\nlength = 0.2\nstrain_modes = "planar"\n')
    out = tmp_path / "out"
    argv = ["bench", "--quick", "--json", "--config", str(cfg), "--out", str(out)]
    code = main([*argv, "--cases", "realtime", "scaling"])
    captured = capsys.readouterr()
    assert code == 1 and captured.out.count("\n") == 1
    assert captured.err.startswith("pcs-sym: failed: bench: realtime: realtime failed")
    result = json.loads(captured.out)
    assert result["success"] is False and "integrator exploded" in result["error"]
    assert [c["name"] for c in result["cases"]] == ["realtime"]  # stopped: no scaling run
    assert "integrator exploded" in result["cases"][0]["error"]
    saved = json.loads((out / "bench.json").read_text())  # what was measured is written
    assert saved["cases"] == result["cases"]
    assert "**error**" in (out / "bench.md").read_text()


def test_failed_simulation_is_an_error_with_the_cases_so_far(monkeypatch, tiny_arm):
    # a simulation that returns success = False (not an exception) is an error too
    from pcs_sym.bench import realtime

    real = realtime.simulate

    def failing(loop, T, method="BDF", **kw):
        traj = real(loop, T, method=method, **kw)
        if method == "RK45":
            traj.success, traj.message = False, "step size too small"
        return traj

    monkeypatch.setattr(realtime, "simulate", failing)
    settings = BenchSettings(horizon=0.01, methods=("BDF", "RK45"), cases=("realtime",))
    with pytest.raises(SolverError, match="step size too small") as exc:
        run_benchmarks(settings, base=tiny_arm, out=None)
    first, second = exc.value.state["cases"]
    assert first["name"] == "realtime BDF" and first["seconds"] > 0 and "error" not in first
    assert second["name"] == "realtime RK45" and "step size too small" in second["error"]


def test_dcm_driver_failure_is_an_error(monkeypatch, tmp_path):
    # DCM and "PyTorch" present (a fake interpreter that passes the probe), the run fails
    (tmp_path / "pde_solvers").mkdir()
    (tmp_path / "pde_solvers" / "cosserat_derivs.py").write_text("")
    fake = tmp_path / "fake-python"
    fake.write_text('#!/bin/sh\n[ "$1" = "-c" ] && exit 0\necho "no DCM here" >&2\nexit 3\n')
    fake.chmod(0o755)
    monkeypatch.setenv(bench.DCM_PATH_ENV, str(tmp_path))
    monkeypatch.setenv(bench.DCM_PYTHON_ENV, str(fake))
    (case,) = bench.dcm_cases(BenchSettings())
    assert "skipped" not in case and case["error"] == "DCM driver failed: no DCM here"
    assert os.access(fake, os.X_OK)
