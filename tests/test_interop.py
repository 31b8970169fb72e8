"""The model in other tools: .casadi files, VTK files, python-control, do-mpc."""

import json
import subprocess
import sys

import numpy as np

import pcs_sym
from pcs_sym.cli import main
from pcs_sym.interop import export_functions

RELOAD = r"""
import json, sys
import casadi as ca
import numpy as np
folder, q, dq, u = sys.argv[1], *(json.loads(a) for a in sys.argv[2:5])
manifest = json.load(open(folder + "/manifest.json"))
fd = ca.Function.load(folder + "/" + manifest["functions"]["fd"]["file"])
ddq = np.asarray(fd(q, dq, u)).ravel()
assert not any(m.startswith("pcs_sym") for m in sys.modules), "pcs_sym was imported"
print(json.dumps({"ddq": ddq.tolist(), "inputs": manifest["functions"]["fd"]["inputs"]}))
"""


def test_saved_fd_reloads_without_pcs_sym(rod3, tmp_path):
    out = export_functions(rod3, tmp_path, names=["fd", "M", "tip_pose"])
    assert set(out["functions"]) == {"fd", "M", "tip_pose"}
    rng = np.random.default_rng(5)
    q, dq = 0.3 * rng.standard_normal(rod3.n), rng.standard_normal(rod3.n)
    u = rng.standard_normal(rod3.n_u)
    args = [json.dumps(v.tolist()) for v in (q, dq, u)]
    proc = subprocess.run(
        [sys.executable, "-c", RELOAD, str(tmp_path), *args],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,  # not the repository: pcs_sym is not importable there by accident
        env={"PATH": "/usr/bin:/bin"},
    )
    got = json.loads(proc.stdout)
    ddq = np.asarray(rod3.fd(q, dq, u)).ravel()
    assert np.max(np.abs(np.asarray(got["ddq"]) - ddq)) <= 1e-14 * max(1.0, np.max(np.abs(ddq)))
    assert got["inputs"] == [
        {"name": "q", "shape": [rod3.n, 1]},
        {"name": "dq", "shape": [rod3.n, 1]},
        {"name": "u", "shape": [rod3.n_u, 1]},
    ]
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["config_hash"] == pcs_sym.config_hash(rod3.config)
    assert manifest["n"] == rod3.n


def test_cli_export(tmp_path, capsys):
    toml = tmp_path / "arm.toml"
    toml.write_text('[rod]\nsections = 1\nstrain_modes = "planar"\n')
    assert main(["export", "--config", str(toml), "--out", str(tmp_path / "f"), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert (tmp_path / "f" / "fd.casadi").is_file() and result["functions"]["fd"].endswith(
        "fd.casadi"
    )
    assert json.loads((tmp_path / "f" / "manifest.json").read_text())["n"] == 3
    (tmp_path / "file").write_text("")
    assert main(["export", "--out", str(tmp_path / "file")]) == 2
