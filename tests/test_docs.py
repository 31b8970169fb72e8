"""The docs in docs/ and the README stand alone and match the code.

Every key the config accepts and every command and option of the parser is documented;
every TOML block of docs/configuration.md loads; the Python blocks of the README and docs/
run; links resolve; the equations of docs/math.md are numbered once each and every
``eq. (n)`` cited in the docs exists; nothing points outside the repository; ``.ci/run``
fails when pytest collects nothing. The accepted keys are read from the config's own
"unknown key (expected one of: …)" messages, so a key added to the schema without a row in
docs/configuration.md fails here.
"""

import argparse
import importlib
import io
import json
import os
import re
import stat
import subprocess
import sys
import tomllib
from contextlib import redirect_stdout
from pathlib import Path

import pytest

import pcs_sym
from pcs_sym.cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
STANDALONE = [ROOT / "README.md", *PAGES]


def _read(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def _sections(text: str) -> dict[str, str]:
    """``## heading`` → the text up to the next ``## `` heading."""
    parts = re.split(r"^## (.*)$", text, flags=re.M)
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts), 2)}


def _section(text: str, marker: str, page: str) -> str:
    found = [body for head, body in _sections(text).items() if marker in head]
    assert found, f"{page}: no section whose heading contains {marker!r}"
    return found[0]


def _first_column(section: str) -> str:
    """The first cells of the table rows of a section, joined."""
    rows = [ln for ln in section.splitlines() if ln.startswith("|") and not ln.startswith("|--")]
    return "\n".join(r.split("|")[1] for r in rows[1:])


def _accepted(data: dict) -> list[str]:
    """The keys the config accepts where ``zzz`` is placed, from its unknown-key message."""
    with pytest.raises(pcs_sym.ConfigError) as info:
        pcs_sym.config_from_dict(data)
    match = re.search(r"unknown key \(expected one of: ([^)]*)\)", str(info.value))
    assert match, f"unexpected message for an unknown key: {info.value}"
    return [k.strip() for k in match.group(1).split(",")]


def _kinds(table: str) -> list[str]:
    with pytest.raises(pcs_sym.ConfigError) as info:
        pcs_sym.config_from_dict({table: [{"kind": "zzz"}]})
    kinds = re.findall(r"'([a-z_]+)'", str(info.value).split(", got")[0])
    assert kinds, f"unexpected message for an unknown kind: {info.value}"
    return kinds


# ----------------------------------------------------------------------------- configuration

CONFIG = _read(DOCS / "configuration.md")
TABLES = {"rod": "`[rod]`", "base": "`[base]`", "environment": "`[environment]`"}
ARRAYS = {
    "loads": "`[[loads]]`",
    "actuators": "`[[actuators]]`",
    "obstacles": "`[[obstacles]]`",
    "bodies": "`[[bodies]]`",
    "joints": "`[[joints]]`",
    "constraints": "`[[constraints]]`",
}


def test_every_top_level_key_has_a_section():
    for key in _accepted({"zzz": 1}):
        if key == "name":
            marker = "`name`"
        else:
            marker = TABLES.get(key) or ARRAYS.get(key) or f"[{key}]"
        _section(CONFIG, marker, "configuration.md")


@pytest.mark.parametrize("table", sorted(TABLES))
def test_every_key_of_a_table_is_documented(table):
    section = _section(CONFIG, TABLES[table], "configuration.md")
    documented = set(re.findall(r"`([a-z_]+)`", _first_column(section)))
    accepted = set(_accepted({table: {"zzz": 1}}))
    assert accepted - documented == set(), f"[{table}]: keys without a row in the docs"
    assert documented - accepted == set(), f"[{table}]: documented keys the config rejects"


