"""Tests of pcs_sym.config: preset values, TOML loading, round trips, validation, hashing."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pcs_sym.config import (
    PLANAR_MODES,
    STRAIN_NAMES,
    ActuatorConfig,
    BaseConfig,
    ConfigError,
    EnvironmentConfig,
    LoadConfig,
    RobotConfig,
    RodConfig,
    config_from_dict,
    config_hash,
    load_config,
    octopus_arm,
)

# ----------------------------------------------------------------------------- helpers


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _to_toml(data: dict[str, Any]) -> str:
    """Minimal TOML writer for the configuration schema (tables and arrays of tables)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, (dict, list))]
    for key, value in data.items():
        if isinstance(value, dict):
            lines.append(f"[{key}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in value.items()]
        elif isinstance(value, list):
            for entry in value:
                lines.append(f"[[{key}]]")
                lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"


def _error(data: dict[str, Any], **kwargs: Any) -> str:
    with pytest.raises(ConfigError) as info:
        config_from_dict(data, **kwargs)
    return str(info.value)


# ----------------------------------------------------------------------------- preset


def test_octopus_arm_values() -> None:
    cfg = octopus_arm()
    rod = cfg.rod
    assert cfg.name == "octopus_arm"
    assert rod.section_lengths == (0.2, 0.2, 0.2, 0.2)
    assert rod.sections == 4
    assert rod.length == pytest.approx(0.8, rel=1e-15)
    assert rod.radius == 0.1
    assert rod.youngs_modulus == 110e3
    assert rod.poisson_ratio == 0.45
    assert rod.density == 2000.0
    assert rod.shear_viscosity == 3e3
    assert rod.strain_modes == STRAIN_NAMES
    assert rod.mode_indices == (0, 1, 2, 3, 4, 5)
    assert (rod.quadrature, rod.quadrature_points) == ("gauss", 5)
    assert cfg.base.rotation == ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    assert cfg.base.position == (0.0, 0.0, 0.0)
    env = cfg.environment
    assert env.gravity == (-9.81, 0.0, 0.0)
    assert env.fluid_density == 0.0
    assert env.drag_coefficient == 0.82
    assert env.axial_drag_coefficient == 0.0
    assert env.added_mass is False
    assert cfg.loads == (LoadConfig("tip_wrench", 0.8, (0.0, 10.0, 0.0), (0.0, 0.0, 0.0), "base"),)
    assert len(cfg.actuators) == 1
    assert cfg.actuators[0].kind == "generalized"
    assert cfg.actuators[0].offset == (0.0, 0.0, 0.0)
    assert cfg.actuators[0].until == pytest.approx(0.8)
    assert cfg.actuators[0].area == 0.0


def test_octopus_arm_derived_properties() -> None:
    rod = octopus_arm().rod
    assert rod.area == pytest.approx(math.pi * 0.1**2, rel=1e-15)
    assert rod.Iy == pytest.approx(math.pi * 0.1**4 / 4, rel=1e-15)
    assert rod.Iz == pytest.approx(math.pi * 0.1**4 / 4, rel=1e-15)
    assert rod.Ix == pytest.approx(math.pi * 0.1**4 / 2, rel=1e-15)
    assert rod.shear_modulus == pytest.approx(110e3 / 2.9, rel=1e-15)
    assert rod.mass == pytest.approx(2000 * math.pi * 0.01 * 0.8, rel=1e-15)
    assert rod.mass == pytest.approx(50.265, abs=1e-3)


def test_types_are_plain_python_and_hashable() -> None:
    cfg = octopus_arm(rod={"radius": np.float64(0.05), "sections": np.int64(2)})
    assert type(cfg.rod.radius) is float
    assert type(cfg.rod.section_lengths) is tuple
    assert all(type(x) is float for x in cfg.rod.section_lengths)
    assert all(type(row) is tuple for row in cfg.base.rotation)
    assert type(cfg.environment.gravity) is tuple
    assert isinstance(cfg.loads, tuple) and isinstance(cfg.actuators, tuple)
    assert {cfg, octopus_arm(rod={"radius": 0.05, "sections": 2})} == {cfg}
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.rod.radius = 1.0  # type: ignore[misc]


def test_octopus_arm_overrides() -> None:
    cfg = octopus_arm(
        rod={"sections": 2, "strain_modes": "planar"}, environment={"gravity": [0, 0, 0]}
    )
    assert cfg.rod.section_lengths == (0.4, 0.4)
    assert cfg.rod.strain_modes == PLANAR_MODES
    assert cfg.environment.gravity == (0.0, 0.0, 0.0)
    assert cfg.environment.drag_coefficient == 0.82  # untouched keys come from the preset
    assert cfg.loads == octopus_arm().loads
    assert octopus_arm(loads=[], actuators=[]).loads == ()
    assert octopus_arm(loads=[], actuators=[]).actuators == ()
    assert octopus_arm(name="arm").name == "arm"


# ----------------------------------------------------------------------------- strain modes


def test_strain_modes_planar_all_and_canonical_order() -> None:
    assert octopus_arm(rod={"strain_modes": "planar"}).rod.strain_modes == ("kz", "ex", "ey")
    assert octopus_arm(rod={"strain_modes": "planar"}).rod.mode_indices == (2, 3, 4)
    assert octopus_arm(rod={"strain_modes": "all"}).rod.strain_modes == STRAIN_NAMES
    rod = octopus_arm(rod={"strain_modes": ["ey", "kz", "ex"]}).rod
    assert rod.strain_modes == ("kz", "ex", "ey")
    rod = octopus_arm(rod={"strain_modes": ["ez", "kx"]}).rod
    assert rod.strain_modes == ("kx", "ez")
    assert rod.mode_indices == (0, 5)


# ----------------------------------------------------------------------------- sections


def test_sections_only_keeps_base_length() -> None:
    rod = octopus_arm(rod={"sections": 2}).rod
    assert rod.section_lengths == (0.4, 0.4)
    assert rod.length == pytest.approx(0.8)


def test_length_only_keeps_base_sections() -> None:
    rod = octopus_arm(rod={"length": 1.2}).rod
    assert rod.sections == 4
    assert rod.section_lengths == pytest.approx((0.3,) * 4)
    assert rod.length == pytest.approx(1.2, rel=1e-15)


def test_sections_and_length_split_equally() -> None:
    rod = octopus_arm(rod={"sections": 3, "length": 0.9}).rod
    assert rod.section_lengths == pytest.approx((0.3, 0.3, 0.3))
    assert len(set(rod.section_lengths)) == 1


def test_section_lengths() -> None:
    rod = octopus_arm(rod={"section_lengths": [0.1, 0.3]}).rod
    assert rod.section_lengths == (0.1, 0.3)
    assert rod.sections == 2
    assert rod.length == pytest.approx(0.4, rel=1e-15)
    rod2 = octopus_arm(rod={"section_lengths": [0.1, 0.3], "sections": 2, "length": 0.4}).rod
    assert rod2 == rod
    # length only, on a base with unequal sections: count kept, split equally
    rod3 = config_from_dict(
        {"rod": {"length": 1.0}}, base=octopus_arm(rod={"section_lengths": [0.1, 0.3]})
    ).rod
    assert rod3.section_lengths == (0.5, 0.5)


def test_section_lengths_mismatch() -> None:
    msg = _error({"rod": {"section_lengths": [0.1, 0.3], "sections": 3}})
    assert msg.startswith("rod.sections:")
    msg = _error({"rod": {"section_lengths": [0.1, 0.3], "length": 0.5}})
    assert msg.startswith("rod.length:")
    # within 1e-12 relative is accepted
    octopus_arm(rod={"section_lengths": [0.1, 0.3], "length": 0.4 * (1 + 1e-13)})


def test_tip_load_and_actuator_follow_a_new_rod_length() -> None:
    cable = {"kind": "cable", "offset": [0, 0.05, 0]}
    base = octopus_arm(actuators=[cable, {**cable, "until": 0.2}])
    cfg = config_from_dict({"rod": {"length": 0.4}}, base=base)
    assert cfg.loads[0].at == pytest.approx(0.4)
    assert cfg.actuators[0].until == pytest.approx(0.4)  # ran to the tip, still does
    assert cfg.actuators[1].until == 0.2
    # direct construction: the tip load is re-placed at the tip
    rod = dataclasses.replace(octopus_arm().rod, section_lengths=(0.5, 0.5))
    moved = dataclasses.replace(octopus_arm(actuators=[]), rod=rod)
    assert moved.loads[0].at == 1.0


def test_inherited_point_load_beyond_new_length_is_rejected() -> None:
    load = {"kind": "point_wrench", "at": 0.7, "force": [1, 0, 0]}
    base = octopus_arm(loads=[load])
    msg = _error({"rod": {"length": 0.4}}, base=base)
    assert msg.startswith("loads[0].at:")


# ----------------------------------------------------------------------------- round trips


def test_to_dict_round_trip() -> None:
    cfgs = [
        octopus_arm(),
        octopus_arm(
            name="custom",
            rod={
                "section_lengths": [0.1, 0.25, 0.15],
                "strain_modes": ["ex", "ky"],
                "quadrature": "uniform",
                "quadrature_points": 41,
            },
            base={"position": [0.1, -0.2, 0.3], "rotation": np.eye(3).tolist()},
            environment={"fluid_density": 997.0, "added_mass": True, "axial_drag_coefficient": 0.1},
            loads=[
                {"kind": "point_wrench", "at": 0.3, "force": [1, 2, 3], "frame": "world"},
                {"kind": "tip_wrench", "moment": [0, 0, 0.5], "frame": "body"},
            ],
            actuators=[
                {"kind": "cable", "offset": [0, 0.05, 0], "until": 0.2},
                {"kind": "chamber", "offset": [0, 0, -0.03], "area": 1e-4},
                {"kind": "generalized"},
            ],
        ),
    ]
    for cfg in cfgs:
        data = cfg.to_dict()
        assert config_from_dict(data) == cfg
        assert config_from_dict(data, base=cfgs[1]) == cfg
        assert config_hash(config_from_dict(data)) == config_hash(cfg)


def test_to_dict_is_plain() -> None:
    data = octopus_arm().to_dict()
    assert set(data) == {"name", "rod", "base", "environment", "loads", "actuators"}
    assert data["rod"]["strain_modes"] == list(STRAIN_NAMES)
    assert data["base"]["rotation"] == [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    assert "at" not in data["loads"][0]

    def plain(v: Any) -> bool:
        if isinstance(v, dict):
            return all(isinstance(k, str) and plain(x) for k, x in v.items())
        if isinstance(v, list):
            return all(plain(x) for x in v)
        return isinstance(v, (str, int, float, bool))

    assert plain(data)


DESIGN_TOML = """\
[rod]
sections = 4
length = 0.8                 # total, m
radius = 0.1                 # m
youngs_modulus = 110e3       # Pa
poisson_ratio = 0.45
density = 2000.0             # kg/m^3
shear_viscosity = 3e3        # Pa s
strain_modes = "all"
quadrature = "gauss"
quadrature_points = 5
[base]
rotation = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
position = [0, 0, 0]
[environment]
gravity = [-9.81, 0, 0]
fluid_density = 0.0
drag_coefficient = 0.82
added_mass = false
[[loads]]
kind = "tip_wrench"
force = [0, 10, 0]
moment = [0, 0, 0]
frame = "base"
[[actuators]]
kind = "cable"
offset = [0, 0.05, 0]
until = 0.2
"""


def test_load_design_toml(tmp_path: Path) -> None:
    path = tmp_path / "design_arm.toml"
    path.write_text(DESIGN_TOML)
    cfg = load_config(path)
    expected = octopus_arm(
        name="design_arm", actuators=[{"kind": "cable", "offset": [0, 0.05, 0], "until": 0.2}]
    )
    assert cfg == expected
    assert cfg.name == "design_arm"  # the file stem
    assert cfg.actuators == (ActuatorConfig("cable", (0.0, 0.05, 0.0), 0.2),)
    assert load_config(str(path)) == cfg


def test_toml_round_trip(tmp_path: Path) -> None:
    cfg = octopus_arm(
        name="wet",
        rod={"section_lengths": [0.3, 0.2], "strain_modes": "planar", "radius": 0.02},
        environment={"fluid_density": 997.0, "added_mass": True},
        loads=[{"kind": "point_wrench", "at": 0.25, "force": [0, -1.5, 0], "frame": "body"}],
        actuators=[{"kind": "chamber", "offset": [0, 0.01, 0.0], "area": 2.5e-5, "until": 0.3}],
    )
    path = tmp_path / "robot.toml"
    path.write_text(_to_toml(cfg.to_dict()))
    assert load_config(path) == cfg
    # without a name, the stem is used
    data = cfg.to_dict()
    del data["name"]
    path2 = tmp_path / "nameless.toml"
    path2.write_text(_to_toml(data))
    assert load_config(path2) == dataclasses.replace(cfg, name="nameless")


def test_empty_toml_is_the_preset(tmp_path: Path) -> None:
    path = tmp_path / "empty.toml"
    path.write_text("")
    assert load_config(path) == octopus_arm(name="empty")


def test_load_config_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    with pytest.raises(ConfigError) as info:
        load_config(path)
    msg = str(info.value)
    assert "nope.toml" in msg and "\n" not in msg


def test_load_config_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text("[rod\nradius = = 1\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    msg = str(info.value)
    assert "broken.toml" in msg and "\n" not in msg


def test_load_config_validation_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[rod]\nradius = -0.1\n")
    with pytest.raises(ConfigError, match=r"^rod\.radius: expected a positive number"):
        load_config(path)


# ----------------------------------------------------------------------------- rejections

PW = {"kind": "point_wrench", "at": 0.4, "force": [0, 1, 0]}
CABLE = {"kind": "cable", "offset": [0, 0.05, 0]}
CHAMBER = {"kind": "chamber", "offset": [0, 0.05, 0], "area": 1e-4}

REJECTIONS: list[tuple[str, dict[str, Any]]] = [
    # unknown keys at every level
    ("colour", {"colour": "red"}),
    ("rod.colour", {"rod": {"colour": "red"}}),
    ("base.colour", {"base": {"colour": "red"}}),
    ("environment.colour", {"environment": {"colour": "red"}}),
    ("loads[0].colour", {"loads": [{"kind": "tip_wrench", "colour": "red"}]}),
    ("actuators[0].colour", {"actuators": [{"kind": "generalized", "colour": "red"}]}),
    # wrong container types
    ("rod", {"rod": 3}),
    ("loads", {"loads": {"kind": "tip_wrench"}}),
    ("loads[0]", {"loads": [3]}),
    ("actuators", {"actuators": "cable"}),
    ("name", {"name": 3}),
    ("name", {"name": ""}),
    # rod numbers
    ("rod.radius", {"rod": {"radius": -0.1}}),
    ("rod.radius", {"rod": {"radius": 0}}),
    ("rod.radius", {"rod": {"radius": "0.1"}}),
    ("rod.radius", {"rod": {"radius": True}}),
    ("rod.radius", {"rod": {"radius": float("nan")}}),
    ("rod.radius", {"rod": {"radius": float("inf")}}),
    ("rod.radius", {"rod": {"radius": [0.1]}}),
    ("rod.length", {"rod": {"length": 0.0}}),
    ("rod.length", {"rod": {"length": -0.8}}),
    ("rod.section_lengths[1]", {"rod": {"section_lengths": [0.2, 0.0]}}),
    ("rod.section_lengths[0]", {"rod": {"section_lengths": [-0.2]}}),
    ("rod.section_lengths[1]", {"rod": {"section_lengths": [0.2, "x"]}}),
    ("rod.section_lengths", {"rod": {"section_lengths": []}}),
    ("rod.section_lengths", {"rod": {"section_lengths": 0.2}}),
    ("rod.youngs_modulus", {"rod": {"youngs_modulus": 0}}),
    ("rod.youngs_modulus", {"rod": {"youngs_modulus": -1e5}}),
    ("rod.density", {"rod": {"density": 0}}),
    ("rod.density", {"rod": {"density": -1000}}),
    ("rod.shear_viscosity", {"rod": {"shear_viscosity": -1}}),
    ("rod.poisson_ratio", {"rod": {"poisson_ratio": 0.5000001}}),
    ("rod.poisson_ratio", {"rod": {"poisson_ratio": -1}}),
    ("rod.poisson_ratio", {"rod": {"poisson_ratio": 0.7}}),
    ("rod.poisson_ratio", {"rod": {"poisson_ratio": False}}),
    ("rod.sections", {"rod": {"sections": 0}}),
    ("rod.sections", {"rod": {"sections": -2}}),
    ("rod.sections", {"rod": {"sections": 2.0}}),
    ("rod.sections", {"rod": {"sections": True}}),
    ("rod.sections", {"rod": {"sections": "4"}}),
    # strain modes
    ("rod.strain_modes", {"rod": {"strain_modes": "spatial"}}),
    ("rod.strain_modes", {"rod": {"strain_modes": []}}),
    ("rod.strain_modes", {"rod": {"strain_modes": ["kz", "ex", "kz"]}}),
    ("rod.strain_modes[1]", {"rod": {"strain_modes": ["kz", "kq"]}}),
    ("rod.strain_modes[0]", {"rod": {"strain_modes": [2]}}),
    ("rod.strain_modes", {"rod": {"strain_modes": 6}}),
    # quadrature
    ("rod.quadrature", {"rod": {"quadrature": "simpson"}}),
    ("rod.quadrature", {"rod": {"quadrature": 5}}),
    ("rod.quadrature_points", {"rod": {"quadrature_points": 0}}),
    ("rod.quadrature_points", {"rod": {"quadrature_points": 2.5}}),
    ("rod.quadrature_points", {"rod": {"quadrature": "uniform", "quadrature_points": 1}}),
    # base
    ("base.rotation", {"base": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}}),
    ("base.rotation", {"base": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1.001]]}}),
    ("base.rotation", {"base": {"rotation": [[2, 0, 0], [0, 0.5, 0], [0, 0, 1]]}}),
    ("base.rotation", {"base": {"rotation": [[1, 0, 0], [0, 1, 0]]}}),
    ("base.rotation[2]", {"base": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 1]]}}),
    ("base.rotation[0][1]", {"base": {"rotation": [[1, "0", 0], [0, 1, 0], [0, 0, 1]]}}),
    ("base.rotation", {"base": {"rotation": "identity"}}),
    ("base.position", {"base": {"position": [0, 0]}}),
    ("base.position[2]", {"base": {"position": [0, 0, float("nan")]}}),
    # environment
    ("environment.gravity", {"environment": {"gravity": "down"}}),
    ("environment.gravity", {"environment": {"gravity": [0, -9.81]}}),
    ("environment.gravity[0]", {"environment": {"gravity": [None, 0, 0]}}),
    ("environment.gravity[1]", {"environment": {"gravity": [0, float("-inf"), 0]}}),
    ("environment.fluid_density", {"environment": {"fluid_density": -997}}),
    ("environment.drag_coefficient", {"environment": {"drag_coefficient": -0.1}}),
    ("environment.axial_drag_coefficient", {"environment": {"axial_drag_coefficient": -0.1}}),
    ("environment.added_mass", {"environment": {"added_mass": 1}}),
    ("environment.added_mass", {"environment": {"added_mass": "yes"}}),
    # loads
    ("loads[0].kind", {"loads": [{"force": [0, 1, 0]}]}),
    ("loads[0].kind", {"loads": [{"kind": "body_force"}]}),
    ("loads[1].frame", {"loads": [PW, {"kind": "tip_wrench", "frame": "global"}]}),
    ("loads[0].force", {"loads": [{"kind": "tip_wrench", "force": [0, 10]}]}),
    ("loads[0].moment", {"loads": [{"kind": "tip_wrench", "moment": [0, 0, 0, 0]}]}),
    ("loads[0].force[1]", {"loads": [{"kind": "tip_wrench", "force": [0, True, 0]}]}),
    ("loads[0].at", {"loads": [{"kind": "point_wrench", "force": [0, 1, 0]}]}),
    ("loads[0].at", {"loads": [{**PW, "at": 0}]}),
    ("loads[0].at", {"loads": [{**PW, "at": -0.1}]}),
    ("loads[0].at", {"loads": [{**PW, "at": 0.81}]}),
    ("loads[0].at", {"loads": [{**PW, "at": "tip"}]}),
    ("loads[0].at", {"loads": [{"kind": "tip_wrench", "at": 0.8}]}),
    # actuators
    ("actuators[0].kind", {"actuators": [{"kind": "muscle"}]}),
    ("actuators[0].kind", {"actuators": [{"offset": [0, 0.05, 0]}]}),
    ("actuators[0].offset", {"actuators": [{"kind": "cable", "offset": [0.01, 0.05, 0]}]}),
    ("actuators[0].offset", {"actuators": [{"kind": "cable", "offset": [0, 0, 0]}]}),
    ("actuators[0].offset", {"actuators": [{"kind": "cable"}]}),
    ("actuators[0].offset", {"actuators": [{**CHAMBER, "offset": [0.1, 0, 0]}]}),
    ("actuators[0].offset", {"actuators": [{**CHAMBER, "offset": [0, 0, 0]}]}),
    ("actuators[0].offset", {"actuators": [{"kind": "generalized", "offset": [0, 0.05, 0]}]}),
    ("actuators[0].offset[1]", {"actuators": [{"kind": "cable", "offset": [0, "a", 0]}]}),
    ("actuators[0].area", {"actuators": [{"kind": "chamber", "offset": [0, 0.05, 0]}]}),
    ("actuators[0].area", {"actuators": [{**CHAMBER, "area": 0}]}),
    ("actuators[0].area", {"actuators": [{**CHAMBER, "area": -1e-4}]}),
    ("actuators[0].area", {"actuators": [{**CABLE, "area": 1e-4}]}),
    ("actuators[1].until", {"actuators": [CABLE, {**CABLE, "until": 0}]}),
    ("actuators[0].until", {"actuators": [{**CABLE, "until": 0.81}]}),
    ("actuators[0].until", {"actuators": [{**CABLE, "until": -0.2}]}),
    ("actuators[0].until", {"actuators": [{"kind": "generalized", "until": 1.0}]}),
]


