"""The `pcs-sym` command line: contract keys, one JSON object, one-line errors with exit 2."""

import json
import subprocess
import sys

import pytest

from pcs_sym.cli import main

SMALL = """
[rod]
sections = 2
length = 0.4
strain_modes = "planar"
"""


@pytest.fixture
def small_toml(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return str(path)


def run_json(capsys, argv):
    assert main([*argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1, "exactly one JSON object on one line"
    return json.loads(out)


def test_info_default_arm(capsys):
    info = run_json(capsys, ["info"])
    assert info["n"] == 24 and info["sections"] == 4 and info["length"] == pytest.approx(0.8)
    assert info["strain_modes"] == ["kx", "ky", "kz", "ex", "ey", "ez"]
    assert info["mass"] == pytest.approx(2000 * 3.141592653589793 * 0.01 * 0.8)


def test_statics_and_modes_keys(capsys, small_toml):
    st = run_json(capsys, ["statics", "--config", small_toml])
    assert {"q", "tip_position", "residual", "converged"} <= set(st)
    assert st["converged"] and len(st["q"]) == 6 and len(st["tip_position"]) == 3
    st2 = run_json(
        capsys,
        ["statics", "--config", small_toml, "--tip-force", "0", "5", "0", "--frame", "world"],
    )
    assert st2["tip_position"] != st["tip_position"]
    md = run_json(capsys, ["modes", "--config", small_toml, "--count", "3"])
    f = md["frequencies_hz"]
    assert len(f) == 3 and f == sorted(f) and f[0] > 0


def test_simulate_keys(capsys, small_toml):
    out = run_json(
        capsys, ["simulate", "--config", small_toml, "--controller", "pd-gravity", "--time", "0.5"]
    )
    assert {"t", "q_final", "tip_position", "wall_time_s", "success"} <= set(out)
    assert out["success"] and out["t"] == pytest.approx(0.5)


@pytest.mark.parametrize(
    "toml,needle",
    [
        ("[rod]\nradius = -0.1\n", "rod.radius"),
        ("[rod]\ncolour = 1\n", "rod.colour"),
        ("[rod]\npoisson_ratio = 0.51\n", "rod.poisson_ratio"),
        ("[rod]\nshear_modulus = 1e4\npoisson_ratio = 0.3\n", "give shear_modulus or"),
        ("[rod]\nsections = 0\n", "rod.sections"),
        ("[[loads]]\nkind = 'tip_wrench'\nforce = [1, 2]\n", "loads[0].force"),
        ("[rod\n", "toml"),
    ],
)
def test_bad_config_exits_2_with_one_line(tmp_path, toml, needle):
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    proc = subprocess.run(
        [sys.executable, "-m", "pcs_sym.cli", "info", "--config", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert needle.lower() in lines[0].lower()


@pytest.mark.parametrize(
    "argv",
    [
        ["modes", "--count", "0"],
        ["simulate", "--controller", "magic"],
        ["simulate", "--time", "-1"],
        ["statics", "--tip-force", "1", "2"],
        ["info", "--config", "/nonexistent/robot.toml"],
    ],
)
def test_bad_options_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        code = main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pcs-sym: error:")