@pytest.mark.parametrize("table", sorted(ARRAYS))
def test_every_key_and_kind_of_an_array_is_documented(table):
    section = _section(CONFIG, ARRAYS[table], "configuration.md")
    documented = set(re.findall(r"`([a-z_]+)`", _first_column(section)))
    accepted: set[str] = set()
    for kind in _kinds(table):
        assert f'`"{kind}"`' in section, f"[[{table}]]: kind {kind!r} not documented"
        accepted |= set(_accepted({table: [{"kind": kind, "zzz": 1}]}))
    assert accepted - documented == set(), f"[[{table}]]: keys without a row in the docs"
    assert documented - accepted == set(), f"[[{table}]]: documented keys the config rejects"


def test_every_toml_block_loads_and_the_first_is_the_default():
    blocks = re.findall(r"```toml\n(.*?)```", CONFIG, flags=re.S)
    assert len(blocks) >= 7  # the defaults, one per table, a complete example
    configs = [pcs_sym.config_from_dict(tomllib.loads(b)) for b in blocks]
    assert configs[0] == pcs_sym.octopus_arm()


def test_the_readme_toml_example_loads():
    section = _section(_read(ROOT / "README.md"), "Command line", "README.md")
    blocks = re.findall(r"```toml\n(.*?)```", section, flags=re.S)
    assert blocks, "README.md: no TOML example in the command-line section"
    for block in blocks:
        assert isinstance(pcs_sym.config_from_dict(tomllib.loads(block)), pcs_sym.RobotConfig)


def test_the_complete_example_has_the_documented_size():
    example = _section(CONFIG, "A complete example", "configuration.md")
    block = re.findall(r"```toml\n(.*?)```", example, flags=re.S)[0]
    cfg = pcs_sym.config_from_dict(tomllib.loads(block))
    model = pcs_sym.build_model(cfg)
    assert (model.n, model.n_u) == (6, 2)
    assert "n = 6" in example and "n_u = 2" in example


# ----------------------------------------------------------------------------- command line

CLI = _read(DOCS / "cli.md")


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_command_and_option_is_documented():
    for name, sub in _subparsers().items():
        section = _section(CLI, f"`{name}`", "cli.md")
        options = {o for a in sub._actions for o in a.option_strings if o.startswith("--")}
        missing = sorted(
            o
            for o in options - {"--help", "--config", "--json"}
            if not re.search(re.escape(o) + r"(?![a-z-])", section)
        )
        assert not missing, f"cli.md, {name}: options not documented: {missing}"
        documented = set(re.findall(r"--[a-z][a-z-]*", _first_column(section)))
        assert documented <= options, f"cli.md, {name}: unknown options {documented - options}"


def test_the_controller_registry_is_documented():
    """Every registered law is in cli.md's ``--controller`` row, with the registry's defaults
    (pcs_sym/control/registry.py: the CLI and the sweeps read the same ones)."""
    from pcs_sym.control.registry import BUILTIN, DEFAULT_CONTROLLER, DEFAULTS

    rows = {
        r.split(" | ")[0].strip("| "): r for r in _section(CLI, "`simulate`", "cli.md").splitlines()
    }
    controller = rows["`--controller`"]
    assert f"| `{DEFAULT_CONTROLLER}` |" in controller
    missing = [e.name for e in BUILTIN if f"`{e.name}`" not in controller]
    assert missing == [], f"cli.md: --controller does not list {missing}"
    assert f"| `{DEFAULTS.setpoint}` |" in rows["`--setpoint D`"]
    assert (
        f"| `{DEFAULTS.kp}`, `{DEFAULTS.kd}`, `{DEFAULTS.ki}` |" in rows["`--kp`, `--kd`, `--ki`"]
    )
    assert f"| `{DEFAULTS.reading}` |" in rows["`--reading`"]


TINY = '[rod]\nsections = 1\nstrain_modes = ["kz", "ex"]\n'


