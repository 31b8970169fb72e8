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
    assert {"id", "name", "seconds", "ratio", "baseline", "baseline_seconds"} <= set(case)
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
    from pcs_sym.bench.tables import render

    assert report == render(str(out / "bench.json"))  # what the table command reprints


def test_every_case_has_a_stable_unique_id(tiny_run):
    result, _ = tiny_run
    ids = [c["id"] for c in result["cases"]]
    assert len(ids) == len(set(ids))
    by_id = {c["id"]: c for c in result["cases"]}
    assert {
        "realtime/arm-b2",
        "realtime/arm-b2/bdf",
        "realtime/arm-b2/bdf-compiled",
        "realtime/arm-b2/bdf-compiled-loop",
        "derivatives/jac-over-fd",
        "build/closed-loop/N=1",
        "build/closed-loop/N=2",
        "scaling/fd-call",
    } <= set(ids)
    # the summary is the fastest run, wall over simulated time
    runs = [c for c in result["cases"] if c["id"].startswith("realtime/arm-b2/")]
    summary = by_id["realtime/arm-b2"]
    assert summary["seconds"] == min(c["seconds"] for c in runs)
    assert summary["ratio"] == pytest.approx(summary["seconds"] / 0.02)
    # jac_fd of the compiled library over its fd (both timed through Function.buffer)
    deriv = by_id["derivatives/jac-over-fd"]
    assert deriv["ratio"] == pytest.approx(deriv["jac_fd_compiled_s"] / deriv["fd_compiled_s"])
    assert deriv["jacobian"] == "sweep"
    # the same-run reference (jac_fd as before issue 13's work) and the rounds' spread
    lo, hi = deriv["ratio_spread"]
    assert len(deriv["ratio_rounds"]) == 5 and lo == min(deriv["ratio_rounds"]) <= hi
    assert deriv["jac_fd_reference_s"] > 0 and deriv["ratio_reference"] > 0
    # the compiled closed loop (plant and law in C) ran the same experiment
    loop = by_id["realtime/arm-b2/bdf-compiled-loop"]
    assert loop["success"] and loop["method"] == "bdf" and loop["compile_s"] > 0
    # build/closed-loop: the symbolic build plus the cold build of that N's loop library
    build = by_id["build/closed-loop/N=2"]
    assert build["includes_compile"] and build["sections"] == 2
    assert build["seconds"] == pytest.approx(build["symbolic_s"] + build["codegen_s"])
    assert build["compile_s"] > 0 and build["structure"] == "flat"


def test_fit_exponent_recovers_a_power_law():
    N = [1, 2, 4, 8, 16]
    assert bench.fit_exponent(N, [3.0 * n**1.5 for n in N]) == pytest.approx(1.5)
    assert bench.fit_exponent([1, 2], [1.0, None]) is None


def test_missing_compiler_is_skipped(monkeypatch, tmp_path, tiny_arm):
    monkeypatch.setenv("PATH", str(tmp_path))  # no gcc: the one optional part of case 1
    ok, why = bench.compiled_support()
    assert not ok and why == "no C compiler (gcc) on PATH"
    settings = BenchSettings(horizon=0.01, methods=(), cases=("realtime",))
    case, deriv, loop = bench.realtime_cases(settings, tiny_arm)
    assert case["name"] == "realtime BDF compiled"
    assert case["skipped"] == "skipped: no C compiler (gcc) on PATH"
    assert deriv["id"] == "derivatives/jac-over-fd" and deriv["skipped"] == case["skipped"]
    assert loop["id"] == "realtime/arm-b2/bdf-compiled-loop"
    assert loop["skipped"] == case["skipped"]
    settings = BenchSettings(sections=(1,), scaling_horizon=0.01, fd_calls=5, cases=("scaling",))
    cases = run_benchmarks(settings, base=tiny_arm, out=None)["cases"]
    names = [c["name"] for c in cases]
    assert "scaling: compile" in names and "scaling: fd compiled evaluation" not in names
    assert cases[-1]["id"] == "build/closed-loop/N=1" and not cases[-1]["includes_compile"]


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
    cases = bench.pyelastica_cases(BenchSettings())
    assert [c["id"] for c in cases] == ["peer/pyelastica-dynamics", "peer/pyelastica-statics"]
    for case in cases:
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
    assert [c["id"] for c in result["cases"]] == [
        "peer/pyelastica-dynamics",
        "peer/pyelastica-statics",
        "peer/dcm-rhs",
    ]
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
        reference_sections=4,
    )
    dynamics, statics = bench.pyelastica_cases(settings)
    assert (
        dynamics["id"] == "peer/pyelastica-dynamics" and statics["id"] == "peer/pyelastica-statics"
    )
    # both codes' tip errors against the same reference; 10 ms after release both are
    # within 2e-3 L of the 4-section tight run (the swing itself is below 1e-2 L)
    assert set(dynamics["tip_error_L"]) == {"pcs_sym", "peer"}
    assert all(0 <= e < 2e-3 for e in dynamics["tip_error_L"].values())
    assert statics["tip_error_L"] == {
        "pcs_sym": pytest.approx(statics["pcs_vs_reissner_over_L"]),
        "peer": pytest.approx(statics["pyelastica_vs_reissner_over_L"]),
    }
    for case in (dynamics, statics):
        _check_case(case)
        assert "skipped" not in case
    assert dynamics["pcs_success"] and np.isfinite(dynamics["tip_gap_max_over_L"])
    # the default at the case's stated tolerances, the compiled methods beside it at the same:
    # their tip errors differ by far less than the sections' error they share
    assert dynamics["pcs_tolerances"] == [1e-3, 1e-5]
    beside = dynamics["pcs_methods_tip_error_L"]
    methods = {"adams", "bdf", "dopri5", "ros4"}
    assert set(beside) == set(dynamics["pcs_methods_seconds"]) == methods
    assert all(abs(e - dynamics["tip_error_L"]["pcs_sym"]) < 1e-4 for e in beside.values())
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


