"""`pcs-sym sweep`: same results as a serial loop, resumable, failures recorded, specs checked.

References are independent of the sweep machinery: direct ``solve_statics`` /
``simulate`` calls on configs built with ``config_from_dict``. Kept light (2-section
planar rods; one Dask LocalCluster for the whole module).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from pcs_sym import build_model, config_from_dict, load_config, solve_statics
from pcs_sym.cli import main
from pcs_sym.errors import UsageError
from pcs_sym.sweep import (
    SerialEngine,
    expand,
    find_table,
    read_metadata,
    read_table,
    spec_from_dict,
    sweep,
)
from pcs_sym.sweep.table import have_pyarrow

ROD = {"sections": 2, "strain_modes": "planar"}
E_VALUES = [1e5, 2e5, 4e5, 8e5, 1.6e6, 3.2e6]
TIP = "tip_position[{}]"


def _write_spec(folder: Path, body: str) -> Path:
    (folder / "arm2.toml").write_text('[rod]\nsections = 2\nstrain_modes = "planar"\n')
    spec = folder / "spec.toml"
    spec.write_text(body)
    return spec


def _run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    out = json.loads(captured.out) if code == 0 else {}
    return code, out, captured.err


def _tip(cfg_data: dict) -> np.ndarray:
    return solve_statics(build_model(config_from_dict(cfg_data))).tip_position


def _comparable(rows: list[dict]) -> list[dict]:
    drop = ("wall_time_s", "traceback")
    return [{k: v for k, v in r.items() if k not in drop} for r in rows]


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """One 6-job grid over E on a Dask LocalCluster with two workers, through the CLI."""
    folder = tmp_path_factory.mktemp("grid")
    values = ", ".join(repr(e) for e in E_VALUES)
    spec = _write_spec(
        folder,
        f'task = "statics"\nconfig = "arm2.toml"\n[grid]\n"rod.youngs_modulus" = [{values}]\n',
    )
    out = folder / "out"
    code = main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--json"])
    assert code == 0
    result = json.loads((out / "spec.json").read_text())
    return {"spec": spec, "out": out, "meta": result, "table": find_table(out)}


def test_grid_on_localcluster_matches_serial_statics(grid_run: dict) -> None:
    rows = read_table(grid_run["table"])
    assert [r["rod.youngs_modulus"] for r in rows] == E_VALUES
    assert all(r["status"] == "done" for r in rows)
    for row, E in zip(rows, E_VALUES, strict=True):
        ref = _tip({"rod": {**ROD, "youngs_modulus": E}, "name": "arm2"})
        got = np.array([row[TIP.format(i)] for i in range(3)])
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
        npz = np.load(grid_run["out"] / row["arrays"])
        assert npz["q"].shape == (6,)


def test_deflection_falls_as_stiffness_grows(grid_run: dict) -> None:
    rows = read_table(grid_run["table"])
    # straight tip at world (0, 0.8, 0); load and gravity push it along world -x
    deflection = [-r[TIP.format(0)] for r in rows]
    assert all(d > 0 for d in deflection)
    assert all(np.diff(deflection) < 0), deflection


def test_rerun_recomputes_nothing(grid_run: dict, capsys: pytest.CaptureFixture[str]) -> None:
    jobs = sorted((grid_run["out"] / "jobs").glob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in jobs]
    before = _comparable(read_table(grid_run["table"]))
    code, out, _ = _run_cli(
        capsys, "sweep", str(grid_run["spec"]), "--out", str(grid_run["out"]), "--json"
    )
    assert code == 0
    assert (out["jobs"], out["done"], out["failed"], out["skipped"], out["ran"]) == (6, 6, 0, 6, 0)
    assert set(out) >= {"jobs", "done", "failed", "skipped", "table", "wall_time_s"}
    assert [p.stat().st_mtime_ns for p in jobs] == stamps
    assert _comparable(read_table(out["table"])) == before


def test_table_metadata_holds_spec_and_versions(grid_run: dict) -> None:
    meta = read_metadata(grid_run["table"])
    assert meta["spec"]["grid"]["rod.youngs_modulus"] == E_VALUES
    assert meta["task"] == "statics"
    assert {"python", "casadi", "numpy", "pcs-sym"} <= set(meta["versions"])


def test_invalid_value_is_that_jobs_config_error(tmp_path: Path) -> None:
    spec = {
        "task": "statics",
        "config": {"rod": ROD},
        "grid": {"rod.radius": [0.08, -0.1, 0.1]},
    }
    res = sweep(spec, tmp_path / "out", workers=0)
    assert (res.jobs, res.done, res.failed) == (3, 2, 1)
    rows = read_table(res.table)
    bad = rows[1]
    assert bad["status"] == "failed" and bad["error_type"] == "ConfigError"
    assert bad["error"] == "rod.radius: expected a positive number (m), got -0.1"
    for row in (rows[0], rows[2]):
        ref = _tip({"rod": {**ROD, "radius": row["rod.radius"]}})
        got = np.array([row[TIP.format(i)] for i in range(3)])
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    assert -rows[2][TIP.format(0)] < -rows[0][TIP.format(0)]  # a thicker rod deflects less
    again = sweep(spec, tmp_path / "out", workers=0)
    assert (again.skipped, again.ran) == (3, 0)
    retry = sweep(spec, tmp_path / "out", workers=0, retry_failed=True)
    assert (retry.skipped, retry.ran, retry.failed) == (2, 1, 1)


class _Interrupted(SerialEngine):
    """A serial engine that is 'Ctrl-C'ed after ``after`` jobs finished."""

    def __init__(self, after: int) -> None:
        self.after = after

    def run(self, fn, payloads):  # type: ignore[no-untyped-def]
        for i, item in super().run(fn, payloads):
            if i == self.after:
                raise KeyboardInterrupt
            yield i, item


def test_interrupted_sweep_resumes_to_the_same_table(tmp_path: Path) -> None:
    spec = {
        "task": "statics",
        "config": {"rod": ROD},
        "grid": {"rod.youngs_modulus": [1e5, 3e5], "loads[0].force[1]": [2.0, 6.0, 10.0]},
    }
    reference = sweep(spec, tmp_path / "ref", workers=0)
    with pytest.raises(KeyboardInterrupt):
        sweep(spec, tmp_path / "out", engine=_Interrupted(after=2))
    partial = read_table(find_table(tmp_path / "out"))
    assert len(partial) == 2  # the finished jobs were kept, and tabulated on the way out
    part = sweep(spec, tmp_path / "out", workers=0, limit=1)  # a subset: one more job
    assert (part.skipped, part.ran) == (2, 1)
    resumed = sweep(spec, tmp_path / "out", workers=0)
    assert (resumed.skipped, resumed.ran, resumed.done) == (3, 3, 6)
    assert _comparable(read_table(resumed.table)) == _comparable(read_table(reference.table))


def test_key_paths_set_the_named_number(tmp_path: Path) -> None:
    spec = {
        "task": "statics",
        "config": {"rod": ROD},
        "list": {"loads[0].force[1]": [4.0, 7.0], "rod.section_lengths[1]": [0.3, 0.5]},
    }
    import pcs_sym

    rows = pcs_sym.sweep(spec, tmp_path / "out", workers=0).rows  # the package is callable
    for row in rows:
        cfg = {
            "rod": {**ROD, "section_lengths": [0.4, row["rod.section_lengths[1]"]]},
            "loads": [{"kind": "tip_wrench", "force": [0.0, row["loads[0].force[1]"], 0.0]}],
        }
        got = np.array([row[TIP.format(i)] for i in range(3)])
        np.testing.assert_allclose(got, _tip(cfg), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "path, needle",
    [
        ("rod.youngs_moduls", "rod.youngs_moduls: unknown key"),
        ("loads[3].force[0]", "index 3 out of range"),
        ("rodd.radius", "rodd: unknown key"),
        ("task_options.nope", "task_options.nope: unknown option"),
        ("rod..radius", "not a key path"),
    ],
)
def test_unknown_key_path_is_one_line_before_any_job(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], path: str, needle: str
) -> None:
    spec = _write_spec(tmp_path, f'task = "statics"\n[grid]\n"{path}" = [1.0, 2.0]\n')
    code, _, err = _run_cli(capsys, "sweep", str(spec), "--out", str(tmp_path / "out"), "--json")
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("pcs-sym: error: ") and needle in err, err
    assert not (tmp_path / "out").exists()


def test_spec_errors() -> None:
    with pytest.raises(UsageError, match="task: expected one of .*mpc: not available"):
        spec_from_dict({"task": "mpc"})
    with pytest.raises(UsageError, match=r"\[list\]: expected lists of one length"):
        spec_from_dict({"task": "statics", "list": {"rod.radius": [0.1], "rod.density": [1, 2]}})
    with pytest.raises(UsageError, match="varied twice"):
        spec_from_dict(
            {"task": "statics", "grid": {"rod.radius": [0.1]}, "list": {"rod.radius": [0.1]}}
        )


def test_random_samples_are_seeded_and_in_bounds() -> None:
    data = {
        "task": "statics",
        "grid": {"rod.youngs_modulus": [1e5, 2e5]},
        "random": {"n": 5, "seed": 3, "rod.radius": [0.05, 0.12], "rod.density": [900, 1100]},
    }
    jobs = expand(spec_from_dict(data))
    assert len(jobs) == 10
    r = np.array([j.values["rod.radius"] for j in jobs])
    rho = np.array([j.values["rod.density"] for j in jobs])
    assert np.all((0.05 <= r) & (r <= 0.12)) and np.all((900 <= rho) & (rho <= 1100))
    assert len(set(r.tolist())) == 5  # the same 5 samples under each grid value
    again = expand(spec_from_dict(data))
    assert [j.id for j in again] == [j.id for j in jobs]
    other = expand(spec_from_dict({**data, "random": {**data["random"], "seed": 4}}))
    assert {j.id for j in other}.isdisjoint({j.id for j in jobs})
    uniform = expand(spec_from_dict({**data, "random": {**data["random"], "method": "uniform"}}))
    assert len(uniform) == 10


def test_csv_and_parquet_tables_agree(tmp_path: Path) -> None:
    spec = {"task": "modes", "config": {"rod": ROD}, "grid": {"rod.youngs_modulus": [1e5, 2e5]}}
    csv_rows = read_table(sweep(spec, tmp_path / "csv", workers=0, table_format="csv").table)
    assert (tmp_path / "csv" / "results.meta.json").exists()
    f = [[row[f"frequencies_hz[{i}]"] for i in range(6)] for row in csv_rows]
    # linear elasticity about a loaded equilibrium: not exactly sqrt(2), but higher
    assert all(b > a for a, b in zip(f[0], f[1], strict=True))
    if not have_pyarrow():
        pytest.skip("pyarrow not installed: Parquet path not checked")
    pq_rows = read_table(sweep(spec, tmp_path / "pq", workers=0, table_format="parquet").table)
    assert _comparable(pq_rows) == _comparable(csv_rows)


def test_simulate_task_matches_a_direct_simulation(tmp_path: Path) -> None:
    from pcs_sym.paper import Experiment, controller_for
    from pcs_sym.simulate import simulate

    spec = {
        "task": "simulate",
        "config": {"rod": ROD},
        "task_options": {"controller": "pd-gravity", "time": 0.2},
        "grid": {"task_options.kp": [4.0]},
    }
    res = sweep(spec, tmp_path / "out", workers=0)
    row = res.rows[0]
    assert row["status"] == "done", row
    model = build_model(config_from_dict({"rod": ROD}))
    exp = Experiment("x", "pd-gravity", "position", True, 0.0, 4.0, 5.5, compensate_gravity=True)
    traj = simulate(model, 0.2, controller=controller_for(exp, model), method="BDF", dt_out=1e-2)
    npz = np.load(tmp_path / "out" / row["arrays"])
    np.testing.assert_allclose(npz["q"], traj.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        [row[TIP.format(i)] for i in range(3)], traj.tip_position[-1], rtol=0, atol=1e-12
    )


def _die(payload: int) -> int:
    if payload == 1:
        os._exit(3)  # a worker killed mid-job
    return payload


def test_killed_process_worker_is_recorded_not_fatal() -> None:
    from pcs_sym.sweep import ProcessPoolEngine

    with ProcessPoolEngine(1) as engine:
        results = dict(engine.run(_die, [0, 1, 2]))
    assert sorted(results) == [0, 1, 2]
    assert isinstance(results[1], Exception)  # BrokenProcessPool, yielded, not raised


def _die_once(marker: str) -> str:
    """Kill the worker process the first time (a worker lost mid-job), then succeed."""
    if not os.path.exists(marker):
        Path(marker).write_text("died")
        os._exit(9)
    return "survived"


def test_killed_dask_worker_loses_nothing(tmp_path: Path) -> None:
    import cloudpickle

    from pcs_sym.sweep import DaskEngine

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers need not import tests
    try:
        with DaskEngine(workers=1, announce=lambda s: None) as engine:
            results = dict(engine.run(_die_once, [str(tmp_path / "marker")]))
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    # the nanny restarts the worker and the scheduler reruns the job it was running
    assert results == {0: "survived"}


def test_cli_config_replaces_the_specs_base(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _write_spec(tmp_path, 'task = "statics"\n[list]\n"rod.density" = [1000.0]\n')
    code = main(
        ["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "0"]
        + ["--config", str(tmp_path / "arm2.toml")]
    )
    printed = capsys.readouterr().out
    assert code == 0 and "done" in printed and "skipped" in printed  # the plain-text summary
    (row,) = read_table(find_table(tmp_path / "out"))
    assert np.load(tmp_path / "out" / row["arrays"])["q"].shape == (6,)  # 2 planar sections
    ref = _tip({"rod": {**ROD, "density": 1000.0}})
    got = np.array([row[TIP.format(i)] for i in range(3)])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_scheduler_address_runs_on_that_cluster(tmp_path: Path) -> None:
    from distributed import LocalCluster

    spec = {"task": "statics", "config": {"rod": ROD}, "grid": {"rod.youngs_modulus": [1e5, 3e5]}}
    serial = sweep(spec, tmp_path / "serial", workers=0)
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as c:
        res = sweep(spec, tmp_path / "remote", scheduler=c.scheduler_address)
        assert (res.engine, res.done) == ("dask", 2)
        assert c.scheduler_address  # the cluster outlives the sweep: only our client closed
        assert len(c.scheduler_info["workers"]) == 1
    assert _comparable(read_table(res.table)) == _comparable(read_table(serial.table))


def test_reach_task_matches_inverse_statics(tmp_path: Path, capsys) -> None:
    """A `reach` sweep over two cable bounds: each row is pcs_sym.inverse_statics' answer."""
    from pcs_sym.inverse_statics import inverse_statics

    cable = '[[actuators]]\nkind = "cable"\noffset = [0, 0.01, 0]\n'
    base = (
        'loads = []\n[rod]\nsections = 2\nlength = 0.4\nradius = 0.02\nstrain_modes = "planar"\n'
        "[environment]\ngravity = [0, 0, 0]\n" + cable + "max = 5.0\n"
    )
    (tmp_path / "cable.toml").write_text(base)
    goal = solve_statics(build_model(load_config(tmp_path / "cable.toml")), u=[2.0]).tip_position
    spec = tmp_path / "reach.toml"
    spec.write_text(
        f'task = "reach"\nconfig = "cable.toml"\n[task_options]\ntarget = {goal.tolist()}\n'
        '[grid]\n"actuators[0].max" = [0.1, 5.0]\n'
    )
    code, out, _ = _run_cli(
        capsys, "sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "0", "--json"
    )
    assert code == 0 and out["done"] == 2
    rows = sorted(read_table(find_table(tmp_path / "o")), key=lambda r: r["actuators[0].max"])
    base_cfg = load_config(tmp_path / "cable.toml")
    for row in rows:
        act = {"kind": "cable", "offset": [0, 0.01, 0], "max": row["actuators[0].max"]}
        cfg = config_from_dict({"actuators": [act]}, base=base_cfg)
        ref = inverse_statics(build_model(cfg), goal)
        assert row["reachable"] == ref.reachable
        assert row["tip_error"] == pytest.approx(ref.tip_error, rel=1e-6, abs=1e-12)
    assert [r["reachable"] for r in rows] == [False, True]  # 0.1 N cannot hold what 2 N did


