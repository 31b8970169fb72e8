"""Generated C dynamics: the library equals the symbolic functions, the cache, the C example.

Compiles the planar 2-section arm and the default 24-DoF arm once per module (about 15 s
each with gcc -O2 on two cores) into a temporary cache; the other libraries are one
function of a 1-section rod.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import pcs_sym
from pcs_sym import cli, codegen
from pcs_sym.codegen import BuildOptions, CodegenError, compile_model, verify
from pcs_sym.simulate import closed_loop, simulate

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "c"


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("pcs_sym_cache")


@pytest.fixture(scope="module")
def compiled_planar(planar2, cache):
    return compile_model(planar2, cache=cache)


@pytest.fixture(scope="module")
def compiled_arm(arm, cache):
    return compile_model(arm, cache=cache)


def tiny(**rod):
    return pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar", **rod})


def rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.linalg.norm(a - b) / np.linalg.norm(b)


@pytest.mark.parametrize("which", ["compiled_planar", "compiled_arm"])
def test_library_matches_the_symbolic_functions(which, request):
    cm = request.getfixturevalue(which)
    report = verify(cm, samples=3, seed=1)
    expected = {"M", "C", "N", "G", "F", "fd", "id", "jac_fd", "tip_pose", "K", "V"}
    assert expected <= set(report["functions"])
    for name, r in report["functions"].items():
        # against the Function the C code came from, and against the model's SX Function
        assert r["max_rel_error"] <= 1e-12, (name, r)
        if "model_max_rel_error" in r:
            assert r["model_max_rel_error"] <= 1e-12, (name, r)
    assert report["max_abs_error"] < 1e-10
    # and by hand: fd and M at a random state against the model
    rng = np.random.default_rng(5)
    model = cm.model
    q, dq, u = 0.3 * rng.normal(size=model.n), rng.normal(size=model.n), rng.normal(size=model.n)
    assert rel(cm.fd(q, dq, u), model.fd(q, dq, u)) <= 1e-12
    assert rel(cm.M(q), model.M(q)) <= 1e-12


def test_jacobian_of_fd_is_exact(compiled_planar, planar2):
    # against the SX Jacobian of the model's fd (automatic differentiation of the flat model)
    n = planar2.n
    q, dq, u = (ca.SX.sym(s, n) for s in ("q", "dq", "u"))
    ddq = planar2.fd(q, dq, u)
    ref = ca.Function("ref", [q, dq, u], [ca.jacobian(ddq, v) for v in (q, dq, u)])
    rng = np.random.default_rng(2)
    x = [0.3 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)]
    got = compiled_planar.jac_fd(*x, np.zeros(n))
    for a, b in zip(got, ref(*x), strict=True):
        assert rel(a, b) <= 1e-12
    # the loaded fd has these as its derivatives (CasADi's jac_ naming)
    xs = ca.MX.sym("x", 2 * n)
    J = ca.Function("J", [xs], [ca.jacobian(compiled_planar.fd(xs[:n], xs[n:], x[2]), xs)])
    assert rel(J(np.concatenate(x[:2])), np.hstack([np.asarray(g) for g in got[:2]])) <= 1e-14


def test_batched_fd_is_fd_column_by_column(compiled_planar):
    cm = compiled_planar
    n, batch = cm.model.n, cm.options.batch
    rng = np.random.default_rng(3)
    Q, DQ, U = (
        0.3 * rng.normal(size=(n, batch)),
        rng.normal(size=(n, batch)),
        rng.normal(size=(n, batch)),
    )
    for name in ("fd_map", "fd_map_serial"):
        A = np.asarray(cm.functions[name](Q, DQ, U))
        for k in (0, batch // 2, batch - 1):
            np.testing.assert_array_equal(
                A[:, k], np.asarray(cm.fd(Q[:, k], DQ[:, k], U[:, k])).ravel()
            )
    rate = codegen.batch_throughput(cm, repeats=2)
    assert rate["serial"]["evaluations_per_s"] > 0 and rate["threaded"]["threads"] == 2


def test_second_call_reuses_the_cache(compiled_planar, planar2, cache):
    lib = compiled_planar.library
    mtime = lib.stat().st_mtime_ns
    again = compile_model(planar2, cache=cache)
    assert again.cached and again.compile_time_s == 0.0
    assert again.library == lib and lib.stat().st_mtime_ns == mtime
    q = np.full(planar2.n, 0.1)
    np.testing.assert_array_equal(np.asarray(again.M(q)), np.asarray(compiled_planar.M(q)))


def test_changed_config_makes_a_new_library(tmp_path):
    options = BuildOptions(functions=("fd",))
    soft = pcs_sym.build_model(tiny())
    stiff = pcs_sym.build_model(tiny(youngs_modulus=2.2e5))
    a = compile_model(soft, options, cache=tmp_path)
    b = compile_model(stiff, options, cache=tmp_path)
    assert not a.cached and not b.cached and a.directory != b.directory
    assert a.key != b.key and sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [a.directory.name, b.directory.name]
    )
    x = [np.array([0.5, 0.01, 0.02]), np.zeros(3), np.zeros(3)]
    for cm, model in ((a, soft), (b, stiff)):
        assert set(cm.functions) == {"fd"}
        assert rel(cm.fd(*x), model.fd(*x)) <= 1e-12
    assert rel(a.fd(*x), b.fd(*x)) > 0.1
    # other build options are part of the key too
    assert codegen.cache_key(soft, options) != codegen.cache_key(soft, BuildOptions())


def test_regressor_compiles_on_request(planar2, cache):
    cm = compile_model(planar2, BuildOptions(regressor=True, functions=("Y",)), cache=cache)
    rng = np.random.default_rng(4)
    x = [0.3 * rng.normal(size=planar2.n), rng.normal(size=planar2.n), rng.normal(size=planar2.n)]
    assert rel(cm.Y(*x), planar2.Y(*x)) <= 1e-12


def test_missing_compiler_and_compile_errors_are_one_line(tmp_path, planar2):
    with pytest.raises(CodegenError, match=r"^compiler: 'no-such-cc' not found on PATH"):
        compile_model(planar2, BuildOptions(compiler="no-such-cc"), cache=tmp_path)
    bad = tmp_path / "bad.c"
    bad.write_text("int f(void) { return undeclared_thing; }\n")
    with pytest.raises(CodegenError, match=r"^compile: gcc failed: .*undeclared_thing") as exc:
        codegen.compile_library(bad, tmp_path / "bad.so", ["-O0", "-fPIC", "-shared"])
    assert "\n" not in str(exc.value)
    assert isinstance(exc.value, ValueError)


def test_cli_codegen_json(compiled_arm, cache, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PCS_SYM_CACHE", str(cache))
    out = tmp_path / "lib"
    code = cli.main(["codegen", "--out", str(out), "--json", "--budget", "0.05"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["cached"] and Path(result["library"]).exists()
    assert Path(result["library"]).parent == out.resolve()
    assert result["max_abs_error"] < 1e-10 and result["model_max_rel_error"] < 1e-12
    for name in ("fd", "M"):
        t = result["eval_time_us"][name]
        assert t["compiled"] > 0 and t["casadi_python"] > 0
    assert result["eval_time_us"]["fd"]["compiled"] < result["eval_time_us"]["fd"]["casadi_python"]
    counts = result["n_instructions"]
    assert counts["fd"]["sx"] < 50_000 and counts["Y"]["sx"] < 60_000


def test_cli_codegen_errors_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("PATH", str(tmp_path))  # no gcc
    cfg = tmp_path / "tiny.toml"
    cfg.write_text('[rod]\nsections = 1\nstrain_modes = "planar"\n')
    code = cli.main(["codegen", "--out", str(tmp_path / "o"), "--config", str(cfg)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("pcs-sym: error: compiler:") and err.count("\n") == 1
    code = cli.main(["codegen", "--out", str(tmp_path), "--structure", "bogus"])
    assert code == 2 and "structure" in capsys.readouterr().err


def test_simulate_with_compiled_fd_matches_symbolic(planar2, compiled_planar):
    from pcs_sym.control import PDController, Reference

    q_d = np.zeros(planar2.n)
    q_d[2::3] = 0.1
    ctrl = PDController(Kp=4.0, Kd=0.5, reference=Reference.setpoint(q_d), compensate_gravity=True)
    sym = simulate(planar2, 0.05, controller=ctrl, method="BDF", dt_out=1e-2)
    comp = simulate(
        planar2, 0.05, controller=ctrl, method="BDF", dt_out=1e-2, compiled=compiled_planar
    )
    assert sym.success and comp.success and comp.n_rhs == sym.n_rhs
    np.testing.assert_allclose(comp.q, sym.q, rtol=0, atol=1e-10)
    cv = simulate(planar2, 0.01, controller=ctrl, method="cvodes", compiled=compiled_planar)
    assert cv.success


def _run(cmd, **kw):
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, **kw)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


def _parse(text):
    out = {}
    for line in text.splitlines():
        key, *values = line.split()
        out[key] = np.array([float(v) for v in values])
    return out


def _python_rk4(f, x0, T, steps):
    """Fixed-step RK4 of ẋ = f(0, x) with ``f`` a CasADi closed loop (called via a buffer)."""
    buf, trigger = f.buffer()
    t0 = np.zeros(1)
    arg = np.zeros(len(x0))
    res = np.zeros(len(x0))
    buf.set_arg(0, memoryview(t0))
    buf.set_arg(1, memoryview(arg))
    buf.set_res(0, memoryview(res))

    def rhs(x):
        arg[:] = x
        trigger()
        return res.copy()

    x, dt = np.array(x0, dtype=float), T / steps
    for _ in range(steps):
        k1 = rhs(x)
        k2 = rhs(x + 0.5 * dt * k1)
        k3 = rhs(x + 0.5 * dt * k2)
        k4 = rhs(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_c_example_matches_python_rk4(compiled_arm, arm, cache, tmp_path):
    from pcs_sym.paper import Experiment, controller_for

    build = tmp_path / "build"
    env = dict(os.environ, PCS_SYM_CACHE=str(cache))
    pcs = f"{sys.executable} -m pcs_sym.cli"
    _run(["make", "-C", str(EXAMPLE), f"BUILD={build}", f"PCS_SYM={pcs}"], env=env)
    assert json.loads((build / "codegen.json").read_text())["cached"]
    exe = build / "arm_pd"
    # the CLI's pd-gravity law (paper reading, tip load cancelled, gravity compensated)
    exp = Experiment(
        key="c",
        title="c",
        kind="position",
        cable=True,
        tip_load=0.0,
        Kp=4.0,
        Kd=5.5,
        compensate_gravity=True,
    )
    ctrl = controller_for(exp, arm, "paper")
    n = arm.n
    # 1 s (the program's default): compiled fd with pcs-sym's own PD law
    out = _parse(_run([str(exe)]))
    steps = int(out["steps"][0])
    x = _python_rk4(closed_loop(arm, ctrl, compiled=compiled_arm).f, np.zeros(2 * n), 1.0, steps)
    tip = np.asarray(arm.tip_pose(x[:n]))[:3, 3]
    np.testing.assert_allclose(out["q_final"], x[:n], rtol=0, atol=1e-6)
    np.testing.assert_allclose(out["tip_position"], tip, rtol=0, atol=1e-6)
    assert np.abs(x[:n]).max() > 0.1  # it moved
    # a short run against the fully symbolic closed loop (CasADi's virtual machine)
    out = _parse(_run([str(exe), "0.02"]))
    x = _python_rk4(closed_loop(arm, ctrl).f, np.zeros(2 * n), 0.02, int(out["steps"][0]))
    np.testing.assert_allclose(out["q_final"], x[:n], rtol=0, atol=1e-9)


# ---------------------------------------------------------------- a damaged or shared cache

TINY_TOML = '[rod]\nsections = 1\nstrain_modes = "planar"\n'
ROOT = Path(__file__).resolve().parents[1]


def _cli(args, cache, **kw):
    """``python -m pcs_sym.cli ARGS`` in a fresh process with ``cache`` as the codegen cache."""
    env = dict(os.environ, PCS_SYM_CACHE=str(cache), PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-m", "pcs_sym.cli", *args],
        capture_output=True,
        text=True,
        check=False,
        env=env,
        **kw,
    )


def test_cache_key_covers_every_source_file(tmp_path, monkeypatch):
    # a formula change in any module of the package (config.py and regressor.py included)
    # must give a new key, so a stale library is never loaded
    copy = tmp_path / "pcs_sym"
    shutil.copytree(Path(codegen.__file__).parent, copy, ignore=shutil.ignore_patterns("*.pyc"))
    monkeypatch.setattr(codegen, "PACKAGE_DIR", copy)
    model = pcs_sym.build_model(tiny())
    keys = {codegen.cache_key(model, BuildOptions())}
    for name in ("config.py", "regressor.py", "lie.py", "cli/bench.py"):
        with open(copy / name, "a") as fh:
            fh.write("\n# changed\n")
        keys.add(codegen.cache_key(model, BuildOptions()))
    assert len(keys) == 5
    (copy / "new_module.py").write_text("x = 1\n")
    assert codegen.cache_key(model, BuildOptions()) not in keys


def test_damaged_cached_library_is_rebuilt_with_a_message(tmp_path):
    # issue 17.1: a truncated pcs_dynamics.so killed the process with a bus error (exit 135)
    # and a 0-byte one gave a mangled "No such file"; both must be detected and rebuilt
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY_TOML)
    cache, out = tmp_path / "cache", tmp_path / "out"
    args = ["codegen", "--config", str(cfg), "--out", str(out), "--no-bench", "--samples", "1"]
    first = _cli([*args, "--json"], cache)
    assert first.returncode == 0, first.stderr
    assert json.loads(first.stdout)["cached"] is False
    (entry,) = [p for p in cache.iterdir() if p.is_dir()]
    library = entry / "pcs_dynamics.so"
    size = library.stat().st_size
    for damaged in (size // 3, 0):
        os.truncate(library, damaged)
        proc = _cli([*args, "--json"], cache)
        assert proc.returncode == 0, (damaged, proc.returncode, proc.stderr)
        result = json.loads(proc.stdout)
        assert result["cached"] is False and "library" in result["rebuilt"], result["rebuilt"]
        assert "rebuilding" in proc.stderr and "pcs_dynamics.so" in proc.stderr
        assert result["max_rel_error"] <= 1e-12 and library.stat().st_size == size
    again = _cli([*args, "--json"], cache)  # and the rebuilt entry is a good cache entry
    assert again.returncode == 0 and json.loads(again.stdout)["cached"] is True
    assert json.loads(again.stdout)["rebuilt"] is None and again.stderr == ""


def test_corrupt_or_missing_metadata_is_rebuilt(tmp_path):
    # issue 17.3: a corrupt meta.json was a JSONDecodeError traceback instead of a rebuild
    model = pcs_sym.build_model(tiny())
    options = BuildOptions(functions=("fd",))
    first = compile_model(model, options, cache=tmp_path)
    meta = json.loads((first.directory / "meta.json").read_text())
    assert meta["library_bytes"] == first.library.stat().st_size
    import hashlib

    assert meta["library_sha256"] == hashlib.sha256(first.library.read_bytes()).hexdigest()
    x = [np.array([0.5, 0.01, 0.02]), np.zeros(3), np.zeros(3)]
    for garbage in ("", "{not json", '{"key": 3}', "[1, 2]"):
        (first.directory / "meta.json").write_text(garbage)
        cm = compile_model(model, options, cache=tmp_path)
        assert not cm.cached and "meta.json" in cm.rebuilt, (garbage, cm.rebuilt)
        assert rel(cm.fd(*x), model.fd(*x)) <= 1e-12
    cm = compile_model(model, options, cache=tmp_path)
    assert cm.cached and cm.rebuilt is None
    # a library whose digest differs (same size, one byte changed) is not loaded either
    data = bytearray(cm.library.read_bytes())
    data[len(data) // 2] ^= 0xFF
    from pcs_sym import atomic

    atomic.write_bytes(cm.library, bytes(data))  # a new file: this process's mapping is safe
    cm = compile_model(model, options, cache=tmp_path)
    assert not cm.cached and "SHA-256" in cm.rebuilt


_BUILD_ONE = """
import json, sys, pcs_sym
from pcs_sym.codegen import BuildOptions, compile_model
cfg = pcs_sym.octopus_arm(rod={"sections": 1, "strain_modes": "planar"})
cm = compile_model(pcs_sym.build_model(cfg), BuildOptions(functions=("fd",)), cache=sys.argv[1])
print(json.dumps({"cached": cm.cached, "fd": float(cm.fd([0.5, 0.01, 0.02], 0, 0)[0])}))
"""


def test_two_builds_at_once_compile_once(tmp_path):
    # issue 17.3: two processes building the same library both compiled; with the per-entry
    # lock one builds and the other waits and loads the finished entry
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _BUILD_ONE, str(tmp_path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        for _ in range(2)
    ]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
        results.append(json.loads(out))
    assert sorted(r["cached"] for r in results) == [False, True]
    assert results[0]["fd"] == results[1]["fd"]
    (entry,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert json.loads((entry / "meta.json").read_text())["functions"] == ["fd"]
    assert not [p.name for p in entry.iterdir() if ".tmp" in p.name]


def test_codegen_out_is_replaced_never_overwritten_in_place(compiled_arm, cache, tmp_path):
    # issue 17.2: copy2 wrote into the loaded pcs_dynamics.so of another process (segfault);
    # the outputs are now new files renamed into place, so an open inode is never changed
    out = tmp_path / "lib"
    args = ["codegen", "--out", str(out), "--no-bench", "--samples", "1", "--json"]
    assert _cli(args, cache).returncode == 0
    before = {p.name: p.stat().st_ino for p in out.iterdir()}
    assert set(before) == {"pcs_dynamics.c", "pcs_dynamics.h", "pcs_dynamics.so"}
    proc = _cli(args, cache)
    assert proc.returncode == 0, proc.stderr
    after = {p.name: p.stat().st_ino for p in out.iterdir()}
    assert set(after) == set(before)
    assert all(after[k] != before[k] for k in before)
    assert (out / "pcs_dynamics.so").read_bytes() == compiled_arm.library.read_bytes()


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--budget", "-1"], "--budget: expected a positive number"),
        (["--budget", "nan"], "--budget: expected finite numbers"),  # refused while parsing
        (["--samples", "0"], "--samples: expected a positive integer"),
    ],
)
def test_cli_codegen_bad_numbers_are_one_line(extra, message, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path / "cache"))
    try:
        code = cli.main(["codegen", "--out", str(tmp_path / "o"), *extra])
    except SystemExit as exc:  # refused while parsing (non-finite numbers)
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"pcs-sym: error: {message}") and err.count("\n") == 1
    assert not (tmp_path / "cache").exists()  # refused before any build


def test_cli_codegen_unwritable_out_is_refused_before_compiling(tmp_path, monkeypatch, capsys):
    # issue 17.9: --out in a read-only folder was reported only after compiling
    monkeypatch.setenv("PCS_SYM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("PATH", str(tmp_path))  # no gcc: a compile would fail differently
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    readonly = tmp_path / "readonly"
    readonly.mkdir()
    readonly.chmod(0o555)
    cases = [a_file, a_file / "sub", Path("/proc/self"), Path("/proc/self/nope/deeper")]
    if os.geteuid() != 0:  # root writes into a 0o555 folder; /proc/self covers that case
        cases.append(readonly)
    for out in cases:
        code = cli.main(["codegen", "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2 and err.startswith("pcs-sym: error: --out:"), (out, err)
        assert err.count("\n") == 1
    assert not (tmp_path / "cache").exists()


def test_cli_codegen_unwritable_cache_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PCS_SYM_CACHE", "/proc/self/no-cache-here")
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY_TOML)
    code = cli.main(["codegen", "--out", str(tmp_path / "o"), "--config", str(cfg)])
    err = capsys.readouterr().err
    assert (
        code == 2
        and err.startswith("pcs-sym: error: cache: cannot create")
        and err.count("\n") == 1
    )


def test_generate_never_passes_the_file_name_to_casadi(tmp_path, monkeypatch):
    # CasADi rejects a prefix containing "pcs_dynamics.c"; a temporary folder named
    # ".pcs_dynamics.<random>" hit that whenever the random part began with "c" (a flake)
    import tempfile as tf

    real = tf.TemporaryDirectory

    def unlucky(*args, **kwargs):
        kwargs["prefix"] = kwargs.get("prefix", "") + "c"  # the worst random draw
        return real(*args, **kwargs)

    monkeypatch.setattr(codegen.tempfile, "TemporaryDirectory", unlucky)
    x = ca.SX.sym("x")
    source = codegen.generate({"f": ca.Function("f", [x], [2 * x])}, tmp_path)
    assert source == tmp_path / "pcs_dynamics.c" and source.stat().st_size > 0
    assert (tmp_path / "pcs_dynamics.h").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pcs_dynamics.c", "pcs_dynamics.h"]
