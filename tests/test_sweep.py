"""``trailarm sweep`` (issue 11): a 2x2 grid through a Dask LocalCluster gives metrics bit-identical to four
``trailarm simulate`` runs (metrics of their CSVs by the same ISO 2631 code); a second run skips; a worker killed
mid-run is recovered; failures and hangs are rows; a bad spec names the bad key.

Short runs (1-3 s of simulated time) on the project's vehicle SSP, one or two workers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from tests.isolated import BUILD_SSP, REPO

VEHICLE = BUILD_SSP / "vehicle.ssp"
SPEEDS = (5.0, 10.0)
MODES = ("passive", "alq")


@pytest.fixture(scope="module")
def vehicle_ssp():
    if not VEHICLE.is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    return VEHICLE


def _spec(tmp_path, body: str, name: str = "spec.toml"):
    path = tmp_path / name
    path.write_text(body)
    return path


GRID = f"""
system = "{VEHICLE}"
stop_time = 1.0
pair = "ctrl_*.mode"
[params]
"vehicle.road_kind" = "bump"
"vehicle.road_mode" = "space"
[grid]
"vehicle.road_speed" = [{SPEEDS[0]}, {SPEEDS[1]}]
"ctrl_*.mode" = ["{MODES[0]}", "{MODES[1]}"]
"""


def _rows(out):
    import pyarrow.parquet as pq

    return pq.read_table(out / "results.parquet").to_pylist()


def test_grid_matches_simulate_bitwise_and_a_second_run_skips(tmp_path, vehicle_ssp):
    from trailarm.cosim.recorder import Results
    from trailarm.study.cases import SIGNALS
    from trailarm.study.ride import ride_metrics
    from trailarm.study.sweep import run_sweep

    out = tmp_path / "sweep"
    doc = run_sweep(_spec(tmp_path, GRID), out, workers=2, progress=False, log=lambda m: None)
    assert doc["cluster"]["kind"] == "local" and doc["cluster"]["workers"] == 2 and doc["cluster"]["threads"] == [1]
    rows = _rows(out)
    assert len(rows) == 4 and {r["status"] for r in rows} == {"completed"}
    assert len({r["worker"] for r in rows}) >= 1
    for row in rows:
        speed, mode = row["vehicle.road_speed"], row["ctrl_FL.mode"]
        assert {row[f"ctrl_{c}.mode"] for c in ("FL", "FR", "ML", "MR")} == {mode}
        csv = tmp_path / f"sim_{speed}_{mode}.csv"
        cmd = [sys.executable, "-m", "trailarm", "simulate", str(vehicle_ssp), "--stop-time", "1.0", "--quiet",
               "--param", "vehicle.road_kind=bump", "--param", "vehicle.road_mode=space",
               "--param", f"vehicle.road_speed={speed!r}", "--output", str(csv)]
        cmd += [a for c in ("FL", "FR", "ML", "MR") for a in ("--param", f"ctrl_{c}.mode={mode}")]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        sim = Results.from_csv(csv)
        fs = 1.0 / float(sim.meta["step_size"])
        for sig, (output, weighting, k) in SIGNALS.items():
            for metric, value in ride_metrics(sim[f"vehicle.{output}"], fs, weighting, k=k).items():
                assert row[f"{sig}.{metric}"] == value, (speed, mode, sig, metric)  # bitwise
    # the ALQ helps on the bump at both speeds (a reduction computed from the rows above)
    import pyarrow.parquet as pq

    pairs = pq.read_table(out / "pairs.parquet").to_pylist()
    assert len(pairs) == 2 and all(p["driver.weighted_rms.reduction_pct"] > 0 for p in pairs)

    from trailarm.study.sweep import plot_sweep

    assert [p.name for p in plot_sweep(out)] == ["vs_vehicle.road_speed.png"]

    # same spec again: nothing runs, no cluster is started, the journal does not grow
    journal = (out / "journal.jsonl").read_text()
    again = run_sweep(_spec(tmp_path, GRID), out, workers=2, progress=False, log=lambda m: None)
    assert again["to_run"] == 0 and again["skipped"] == 4 and again["cluster"] is None
    assert (out / "journal.jsonl").read_text() == journal
    assert _rows(out) == rows
    # a killed sweep keeps what it finished: drop one journal line (and tear the last), only that run reruns
    lines = journal.splitlines()
    (out / "journal.jsonl").write_text("\n".join(lines[1:]) + "\n" + lines[0][:40])
    third = run_sweep(_spec(tmp_path, GRID), out, workers=1, progress=False, log=lambda m: None)
    assert third["to_run"] == 1
    assert _rows(out) == rows or [r["run_id"] for r in _rows(out)] == [r["run_id"] for r in rows]
    assert {r["run_id"]: r["driver.weighted_rms"] for r in _rows(out)} == \
        {r["run_id"]: r["driver.weighted_rms"] for r in rows}


def test_a_worker_killed_mid_run_is_recovered(tmp_path, vehicle_ssp):
    import psutil
    from distributed import Client, LocalCluster

    from trailarm.study.sweep import LOCAL_SCHEDULER, run_sweep

    spec = _spec(tmp_path, f"""
