"""Bad input through the CLI and the API: exit codes, one-line messages, no silent wrong answer.

Exit codes: 0 success; 1 the computation ran and failed (the JSON of the state reached is
still printed); 2 bad input (exactly one line on stderr, ``pcs-sym: error: ...``, no
traceback).
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.errors import ConfigError, ShapeError, SolverError, UsageError

SMALL = """
[rod]
sections = 2
length = 0.4
strain_modes = "planar"
"""

# 2 planar sections of 0.4 m under a 1000 N, 100 N·m follower wrench: the load continuation
# stalls at λ ≈ 0.64 with a residual of about 98 N (issue 17, item 4).
STALLING = """
[rod]
sections = 2
strain_modes = "planar"

[[loads]]
kind = "tip_wrench"
force = [1000, 1000, 0]
moment = [0, 0, 100]
frame = "body"
"""

CABLE = """
[rod]
sections = 2
length = 0.4
strain_modes = "planar"

[[actuators]]
kind = "cable"
offset = [0, 0.05, 0]
"""


def write(tmp_path, text, name="robot.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def run(capsys, argv):
    """(exit code, stdout, stderr) of an in-process ``pcs-sym`` call."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_usage_error(code, out, err, *needles):
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("pcs-sym: error:"), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle.lower() in lines[0].lower(), lines[0]


def refuse(*_args, **_kwargs):
    raise AssertionError("the computation ran before the input was checked")


@pytest.fixture
def small(tmp_path):
    return write(tmp_path, SMALL)


@pytest.fixture(scope="module")
def small_model():
    return pcs_sym.build_model(
        pcs_sym.octopus_arm(rod={"sections": 2, "length": 0.4, "strain_modes": "planar"})
    )


# ------------------------------------------------------------------ bad input: exit 2, one line


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["info", "--config", ""], "--config"),
        (["statics", "--tip-force", "nan", "0", "0"], "--tip-force"),
        (["statics", "--tip-force", "0", "inf", "0"], "--tip-force"),
        (["simulate", "--kp", "nan"], "--kp"),
        (["simulate", "--kd", "inf"], "--kd"),
        (["simulate", "--kd", "-inf"], "--kd"),
        (["simulate", "--ki", "nan"], "--ki"),
        (["simulate", "--setpoint", "nan"], "--setpoint"),
        (["simulate", "--time", "nan"], "--time"),
        (["check", "--strain-range", "inf"], "--strain-range"),
        (["modes", "--count", "-1"], "--count"),
        (["check", "--plot", "report.xyz"], "xyz"),
    ],
)
def test_bad_option_is_one_line_exit_2(capsys, monkeypatch, argv, needle):
    import pcs_sym.cli.common as common

    monkeypatch.setattr(common, "load_config", refuse)
    monkeypatch.setattr(common, "octopus_arm", refuse)
    code, out, err = run(capsys, argv)
    assert_usage_error(code, out, err, needle)
    assert out == ""


@pytest.mark.parametrize(
    "toml,needle",
    [
        ("[rod]\nradius = 1e-200\n", "rod.radius"),
        ("[rod]\nsections = 100000000000000000\n", "rod.sections"),
        ("[rod]\nquadrature_points = 10000000000\n", "rod.quadrature_points"),
        ("[rod]\nyoungs_modulus = 1" + "0" * 400 + "\n", "rod.youngs_modulus"),
        ("[rod]\nyoungs_modulus = 1e300\nradius = 1e5\n", "rod"),
    ],
)
def test_extreme_config_values_are_config_errors(capsys, tmp_path, toml, needle):
    path = write(tmp_path, toml)
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
        pcs_sym.load_config(path)
    code, out, err = run(capsys, ["info", "--config", path, "--json"])
    assert_usage_error(code, out, err, needle)


def test_paper_out_unwritable_checked_before_running(capsys, monkeypatch, tmp_path):
    import pcs_sym.cli.simulate as cli_sim

    monkeypatch.setattr(cli_sim, "run_paper", refuse)
    code, out, err = run(capsys, ["paper", "--out", "/proc/nope"])
    assert_usage_error(code, out, err, "--out", "/proc/nope")
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    code, out, err = run(capsys, ["paper", "--out", str(blocker / "sub")])
    assert_usage_error(code, out, err, "--out")
    if os.geteuid() != 0:  # root writes everywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        code, out, err = run(capsys, ["paper", "--out", str(locked / "sub")])
        assert_usage_error(code, out, err, "--out", "not writable")


