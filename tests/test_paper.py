"""`pcs-sym paper --quick` writes every figure, the animation and the report."""

import json

from pcs_sym.cli import main
from pcs_sym.paper import EXPERIMENTS


def test_paper_quick_writes_everything(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "--quick", "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert (
        set(result["experiments"])
        == {"a1", "a2", "a3", "a4", "b1", "b2", "c1", "c2"}
        == set(EXPERIMENTS)
    )
    for key, entry in result["experiments"].items():
        assert entry["success"], key
        png = out / f"{key}.png"
        assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", key
        assert entry["steady_state_error"] is not None and entry["steady_state_error"] >= 0
    assert (out / "b2_shape.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    report = (out / "report.md").read_text()
    assert all(f"| {k} |" in report for k in EXPERIMENTS)
    # gravity compensation must beat the same law without it (b2 vs b1), in the paper's reading
    exps = result["experiments"]
    assert exps["b2"]["steady_state_error"] < 0.1 * exps["b1"]["steady_state_error"]
    assert "physical_reading_steady_state_error" in exps["b1"]
    saved = json.loads((out / "results.json").read_text())
    assert saved["quick"] is True