#: The MuJoCo case at a small size: statics with 10 cable segments and 2 sections; 50 ms of
#: dynamics, each code refined until its tip error against the Richardson reference of
#: pcs-sym at 2, 4, 8 sections is ≤ 1.2e-3 L (pcs-sym 4, 6 sections; MuJoCo 5, 10, 20).
MUJOCO_SMALL = BenchSettings(
    rod_sections=2,
    pyelastica_elements=10,
    rod_horizon=0.05,
    reference_sections=8,
    mujoco_target_error_L=1.2e-3,
    mujoco_pcs_ladder=(4, 6),
    mujoco_ladder=(5, 10, 20),
    repeats=1,
)


def test_mujoco_case_runs_when_installed():
    # skipped only where MuJoCo (with its cable plugin, MuJoCo < 4) is absent
    mj = pytest.importorskip("mujoco")
    from pcs_sym.bench.peers import mujoco_cable

    try:
        mujoco_cable._import_mujoco()
    except ImportError as exc:
        pytest.skip(str(exc))
    dynamics, statics = bench.mujoco_cases(MUJOCO_SMALL)
    for case in (dynamics, statics):
        _check_case(case)
        assert "skipped" not in case and set(case["tip_error_L"]) == {"pcs_sym", "peer"}
    assert dynamics["id"] == "peer/mujoco-dynamics" and statics["id"] == "peer/mujoco-statics"
    assert statics["mujoco_success"] and statics["mujoco_residual_max"] < 1e-10
    # measured (this branch, 2026-12-16): MuJoCo's static tip with 10 segments is 7.44e-4 L
    # from the elastica, pcs-sym's with 2 sections 1.55e-2 L; the equilibrium solves are
    # deterministic, so 10 % each
    assert statics["tip_error_L"]["peer"] == pytest.approx(7.44e-4, rel=0.1)
    assert statics["tip_error_L"]["pcs_sym"] == pytest.approx(1.55e-2, rel=0.1)
    # dynamics, 50 ms from rest (swing 8.5e-2 L), measured (this branch, 2026-12-22; the
    # adaptive runs and MuJoCo's steps are deterministic, so 10 % each): the reference's
    # tip changes 4.69e-3 → 1.13e-3 L (2 → 4 → 8 sections), order 2.06; its recipe on the
    # static tip is 1.2e-6 L from the elastica
    dyn = dynamics
    assert dyn["tip_swing_max_over_L"] == pytest.approx(8.5e-2, rel=0.1)
    assert dyn["reference_sections"] == [2, 4, 8] and 1.7 < dyn["reference_order"] < 2.4
    assert dyn["reference_statics_error_L"] < 1e-5
    # pcs-sym: 4 sections 1.50e-3 L (> target at rtol 1e-7: too coarse), 6 sections
    # 7.03e-4 L at rtol 1e-7, then 6.91e-4 at the loosest rtol 1e-1 (auto: ros4), the
    # chosen rung (measured 2026-12-22)
    rungs = [(r["sections"], r["rtol"], r["chosen"]) for r in dyn["pcs_ladder"]]
    assert rungs == [(4, 1e-7, False), (6, 1e-7, False), (6, 1e-1, True)]
    errs = [r["tip_error_L"] for r in dyn["pcs_ladder"]]
    assert errs == pytest.approx([1.50e-3, 7.03e-4, 6.91e-4], rel=0.1)
    assert dyn["pcs_sections"] == 6 and dyn["pcs_rtol"] == 1e-1
    # MuJoCo, a code that did not compute the reference, converges to it: 5 segments
    # 1.47e-3 L, 10 segments 9.7e-4 L (the first under the target); halving its step moves
    # its tip 2.7e-4 L
    mj_errs = [r["tip_error_L"] for r in dyn["mujoco_ladder"]]
    assert [r["elements"] for r in dyn["mujoco_ladder"]] == [5, 10] and dyn["mujoco_elements"] == 10
    assert mj_errs == pytest.approx([1.47e-3, 9.7e-4], rel=0.1) and mj_errs[1] < mj_errs[0]
    assert dyn["mujoco_dt_halved_change_L"] < dyn["target_tip_error_L"]
    assert dyn["equal_accuracy"]
    assert dyn["tip_error_L"] == {"pcs_sym": errs[-1], "peer": mj_errs[-1]}
    # pcs-sym is timed at a tip error no larger than MuJoCo's
    assert dyn["pcs_target_tip_error_L"] == min(dyn["target_tip_error_L"], mj_errs[-1])
    assert dyn["tip_error_L"]["pcs_sym"] <= dyn["tip_error_L"]["peer"]
    # a step at half MuJoCo's semi-implicit Euler limit 2 / ω_max
    assert dynamics["mujoco_dt"] <= 1 / dynamics["mujoco_omega_max"] * (1 + 1e-12)
    del mj