system = "{VEHICLE}"
stop_time = 3.0
[grid]
"vehicle.road_speed" = [4.0, 6.0, 8.0, 10.0]
[metrics]
driver = {{ output = "vehicle.acc_driver", weighting = "Wk" }}
""")
    out = tmp_path / "sweep"
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           scheduler_kwargs=LOCAL_SCHEDULER)
    client = Client(cluster)
    try:
        pids = client.run(os.getpid)
        done: dict = {}
        thread = threading.Thread(target=lambda: done.update(doc=run_sweep(
            spec, out, client=client, progress=False, log=lambda m: None)))
        thread.start()
        victim = victim_key = runner_pids = None
        deadline = time.monotonic() + 120
        while victim is None and time.monotonic() < deadline:
            time.sleep(0.2)
            for addr, keys in client.processing().items():
                proc = psutil.Process(pids[addr]) if addr in pids else None
                runners = [c for c in (proc.children() if proc else []) if "sweep_runner" in " ".join(c.cmdline())]
                if keys and runners and (out / "journal.jsonl").is_file():  # busy, and other runs have finished
                    victim, victim_key, runner_pids = addr, keys[0], [c.pid for c in runners]
                    break
        assert victim is not None, "no worker was seen running a task"
        os.kill(pids[victim], signal.SIGKILL)
        thread.join(timeout=240)
        assert not thread.is_alive()
        rows = _rows(out)
        assert len(rows) == 4 and {r["status"] for r in rows} == {"completed"}, rows
        killed = [r for r in rows if r["run_id"] in victim_key]
        assert len(killed) == 1 and killed[0]["worker"] != victim  # rerun elsewhere
        time.sleep(1.0)
        assert not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE
                       for p in runner_pids), "the killed worker's runner process outlived it"
    finally:
        client.close()
        cluster.close()


def test_failures_and_hangs_are_rows(tmp_path, vehicle_ssp):
    from trailarm.study.sweep import run_sweep

    spec = _spec(tmp_path, f"""
system = "{VEHICLE}"
stop_time = 60.0
timeout = 3.0
[grid]
"vehicle.road_kind" = ["nonsense", "bump"]
[metrics]
driver = {{ output = "vehicle.acc_driver", weighting = "Wk" }}
""")
    out = tmp_path / "sweep"
    t0 = time.perf_counter()
    doc = run_sweep(spec, out, workers=1, progress=False, log=lambda m: None)
    assert time.perf_counter() - t0 < 60  # the 60 s run was stopped at its timeout
    rows = {r["vehicle.road_kind"]: r for r in _rows(out)}
    assert rows["nonsense"]["status"] == "failed" and "road_kind" in rows["nonsense"]["error"]
    assert rows["bump"]["status"] == "timeout" and "3 s" in rows["bump"]["error"]
    assert rows["bump"]["driver.weighted_rms"] is None
    assert doc["counts"] == {"failed": 1, "timeout": 1}
    # a timed-out run is run again next time, a failed one is not
    journal = [json.loads(x) for x in (out / "journal.jsonl").read_text().splitlines()]
    assert len(journal) == 2


@pytest.mark.parametrize("body, named", [
    ('system = "X"\nstop_tme = 1.0\n', "stop_tme"),
    (f'system = "{VEHICLE}"\nstop_time = -1\n', "stop_time"),
    (f'system = "{VEHICLE}"\nstop_time = 1\n[grid]\n"vehicle.road_speed" = []\n', "vehicle.road_speed"),
    (f'system = "{VEHICLE}"\nstop_time = 1\n[grid]\n"vehicle.road_sped" = [1.0]\n', "road_sped"),
    (f'system = "{VEHICLE}"\nstop_time = 1\n[grid]\n"ctl_*.mode" = ["alq"]\n', "ctl_*.mode"),
    (f'system = "{VEHICLE}"\nstop_time = 1\n[params]\n"vehicle.road_speed" = "fast"\n', "vehicle.road_speed"),
    (f'system = "{VEHICLE}"\nstop_time = 1\n[random]\nsamples = 3\n"vehicle.road_seed" = {{ gauss = [0, 1] }}\n',
     "random.seed"),
    (f'system = "{VEHICLE}"\nstop_time = 1\n[random]\nsamples = 3\nseed = 1\n'
     f'"vehicle.road_seed" = {{ gauss = [0, 1] }}\n', "vehicle.road_seed"),
    (f'system = "{VEHICLE}"\nstop_time = 1\npair = "ctrl_*.mode"\n', "pair"),
    (f'system = "{VEHICLE}"\nstop_time = 1\n[metrics]\nx = {{ output = "vehicle.acc_drive" }}\n', "acc_drive"),
    (f'system = "{VEHICLE}"\nstop_time = 1\n[metrics]\nx = {{ output = "vehicle.acc_driver", weighting = "Wz" }}\n',
     "weighting"),
])
def test_a_bad_spec_names_the_bad_key(tmp_path, vehicle_ssp, body, named):
    from trailarm.study.sweep import prepare
    from trailarm.study.sweep_spec import SpecError

    with pytest.raises(SpecError) as err:
        prepare(_spec(tmp_path, body))
    assert named in str(err.value)


def test_cli_reports_a_bad_spec_without_running(tmp_path, vehicle_ssp):
    spec = _spec(tmp_path, f'system = "{VEHICLE}"\nstop_time = 1\n[grid]\n"vehicle.road_sped" = [1.0]\n')
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "trailarm", "sweep", str(spec), "--out", str(out)],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 2 and "road_sped" in proc.stderr and "did you mean" in proc.stderr
    assert not out.exists()  # nothing written for a spec that cannot run


def test_random_draws_are_seeded_and_typed(tmp_path, vehicle_ssp):
    from trailarm.study.sweep import prepare

    body = f"""
