"""The compiled-library cache (pcs_sym.cache): one check for every kind, the host identity,
``pcs-sym cache info|clear``, and damaged entries rebuilt with a message.

References: file sizes from ``os.stat`` and digests from ``hashlib`` (not the module's own
helpers), ``/proc/cpuinfo`` read here, and the symbolic closed loop in CasADi's VM for the
trajectory after a rebuild.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

import pcs_sym
from pcs_sym import cache, cli
from pcs_sym.cache import Entry, entry_key
from pcs_sym.simulate import simulate

from .test_docs import CLI, _section

TINY = '[rod]\nsections = 1\nstrain_modes = "planar"\n'

#: Ways to damage an entry, each with a word its reason must contain. A damaged library is a
#: new file renamed into place, as a bad copy would leave it (never changed in place: this
#: process may have it loaded, and a mapped file cut short is a bus error).
DAMAGE = {
    "truncated": ("library", lambda e: _replace(e.library, lambda b: b[: len(b) // 3])),
    "flipped": ("SHA-256", lambda e: _replace(e.library, _flip)),
    "emptied": ("library", lambda e: _replace(e.library, lambda b: b"")),
    "meta missing": ("meta.json", lambda e: e.meta_path.unlink()),
    "meta garbage": ("meta.json", lambda e: e.meta_path.write_text("{not json")),
}


def _flip(data: bytes) -> bytes:
    out = bytearray(data)
    out[len(out) // 2] ^= 0xFF
    return bytes(out)


def _replace(path: Path, change) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(change(path.read_bytes()))
    os.replace(tmp, path)


def _fake(root: Path, kind: str, seed: int, size: int = 4096) -> Entry:
    """A complete entry whose 'library' is random bytes (the check reads bytes only)."""
    key = hashlib.sha256(f"{kind}{seed}".encode()).hexdigest()
    entry = Entry.at(kind, key, root)
    entry.directory.mkdir(parents=True)
    entry.library.write_bytes(np.random.default_rng(seed).bytes(size))
    entry.record(functions=["f"])
    return entry


@pytest.mark.parametrize("damage", DAMAGE)
@pytest.mark.parametrize("kind", cache.KINDS)
def test_every_damage_to_every_kind_fails_the_check(tmp_path, kind, damage):
    entry = _fake(tmp_path, kind, 0)
    meta, why = entry.check()
    assert why is None and meta is not None
    assert meta["library_bytes"] == os.stat(entry.library).st_size
    assert meta["library_sha256"] == hashlib.sha256(entry.library.read_bytes()).hexdigest()
    word, apply = DAMAGE[damage]
    apply(entry)
    meta, why = entry.check()
    assert meta is None and word in why, why


def test_foreign_or_incomplete_metadata_fails_the_check(tmp_path):
    entry = _fake(tmp_path, "loop", 1)
    good = json.loads(entry.meta_path.read_text())
    for bad in ({**good, "key": "0" * 64}, {**good, "kind": "ocp"}, {"key": entry.key}, [1, 2]):
        entry.meta_path.write_text(json.dumps(bad))
        assert entry.check()[0] is None and "meta.json" in entry.check()[1]
    entry.meta_path.unlink()
    entry.library.unlink()
    assert entry.check() == (None, None)  # absent: built without a message


def test_the_host_identity_carries_the_isa_flags(monkeypatch):
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        lines = []
    flags = [ln for ln in lines if ln.startswith(("flags", "Features"))]
    if flags:  # Linux: -march=native code depends on these, so the key must
        assert flags[0] in cache.host()
    native, portable = ["-O3", "-march=native"], ["-O1"]
    before = entry_key("loop", "c", native), entry_key("loop", "c", portable)
    monkeypatch.setattr(cache, "host", lambda: "x86_64\nflags : fpu sse2")  # another CPU
    assert entry_key("loop", "c", native) != before[0]
    assert entry_key("loop", "c", portable) == before[1]
    assert len({entry_key(k, "c", portable) for k in cache.KINDS}) == len(cache.KINDS)


def _cli(argv: list[str]) -> tuple[int, dict, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = cli.main(argv)
    return code, (json.loads(out.getvalue()) if "--json" in argv else {}), err.getvalue()


def test_cache_info_and_clear(tmp_path, monkeypatch):
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path))
    made = {kind: _fake(tmp_path, kind, i, 1000 + i) for i, kind in enumerate(cache.KINDS)}
    _replace(made["kernel"].library, _flip)
    code, info, _ = _cli(["cache", "info", "--json"])
    assert code == 0 and info["count"] == 4 and info["unsound"] == 1
    rows = {r["kind"]: r for r in info["entries"]}
    for kind, entry in made.items():
        on_disk = sum(p.stat().st_size for p in entry.directory.rglob("*") if p.is_file())
        assert rows[kind]["size"] == on_disk and rows[kind]["key"] == entry.key
        assert rows[kind]["sound"] is (kind != "kernel")
    assert "SHA-256" in rows["kernel"]["check"] and rows["loop"]["check"] == "passed"
    assert re.match(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ$", rows["model"]["created"])
    assert info["total_bytes"] == sum(r["size"] for r in rows.values())
    # a loop links its kernels: a loop whose kernel is gone fails its check
    meta = json.loads(made["loop"].meta_path.read_text())
    made["loop"].meta_path.write_text(json.dumps({**meta, "kernels": [made["kernel"].key]}))
    rows = {r["kind"]: r for r in _cli(["cache", "info", "--json"])[1]["entries"]}
    assert rows["loop"]["check"].startswith("kernel ") and not rows["loop"]["sound"]
    code, _, _ = _cli(["cache", "info"])  # as text: one line per entry, then the totals
    assert code == 0
    total = _cli(["cache", "info", "--json"])[1]["total_bytes"]
    code, cleared, _ = _cli(["cache", "clear", "--json"])
    assert code == 0 and cleared["removed"] == 4 and cleared["freed_bytes"] == total
    assert not any(e.directory.exists() for e in made.values())
    assert _cli(["cache", "info", "--json"])[1]["entries"] == []


def test_an_interrupted_clear_leaves_no_entry_that_passes(tmp_path, monkeypatch):
    entry = _fake(tmp_path, "model", 7)

    def fail(*args):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(cache.os, "replace", fail)
    with pytest.raises(pcs_sym.errors.CodegenError, match="^cache: cannot remove"):
        cache.clear(tmp_path)
    assert entry.library.exists() and entry.check()[0] is None  # invalidated first


def test_every_cache_json_key_is_documented(tmp_path, monkeypatch):
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path))
    _fake(tmp_path, "ocp", 3)
    section = _section(CLI, "`cache`", "cli.md")
    documented = set(re.findall(r"`([a-z_A-Z0-9]+)`", section))
    info = _cli(["cache", "info", "--json"])[1]
    keys = set(info) | set(info["entries"][0]) | set(_cli(["cache", "clear", "--json"])[1])
    assert sorted(keys - documented) == []


# ------------------------------------------------------------- damaged libraries, rebuilt


def test_a_damaged_ocp_library_is_rebuilt_with_a_message(tmp_path, capsys):
    """The OCP kind (:func:`ocp.compiled.compiled_functions`) on a small Function: each
    damage is said on stderr, reported in ``rebuilt``, and the rebuilt library is right."""
    import casadi as ca

    from ocp.compiled import compiled_functions

    x = ca.SX.sym("x", 3)
    f = ca.Function("probe", [x], [ca.sin(x) * ca.sum1(x)])
    flags = ("-O1", "-fPIC", "-shared")
    _, facts = compiled_functions([f], flags, tmp_path)
    entry = Entry("ocp", facts["key"], Path(facts["directory"]), Path(facts["library"]).name)
    v = np.array([0.3, -0.2, 1.1])
    for damage, (word, apply) in DAMAGE.items():
        apply(entry)
        capsys.readouterr()
        (ext,), facts = compiled_functions([f], flags, tmp_path)
        assert facts["cached"] is False and word in facts["rebuilt"], (damage, facts["rebuilt"])
        expected = f"pcs-sym: cache: {facts['rebuilt']}; rebuilding {entry.directory}\n"
        assert capsys.readouterr().err == expected
        assert np.allclose(np.asarray(ext(v)).ravel(), np.sin(v) * v.sum(), rtol=1e-14)
    _, facts = compiled_functions([f], flags, tmp_path)
    assert facts["cached"] is True and facts["rebuilt"] is None and capsys.readouterr().err == ""


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY)
    return path


def test_a_damaged_loop_is_rebuilt_with_a_message(tiny_config, tmp_path, monkeypatch):
    """A truncated library of the compiled loop (CVODES BDF on its cl_f and jac_cl_f): one
    line on stderr naming the entry, ``rebuilt`` in the JSON, and the trajectory of the
    symbolic loop (scipy's BDF)."""
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path))
    argv = ["simulate", "--config", str(tiny_config), "--controller", "none", "--time", "0.05"]
    argv += ["--method", "bdf", "--json"]
    code, first, err = _cli(argv)
    assert code == 0 and first["rebuilt"] is None and "cache" not in err
    # the entry (the dot-folder beside it is the index of loops, `.index`)
    (folder,) = [p for p in (tmp_path / "loops").iterdir() if not p.name.startswith(".")]
    key = json.loads((folder / "meta.json").read_text())["key"]
    entry = Entry("loop", key, folder, "pcs_loop.so")
    model = pcs_sym.build_model(pcs_sym.load_config(tiny_config))
    ref = simulate(model, 0.05, method="BDF", dt_out=0.01).q[-1]  # scipy, symbolic
    for damage in ("truncated",):  # every damage: the tests above, each kind's check
        word, apply = DAMAGE[damage]
        apply(entry)
        code, result, err = _cli(argv)
        assert code == 0 and result["cached"] is False, damage
        assert word in result["rebuilt"], (damage, result["rebuilt"])
        lines = [ln for ln in err.splitlines() if ln.startswith("pcs-sym: cache:")]
        assert len(lines) == 1 and word in lines[0] and lines[0].endswith(f"rebuilding {folder}")
        assert np.max(np.abs(np.array(result["q_final"]) - ref)) <= 1e-6 * np.max(np.abs(ref))
    code, again, err = _cli(argv)
    assert again["cached"] is True and again["rebuilt"] is None and "cache" not in err