def test_mujoco_cable_converges_to_the_elastica_at_second_order():
    # an independent check of the MuJoCo model (clamp, loads, section): its static tip
    # error against the elastica falls about fourfold per doubling of the segments
    mj = pytest.importorskip("mujoco")
    from pcs_sym.bench.peers import mujoco_cable

    try:
        mujoco_cable._import_mujoco()
    except ImportError as exc:
        pytest.skip(str(exc))
    rod = MUJOCO_SMALL.rod
    tip_ref = bench.elastica_cantilever(rod.length, rod.EI, rod.tip_force, rod.weight_per_length)
    errors = [
        np.linalg.norm(mujoco_cable.mujoco_statics(mj, rod, n)["tip"][:2] - tip_ref)
        for n in (10, 20)
    ]
    assert 3.0 < errors[0] / errors[1] < 5.0 and errors[1] < 1e-3 * rod.length


def test_missing_mujoco_is_skipped(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # as if not installed
    cases = bench.mujoco_cases(BenchSettings())
    assert [c["id"] for c in cases] == ["peer/mujoco-dynamics", "peer/mujoco-statics"]
    for case in cases:
        _check_case(case)
        assert case["skipped"].startswith("skipped: MuJoCo with its cable plugin not installed")


def test_mpc_step_case_reports_median_and_max():
    settings = BenchSettings(mpc_time=0.3)
    (case,) = bench.mpc_cases(settings, arms=("planar",))
    _check_case(case)
    assert case["id"] == "mpc/rti-step" and case["steps"] == 3 and case["failed_steps"] == 0
    assert 0 < case["median_ms"] <= case["max_ms"]
    assert case["compute_ms"] == {"median": case["median_ms"], "max": case["max_ms"]}
    assert 0 < case["cpu_ms"]["median"] <= case["cpu_ms"]["max"]
    assert case["seconds"] == pytest.approx(1e-3 * case["median_ms"])
    assert case["baseline_seconds"] == pytest.approx(0.1)  # the sample time


def test_first_result_case_runs_the_default_on_an_empty_cache():
    """``simulate/first-result``: the damped 6-DoF rod, 3 s, the default method (auto: the
    VM, since nothing is cached), seconds = build + simulate, ratio over the 3 s simulated."""
    from pcs_sym.bench.simulate_cases import FIRST_ID, first_result_case

    c = first_result_case()
    _check_case(c)
    assert c["id"] == FIRST_ID and c["baseline_seconds"] == 3.0 and c["n"] == 6
    assert c["method"] == "auto" and c["method_chosen"] == "cvodes"
    assert c["seconds"] == pytest.approx(c["model_build_s"] + c["simulate_s"])