@pytest.mark.parametrize(
    ("path", "data"), REJECTIONS, ids=[f"{p}-{i}" for i, (p, _) in enumerate(REJECTIONS)]
)
def test_rejections(path: str, data: dict[str, Any]) -> None:
    msg = _error(data)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: "), msg
    assert len(msg) > len(path) + 10


def test_config_error_is_value_error() -> None:
    assert issubclass(ConfigError, ValueError)
    with pytest.raises(ValueError):
        octopus_arm(rod={"radius": -1})


def test_error_messages_read_well() -> None:
    assert (
        _error({"rod": {"radius": -0.1}}) == "rod.radius: expected a positive number (m), got -0.1"
    )
    assert _error({"rod": {"poisson_ratio": 0.6}}) == (
        "rod.poisson_ratio: expected a number in (-1, 0.5], got 0.6"
    )
    assert (
        _error({"rod": {"sections": 0}}) == "rod.sections: expected an integer in [1, 1000], got 0"
    )
    assert _error({"loads": [{"kind": "tip_wrench", "force": [0, 1]}]}).startswith(
        "loads[0].force: expected 3 numbers"
    )
    assert _error({"loads": [{"kind": "tip_wrench", "force": [0, 1]}]}).endswith("got 2")
    msg = _error({"rod": {"colour": "red"}})
    assert msg.startswith("rod.colour: unknown key (expected one of: ")
    assert "poisson_ratio" in msg and "length" in msg
    msg = _error({"base": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}})
    assert msg.startswith("base.rotation: expected a 3x3 proper rotation matrix")


