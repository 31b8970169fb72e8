"""The results of a sweep on disk: one JSON row (and one ``.npz``) per job, and the table.

Layout of ``--out``::

    DIR/.lock                held by the sweep running there (a second one waits)
    DIR/spec.json            the spec as given, the versions, the job list
    DIR/jobs/<id>.json       one finished job's row (written last: its presence = finished)
    DIR/jobs/<id>.npz        that job's arrays (trajectory, q, mode shapes)
    DIR/results.parquet      every row, the spec and versions in the file's metadata
    DIR/results.csv          instead, when pyarrow is absent (+ results.meta.json)

Every file goes through :mod:`pcs_sym.atomic` (temporary name + rename), so an
interrupted sweep leaves only whole files: a job either has its row or is rerun.
"""

from __future__ import annotations

import csv
import io
import json
import math
import platform
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import save_npz, write_json, write_text

__all__ = [
    "ResultStore",
    "write_table",
    "read_table",
    "read_metadata",
    "versions",
    "have_pyarrow",
    "find_table",
    "FIXED_COLUMNS",
]

FIXED_COLUMNS = ("job", "index")
STATUS_COLUMNS = ("status", "error", "error_type", "wall_time_s", "arrays")
#: Columns read back from CSV as text, whatever they look like (a job id may be all digits).
TEXT_COLUMNS = ("job", "status", "error", "error_type", "arrays", "message", "traceback")


def have_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def versions() -> dict[str, str]:
    """Versions of Python and the packages a result depends on."""
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for pkg in ("pcs-sym", "casadi", "numpy", "scipy", "dask", "distributed", "pyarrow"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            if pkg == "pcs-sym":
                from .. import __version__

                out[pkg] = __version__
    return out


class ResultStore:
    """Per-job results in ``DIR/jobs``, each written atomically when the job finishes."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.jobs = self.out / "jobs"

    def prepare(self) -> None:
        self.jobs.mkdir(parents=True, exist_ok=True)

    def row_path(self, job_id: str) -> Path:
        return self.jobs / f"{job_id}.json"

    def arrays_path(self, job_id: str) -> Path:
        return self.jobs / f"{job_id}.npz"

    def load(self, job_id: str) -> dict[str, Any] | None:
        """The finished row of a job, or None (not run, or unreadable: run it again)."""
        try:
            row = json.loads(self.row_path(job_id).read_text())
        except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
            return None
        return row if isinstance(row, dict) and row.get("job") == job_id else None

    def save(self, result: Mapping[str, Any]) -> dict[str, Any]:
        """Write a job's arrays, then its row (the row last: it marks the job finished)."""
        row = dict(result["row"])
        arrays = result.get("arrays") or {}
        if arrays:
            save_npz(self.arrays_path(row["job"]), **arrays)
            row["arrays"] = f"jobs/{row['job']}.npz"
        else:
            row["arrays"] = None
        write_json(self.row_path(row["job"]), _json_safe(row), indent=None)
        return row


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return _json_safe(obj.item())
    return obj


def _columns(rows: Sequence[Mapping[str, Any]], varied: Sequence[str]) -> list[str]:
    cols = [*FIXED_COLUMNS, *varied, *STATUS_COLUMNS]
    seen = set(cols)
    rest: list[str] = []
    for row in rows:
        for key in row:
            if key not in seen:
                seen.add(key)
                rest.append(key)
    tail = [c for c in rest if c == "traceback"]
    return cols + [c for c in rest if c != "traceback"] + tail


def _arrow_column(values: list[Any]) -> Any:
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.bool_())
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        if all(isinstance(v, int) for v in present):
            return pa.array(values, type=pa.int64())
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    if not present:
        return pa.array(values, type=pa.null())
    return pa.array(
        [None if v is None else v if isinstance(v, str) else json.dumps(v) for v in values],
        type=pa.string(),
    )


def write_table(
    out: str | Path,
    rows: Sequence[Mapping[str, Any]],
    varied: Sequence[str],
    metadata: Mapping[str, Any],
    fmt: str = "auto",
) -> Path:
    """Write all rows as one table; Parquet with ``metadata`` in its schema, or CSV.

    Parameters
    ----------
    fmt : str
        "parquet", "csv", or "auto" (Parquet when pyarrow is importable).
    """
    folder = Path(out)
    cols = _columns(rows, varied)
    if fmt == "auto":
        fmt = "parquet" if have_pyarrow() else "csv"
    meta_text = json.dumps(_json_safe(dict(metadata)), default=str)
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        from ..atomic import atomic_path

        table = pa.table({c: _arrow_column([r.get(c) for r in rows]) for c in cols})
        table = table.replace_schema_metadata({"pcs_sym.sweep": meta_text})
        path = folder / "results.parquet"
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp)
        return path
    if fmt != "csv":
        raise ValueError(f"fmt: expected 'auto', 'parquet' or 'csv', got {fmt!r}")
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(cols)
    for r in rows:
        writer.writerow([_csv_cell(r.get(c)) for c in cols])
    write_text(folder / "results.meta.json", meta_text + "\n")
    return write_text(folder / "results.csv", buf.getvalue())


def _csv_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return str(value)


def _csv_value(text: str) -> Any:
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a results table (Parquet or CSV), in job order."""
    file = Path(path)
    if file.suffix == ".parquet":
        import pyarrow.parquet as pq

        rows = pq.read_table(file).to_pylist()
    else:
        with file.open(newline="") as fh:
            rows = [
                {k: (v or None) if k in TEXT_COLUMNS else _csv_value(v) for k, v in r.items()}
                for r in csv.DictReader(fh)
            ]
    return sorted(rows, key=lambda r: r["index"])


def find_table(out: str | Path) -> Path:
    """The results table in a sweep's folder (``results.parquet`` or ``results.csv``)."""
    folder = Path(out)
    for name in ("results.parquet", "results.csv"):
        if (folder / name).exists():
            return folder / name
    raise FileNotFoundError(f"{folder}: no results.parquet or results.csv")


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The spec and versions stored with a results table."""
    file = Path(path)
    if file.suffix == ".parquet":
        import pyarrow.parquet as pq

        meta = pq.read_schema(file).metadata or {}
        return json.loads(meta[b"pcs_sym.sweep"])
    return json.loads((file.parent / "results.meta.json").read_text())


def iter_rows(store: ResultStore, ids: Iterable[str]) -> list[dict[str, Any]]:
    """The finished rows of ``ids`` (missing ones left out), in the given order."""
    return [row for row in (store.load(i) for i in ids) if row is not None]
