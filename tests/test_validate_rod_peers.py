"""``pcs-sym validate --peers``, the discrete-rod peers (pcs_sym.validation_rod_peers): where
PyElastica and MuJoCo are installed (the extra ``test``: CI), each on SoRoMoX's planar rod at
rest under its weight converges in its element count towards pcs-sym's tip (PyElastica at
first order, MuJoCo's cable at second) and lands within the sum of the two codes' mesh-halving
changes; pcs-sym's extrapolated tip and the peers' approach the continuum solution, which
neither computed; docs/validation.md's numbers are these. A peer not installed is one line
and its case is not run (the import made to fail here)."""

import io
import json
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

from pcs_sym import validation_rod_peers
from pcs_sym.cli import main

STATUS = validation_rod_peers.rod_peer_status()
#: docs/validation.md: the peer's distance to pcs-sym's extrapolated tip at n = 25, 50, 100
#: (L, asserted to 2 %), the judged distance and tolerance (L, 2 %), the order's range.
DOC = {
    "peer/pyelastica-planar-statics": ((3.68e-2, 1.72e-2, 7.47e-3), (6.78e-3, 1.19e-2), (1, 1.5)),
    "peer/mujoco-planar-statics": ((6.93e-4, 1.79e-4, 4.75e-5), (6.62e-4, 2.26e-3), (1.8, 2.2)),
}


def _cli(*argv: str) -> tuple[int, dict, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(["validate", *argv, "--json"])
    return code, (json.loads(out.getvalue()) if out.getvalue() else {}), err.getvalue()


@pytest.mark.slow
def test_rod_peers_converge_to_pcs_sym():
    """~40 s: PyElastica's relaxations at 25, 50, 100 elements dominate."""
    code, result, err = _cli("--cases", *validation_rod_peers.ROD_LIVE)
    installed = [
        c for c, p in validation_rod_peers.ROD_LIVE.items() if STATUS[p] != "not installed"
    ]
    assert code == 0 and [r["id"] for r in result["cases"]] == installed
    for peer, version in STATUS.items():
        assert result["peers"][peer] == version
        assert (f"{peer}: not installed" in err) == (version == "not installed")
    for row in result["cases"]:
        distances, (error, tolerance), (low, high) = DOC[row["id"]]
        falling = [r["error"] for r in row["convergence"]]
        assert np.all(np.diff(falling) < 0), row["id"]
        assert falling == pytest.approx(list(distances), rel=0.02)
        assert low < row["order"] < high
        assert row["passed"] and row["error"] == pytest.approx(error, rel=0.02)
        assert row["tolerance"] == pytest.approx(tolerance, rel=0.02)
        peer = validation_rod_peers.ROD_LIVE[row["id"]]
        continuum = row["continuum_distance_L"]
        assert continuum["pcs_sym"]["extrapolated"] < 1e-5  # PCS: exactly second order
        assert continuum[peer]["100"] < continuum[peer]["50"] < continuum[peer]["25"]
        # the peer's distance to pcs-sym is its distance to the continuum, to 1e-5 L
        assert abs(falling[-1] - continuum[peer]["100"]) < 1e-5
        assert row["inextensible_gap_L"] == pytest.approx(5.54e-3, rel=0.01)


def test_a_missing_rod_peer_is_one_line_and_not_run(monkeypatch):
    real = validation_rod_peers._import

    def fail(peer):
        if peer == "pyelastica":
            raise ImportError("No module named 'elastica' (made to fail by the test)")
        return real(peer)

    monkeypatch.setattr(validation_rod_peers, "_import", fail)
    code, result, err = _cli("--cases", "peer/pyelastica-planar-statics", "helix/rest", "--quick")
    assert code == 0 and result["peers"]["pyelastica"] == "not installed"
    assert [r["id"] for r in result["cases"]] == ["helix/rest"]
    assert err.count("pyelastica: not installed") == 1