@pytest.mark.parametrize(
    "argv",
    [
        ["info"],
        ["statics"],
        ["modes", "--count", "2"],
        ["simulate", "--controller", "none", "--time", "0.01"],
        ["check", "--samples", "2"],
        ["identify", "--time", "0.5", "--samples", "200"],
        ["branches", "--param", "loads[0].force[1]", "--from", "10", "--to", "5"],
    ],
    ids=lambda argv: argv[0],
)
def test_every_json_key_is_documented(argv, tmp_path):
    """Each key a command prints (on a 2-DoF rod) has a row in its section of cli.md."""
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    out = io.StringIO()
    with redirect_stdout(out):
        assert main([*argv, "--json", "--config", str(path)]) == 0
    result = json.loads(out.getvalue())
    section = _section(CLI, f"`{argv[0]}`", "cli.md")
    documented = set(re.findall(r"`([a-z_A-Z0-9]+)`", _first_column(section)))
    assert sorted(set(result) - documented) == [], f"cli.md, {argv[0]}: keys without a row"
    contract = {
        k
        for row in section.splitlines()
        if row.startswith("| `") and row.split("|")[2].strip() == "yes"
        for k in re.findall(r"`([a-z_A-Z0-9]+)`", row.split("|")[1])
    }
    assert sorted(contract - set(result)) == [], f"{argv[0]}: contract keys not printed"


# ----------------------------------------------------------------------------- math

MATH = _read(DOCS / "math.md")


def test_equations_are_numbered_once_each_and_citations_exist():
    numbers = [int(n) for n in re.findall(r"\s\((\d+)\)\s*$", MATH, flags=re.M)]
    assert numbers == list(range(1, len(numbers) + 1)), "math.md: equations not 1…n in order"
    cited = set()
    for path in STANDALONE:
        cited |= {int(n) for n in re.findall(r"eqs?\. \((\d+)\)", _read(path))}
    assert cited <= set(numbers), f"cited equations missing from math.md: {cited - set(numbers)}"


# ----------------------------------------------------------------------------- names