def test_direct_construction_is_validated() -> None:
    rod = octopus_arm().rod
    with pytest.raises(ConfigError, match=r"^rod\.radius:"):
        dataclasses.replace(rod, radius=-1.0)
    with pytest.raises(ConfigError, match=r"^rod\.strain_modes"):
        dataclasses.replace(rod, strain_modes=("kz", "kz"))
    assert dataclasses.replace(rod, strain_modes=["ey", "kz"]).strain_modes == ("kz", "ey")
    with pytest.raises(ConfigError, match=r"^base\.rotation:"):
        BaseConfig(rotation=((1, 0, 0), (0, 1, 0), (0, 0, -1)), position=(0, 0, 0))
    with pytest.raises(ConfigError, match=r"^environment\.fluid_density:"):
        EnvironmentConfig(gravity=(0, 0, 0), fluid_density=-1.0, drag_coefficient=0.0)
    with pytest.raises(ConfigError, match=r"^load\.frame:"):
        LoadConfig("tip_wrench", 0.8, (0, 0, 0), (0, 0, 0), "global")
    with pytest.raises(ConfigError, match=r"^actuator\.offset:"):
        ActuatorConfig("cable", (0.0, 0.0, 0.0), 0.5)
    cfg = octopus_arm()
    with pytest.raises(ConfigError, match=r"^actuators\[0\]\.until:"):
        dataclasses.replace(cfg, actuators=(ActuatorConfig("cable", (0, 0.05, 0), 0.9),))
    with pytest.raises(ConfigError, match=r"^loads\[0\]:"):
        RobotConfig(cfg.rod, cfg.base, cfg.environment, ({"kind": "tip_wrench"},), ())  # type: ignore[arg-type]
    assert isinstance(
        RodConfig((0.5,), 0.01, 1e6, 0.3, 1000.0, 0.0, "planar", "uniform", 2), RodConfig
    )