# ------------------------------------------------- issue 29: one sweep per --out (rel-io)

ONE = {"sections": 1, "strain_modes": "planar"}


def _statics_spec(name: str, key: str, values: list) -> dict:
    return {"task": "statics", "name": name, "config": {"rod": ONE}, "grid": {key: values}}


def test_another_specs_folder_is_refused_naming_both(tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = sweep(_statics_spec("stiffness", "rod.youngs_modulus", [1e5, 2e5]), out, workers=0)
    table, spec_json = Path(first.table).read_bytes(), (out / "spec.json").read_bytes()
    with pytest.raises(UsageError, match=r"another sweep \(spec 'stiffness'.*spec 'radius'"):
        sweep(_statics_spec("radius", "rod.radius", [0.05]), out, workers=0)
    assert Path(first.table).read_bytes() == table  # nothing replaced
    assert (out / "spec.json").read_bytes() == spec_json
    longer = sweep(
        _statics_spec("stiffness", "rod.youngs_modulus", [1e5, 2e5, 4e5]), out, workers=0
    )
    assert (longer.jobs, longer.skipped, longer.ran) == (3, 2, 1)  # a longer grid resumes


class _HoldsTheFolder(SerialEngine):
    """Runs the jobs serially, but first starts a second sweep on the same folder and waits
    until that one says it is waiting for the lock."""

    def __init__(self, second) -> None:  # type: ignore[no-untyped-def]
        self.second = second

    def run(self, fn, payloads):  # type: ignore[no-untyped-def]
        self.second.start()
        assert self.second.waiting.wait(timeout=60), "the second sweep did not wait"
        yield from super().run(fn, payloads)


def test_two_sweeps_on_one_folder_compute_each_job_once(tmp_path: Path) -> None:
    import threading

    spec = _statics_spec("stiffness", "rod.youngs_modulus", [1e5, 2e5, 4e5])
    out = tmp_path / "out"
    results: list = []
    waiting = threading.Event()

    def announce(text: str) -> None:
        if "waiting" in text:
            waiting.set()

    second = threading.Thread(
        target=lambda: results.append(sweep(spec, out, workers=0, announce=announce))
    )
    second.waiting = waiting  # type: ignore[attr-defined]
    first = sweep(spec, out, engine=_HoldsTheFolder(second))
    second.join(timeout=120)
    (again,) = results
    assert (first.ran, first.done) == (3, 3)
    assert (again.ran, again.skipped, again.done) == (0, 3, 3)  # waited, then found them done


def test_killing_the_parent_ends_process_pool_workers(tmp_path: Path) -> None:
    import signal
    import subprocess
    import time

    script = (
        "import sys, time\n"
        "from pcs_sym.sweep import ProcessPoolEngine\n"
        "engine = ProcessPoolEngine(1)\n"
        "engine._pool.submit(time.sleep, 120)\n"
        "while not engine._pool._processes: time.sleep(0.05)\n"
        "print(*engine._pool._processes, flush=True)\n"
        "time.sleep(120)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, env=env)
    assert parent.stdout is not None
    workers = [int(pid) for pid in parent.stdout.readline().split()]
    assert workers

    def alive(pid: int) -> bool:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return False
        return state not in ("Z", "X")  # a zombie waiting for a reaper is gone

    try:
        time.sleep(1.0)  # the worker is sleeping in its job
        assert all(alive(pid) for pid in workers)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 15
        while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(alive(pid) for pid in workers), "a worker outlived its parent"
    finally:
        for pid in workers:  # only the processes this test started
            if alive(pid):
                os.kill(pid, signal.SIGKILL)


def test_task_options_are_checked_before_any_job_or_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _write_spec(
        tmp_path, 'task = "reach"\nconfig = "arm2.toml"\n[grid]\n"rod.radius" = [0.05, 0.06]\n'
    )
    out = tmp_path / "out"
    code = main(["sweep", str(spec), "--out", str(out), "--workers", "0"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "task_options.target" in err and "Traceback" not in err
    assert not out.exists()  # validated before the folder was made
    bad = {"task": "simulate", "config": {"rod": ONE}, "grid": {"task_options.time": [1.0, -1.0]}}
    with pytest.raises(UsageError, match=r"task_options\.time: expected a positive duration"):
        sweep(bad, out, workers=0)
    assert not out.exists()