def test_check_writable_dir_helper(tmp_path):
    from pcs_sym.cli.common import check_writable_dir

    assert check_writable_dir(tmp_path / "new" / "deeper", "--out") == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists(), "checking must not create anything"
    (tmp_path / "f").write_text("x")
    with pytest.raises(UsageError, match="--out: .*not a directory"):
        check_writable_dir(tmp_path / "f", "--out")
    with pytest.raises(UsageError, match="--out"):
        check_writable_dir("/proc/nope", "--out")
    with pytest.raises(UsageError, match="--out"):
        check_writable_dir("", "--out")


def test_pd_cable_on_a_cable_config_is_explained(capsys, tmp_path):
    code, out, err = run(
        capsys, ["simulate", "--config", write(tmp_path, CABLE), "--controller", "pd-cable"]
    )
    assert_usage_error(code, out, err, "pd-cable", "generalized", "mpc")


def test_size_guard_refuses_a_huge_build_unless_forced(capsys, monkeypatch, tmp_path):
    import pcs_sym.cli.common as common

    path = write(tmp_path, "[rod]\nsections = 200\n")
    monkeypatch.setattr(common, "build_model", refuse)
    code, out, err = run(capsys, ["info", "--config", path])
    assert_usage_error(code, out, err, "estimated", "--force")

    def reached(cfg):
        raise UsageError("build reached")

    monkeypatch.setattr(common, "build_model", reached)
    code, out, err = run(capsys, ["info", "--config", path, "--force"])
    assert code == 2 and "build reached" in err
    assert "estimated" in err, "a forced large build still warns with the estimate"


def test_build_cost_estimate_grows_with_size():
    from pcs_sym.cli.common import BUILD_LIMIT_S, estimate_build_seconds

    small = estimate_build_seconds(pcs_sym.octopus_arm(rod={"sections": 1}))
    arm = estimate_build_seconds(pcs_sym.octopus_arm())
    big = estimate_build_seconds(pcs_sym.octopus_arm(rod={"sections": 200}))
    assert 0 < small < arm < 5.0 < BUILD_LIMIT_S < big


# ------------------------------------------------------------ argparse: e-notation negatives


def test_negative_e_notation_is_a_number(capsys, small):
    code, out, err = run(
        capsys, ["statics", "--config", small, "--tip-force", "0", "-1e0", "0", "--json"]
    )
    assert code == 0, err
    assert json.loads(out)["converged"]


# ----------------------------------------------------- failures: exit 1, the state reached


def test_simulate_negative_damping_exits_1_with_state_reached(capsys, small):
    code, out, err = run(
        capsys, ["simulate", "--config", small, "--kd", "-1e4", "--time", "0.5", "--json"]
    )
    assert code == 1, err
    state = json.loads(out)
    assert state["success"] is False
    assert 0 < state["t"] < 0.5
    assert np.max(np.abs(state["q_final"])) > 1.0, "q_final is the diverged state, not x0"
    assert err.startswith("pcs-sym: failed:") and "diverged" in err


def test_statics_not_converged_exits_1(capsys, tmp_path):
    code, out, err = run(capsys, ["statics", "--config", write(tmp_path, STALLING), "--json"])
    assert code == 1, err
    state = json.loads(out)
    assert state["converged"] is False and state["success"] is False
    assert "stalled" in state["message"]
    assert state["q_final"] == state["q"] and np.max(np.abs(state["q"])) > 0.1
    assert state["residual"] > 1.0


def test_modes_refuses_a_non_equilibrium_unless_given_q(capsys, tmp_path):
    path = write(tmp_path, STALLING)
    code, out, err = run(capsys, ["modes", "--config", path, "--json"])
    assert code == 1, err
    assert "stalled" in err and "frequencies_hz" not in json.loads(out)
    q_file = tmp_path / "q.json"
    q_file.write_text(json.dumps({"q": [0.0] * 6}))
    code, out, err = run(capsys, ["modes", "--config", path, "--about-q", str(q_file), "--json"])
    assert code == 0, err
    md = json.loads(out)
    assert len(md["frequencies_hz"]) == 6
    assert str(q_file) in md["about"] and "not an equilibrium" in md["about"]
    assert md["static_residual"] > 100.0  # the straight rod under 1000 N is far from one


def test_modes_about_is_truthful(capsys, tmp_path):
    free = write(
        tmp_path, "loads = []\n" + SMALL + "[environment]\ngravity = [0, 0, 0]\n", "f.toml"
    )
    code, out, err = run(capsys, ["modes", "--config", free, "--json"])
    assert code == 0, err
    assert json.loads(out)["about"].startswith("straight rod")
    code, out, err = run(capsys, ["modes", "--config", write(tmp_path, SMALL), "--json"])
    assert code == 0, err
    assert json.loads(out)["about"].startswith("static equilibrium")
    code, out, err = run(
        capsys,
        ["modes", "--config", write(tmp_path, "[rod]\ndensity = 1e308\n", "d.toml"), "--json"],
    )
    assert code == 1 and "straight rod" not in out


