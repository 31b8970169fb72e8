"""The model's CasADi Functions as ``.casadi`` files plus a JSON manifest.

``casadi.Function.save`` writes a self-contained serialization that
``casadi.Function.load`` (Python, C++, MATLAB) reads back without pcs-sym. The manifest
lists per Function its file, input and output names and shapes, and the config hash and
CasADi version that produced it.

On a closed chain (``[[constraints]]``, docs/constraints.md) ``fd`` is the constrained,
Baumgarte-stabilized q̈, and the set also holds :data:`CONSTRAINT_FUNCTIONS`: ``fd_free``
(q̈ without the constraint forces), ``constraint_forces`` (q, q̇, u) → λ (every row),
``constraint_state`` (q, q̇) → (Φ, Φ̇ of every row, A of the rows kept) and
``constraint_dae`` (q, q̇, u, λ_kept) → (q̈, A q̈ − γ); the manifest's ``constraints`` lists
the rows (``rows``, ``kept``: indices into every row) and each constraint's ``kind``,
``a``, ``b``, ``alpha`` and ``beta``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import casadi as ca

from ..atomic import atomic_path, write_json
from ..config import config_hash
from ..functions import PCSModel

__all__ = ["export_functions", "DEFAULT_FUNCTIONS", "CONSTRAINT_FUNCTIONS"]

#: Exported by default: every Function of the bundle but the regressors ``Y``, ``Y_r``
#: (exported only when asked: they are built on first use) and the aliased ``C_bar``.
DEFAULT_FUNCTIONS = tuple(
    name for name in PCSModel.FUNCTION_NAMES if name not in ("Y", "Y_r", "C_bar")
)
#: Exported by default as well on a closed chain (the model's Functions of ``_constrain``).
CONSTRAINT_FUNCTIONS = ("fd_free", "constraint_forces", "constraint_state", "constraint_dae")


def _constraints_entry(model: Any) -> dict[str, Any]:
    """The manifest's ``constraints``: the rows of Φ and every constraint's keys."""
    terms = model.constraint_terms
    return {
        "rows": int(terms.total),
        "kept": [int(k) for k in terms.keep],
        "items": [c.to_dict() for c in model.config.constraints],
    }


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
        Which Functions (default :data:`DEFAULT_FUNCTIONS`, and on a closed chain
        :data:`CONSTRAINT_FUNCTIONS`; any name of ``model.function_names``, or of
        :data:`CONSTRAINT_FUNCTIONS` on a closed chain).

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
    loop = bool(getattr(model, "n_lambda", 0))
    extra = CONSTRAINT_FUNCTIONS if loop else ()
    chosen = list((*DEFAULT_FUNCTIONS, *extra) if names is None else names)
    available = {*model.function_names, *extra}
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
    if loop:
        manifest["constraints"] = _constraints_entry(model)
    manifest_path = write_json(out / "manifest.json", manifest)
    return {"functions": files, "manifest": str(manifest_path)}