# ----------------------------------------------------------------------------- hashing


def test_config_hash() -> None:
    a = octopus_arm()
    h = config_hash(a)
    assert len(h) == 64 and all(c in "0123456789abcdef" for c in h)
    assert config_hash(octopus_arm()) == h
    assert config_hash(config_from_dict(a.to_dict())) == h
    assert config_hash(octopus_arm(rod={"sections": 4, "length": 0.8})) == h
    assert config_hash(octopus_arm(rod={"strain_modes": list(reversed(STRAIN_NAMES))})) == h
    assert config_hash(octopus_arm(environment={"gravity": [-9.81, -0.0, 0]})) == h
    changed = [
        octopus_arm(rod={"radius": 0.1000001}),
        octopus_arm(rod={"strain_modes": "planar"}),
        octopus_arm(rod={"quadrature_points": 6}),
        octopus_arm(base={"position": [0, 0, 1e-3]}),
        octopus_arm(environment={"added_mass": True}),
        octopus_arm(loads=[{"kind": "tip_wrench", "force": [0, 10, 1e-9]}]),
        octopus_arm(loads=[]),
        octopus_arm(actuators=[CABLE]),
        octopus_arm(name="other"),
    ]
    hashes = {config_hash(c) for c in changed}
    assert h not in hashes and len(hashes) == len(changed)
