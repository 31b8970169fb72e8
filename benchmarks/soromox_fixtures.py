"""Convert SoRoMoX's published tip trajectories into pcs-sym's peer fixtures (run once).

    python benchmarks/soromox_fixtures.py --mirror DIR_OF_A_SOROMOX_GIT_CLONE

Reads, from the git repository of tud-phi/soromox (MIT licence) at its HEAD, the end-effector
trajectories that SoRoMoX (CSV), SoRoSim (MAT) and PyElastica (XLSX) computed for the planar
and spatial PCS rods and the tendon-driven and complex GVS rods (no PyElastica run) of
paper_results/secIVa_benchmarking_sequential_cpu/data, and writes
tests/fixtures/peers/<case>.npz: for each peer ``<peer>_t`` (s) and ``<peer>_tip`` (m, one
row per sample, in the peers' world frame x, y, z; z along the rod at rest), every sample
of the common 2 ms grid (SoRoMoX 1 ms and SoRoSim 0.1 ms runs subsampled, PyElastica's at
its own 2 ms; SoRoMoX saved its tendon run every 10 ms, kept as it is). SOURCE.json next
to them records the origin, commit, files and licence; the
licence text is copied as LICENSE.soromox.txt. Only numbers are taken, no code. The XLSX
sheets are read with the standard library (zip + XML).
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import scipy.io

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from pcs_sym.atomic import save_npz, write_json, write_text  # noqa: E402

REPOSITORY = "https://github.com/tud-phi/soromox"
FOLDER = "paper_results/secIVa_benchmarking_sequential_cpu/data"
STEP = 2e-3  # s, the common output grid (PyElastica's own period)
FILES = {
    "planar_pcs": {
        "soromox": "end_effector_position_planar_pcs_soromox.csv",
        "sorosim": "end_effector_position_planar_pcs_sorosim.mat",
        "pyelastica": "end_effector_position_planar_pyelastica.xlsx",
    },
    "spatial_pcs": {
        "soromox": "end_effector_position_spatial_pcs_soromox.csv",
        "sorosim": "end_effector_position_spatial_pcs_sorosim.mat",
        "pyelastica": "end_effector_position_spatial_pyelastica.xlsx",
    },
    "tendon_gvs": {
        "soromox": "end_effector_position_tendon_driven_gvs_soromox.csv",
        "sorosim": "end_effector_position_tendon_driven_gvs_sorosim.mat",
        "pyelastica": "end_effector_position_tendon_driven_pyelastica.xlsx",
    },
    "complex_gvs": {  # PyElastica published no run of this rod
        "soromox": "end_effector_position_complex_gvs_soromox.csv",
        "sorosim": "end_effector_position_complex_gvs_sorosim.mat",
    },
}
OUT = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "peers"


def _git(mirror: Path, *args: str) -> bytes:
    return subprocess.run(["git", "-C", str(mirror), *args], check=True, capture_output=True).stdout


def _table(columns: list[str], rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, tip) from a table with columns t|time, x, [y], z (planar tables have no y)."""
    t = rows[:, columns.index("t" if "t" in columns else "time")]
    tip = np.column_stack(
        [rows[:, columns.index(c)] if c in columns else np.zeros_like(t) for c in "xyz"]
    )
    return t, tip


def read_csv(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    header = data.decode().splitlines()[0].split(",")
    return _table(header, np.loadtxt(io.BytesIO(data), delimiter=",", skiprows=1))


def read_mat(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    mat = scipy.io.loadmat(io.BytesIO(data))
    return np.asarray(mat["t"], float).ravel(), np.asarray(mat["Pos_EE_all"], float).T


def read_xlsx(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """The first sheet of an XLSX file with inline-string headers and numeric cells."""
    ns = {"s": "http://schemas.openxmlformats.org/spreadsheetml/2006/main"}
    sheet = ET.fromstring(zipfile.ZipFile(io.BytesIO(data)).read("xl/worksheets/sheet1.xml"))
    rows = sheet.findall("s:sheetData/s:row", ns)
    header = ["".join(c.itertext()) for c in rows[0].findall("s:c", ns)]
    values = np.array(
        [[float(c.findtext("s:v", namespaces=ns)) for c in r.findall("s:c", ns)] for r in rows[1:]]
    )
    return _table(header, values)


READERS = {"csv": read_csv, "mat": read_mat, "xlsx": read_xlsx}


def subsample(t: np.ndarray, tip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples on the STEP grid (the runs' periods divide it)."""
    keep = np.abs(t / STEP - np.round(t / STEP)) < 1e-6
    return t[keep], tip[keep]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mirror", type=Path, required=True, help="a git clone of tud-phi/soromox")
    args = parser.parse_args(argv)
    commit = _git(args.mirror, "rev-parse", "HEAD").decode().strip()
    date = _git(args.mirror, "log", "-1", "--format=%cI").decode().strip()
    OUT.mkdir(parents=True, exist_ok=True)
    source: dict = {
        "repository": REPOSITORY,
        "commit": commit,
        "commit_date": date,
        "folder": FOLDER,
        "licence": "MIT (LICENSE.txt of the repository, copied here as LICENSE.soromox.txt)",
        "content": "numbers only: tip (end-effector) positions over time, no code",
        "grid_s": STEP,
        "frame": "the peers' world frame (x, y, z), m; z along the rod at rest, planar: y = 0",
        "cases": {},
    }
    for case, files in FILES.items():
        arrays = {}
        for peer, name in files.items():
            t, tip = READERS[name.rsplit(".", 1)[1]](
                _git(args.mirror, "show", f"HEAD:{FOLDER}/{name}")
            )
            t, tip = subsample(t, tip)
            arrays[f"{peer}_t"], arrays[f"{peer}_tip"] = t, tip
        save_npz(OUT / f"{case}.npz", **arrays)
        source["cases"][case] = {peer: f"{FOLDER}/{name}" for peer, name in files.items()}
    write_json(OUT / "SOURCE.json", source)
    write_text(OUT / "LICENSE.soromox.txt", _git(args.mirror, "show", "HEAD:LICENSE.txt").decode())
    print(f"wrote {', '.join(FILES)} to {OUT} from {REPOSITORY} @ {commit}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
