"""The compiled kernel library: closed loops linked against shared kernels.

References: the loop's symbolic right-hand side in CasADi's virtual machine and its AD
Jacobian (``ClosedLoop.jac``, the flat SX expression), independent of the generated code.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym import integrators
from pcs_sym.algorithms.linkage import generation, linked, resolving
from pcs_sym.codegen import LIBRARY_FUNCTIONS, BuildOptions, library_functions
from pcs_sym.control import PDController, Reference
from pcs_sym.errors import CodegenError
from pcs_sym.integrators import compile_loop
from pcs_sym.kernel_library import KernelLibrary
from pcs_sym.simulate import closed_loop, simulate

from .conftest import HORIZONTAL

#: relative agreement of compiled and symbolic (round-off of different operation orders)
RTOL = 1e-10


def _loop(sections: int):
    """Planar rod, generalized actuation, tip load: PD with gravity and load compensation
    (the law's G(q) and F(q) are the dual passes' tangent Functions in the skeleton)."""
    cfg = pcs_sym.octopus_arm(
        rod={"sections": sections, "length": 0.4, "strain_modes": "planar"},
        environment=HORIZONTAL,
        loads=[{"kind": "tip_wrench", "force": [0.0, 0.0, -2.0], "frame": "world"}],
    )
    model = pcs_sym.build_model(cfg)
    ctrl = PDController(
        Kp=2.0,
        Kd=0.2,
        reference=Reference.setpoint(np.full(model.n, 0.05)),
        compensate_gravity=True,
    )
    return closed_loop(model, ctrl)


@pytest.fixture()
def kernels_path(monkeypatch):
    """Every loop through the kernels path (MX skeleton over linked kernels)."""
    monkeypatch.setattr(integrators, "FLAT_MAX_SECTIONS", 0)


def _agree(loop, cl, seed=0):
    rng = np.random.default_rng(seed)
    x = 0.1 * rng.standard_normal(loop.nx)
    f_ref = np.asarray(loop.f(0.3, x)).ravel()
    J_ref = np.asarray(loop.jac(0.3, x))
    f_c = np.asarray(cl.f(0.3, x)).ravel()
    J_c = cl.jacobian(0.3, x)
    assert np.max(np.abs(f_c - f_ref)) <= RTOL * np.max(np.abs(f_ref))
    assert np.max(np.abs(J_c - J_ref)) <= RTOL * np.max(np.abs(J_ref))


def test_linked_loop_matches_the_symbolic_loop(tmp_path, kernels_path):
    loop = _loop(2)
    cl = compile_loop(loop, cache=tmp_path)
    assert cl.facts["structure"] == "kernels"
    assert cl.facts["kernels"] >= 5 and cl.facts["kernels_compiled"] == cl.facts["kernels"]
    # the skeleton carries no kernel code: it calls the kernels' exported symbols
    source = (cl.directory / "pcs_loop.c").read_text()
    assert source.count("pcsk_") >= cl.facts["kernels"]
    assert "casadi_f0" in source
    _agree(loop, cl)


def test_kernels_are_compiled_once_for_every_loop(tmp_path, kernels_path):
    first = compile_loop(_loop(2), cache=tmp_path)
    loop3 = _loop(3)
    second = compile_loop(loop3, cache=tmp_path)
    assert second.facts["kernels_compiled"] == 0
    assert not second.cached  # a new skeleton (n differs) over the same kernels
    meta = (first.directory / "meta.json").read_text(), (second.directory / "meta.json").read_text()
    assert all('"kernels"' in m for m in meta)
    _agree(loop3, second, seed=1)


def test_a_corrupted_kernel_is_rebuilt(tmp_path, kernels_path, monkeypatch, capsys):
    """Five kernels damaged five ways (truncated, flipped, emptied, meta.json missing or
    garbage): each rebuilt, with one line on stderr, named in simulate's ``rebuilt``."""
    from .test_cache import DAMAGE

    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path))
    compile_loop(_loop(2))
    folders = sorted((tmp_path / "kernels").iterdir())
    assert len(folders) >= len(DAMAGE)
    damaged = {}
    for folder, (word, apply) in zip(folders, DAMAGE.values(), strict=False):
        key = json.loads((folder / "meta.json").read_text())["key"]
        apply(KernelLibrary(tmp_path / "kernels").entry(key))
        damaged[folder] = word
    capsys.readouterr()
    loop = _loop(2)  # a fresh loop: no in-process memo
    cl = compile_loop(loop)
    assert cl.facts["kernels_compiled"] == len(damaged)
    assert cl.cached  # the skeleton is unchanged: kernels are linked by content
    err = capsys.readouterr().err.splitlines()
    for folder, word in damaged.items():
        (line,) = [ln for ln in err if ln.endswith(f"rebuilding {folder}")]
        assert line.startswith("pcs-sym: cache: ") and word in line
        meta = json.loads((folder / "meta.json").read_text())
        (lib,) = folder.glob("libpcsk_*.so")
        assert hashlib.sha256(lib.read_bytes()).hexdigest() == meta["library_sha256"]
    run = simulate(loop, 0.02, method="bdf")  # the same loop: its compile's reasons
    assert run.success and run.summary()["rebuilt"].count("kernel ") == len(damaged)
    _agree(loop, cl, seed=2)