def test_modes_count_above_n_says_so(capsys, small):
    code, out, err = run(capsys, ["modes", "--config", small, "--count", "1000", "--json"])
    assert code == 0, err
    md = json.loads(out)
    assert len(md["frequencies_hz"]) == 6
    assert any("1000" in w and "6" in w for w in md["warnings"])
    assert err.startswith("pcs-sym: warning: --count 1000")


def test_statics_validity_warning_in_json_and_on_stderr(capsys, small):
    code, out, err = run(
        capsys, ["statics", "--config", small, "--tip-force", "0", "1e6", "0", "--json"]
    )
    assert code == 0, err
    st = json.loads(out)
    assert len(st["warnings"]) == 1 and "validity" in st["warnings"][0]
    assert err.startswith("pcs-sym: warning: material strain")
    code, out, err = run(capsys, ["statics", "--config", small, "--json"])
    assert code == 0 and json.loads(out)["warnings"] == [] and err == ""


# --------------------------------------------------------------------------- smaller items


def test_version(capsys):
    code, out, err = run(capsys, ["--version"])
    assert code == 0 and out.strip() == f"pcs-sym {pcs_sym.__version__}"


def test_check_plot_into_a_directory_reports_the_file(capsys, tmp_path, small):
    code, out, err = run(
        capsys, ["check", "--config", small, "--samples", "2", "--plot", str(tmp_path), "--json"]
    )
    assert code in (0, 1), err
    figure = json.loads(out)["figure"]
    assert os.path.isfile(figure) and os.path.dirname(figure) == str(tmp_path)


def test_paper_over_an_existing_report_says_so(capsys, monkeypatch, tmp_path):
    import pcs_sym.cli.simulate as cli_sim

    def fake_run_paper(out, **kwargs):
        (out / "report.md").write_text("new")
        return {"experiments": {}, "report": str(out / "report.md"), "horizon_s": 5.0}

    monkeypatch.setattr(cli_sim, "run_paper", fake_run_paper)
    code, out, err = run(capsys, ["paper", "--out", str(tmp_path), "--json"])
    assert code == 0 and "overwrote" not in json.loads(out)
    code, out, err = run(capsys, ["paper", "--out", str(tmp_path), "--json"])
    assert code == 0
    assert json.loads(out)["overwrote"] == str(tmp_path / "report.md")


# ----------------------------------------------------------------------------- subprocesses


def cli(*argv, stdin=None):
    return subprocess.run(
        [sys.executable, "-m", "pcs_sym.cli", *argv],
        capture_output=True,
        text=True,
        timeout=300,
        input=stdin,
    )


def test_subprocess_config_from_stdin_is_read_once():
    proc = cli("info", "--config", "/dev/stdin", "--json", stdin=SMALL)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["sections"] == 2 and info["n"] == 6


def test_subprocess_config_from_process_substitution_is_read_once():
    cmd = f"{sys.executable} -m pcs_sym.cli info --json --config <(printf '{SMALL.strip()}\\n')"
    proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["sections"] == 2 and info["n"] == 6 and info["strain_modes"] == ["kz", "ex", "ey"]


def test_subprocess_nan_and_version():
    proc = cli("statics", "--tip-force", "nan", "0", "0", "--json")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith("pcs-sym: error: --tip-force") and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    proc = cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"pcs-sym {pcs_sym.__version__}"


def test_subprocess_simulate_failure_exits_1(tmp_path):
    proc = cli(
        "simulate", "--config", write(tmp_path, SMALL), "--kd", "-1e4", "--time", "0.5", "--json"
    )
    assert proc.returncode == 1, proc.stderr
    assert json.loads(proc.stdout)["success"] is False
    assert "Traceback" not in proc.stderr


# ------------------------------------------------------------------------------------- API


def test_load_config_none_and_empty():
    with pytest.raises(UsageError, match="path"):
        pcs_sym.load_config(None)
    with pytest.raises(UsageError, match="path"):
        pcs_sym.load_config("")


def test_api_shapes_and_finiteness(small_model):
    from pcs_sym.modal import linearize, natural_modes, tangent_stiffness
    from pcs_sym.simulate import simulate
    from pcs_sym.statics import solve_statics

    m, n = small_model, small_model.n
    with pytest.raises(UsageError, match="count"):
        natural_modes(m, count=-1)
    with pytest.raises(UsageError, match="count"):
        natural_modes(m, count=0)
    with pytest.raises(ShapeError, match="q: expected finite"):
        linearize(m, np.full(n, np.nan))
    with pytest.raises(ShapeError, match=rf"q: expected shape \({n},\)"):
        tangent_stiffness(m, np.zeros(n + 1))
    with pytest.raises(ShapeError, match=r"tip_force: expected shape \(3,\), got \(2,\)"):
        solve_statics(m, tip_force=[1, 2])
    with pytest.raises(ShapeError, match="tip_force: expected finite"):
        solve_statics(m, tip_force=[np.nan, 0, 0])
    with pytest.raises(ShapeError, match="x0: expected finite"):
        simulate(m, 0.1, x0=np.full(2 * n, np.nan))
    with pytest.raises(UsageError, match="T"):
        simulate(m, float("nan"))