def _resolve(dotted: str) -> object:
    """The object a dotted name such as ``pcs_sym.lie.exp`` refers to."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def test_every_python_name_in_the_docs_exists():
    """`pcs_sym.…`, `ocp.…`, `lie.…` names and the attributes of a model (`m.M`,
    `model.strains`) named in backticks in the README and docs/ exist."""
    model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}))
    missing = []
    for path in STANDALONE:
        text = _read(path)
        for name in set(re.findall(r"`((?:pcs_sym|ocp|lie)\.[A-Za-z_][\w.]*)", text)):
            try:
                _resolve(name if not name.startswith("lie.") else "pcs_sym." + name)
            except (ImportError, AttributeError):
                missing.append(f"{path.name}: {name}")
        for name in set(re.findall(r"`(?:m|model)\.([A-Za-z_][\w.]*)", text)):
            obj: object = model
            try:
                for attr in name.split("."):
                    obj = getattr(obj, attr)
            except AttributeError:
                missing.append(f"{path.name}: model.{name}")
    assert missing == []


# ----------------------------------------------------------------------------- standalone

OUTSIDE = re.compile(r"\.\./|DESIGN\.md|STYLE\.md|/work/|/root/|/home/|file://")


@pytest.mark.parametrize("path", STANDALONE, ids=[p.name for p in STANDALONE])
def test_nothing_points_outside_the_repository(path):
    hits = [ln for ln in _read(path).splitlines() if OUTSIDE.search(ln)]
    assert hits == [], f"{path.name} refers outside the repository: {hits[:3]}"


@pytest.mark.parametrize("path", STANDALONE, ids=[p.name for p in STANDALONE])
def test_links_resolve(path):
    for target in re.findall(r"\]\(([^)\s]+)\)", _read(path)):
        if re.match(r"[a-z]+://", target) or target.startswith("#"):
            continue
        assert (path.parent / target.split("#")[0]).exists(), f"{path.name}: broken {target}"


def test_readme_points_to_the_docs():
    readme = _read(ROOT / "README.md")
    for page in ("docs/configuration.md", "docs/conventions.md", "docs/math.md", "docs/cli.md"):
        assert f"({page})" in readme, f"README.md does not link {page}"


def test_readme_is_a_landing_page_and_the_index_lists_every_page():
    """The README stays under 250 lines and links every page of docs/; docs/README.md lists
    every page."""
    readme = _read(ROOT / "README.md")
    assert len(readme.splitlines()) < 250
    index = _read(DOCS / "README.md")
    for page in PAGES:
        if page.name == "README.md":
            continue
        assert f"(docs/{page.name})" in readme, f"README.md does not link docs/{page.name}"
        assert f"({page.name})" in index, f"docs/README.md does not list {page.name}"


def test_the_site_navigation_lists_every_page():
    """mkdocs.yml (built by .ci/run with --strict) has each page of docs/ and of the API
    reference docs/api/ in its nav once."""
    site = _read(ROOT / "mkdocs.yml")
    listed = re.findall(r"^\s*- (?:[^:\n]+: )?([\w./-]+\.md)\s*$", site, flags=re.M)
    pages = [p.name for p in PAGES] + [f"api/{p.name}" for p in sorted(DOCS.glob("api/*.md"))]
    assert sorted(listed) == sorted(pages), "mkdocs.yml nav and docs/*.md, docs/api/*.md differ"


PYTHON_BLOCKS = [
    (path, i, block)
    for path in STANDALONE
    for i, block in enumerate(re.findall(r"```python\n(.*?)```", _read(path), flags=re.S))
]


@pytest.mark.parametrize(
    "path, index, block", PYTHON_BLOCKS, ids=[f"{p.name}-{i}" for p, i, _ in PYTHON_BLOCKS]
)
def test_python_blocks_run(path, index, block, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    proc = subprocess.run(
        [sys.executable, "-c", block],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"{path.name}, python block {index}:\n{proc.stderr[-2000:]}"


# ----------------------------------------------------------------------------- collection


def test_plain_pytest_collects_the_doctests_once():
    """``pytest`` from the root (the README's command) collects tests/ and the docstring
    examples of pcs_sym and ocp, each item once."""
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider"],
        cwd=ROOT,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    items = [ln for ln in proc.stdout.splitlines() if "::" in ln]
    assert len(items) == len(set(items)), "some tests are collected twice"
    for doctest in (
        "pcs_sym/config.py::pcs_sym.config.load_config",
        "pcs_sym/config.py::pcs_sym.config.octopus_arm",
        "pcs_sym/simulate.py::pcs_sym.simulate.simulate",
        "ocp/problem.py::ocp.problem.declare_ocp",
    ):
        assert doctest in items, f"doctest {doctest} not collected"
    assert any(i.startswith("tests/test_docs.py::") for i in items)


# ----------------------------------------------------------------------------- CI script


def _fake_ci(tmp_path: Path, pytest_status: int) -> subprocess.CompletedProcess:
    """Run a copy of .ci/run with a fake interpreter whose venv tools succeed and whose
    pytest exits with ``pytest_status``."""
    (tmp_path / ".ci").mkdir()
    (tmp_path / ".ci" / "run").write_text(_read(ROOT / ".ci" / "run"))
    fake = tmp_path / "fakepython"
    fake.write_text(
        "#!/usr/bin/env bash\n"
        'mkdir -p "$3/bin"\n'
        "for tool in pip ruff mypy mkdocs; do\n"
        '  printf "#!/bin/sh\\nexit 0\\n" > "$3/bin/$tool"\n'
        "done\n"
        f'printf "#!/bin/sh\\nexit {pytest_status}\\n" > "$3/bin/pytest"\n'
        'chmod +x "$3"/bin/*\n'
    )
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    return subprocess.run(
        ["bash", str(tmp_path / ".ci" / "run")],
        env=dict(os.environ, PYTHON=str(fake)),
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.parametrize("status, expected", [(0, 0), (1, 1), (5, 1)])
def test_ci_fails_when_pytest_fails_or_collects_nothing(tmp_path, status, expected):
    proc = _fake_ci(tmp_path, status)
    assert proc.returncode == expected, proc.stderr
    if status == 5:
        assert "collected no tests" in proc.stderr