system = "{VEHICLE}"
stop_time = 1
[grid]
"ctrl_*.mode" = ["passive", "alq"]
[random]
samples = 50
seed = 7
"vehicle.road_seed" = {{ integers = [0, 1000] }}
"vehicle.road_class" = {{ choice = ["C", "D", "E"] }}
"vehicle.road_speed" = {{ uniform = [5.0, 20.0] }}
"""
    spec, runs, _, keys = prepare(_spec(tmp_path, body))
    assert len(runs) == 100 and len(set(keys)) == 100
    again = prepare(_spec(tmp_path, body, "again.toml"))[1]
    assert [r.params for r in runs] == [r.params for r in again]
    speeds = [r.varied["vehicle.road_speed"] for r in runs[:50]]
    assert all(5.0 <= s <= 20.0 for s in speeds) and len(set(speeds)) == 50
    assert {r.varied["vehicle.road_class"] for r in runs} == {"C", "D", "E"}
    assert all(isinstance(r.varied["vehicle.road_seed"], int) for r in runs)
    # the two modes of one sample share its draws (what pairing needs)
    assert [r.varied["vehicle.road_speed"] for r in runs[50:]] == speeds


def test_master_reuses_caller_owned_extractions():
    """``Master(archives=...)``: each FMU extracted once for many runs, left in place for the caller, same bits as a
    master with its own extractions (fresh interpreter: pythonfmu FMUs share one per process)."""
    from tests.isolated import run_isolated

    ssp = BUILD_SSP / "quarter_car.ssp"
    if not ssp.is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    res = run_isolated(f"""
        import json, os
        import numpy as np
        from trailarm.cosim.master import Master
        from trailarm.cosim.ssp import load_system
        system = load_system({str(ssp)!r})
        shared, dirs, runs = {{}}, [], []
        for archives in (shared, shared, None):
            with Master(system, params={{"controller.mode": "alq"}}, archives=archives) as m:
                r = m.run(0.5)
            runs.append(np.column_stack([r[n] for n in r.names]))
            dirs.append(sorted(str(a.directory) for a in shared.values()))
        alive = all(os.path.isdir(d) for d in dirs[-1])
        instances = sum(len(a.instances) for a in shared.values())
        for a in shared.values():
            a.cleanup()
        print(json.dumps({{"n": len(shared), "same_dirs": dirs[0] == dirs[1], "alive": alive,
                          "instances": instances, "equal": bool(np.array_equal(runs[0], runs[1])
                                                                and np.array_equal(runs[0], runs[2]))}}))
    """)
    assert res == {"n": 2, "same_dirs": True, "alive": True, "instances": 0, "equal": True}


def test_a_crashed_runner_is_a_row_and_the_sweep_goes_on(tmp_path, vehicle_ssp):
    import psutil
    from distributed import Client, LocalCluster

    from trailarm.study.sweep import LOCAL_SCHEDULER, run_sweep

    spec = _spec(tmp_path, f"""
system = "{VEHICLE}"
stop_time = 3.0
[grid]
"vehicle.road_speed" = [4.0, 6.0]
[metrics]
driver = {{ output = "vehicle.acc_driver", weighting = "Wk" }}
""")
    out = tmp_path / "sweep"
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                           scheduler_kwargs=LOCAL_SCHEDULER)
    client = Client(cluster)
    try:
        (pid,) = client.run(os.getpid).values()
        done: dict = {}
        thread = threading.Thread(target=lambda: done.update(doc=run_sweep(
            spec, out, client=client, progress=False, log=lambda m: None)))
        thread.start()
        deadline, killed = time.monotonic() + 120, None
        while killed is None and time.monotonic() < deadline:
            time.sleep(0.2)
            runners = [c for c in psutil.Process(pid).children() if "sweep_runner" in " ".join(c.cmdline())]
            if runners:  # a fresh runner: in its first run (importing, loading or stepping)
                killed = runners[0].pid
                runners[0].kill()  # an FMU that segfaults/aborts looks the same to the worker
        thread.join(timeout=180)
        assert killed is not None and not thread.is_alive()
        rows = _rows(out)
        assert sorted(r["status"] for r in rows) == ["completed", "crashed"], rows
        crashed = next(r for r in rows if r["status"] == "crashed")
        assert "SIGKILL" in crashed["error"] and crashed["driver.weighted_rms"] is None
    finally:
        client.close()
        cluster.close()