def test_huge_output_grid_is_refused(capsys, small_model, small):
    from pcs_sym.simulate import MAX_SAMPLES, simulate

    with pytest.raises(UsageError, match="samples"):
        simulate(small_model, 1e10)  # 1e13 samples at dt_out = 1 ms: a MemoryError before
    assert MAX_SAMPLES >= 10**6
    code, out, err = run(capsys, ["simulate", "--config", small, "--time", "1e10"])
    assert_usage_error(code, out, err, "samples")


def test_api_controller_gains_must_be_finite(small_model):
    from pcs_sym.control import PDController, Reference
    from pcs_sym.simulate import closed_loop

    ref = Reference.setpoint(np.zeros(small_model.n))
    with pytest.raises(ShapeError, match="Kp"):
        closed_loop(small_model, PDController(Kp=np.nan, Kd=1.0, reference=ref))
    from pcs_sym.control import lqr_controller

    with pytest.raises(ShapeError, match="q_d: expected finite"):
        lqr_controller(small_model, np.full(small_model.n, np.nan))
    with pytest.raises(ShapeError, match="reference"):
        closed_loop(
            small_model,
            PDController(Kp=1.0, Kd=1.0, reference=Reference.setpoint([np.inf] * small_model.n)),
        )


def test_api_natural_modes_refuses_a_failed_equilibrium():
    cfg = pcs_sym.config_from_dict(
        {
            "rod": {"sections": 2, "strain_modes": "planar"},
            "loads": [
                {
                    "kind": "tip_wrench",
                    "force": [1000, 1000, 0],
                    "moment": [0, 0, 100],
                    "frame": "body",
                }
            ],
        }
    )
    from pcs_sym.modal import natural_modes

    with pytest.raises(SolverError, match="stalled") as exc:
        natural_modes(pcs_sym.build_model(cfg))
    assert np.asarray(exc.value.state["q"]).shape == (6,)


def test_statics_far_outside_validity_warns(small_model):
    """Criterion: the largest material strain (|ξ − ξ*| of stretch/shear, r·|κ| of bending and
    torsion) above 1 (100 %) is outside the model's linear-elastic validity."""
    from pcs_sym.statics import solve_statics

    nominal = solve_statics(small_model)
    assert nominal.converged and nominal.warnings == []
    huge = solve_statics(small_model, tip_force=[0, 1e6, 0])
    assert huge.converged
    assert len(huge.warnings) == 1 and "strain" in huge.warnings[0]
    assert "warnings" in huge.as_dict()


# =============================================================================================
# issue 29 (rel-io): identify's files, codegen's documented --opt, no --out folder on bad input,
# and the README's count of the cases in this file. Other blocks of this file belong to others.
# =============================================================================================


def _trajectory(path, model, T=400, n=None, t=None):
    t = np.arange(T) * 1e-3 if t is None else t
    q = np.zeros((T, model.n if n is None else n))
    np.savez(path, t=t, q=q, u=np.zeros((T, model.n_u)))
    return str(path)


@pytest.fixture
def no_identification(monkeypatch):
    import pcs_sym.cli.properties as cli_props

    monkeypatch.setattr(cli_props, "identify", refuse)


def test_identify_data_with_text_times_is_a_type_error(
    capsys, tmp_path, small, small_model, no_identification
):
    text = np.array([f"t{k}" for k in range(400)])
    data = _trajectory(tmp_path / "text.npz", small_model, t=text)
    code, out, err = run(capsys, ["identify", "--config", small, "--data", data])
    assert_usage_error(code, out, err, "--data", "t: expected an array of numbers", "<U")
    with pytest.raises(UsageError, match="t: expected an array of numbers"):
        pcs_sym.identify(small_model, text, np.zeros((400, 6)), np.zeros((400, 6)))


def test_identify_validate_with_the_wrong_n_names_validate(
    capsys, tmp_path, small, small_model, no_identification
):
    data = _trajectory(tmp_path / "data.npz", small_model)
    held = _trajectory(tmp_path / "held.npz", small_model, n=small_model.n + 3)
    code, out, err = run(
        capsys, ["identify", "--config", small, "--data", data, "--validate", held]
    )
    assert_usage_error(code, out, err, "--validate", "held.npz", "q: expected shape (400, 6)")