def test_the_cache_can_move(tmp_path, kernels_path):
    """A fresh process loads the moved skeleton by its run path alone (no kernel preloaded)."""
    compile_loop(_loop(2), cache=tmp_path / "a")
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    shutil.rmtree(tmp_path / "a")
    (skeleton,) = (tmp_path / "b" / "loops").glob("*/pcs_loop.so")
    code = f"import ctypes; ctypes.CDLL({str(skeleton)!r}).cl_f"
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    dynamic = subprocess.run(["readelf", "-d", str(skeleton)], capture_output=True, text=True)
    if dynamic.returncode == 0:  # binutils present: the entries themselves
        assert "$ORIGIN/../../kernels/" in dynamic.stdout
        assert dynamic.stdout.count("libpcsk_") >= 2
    loop = _loop(2)
    cl = compile_loop(loop, cache=tmp_path / "b")
    assert cl.cached and cl.facts["kernels_compiled"] == 0
    _agree(loop, cl, seed=3)


def test_two_processes_build_into_one_empty_cache(tmp_path, kernels_path):
    """Both succeed; each kernel is compiled once (entries locked while built)."""
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parents[1])!r}); "
        "from pcs_sym import integrators; integrators.FLAT_MAX_SECTIONS = 0; "
        "from tests.test_kernel_library import _loop; "
        f"cl = integrators.compile_loop(_loop(2), cache={str(tmp_path)!r}); "
        "print(cl.facts['kernels_compiled'], cl.facts['kernels'])"
    )
    procs = [
        subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=600)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    compiled, linked_ = [int(o[0]) for o in outs], {int(o[1]) for o in outs}
    assert len(linked_) == 1 and sum(compiled) == linked_.pop()
    loop = _loop(2)
    cl = compile_loop(loop, cache=tmp_path)
    assert cl.cached and cl.facts["kernels_compiled"] == 0
    _agree(loop, cl, seed=4)


def test_linked_is_the_kernel_outside_resolving():
    x = ca.SX.sym("x")
    f, g = ca.Function("f", [x], [x]), ca.Function("g", [x], [2 * x])
    assert linked(f) is f and generation() == 0
    with resolving(lambda k: g):
        first = generation()
        assert float(linked(f)(3.0)) == 6.0  # numeric and MX calls: the resolved Function
        y = ca.MX.sym("y")
        assert float(ca.Function("h", [y], [linked(f)(y)])(3.0)) == 6.0
        assert float(ca.evalf(ca.substitute(linked(f)(x), x, 3.0))) == 3.0  # SX: the kernel
    with resolving(lambda k: k):
        assert generation() not in (0, first)
    assert linked(f) is f