def test_a_cached_loop_is_found_without_generating_c(tmp_path, monkeypatch):
    """The loop entry's key is known from the loop's serialization: a fresh loop of the same
    model loads the entry with no C generated (``generate`` would raise) and evaluates as the
    symbolic loop does (1e-12); a rod of another stiffness has another key."""
    from pcs_sym import codegen
    from pcs_sym.integrators import _deferred_loop, _symbolic, compile_loop
    from pcs_sym.simulate import closed_loop

    cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": ["kz"]})
    model = pcs_sym.build_model(cfg)
    first = compile_loop(closed_loop(model), cache=tmp_path)
    assert first.cached is False

    def refuse(*_args, **_kwargs):
        raise AssertionError("C generated for a cached loop")

    monkeypatch.setattr(codegen, "generate", refuse)
    loop = closed_loop(model)
    again = compile_loop(loop, cache=tmp_path)
    assert again.cached is True and again.directory == first.directory
    x = np.random.default_rng(3).normal(size=loop.nx) * 0.1
    want = np.asarray(loop.f(0.0, x)).ravel()
    got = np.asarray(again.f(0.0, x)).ravel()
    assert np.max(np.abs(got - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))
    E = model.config.rod.youngs_modulus
    stiffer = pcs_sym.build_model(
        pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": ["kz"], "youngs_modulus": 2 * E})
    )
    keys = [_deferred_loop(lp, *_symbolic(lp)[::2]).payload for lp in (loop, closed_loop(stiffer))]
    assert keys[0]["cl_f"] != keys[1]["cl_f"] and keys[0]["source"] == keys[1]["source"]


def test_simulate_compiled_reports_a_rebuilt_model_library(tiny_config, tmp_path, capsys):
    """``simulate(..., compiled=cm)`` (the CLI's ``--compiled``) carries the model library's
    ``cached`` and ``rebuilt`` into its JSON; the trajectory is the symbolic one's."""
    from pcs_sym.codegen import BuildOptions, cache_key, compile_model

    model = pcs_sym.build_model(pcs_sym.load_config(tiny_config))
    options = BuildOptions(functions=("fd", "jac_fd"))  # jac_fd: scipy's BDF differentiates fd
    compile_model(model, options, cache=tmp_path)
    word, apply = DAMAGE["flipped"]
    apply(Entry.at("model", cache_key(model, options), tmp_path))
    capsys.readouterr()
    cm = compile_model(model, options, cache=tmp_path)
    assert word in capsys.readouterr().err
    summary = simulate(model, 0.05, compiled=cm, method="BDF", dt_out=0.01).summary()
    assert summary["cached"] is False and word in summary["rebuilt"]
    ref = simulate(model, 0.05, method="BDF", dt_out=0.01).summary()["q_final"]
    assert np.max(np.abs(np.subtract(summary["q_final"], ref))) <= 1e-6 * np.max(np.abs(ref))
