"""The model's CasADi Functions as ``.casadi`` files plus a JSON manifest.

``casadi.Function.save`` writes a self-contained serialization that
``casadi.Function.load`` (Python, C++, MATLAB) reads back without pcs-sym. The manifest
lists per Function its file, input and output names and shapes, and the config hash and
CasADi version that produced it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import casadi as ca

from ..atomic import atomic_path, write_json
from ..config import config_hash
from ..functions import PCSModel

__all__ = ["export_functions", "DEFAULT_FUNCTIONS"]

#: Exported by default: every Function of the bundle but the regressors ``Y``, ``Y_r``
#: (exported only when asked: they are built on first use) and the aliased ``C_bar``.
DEFAULT_FUNCTIONS = tuple(
    name for name in PCSModel.FUNCTION_NAMES if name not in ("Y", "Y_r", "C_bar")
)


def _signature(f: ca.Function, io: str) -> list[dict[str, Any]]:
    count = f.n_in() if io == "in" else f.n_out()
    name = f.name_in if io == "in" else f.name_out
    size = f.size_in if io == "in" else f.size_out
    return [{"name": name(i), "shape": list(size(i))} for i in range(count)]


def export_functions(
    model: Any, folder: str | Path, names: Sequence[str] | None = None
) -> dict[str, Any]:
    """Save Functions of ``model`` to ``folder/<name>.casadi`` and ``folder/manifest.json``.

    Parameters
    ----------
    model : PCSModel
    folder : str or Path
        Created if missing; files are written atomically.
    names : sequence of str, optional
        Which Functions (default :data:`DEFAULT_FUNCTIONS`; any name of
        ``model.function_names``).

    Returns
    -------
    dict
        ``functions`` (name → path), ``manifest`` (path).

    Examples
    --------
    >>> import tempfile, casadi, pcs_sym
    >>> from pcs_sym.interop import export_functions
    >>> m = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"}))
    >>> out = export_functions(m, tempfile.mkdtemp(), names=["fd"])
    >>> casadi.Function.load(out["functions"]["fd"]).name_in()
    ['q', 'dq', 'u']
    """
    out = Path(folder)
    chosen = list(DEFAULT_FUNCTIONS if names is None else names)
    available = set(model.function_names)
    unknown = [n for n in chosen if n not in available]
    if unknown:
        raise ValueError(
            f"names: unknown Functions {unknown}; expected some of {sorted(available)}"
        )
    out.mkdir(parents=True, exist_ok=True)  # after the checks: bad input leaves no folder
    files: dict[str, str] = {}
    entries: dict[str, Any] = {}
    for name in chosen:
        f = ca.Function(getattr(model, name))  # a plain Function (no shape-check wrapper)
        path = out / f"{name}.casadi"
        with atomic_path(path) as tmp:
            f.save(str(tmp))
        files[name] = str(path)
        entries[name] = {
            "file": path.name,
            "inputs": _signature(f, "in"),
            "outputs": _signature(f, "out"),
        }
    cfg = model.config
    manifest = {
        "config_name": cfg.name,
        "config_hash": config_hash(cfg),
        "casadi_version": ca.__version__,  # type: ignore[attr-defined]
        "n": int(model.n),
        "n_u": int(model.n_u),
        "coordinates": list(model.basis.names),
        "functions": entries,
    }
    manifest_path = write_json(out / "manifest.json", manifest)
    return {"functions": files, "manifest": str(manifest_path)}
