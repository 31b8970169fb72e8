"""``pcs-sym validate --peers`` (pcs_sym.validation_peers): where SoRoMoX is installed (the
extra ``peers``), the live cases put pcs-sym and SoRoMoX on the same PCS rod and quadrature
within 1e-8 L over 3 s, and with SoRoMoX's own Gauss nodes at the distance docs/validation.md
states; everywhere, a missing peer is one "not installed" line and ``peers`` in the JSON
(the import made to fail here), never a silent skip; every new key has a row in docs/cli.md.
"""

import importlib
import io
import json
import re
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from pcs_sym import validation_peers, validation_rod_peers
from pcs_sym.cli import main
from pcs_sym.validation_suite import CASES, Settings, select_cases

DOCS = Path(__file__).resolve().parents[1] / "docs"
INSTALLED = validation_peers.peer_status()["soromox"] != "not installed"
#: docs/validation.md's live numbers (L), asserted to 10 %: SoRoMoX's own nodes, own defaults.
DOC_L = {
    "peer/soromox-planar-live": (1.02e-7, 1.04e-7),
    "peer/soromox-spatial-live": (1.11e-7, 1.21e-7),
}


def _cli(*argv: str) -> tuple[int, dict, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(["validate", *argv, "--json"])
    return code, (json.loads(out.getvalue()) if out.getvalue() else {}), err.getvalue()


@pytest.fixture
def no_soromox(monkeypatch):
    real = importlib.import_module

    def fail(name, *args):
        if name == "soromox":
            raise ImportError("No module named 'soromox' (made to fail by the test)")
        return real(name, *args)

    monkeypatch.setattr(validation_peers.importlib, "import_module", fail)


@pytest.fixture
def no_peers(no_soromox, monkeypatch):
    """SoRoMoX, PyElastica and MuJoCo all made to fail (--peers then runs no live case)."""

    def fail(peer):
        raise ImportError(f"No module for {peer} (made to fail by the test)")

    monkeypatch.setattr(validation_rod_peers, "_import", fail)


def test_live_cases_only_with_peers():
    ids = {c.id for c in select_cases(None)}
    assert not ids & set(validation_peers.LIVE)
    assert set(validation_peers.LIVE) <= {c.id for c in select_cases(None, peers=True)}


def test_not_installed_is_one_line_and_in_the_json(no_peers, tmp_path):
    assert validation_peers.peer_status() == {"soromox": "not installed"}
    code, result, err = _cli("--cases", "helix/rest", "--quick", "--peers", "--out", str(tmp_path))
    assert code == 0 and result["peers"]["soromox"] == "not installed"
    assert [r["id"] for r in result["cases"]] == ["helix/rest"]
    assert err.count("soromox: not installed") == 1
    report = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "Live peer soromox: not installed." in report


def test_without_peers_no_peers_key():
    code, result, _ = _cli("--cases", "helix/rest", "--quick")
    assert code == 0 and "peers" not in result


def test_new_keys_documented():
    section = re.split(r"^## ", (DOCS / "cli.md").read_text(encoding="utf-8"), flags=re.M)
    (validate,) = [s for s in section if s.startswith("`validate`")]
    documented = set(re.findall(r"`([a-z_A-Z0-9/-]+)`", validate))
    keys = {"peers", "quadrature_distance_L", "defaults_distance_L", "peer_version", "--peers"}
    keys |= {"elements", "pcs_sections", "pcs_strain_modes", "continuum", "order"}
    keys |= {"continuum_distance_L", "peer_residual", "inextensible_gap_L", "extrapolated"}
    keys |= set(validation_peers.LIVE) | set(validation_rod_peers.ROD_LIVE)
    assert sorted(keys - documented) == []


def test_live_soromox_same_equations():
    """Where SoRoMoX is installed: ≤ 1e-8 L; its own nodes: docs' numbers. Elsewhere the
    command must say "not installed" (this test then checks exactly that)."""
    if not INSTALLED:
        code, result, err = _cli("--cases", "helix/rest", *validation_peers.LIVE, "--quick")
        assert result["peers"]["soromox"] == "not installed" and "not installed" in err
        return
    import jax

    jax.config.update("jax_enable_x64", True)
    from soromox.utils.integration import gauss_quadrature

    from pcs_sym.model import quadrature_rule

    nodes, weights, _ = gauss_quadrature(5)  # docs: nodes off by 2.8e-8, weights sum 1 + 5.2e-8
    x, w = quadrature_rule("gauss", 5)
    assert float(abs(np.sort(np.asarray(nodes)[1:-1]) - x).max()) == pytest.approx(2.8e-8, rel=0.1)
    assert float(np.sum(weights)) - 1 == pytest.approx(5.2e-8, rel=0.1)
    for case_id in validation_peers.LIVE:
        row = CASES[case_id].run(Settings()).as_dict()
        assert row["passed"] and row["distance_L"] <= validation_peers.TOLERANCE_L
        nodes, defaults = DOC_L[case_id]
        assert row["quadrature_distance_L"] == pytest.approx(nodes, rel=0.1)
        assert row["defaults_distance_L"] == pytest.approx(defaults, rel=0.1)
        assert row["peer_version"] == "0.5.0"


def test_a_live_case_named_without_peers_reports_too(no_soromox):
    code, result, err = _cli("--cases", "peer/soromox-planar-live", "helix/rest", "--quick")
    assert code == 0 and result["peers"]["soromox"] == "not installed"
    assert [r["id"] for r in result["cases"]] == ["helix/rest"]
    missing = sum(v == "not installed" for v in result["peers"].values())
    assert err.count("\n") == missing and "soromox: not installed" in err