@pytest.mark.parametrize(
    "content,needle",
    [
        ("hello, a text file\n", "is not an .npz archive"),
        (None, "is one array, not an .npz archive"),  # an .npy file
        ("", "is not an .npz archive"),  # an empty file
    ],
)
def test_identify_file_that_is_not_an_npz_archive(
    capsys, tmp_path, small, no_identification, content, needle
):
    path = tmp_path / "data.npz"
    if content is None:
        with open(path, "wb") as fh:
            np.save(fh, np.zeros(3))
    else:
        path.write_text(content)
    code, out, err = run(capsys, ["identify", "--config", small, "--data", str(path)])
    assert_usage_error(code, out, err, "--data", needle, "expected arrays t (T,), q (T, 6)")
    assert "pickle" not in err


def test_codegen_opt_with_a_space_as_documented():
    from pcs_sym.cli import build_parser

    parser = build_parser()
    for flag in ("-O0", "-O2", "-O3", "-Os", "-Ofast"):
        assert parser.parse_args(["codegen", "--out", "x", "--opt", flag]).opt == flag
    assert parser.parse_args(["statics", "--tip-force", "-1e3", "0", "-2"]).tip_force == [
        -1000.0,
        0.0,
        -2.0,
    ]


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["codegen", "--config", "{small}", "--structure", "tangled"], "structure"),
        (["workspace", "--config", "{small}", "--samples", "0"], "--samples"),
        (["paper", "--method", "euler"], "--method"),
        (["sweep", "{reach}"], "task_options.target"),
    ],
)
def test_bad_input_leaves_no_output_folder(capsys, tmp_path, argv, needle):
    files = {
        "small": write(tmp_path, SMALL, "small.toml"),
        "reach": write(tmp_path, 'task = "reach"\n[grid]\n"rod.radius" = [0.05]\n', "r.toml"),
    }
    out = tmp_path / "new" / "out"
    argv = [a.format(**files) for a in argv] + ["--out", str(out)]
    code, printed, err = run(capsys, argv)
    assert_usage_error(code, printed, err, needle)
    assert not (tmp_path / "new").exists()


def test_bench_out_is_checked_before_the_runs(capsys, monkeypatch, tmp_path):
    import pcs_sym.cli.bench as cli_bench

    monkeypatch.setattr(cli_bench, "run_benchmarks", refuse)
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    code, out, err = run(capsys, ["bench", "--quick", "--out", str(blocker / "sub")])
    assert_usage_error(code, out, err, "--out", "a_file")


# The README's reliability paragraph states how many cases this file holds and what each class
# gets. A case is one test function, or one parameter set of a parametrized one; its class is
# read from what it asserts.
_BAD_INPUT = (
    r"assert_usage_error\(|pytest\.raises\((UsageError|ConfigError|ShapeError|CodegenError)"
    r"|(code|returncode) == 2\b"
)
_FAILED = r"pytest\.raises\(SolverError|(code|returncode) == 1\b"


def robustness_cases():
    """{"bad input": count, "failed computation": count} over this file's cases."""
    import ast
    import re

    source = open(__file__, encoding="utf-8").read()
    counts = {"bad input": 0, "failed computation": 0}
    for node in ast.parse(source).body:
        if not (isinstance(node, ast.FunctionDef) and node.name.startswith("test_")):
            continue
        cases = 1
        for deco in node.decorator_list:
            if isinstance(deco, ast.Call) and ast.unparse(deco.func) == "pytest.mark.parametrize":
                values = deco.args[1]
                cases *= len(values.elts) if isinstance(values, (ast.List, ast.Tuple)) else 1
        body = ast.get_source_segment(source, node) or ""
        counts["bad input"] += cases if re.search(_BAD_INPUT, body) else 0
        counts["failed computation"] += cases if re.search(_FAILED, body) else 0
    return counts


def test_readme_states_the_count_of_bad_input_cases():
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    counts = robustness_cases()
    found = re.search(r"`tests/test_robustness.py` runs (\d+) bad-input cases", readme)
    assert found, "README: the reliability paragraph does not state the count"
    assert int(found.group(1)) == counts["bad input"], counts
    found = re.search(r"and (\d+) failed computations", readme)
    assert found and int(found.group(1)) == counts["failed computation"], counts


# ======================================================================================
# Issue 29, simulation and numerics (branch rel-sim): singular M, the basis-degree size
# guard, the fixed-step budget, contact in compiled and fixed-step methods, bounded adaptive
# runs, validity warnings of simulate, obstacles overlapping q = 0, silent config values.
# ======================================================================================

