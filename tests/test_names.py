"""Names and errors (issue 23, part 4): one error hierarchy, no internal shim imports."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from pcs_sym.errors import ConfigError, ShapeError, UsageError

ROOT = Path(__file__).resolve().parents[1]


def _raised_names(path: Path) -> list[tuple[int, str]]:
    """(line, name) of every ``raise Name(...)`` / ``raise Name`` in a file."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Raise) and node.exc is not None:
            exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            if isinstance(exc, ast.Name):
                out.append((node.lineno, exc.id))
    return out


@pytest.mark.parametrize("folder", ["ocp", "pcs_sym/control"])
def test_no_bare_value_error(folder):
    """Bad input in the OCP and control packages raises the hierarchy's classes."""
    files = sorted((ROOT / folder).rglob("*.py"))
    assert files
    bare = [
        f"{p.relative_to(ROOT)}:{line}"
        for p in files
        for line, name in _raised_names(p)
        if name == "ValueError"
    ]
    assert not bare, bare


def test_hierarchy_keeps_value_error():
    """``except ValueError`` callers keep working: each input error is a ValueError."""
    for cls in (UsageError, ConfigError, ShapeError):
        assert issubclass(cls, ValueError)


def test_input_errors_carry_the_class():
    """A shape error and a usage error raised by the OCP and control helpers."""
    from ocp.problem import _matrix, _vector
    from pcs_sym.control.laws import _gain

    with pytest.raises(ShapeError, match=r"u_min: expected a scalar or shape \(3,\)"):
        _vector(np.zeros(2), 3, "u_min", 0.0)
    with pytest.raises(ShapeError, match="Q_q: expected a scalar"):
        _matrix(np.zeros((2, 3)), 3, "Q_q")
    with pytest.raises(UsageError, match="symmetric positive semidefinite"):
        _matrix(-1.0, 2, "Q_q")
    with pytest.raises(ShapeError, match="Kp: expected a scalar"):
        _gain(np.zeros(3), 2, "Kp")


def test_no_internal_import_of_the_shim():
    """Only users import :mod:`pcs_sym.dynamics`; the package imports the real modules."""
    users = []
    for folder in ("pcs_sym", "ocp", "benchmarks"):
        for p in sorted((ROOT / folder).rglob("*.py")):
            rel = str(p.relative_to(ROOT))
            if rel == "pcs_sym/dynamics.py":
                continue
            for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[-1] == (
                    "dynamics"
                ):
                    users.append(f"{rel}:{node.lineno}")
    assert not users, users


def test_shim_names_are_the_real_objects():
    """The compatibility module re-exports the same objects, not copies."""
    import pcs_sym.dynamics as shim
    from pcs_sym import functions, model

    assert shim.PCSModel is functions.PCSModel and shim.build_model is functions.build_model
    assert shim.cross_section_matrices is model.cross_section_matrices


def test_old_names_are_aliases():
    """Renamed duplicates keep their old public names (deprecated) as the same objects."""
    import ocp
    from ocp import problem, transcription
    from pcs_sym import codegen, regressor
    from pcs_sym.bench import common

    assert problem.tip_jacobian is problem.tip_position_jacobian_world
    assert ocp.tip_jacobian is ocp.tip_position_jacobian_world
    assert transcription.METHODS is transcription.TRANSCRIPTION_METHODS is ocp.TRANSCRIPTION_METHODS
    assert codegen.time_per_call is codegen.buffered_time_per_call
    assert common.time_per_call is not codegen.time_per_call  # a callable's timer, kept
    assert regressor.slotine_li_regressor is regressor.slotine_li_regressor_function


def test_tip_jacobians_name_their_frames(planar2, rng):
    """The world position Jacobian is R_WT times the body Jacobian's linear rows (twist (ω, v)),
    and matches central differences of p_WT(q)."""
    from ocp.problem import tip_position_jacobian_world

    model = planar2
    q = 0.3 * rng.standard_normal(model.n)
    J_W = tip_position_jacobian_world(model, q)
    J_B = np.asarray(model.tip_jacobian_body(q))
    assert J_W.shape == (3, model.n) and J_B.shape == (6, model.n)
    assert model.tip_jacobian_body is model.tip_jacobian
    R_WT = np.asarray(model.tip_pose(q))[:3, :3]
    np.testing.assert_allclose(R_WT @ J_B[3:6], J_W, atol=1e-12)
    h, fd = 1e-6, np.zeros_like(J_W)
    for k in range(model.n):
        e = np.zeros(model.n)
        e[k] = h
        p_plus = np.asarray(model.tip_pose(q + e))[:3, 3]
        p_minus = np.asarray(model.tip_pose(q - e))[:3, 3]
        fd[:, k] = (p_plus - p_minus) / (2 * h)
    np.testing.assert_allclose(fd, J_W, atol=1e-7)


def test_pcs_sym_ocp_is_the_ocp_package():
    """``pcs_sym.ocp`` and its submodules are :mod:`ocp`'s own objects, not copies."""
    import pcs_sym.ocp.problem
    from pcs_sym.ocp.tasks import setpoint_task

    import ocp
    import ocp.problem
    import ocp.tasks
    import pcs_sym.ocp

    assert pcs_sym.ocp.problem is ocp.problem and pcs_sym.ocp.OCP is ocp.OCP
    assert setpoint_task is ocp.tasks.setpoint_task
    assert set(pcs_sym.ocp.__all__) == set(ocp.__all__)
    assert all(getattr(pcs_sym.ocp, name) is getattr(ocp, name) for name in ocp.__all__)


def test_model_is_the_resolved_data_and_functions_the_bundle():
    """docs/conventions.md, "Model and Functions": ``resolve`` gives the numeric Model,
    ``build_model`` the Function bundle (PCSModel, also named Functions) that keeps it."""
    import casadi as ca

    import pcs_sym

    cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"})
    data = pcs_sym.resolve(cfg)
    assert pcs_sym.Functions is pcs_sym.PCSModel
    assert not any(isinstance(v, ca.Function) for v in vars(data).values())
    model = pcs_sym.build_model(cfg)
    assert isinstance(model, pcs_sym.Functions) and isinstance(model.model, pcs_sym.Model)
    assert model.config is cfg and model.model.n == data.n == model.n
    np.testing.assert_array_equal(model.model.lengths, data.lengths)


def test_mpc_reports_the_config_error_once(tmp_path, capsys):
    """ocp/cli.py does not re-validate what ``input_kind`` checks: a config with two kinds of
    actuator is the ConfigError's one line naming ``actuators``, exit 2."""
    from pcs_sym.cli import main

    cfg = tmp_path / "mixed.toml"
    cfg.write_text(
        '[rod]\nsections = 1\nstrain_modes = "planar"\n\n'
        '[[actuators]]\nkind = "cable"\noffset = [0, 0.05, 0]\n\n'
        '[[actuators]]\nkind = "chamber"\noffset = [0, 0, 0.03]\narea = 1e-4\n'
    )
    assert main(["mpc", "--config", str(cfg), "--time", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "actuators: expected one kind of actuator" in err[0], err
    assert "--config" not in err[0]  # not wrapped a second time
