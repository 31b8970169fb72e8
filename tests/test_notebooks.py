"""Every notebooks/*.py (jupytext percent format) runs as a script, quickly, without a display.

Each notebook runs in a subprocess with ``MPLBACKEND=Agg`` and ``PCS_SYM_QUICK=1`` (the
notebook's short setting), in a temporary working directory (figures land there), with
this checkout first on ``PYTHONPATH``.
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.py"))
TIMEOUT_S = 600


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path):
    text = path.read_text(encoding="utf-8")
    assert "# %%" in text, f"{path.name}: not a jupytext percent-format notebook"
    assert "# %% [markdown]" in text, f"{path.name}: no markdown cell to walk the reader through"
    env = dict(os.environ)
    env.update(
        MPLBACKEND="Agg",
        PCS_SYM_QUICK="1",
        PCS_SYM_FIGURES=str(tmp_path / "figures"),
        PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep),
        # many-threaded BLAS on small matrices only slows a loaded CI machine down
        OPENBLAS_NUM_THREADS=env.get("OPENBLAS_NUM_THREADS", "1"),
    )
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, str(path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    elapsed = time.perf_counter() - start
    tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-30:])
    assert proc.returncode == 0, f"{path.name} failed after {elapsed:.0f} s:\n{tail}"