# One planar 0.2 m section, a monomial basis of degree 8 (its default 10 Gauss points integrate
# M exactly): the powers of X are numerically dependent, λmin/λmax of M is at rounding level.
ILL_CONDITIONED = """
[rod]
sections = 1
length = 0.2
strain_modes = "planar"
strain_basis = { kind = "monomial", degree = 8 }
"""

# Two undamped planar sections of 0.4 m (r = 0.1 m) falling under gravity onto a floor 0.1 m
# below the axis (the rod touches at once and bounces); penalty stiffness 4.9e5 N/m.
FLOOR = """
[rod]
sections = 2
length = 0.4
strain_modes = "planar"
shear_viscosity = 0.0
[[obstacles]]
kind = "plane"
point = [-0.2, 0, 0]
normal = [1, 0, 0]
"""


def assert_one_line_failure(code, err, *needles):
    """Exit 1 or 2, exactly one line on stderr, no traceback."""
    assert code in (1, 2), err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle.lower() in lines[0].lower(), lines[0]


@pytest.mark.parametrize(
    "argv",
    [
        ["modes"],
        ["simulate", "--time", "0.2"],
        ["simulate", "--controller", "lqr", "--time", "0.1"],
        ["statics"],
    ],
)
def test_singular_mass_is_one_line_never_a_traceback(capsys, tmp_path, argv):
    path = write(tmp_path, ILL_CONDITIONED)
    code, out, err = run(capsys, [*argv, "--config", path, "--json"])
    assert_one_line_failure(code, err, "positive definite", "rod.strain_basis.degree")


def test_singular_mass_refused_by_the_api():
    from pcs_sym.mass_check import require_positive_mass
    from pcs_sym.modal import natural_modes
    from pcs_sym.simulate import simulate

    rod = {"sections": 1, "length": 0.2, "strain_modes": "planar"}
    ill = {**rod, "strain_basis": {"kind": "monomial", "degree": 8}}
    model = pcs_sym.build_model(pcs_sym.config_from_dict({"rod": ill}))
    with pytest.raises(ConfigError, match="strain_basis.degree"):
        natural_modes(model)
    with pytest.raises(ConfigError, match="M\\(x0\\)"):
        simulate(model, 0.1, method="BDF")
    # the same functions' span in the orthogonal Legendre basis is well conditioned
    legendre = {**rod, "strain_basis": {"kind": "legendre", "degree": 8}}
    resolved = pcs_sym.build_model(pcs_sym.config_from_dict({"rod": legendre}))
    M = require_positive_mass(resolved, np.zeros(resolved.n))
    assert np.min(np.linalg.eigvalsh(M)) > 1e-12 * np.max(np.linalg.eigvalsh(M))


def test_size_guard_sees_the_basis_degree(capsys, monkeypatch, tmp_path):
    import pcs_sym.cli.common as common

    basis = '[rod]\nsections = 1\nstrain_modes = "planar"\n'
    path = write(tmp_path, basis + 'strain_basis = { kind = "monomial", degree = 198 }\n')
    monkeypatch.setattr(common, "build_model", refuse)
    code, out, err = run(capsys, ["info", "--config", path])
    assert_usage_error(code, out, err, "estimated", "--force", "n = 597")
    # measured builds (the estimate's docstring): 4.1 s at p = 10, 30 s at p = 30; a factor 3
    cfg = lambda p: pcs_sym.config_from_dict(  # noqa: E731
        {"rod": {"sections": 1, "strain_modes": "planar", "strain_basis": ["monomial", p]}}
    )
    assert 4.1 / 3 < common.estimate_build_seconds(cfg(10)) < 4.1 * 3
    assert 30 / 3 < common.estimate_build_seconds(cfg(30)) < 30 * 3


def test_fixed_step_budget_refuses_up_front_unless_forced(capsys, monkeypatch, small, small_model):
    import pcs_sym.integrators as integrators
    from pcs_sym.simulate import simulate

    monkeypatch.setattr(integrators, "compile_loop", refuse)
    argv = ["simulate", "--config", small, "--method", "rk4", "--dt", "1e-9", "--time", "1"]
    code, out, err = run(capsys, argv)
    assert_usage_error(code, out, err, "1e+09 steps", "budget", "--force", "estimated")
    with pytest.raises(UsageError, match="budget"):
        simulate(small_model, 1.0, method="gauss", dt=1e-9)
    with pytest.raises(AssertionError, match="before the input was checked"):  # forced: runs
        simulate(small_model, 1.0, method="rk4", dt=1e-9, max_steps=float("inf"))