def test_kernel_library_refuses_a_failed_compile(tmp_path):
    x = ca.SX.sym("x")
    f = ca.Function("k", [x], [ca.sin(x)])
    flags = ["-O0", "-fPIC", "-shared", "-Wl,--no-such-flag"]
    with KernelLibrary(tmp_path, flags=flags) as lib:
        lib.build(lambda: {"y": _call(f)})  # over the kernel's stand-in, compiling
        with pytest.raises(CodegenError, match="compile"):
            lib.wait()
    assert not lib.is_sound(lib.key(f))


def test_a_stand_in_has_the_kernels_interface_and_refuses_a_call(tmp_path):
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2, 2)
    f = ca.Function("k", [x, p], [ca.sin(x) * p[0, 0], ca.mtimes(p, x[:2])], ["x", "p"], ["a", "b"])
    with KernelLibrary(tmp_path) as lib:
        g = lib.build(lambda: {"y": _call2(f)})["y"]
        standin = lib._standins[lib.key(f)]
        assert standin.name_in() == ["x", "p"] and standin.name_out() == ["a", "b"]
        with pytest.raises(RuntimeError):
            standin(np.ones(3), np.eye(2))
        lib.wait()  # the compiled kernel matches its stand-in (else CodegenError)
        real = lib.resolve(f)
    assert np.allclose(np.asarray(real(np.ones(3), np.eye(2))[0]).ravel(), np.sin(1.0))
    assert g.n_in() == 1


def _call2(f):
    x = ca.MX.sym("x", 3)
    return ca.Function("y", [x], [linked(f)(x, ca.DM.eye(2))[0]])


def _call(f):
    x = ca.MX.sym("x")
    return ca.Function("y", [x], [linked(f)(x)])


def test_library_functions_builds_only_what_is_asked():
    model = pcs_sym.build_model(pcs_sym.octopus_arm(rod={"sections": 1}))
    assert set(library_functions(model)) == set(LIBRARY_FUNCTIONS)  # the list is complete
    out = library_functions(model, BuildOptions(functions=("jac_fd",)))
    assert set(out) == {"jac_fd"}
    met: list[str] = []
    with resolving(lambda k: met.append(k.name()) or k):
        library_functions(model, BuildOptions(functions=("G",)))
    assert met and all("dynamics" not in name and "mass" not in name for name in met)

    with pytest.raises(CodegenError, match="unknown \\['Q'\\]"):
        library_functions(model, BuildOptions(functions=("Q",)))


def test_linked_dae_residual_vanishes_at_fd(tmp_path, kernels_path):
    """IDAS's residual (q̇, a, ż, id − B u) over linked kernels: zero at a = fd."""
    loop = _loop(2)
    f, _, _ = integrators.compile_dae(loop, cache=tmp_path)
    assert any((tmp_path / "kernels").iterdir())
    n, nx = loop.model.n, loop.nx
    x = 0.1 * np.random.default_rng(5).standard_normal(nx)
    xdot = np.asarray(loop.f(0.2, x)).ravel()
    r = np.asarray(f(0.2, x, xdot[n : 2 * n])).ravel()
    assert np.allclose(r[:nx], xdot, rtol=1e-12, atol=1e-12)
    tau_scale = np.max(np.abs(np.asarray(loop.model.M(x[:n])) @ xdot[n : 2 * n]))
    assert np.max(np.abs(r[nx:])) <= 1e-10 * max(1.0, tau_scale)


def test_linked_gauss_steps_equal_the_inlined_ones(tmp_path, monkeypatch):
    """The same 100 Gauss steps with the kernels linked and inlined in the C file."""
    steps = {}
    for flat_max in (0, 100):
        monkeypatch.setattr(integrators, "FLAT_MAX_SECTIONS", flat_max)
        loop = _loop(2)
        g, _, _ = integrators.compile_gauss(loop, 2, cache=tmp_path / str(flat_max))
        y0 = np.concatenate([[0.0], 0.05 * np.ones(loop.nx), [0.0]])
        steps[flat_max] = np.asarray(g(y0, np.full((1, integrators.CHUNK), 1e-3)))
    assert any((tmp_path / "0" / "kernels").iterdir())
    assert not (tmp_path / "100" / "kernels").exists()
    scale = np.max(np.abs(steps[100]))
    assert np.max(np.abs(steps[0] - steps[100])) <= RTOL * scale
