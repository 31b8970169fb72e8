"""Regenerate docs/notebooks/*.ipynb (with outputs) from the jupytext sources in notebooks/.

    PYTHONPATH=$PWD python docs/notebooks/build.py [NAME ...]

Each notebooks/NAME.py (percent format) is read with jupytext, executed top to bottom by a
python3 Jupyter kernel (nbclient) in a temporary folder (its figures land there, and are
embedded in the outputs where the notebook displays them), and written to
docs/notebooks/NAME.ipynb through a temporary name and a rename. The .ipynb files are
generated, never edited by hand. Needs ``jupytext``, ``nbclient`` and ``ipykernel``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def build(name: str) -> Path:
    import jupytext
    import nbformat
    from nbclient import NotebookClient

    source = ROOT / "notebooks" / f"{name}.py"
    target = ROOT / "docs" / "notebooks" / f"{name}.ipynb"
    nb = jupytext.read(source)
    nb.metadata["kernelspec"] = {
        "display_name": "Python 3",
        "language": "python",
        "name": "python3",
    }
    with tempfile.TemporaryDirectory() as work:
        os.environ["PCS_SYM_FIGURES"] = str(Path(work) / "figures")
        os.environ.setdefault("MPLBACKEND", "Agg")
        os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
        start = time.perf_counter()
        NotebookClient(
            nb, timeout=3600, kernel_name="python3", resources={"metadata": {"path": work}}
        ).execute()
        print(f"{name}: executed in {time.perf_counter() - start:.0f} s", file=sys.stderr)
    sys.path.insert(0, str(ROOT))
    from pcs_sym.atomic import write_text

    return write_text(target, nbformat.writes(nb) + "\n")


if __name__ == "__main__":
    names = sys.argv[1:] or [p.stem for p in sorted((ROOT / "notebooks").glob("*.py"))]
    for name in names:
        print(build(name))