def test_fixed_step_memory_does_not_grow_with_the_step_count():
    from pcs_sym.integrators import CHUNK, _ColumnSteps

    columns = _ColumnSteps(np.full(10**5, 1e-9), 10**7)  # 10¹² steps: nothing allocated
    assert len(columns) == 10**12
    window = columns[len(columns) - CHUNK : len(columns)]
    assert window.shape == (CHUNK,) and np.all(window == 1e-9)
    padded = _ColumnSteps(np.array([1e-3, 5e-4]), 3)  # 6 columns, padded with zero steps
    np.testing.assert_array_equal(padded[0:CHUNK][:7], [1e-3] * 3 + [5e-4] * 3 + [0.0])


def test_fixed_step_finer_than_one_column_holds_matches_the_coarse_run(small_model):
    """5000 steps per 10 ms sample: 5 columns of 1000 unrolled steps each; rk4 is 4th order,
    so the runs at 2 µs and 0.1 ms agree to far better than 1e-6 of the tip position."""
    from pcs_sym.integrators import MAX_STEPS_PER_COLUMN
    from pcs_sym.simulate import simulate

    fine = simulate(small_model, 0.02, method="rk4", dt_out=1e-2, dt=2e-6)
    coarse = simulate(small_model, 0.02, method="rk4", dt_out=1e-2, dt=1e-4)
    assert fine.success and fine.extras["steps_per_sample"] == 5000 > MAX_STEPS_PER_COLUMN
    np.testing.assert_allclose(fine.tip_position, coarse.tip_position, atol=1e-8)


def test_rk4_default_step_resolves_the_contact(capsys, tmp_path):
    """The rod lands on the floor at once: at the step of the free rod's limit (10 ms) rk4
    flung it to (−0.03, 0.28) and reported success. The default step now resolves the
    contact stiffness: its tip matches rk4 at 0.5 ms (converged: the same to 1 mm at 1 ms)
    within 5 mm after 1 s."""
    path = write(tmp_path, FLOOR)
    argv = ["simulate", "--config", path, "--controller", "none", "--method", "rk4"]
    argv += ["--time", "1", "--json"]
    code, out, err = run(capsys, argv)
    assert code == 0, err
    default = json.loads(out)
    code, out, err = run(capsys, [*argv, "--dt", "5e-4"])
    assert code == 0, err
    fine = json.loads(out)
    assert default["dt"] <= default["stability"]["dt_limit_contact_s"] < 0.01
    np.testing.assert_allclose(default["tip_position"], fine["tip_position"], atol=5e-3)


def test_adaptive_run_is_bounded_exit_1_with_the_state(capsys, monkeypatch, tmp_path):
    import pcs_sym.simulate as sim

    monkeypatch.setattr(sim, "MAX_ADAPTIVE_STEPS", 300)
    monkeypatch.setattr(sim, "HEARTBEAT_S", 0.0)  # every step says where it is
    follower = SMALL + '[[loads]]\nkind = "tip_wrench"\nforce = [0, 1e6, 0]\nframe = "body"\n'
    argv = ["simulate", "--config", write(tmp_path, follower), "--controller", "none"]
    code, out, err = run(capsys, [*argv, "--method", "RK45", "--time", "1", "--json"])
    assert code == 1, err
    state = json.loads(out)
    assert state["success"] is False and state["steps"] == 300 and 0 < state["t"] < 1
    assert "3e+02 steps" in state["message"] and "stiff" in state["message"]
    assert err.count("pcs-sym: RK45 at t =") >= 299, "no silent run: it says where it is"


def test_simulate_reports_the_validity_warning(capsys, tmp_path):
    huge = SMALL + '[[loads]]\nkind = "tip_wrench"\nforce = [0, 1e9, 0]\n'
    argv = ["simulate", "--config", write(tmp_path, huge), "--controller", "none"]
    code, out, err = run(capsys, [*argv, "--time", "0.05", "--json"])
    assert code == 0, err
    result = json.loads(out)
    assert len(result["warnings"]) == 1 and "validity" in result["warnings"][0]
    assert "at t = " in result["warnings"][0]
    assert err.startswith("pcs-sym: warning: material strain")
    code, out, err = run(capsys, ["simulate", "--config", write(tmp_path, SMALL), "--time", "0.05"])
    assert code == 0 and "warning" not in err


def test_statics_warns_when_obstacles_overlap_the_straight_rod(capsys, tmp_path):
    """A sphere of radius 0.15 m centred on the base: the first contact point (X ≈ 9.4 mm) is
    0.1406 m inside it; the normal there runs along the rod's axis, so the cross section adds no
    support distance (docs/math.md, contact) and the penetration is 0.15 − X ≈ 0.14 m = 1.4 r."""
    sphere = SMALL + '[[obstacles]]\nkind = "sphere"\ncenter = [0, 0, 0]\nradius = 0.15\n'
    code, out, err = run(capsys, ["statics", "--config", write(tmp_path, sphere), "--json"])
    assert code in (0, 1), err
    st = json.loads(out)
    overlap = [w for w in st["warnings"] if "already penetrates" in w]
    assert len(overlap) == 1 and "q = 0" in overlap[0]
    depth = float(overlap[0].split(" penetrates an obstacle by ")[1].split(" m")[0])
    assert 0.139 < depth <= 0.15  # 0.15 m at the base itself, 0.1406 m at X = 9.4 mm
    assert "pcs-sym: warning: the straight rod (q = 0) already penetrates" in err
    clear = SMALL + '[[obstacles]]\nkind = "plane"\npoint = [-0.5, 0, 0]\nnormal = [1, 0, 0]\n'
    code, out, err = run(capsys, ["statics", "--config", write(tmp_path, clear, "c.toml")])
    assert code == 0 and "penetrates" not in err


@pytest.mark.parametrize(
    "rod,needle",
    [
        ({"strain_basis": {"kind": "legendre"}}, "rod.strain_basis.degree: missing"),
        (
            {"cross_section": "rectangle", "width": 0.02, "height": 0.01, "radius": 0.3},
            "rod.radius: not used by a rectangle",
        ),
        (
            {"cross_section": "ellipse", "semi_axes": [0.02, 0.01], "radius": 0.3},
            "rod.radius: not used by a ellipse",
        ),
    ],
)
def test_config_values_that_were_silently_ignored(rod, needle):
    with pytest.raises(ConfigError, match=needle.replace("(", "\\(")):
        pcs_sym.config_from_dict({"rod": rod})


def test_impossible_rest_curvature_warns(capsys, tmp_path):
    rest = SMALL + "rest_strain = [0, 0, 1e12, 1, 0, 0]\n"
    code, out, err = run(capsys, ["info", "--config", write(tmp_path, rest), "--json"])
    assert code == 0, err
    assert err.startswith("pcs-sym: warning: rod.rest_strain: rest curvature 1e+12 1/m")
    assert "surface strain of 1e+11" in err  # r κ* = 0.1 m × 1e12 1/m
    curved = SMALL + "rest_strain = [0, 0, 5, 1, 0, 0]\n"  # r κ* = 0.5: a possible rest shape
    code, out, err = run(capsys, ["info", "--config", write(tmp_path, curved, "c.toml")])
    assert code == 0 and err == ""


def test_documented_limits_are_the_codes():
    """The numbers docs/simulation.md and docs/cli.md give for the limits of this block."""
    import pcs_sym.integrators as integrators
    import pcs_sym.simulate as sim
    from pcs_sym.cli.common import estimate_build_seconds
    from pcs_sym.rest_shape import MAX_REST_SURFACE_STRAIN
    from pcs_sym.statics import OVERLAP_FRACTION

    assert integrators.MAX_FIXED_STEPS == 10**7 and integrators.MAX_STEPS_PER_COLUMN == 1000
    assert integrators.CHUNK == 100
    assert sim.MAX_ADAPTIVE_STEPS == 10**6 and sim.HEARTBEAT_S == 30.0
    assert sim.VALIDITY_SAMPLES == 200 and OVERLAP_FRACTION == 0.1
    assert MAX_REST_SURFACE_STRAIN == 1.0
    from pcs_sym.mass_check import RELATIVE_EIGENVALUE_MIN

    assert RELATIVE_EIGENVALUE_MIN == 1e-12  # docs/cli.md: λmin ≤ 10⁻¹² λmax
    degree_198 = pcs_sym.config_from_dict(
        {"rod": {"sections": 1, "strain_modes": "planar", "strain_basis": ["monomial", 198]}}
    )
    assert estimate_build_seconds(degree_198) == pytest.approx(1550, rel=0.05)  # "about 1550 s"
    for doc in ("docs/simulation.md", "docs/cli.md"):
        text = open(os.path.join(os.path.dirname(__file__), "..", doc)).read()
        assert "10⁷" in text and "--force" in text and "10⁶ steps" in text


@pytest.mark.parametrize("T", [0.015, 0.004])
def test_simulate_reaches_a_horizon_off_the_output_grid(capsys, small, T):
    """--time 0.015 with 10 ms samples ended at 0.01 s and reported success; 0.004 s (below
    one sample) was a traceback. The last sample is T itself."""
    code, out, err = run(capsys, ["simulate", "--config", small, "--time", str(T), "--json"])
    assert code == 0, err
    result = json.loads(out)
    assert result["t"] == pytest.approx(T, abs=1e-15) and result["success"] is True
    assert result["samples"] == (3 if T > 0.01 else 2)
