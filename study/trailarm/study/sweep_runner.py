"""Where a sweep's runs execute: one *runner* process per Dask worker, holding that worker's unpacked systems.

Layers (docs/sweeps.md, "Isolation"):

* the **Dask worker** (one process, one thread, restarted by its nanny when it dies) executes :func:`run_task`; it
  never loads an FMU itself;
* :class:`Runner` (one per worker process) keeps a **runner process** (``python -m trailarm.study.sweep_runner``)
  and talks to it over a pipe: a request per run, first a "started" message once the system is loaded, then the
  result. The runner caches each SSP unpacked once and each FMU extracted once (``Master(archives=...)``), so a
  worker extracts each FMU once, not once per run;
* a run that does not answer within its ``timeout`` is a *hang*: the runner process is killed (SIGKILL) and the run
  recorded as ``timeout``; a runner that dies (segfault, abort, os._exit inside an FMU) is recorded as ``crashed``
  with the tail of its stderr. Either way the worker survives and starts a fresh runner for its next run. A runner
  that saw a failed run is replaced too, so no run sees an FMU library left behind by an fmi2Fatal.
* the runner dies with its worker (``PR_SET_PDEATHSIG`` on Linux, and a parent watchdog), so a worker killed
  mid-run leaves nothing behind; Dask reschedules that run on another worker.

pythonfmu FMUs share one interpreter per process (fmi-notes §1.3): the runner runs one system at a time and ends
with ``os._exit`` (pythonfmu 0.7.0's exit-time heap corruption cannot hurt a finished run).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time as _time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from trailarm.study.errors import RunFailedError

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

#: time a fresh runner process gets to import, unpack the SSP and extract the FMUs before its run's timeout starts
LOAD_BUDGET_S = 300.0


def cache_dir() -> Path:
    """Per-user folder where workers keep shipped SSP files by content hash."""
    path = Path(tempfile.gettempdir()) / f"trailarm-sweep-{os.getuid()}"
    path.mkdir(parents=True, exist_ok=True)
    return path


def ssp_file(sha: str, data: bytes | None, path: str | None) -> str:
    """A local SSP file with content hash ``sha``: the client's path if this machine sees the same file, else the
    shipped bytes written once into :func:`cache_dir` (atomic rename)."""
    if path is not None and os.path.isfile(path):
        known = _SHA_OF.get(path)
        st = os.stat(path)
        if known is None or known[0] != (st.st_size, st.st_mtime_ns):
            known = ((st.st_size, st.st_mtime_ns), hashlib.sha256(Path(path).read_bytes()).hexdigest())
            _SHA_OF[path] = known
        if known[1] == sha:
            return path
    target = cache_dir() / f"{sha}.ssp"
    if not target.is_file():
        if data is None:
            raise FileNotFoundError(f"the SSP {path} (sha256 {sha[:12]}) is not on this worker and was not shipped")
        tmp = target.with_suffix(f".{os.getpid()}.partial")
        tmp.write_bytes(data)
        os.replace(tmp, target)
    return str(target)


_SHA_OF: dict[str, tuple[tuple[int, int], str]] = {}


def _remove_stale_workdirs() -> None:
    """Remove the work folders of runners whose worker process is gone (a worker killed with SIGKILL)."""
    for path in cache_dir().glob("runner-*"):
        try:
            pid = int(path.name.split("-")[1])
        except (IndexError, ValueError):
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(path, ignore_errors=True)
        except PermissionError:
            pass


# ---------------------------------------------------------------------------------------------- worker side
class Runner:
    """The worker's handle on its runner process (created lazily, replaced after a timeout, crash or failure)."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.conn: tuple[Connection, Connection] | None = None
        self.workdir: Path | None = None  # the runner's TMPDIR: its unpacked SSPs and FMUs, its log
        self.log_path: Path | None = None
        self.runs = 0
        self.lock = threading.Lock()

    def _start(self) -> None:
        from multiprocessing.connection import Connection

        to_child_r, to_child_w = os.pipe()
        from_child_r, from_child_w = os.pipe()
        _remove_stale_workdirs()
        self.workdir = Path(tempfile.mkdtemp(prefix=f"runner-{os.getpid()}-", dir=cache_dir()))
        self.log_path = self.workdir / "runner.log"
        fd = os.open(self.log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        env = dict(os.environ)
        env["TMPDIR"] = str(self.workdir)  # everything the runner unpacks goes here, removed even after a SIGKILL
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "trailarm.study.sweep_runner", str(to_child_r), str(from_child_w), str(os.getpid())],
            pass_fds=(to_child_r, from_child_w), stdin=subprocess.DEVNULL, stdout=fd, stderr=fd, env=env,
            start_new_session=False)
        os.close(fd)
        os.close(to_child_r)
        os.close(from_child_w)
        self.conn = (Connection(to_child_w, readable=False), Connection(from_child_r, writable=False))
        self.runs = 0

    def pipes(self) -> tuple[Connection, Connection]:
        """(to the runner, from the runner) of the started runner process."""
        if self.conn is None:
            raise RunFailedError("the sweep runner process is not running (it was stopped or never started)")
        return self.conn

    def stop(self, kill: bool = False) -> None:
        """End the runner process (politely, or SIGKILL) and remove its log."""
        proc, self.proc = self.proc, None
        if proc is not None:
            if kill or proc.poll() is None:
                try:
                    if kill:
                        proc.kill()
                    elif self.conn is not None:
                        self.conn[0].send(None)
                except (OSError, ValueError):
                    proc.kill()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        if self.conn is not None:
            for c in self.conn:
                c.close()
            self.conn = None
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = self.log_path = None

    def _tail(self) -> str:
        try:
            text = self.log_path.read_text(errors="replace") if self.log_path else ""
        except OSError:
            text = ""
        return " ".join(text.strip().splitlines()[-8:])[-1500:]

    def warm(self) -> float:
        """Start the runner process and let it import the master and the metric code; returns the seconds taken."""
        t0 = _time.perf_counter()
        with self.lock:
            if self.proc is None or self.proc.poll() is not None:
                self.stop()
                self._start()
            send, recv = self.pipes()
            send.send({"warm": True})
            if not recv.poll(LOAD_BUDGET_S):
                self.stop(kill=True)
                raise RuntimeError(f"the runner process did not start within {LOAD_BUDGET_S:g} s")
            recv.recv()
        return _time.perf_counter() - t0

    def run(self, request: dict[str, Any]) -> dict[str, Any]:
        """Send one run, wait for it (load budget, then the run's timeout); always returns a result dict."""
        with self.lock:
            return self._run(request)

    def _run(self, request: dict[str, Any]) -> dict[str, Any]:
        t0 = _time.perf_counter()
        if self.proc is None or self.proc.poll() is not None:
            self.stop()
            self._start()
        send, recv = self.pipes()
        timeout = request.get("timeout")
        try:
            send.send(request)
            if not recv.poll(LOAD_BUDGET_S):
                raise TimeoutError(f"the runner did not load the system within {LOAD_BUDGET_S:g} s")
            started = recv.recv()
            assert started.get("started"), started
            if not recv.poll(timeout):  # None: wait for ever
                self.stop(kill=True)
                return {"status": "timeout", "error": f"no result within the timeout of {timeout:g} s; the runner "
                        f"process was killed", "wall_time": _time.perf_counter() - t0}
            result = recv.recv()
        except (EOFError, OSError, TimeoutError) as exc:
            code = self.proc.wait(timeout=10) if self.proc is not None else None
            how = (f"killed by signal {signal.Signals(-code).name}" if code is not None and code < 0
                   else f"exit code {code}")
            text = f"runner process died ({how}): {exc or type(exc).__name__}"
            tail = self._tail()
            if tail:
                text += f"; its last output: {tail}"
            self.stop(kill=True)
            return {"status": "crashed", "error": text, "wall_time": _time.perf_counter() - t0}
        self.runs += 1
        if result.get("status") != "completed":  # a fresh process after any failure (fmi2Fatal leaves libraries)
            self.stop()
        return result


_RUNNER: Runner | None = None
_RUNNER_LOCK = threading.Lock()


def runner() -> Runner:
    """This process's :class:`Runner` (one per Dask worker process)."""
    global _RUNNER
    with _RUNNER_LOCK:
        if _RUNNER is None:
            import atexit

            _RUNNER = Runner()
            atexit.register(_RUNNER.stop)
        return _RUNNER


def warm_task() -> float:
    """Dask task: start this worker's runner process ahead of the runs (part of bringing a cluster up)."""
    return runner().warm()


def run_task(job: dict[str, Any], ssp_bytes: bytes | None = None) -> dict[str, Any]:
    """The Dask task: one run on this worker's runner process; returns the journal row fields."""
    import socket

    request = dict(job)
    request["ssp"] = ssp_file(job["ssp_sha"], ssp_bytes, job.get("ssp_path"))
    result = runner().run(request)
    try:
        from distributed import get_worker

        worker = get_worker().address
    except (ImportError, ValueError):
        worker = f"local:{os.getpid()}"
    result["worker"] = worker
    result["host"] = socket.gethostname()
    return result


# ---------------------------------------------------------------------------------------------- runner process
def _execute(request: dict[str, Any], systems: dict, archives: dict, started=lambda: None) -> dict[str, Any]:
    """Run one request in this (runner) process: load (cached), run with a Recorder, compute the metrics."""
    import numpy as np

    from trailarm.cosim.fmi import CosimError
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.cosim.ssp import SspError, load_system
    from trailarm.study.ride import ride_metrics

    key = (request["ssp"], request["ssp_sha"])
    system = systems.get(key)
    if system is None:
        try:
            system = systems[key] = load_system(request["ssp"])
        except SspError as exc:
            started()
            return {"status": "failed", "error": f"SspError: {exc}", "wall_time": 0.0}
    started()  # the run's timeout starts now
    metrics = request["metrics"]  # [(name, output, weighting, k)]
    record = request.get("record") or []  # False / [] -> the metric outputs only; "all" -> every output
    if record == "all":
        record = None
    t0, c0 = _time.perf_counter(), _time.process_time()
    try:
        names = None
        if record is not None:
            names = list(dict.fromkeys([m[1] for m in metrics] + list(record)))
        # optional coupling algorithm ("gauss-seidel" / "jacobi"); absent or None: the SSD's (Master validates it)
        master = Master(system, algorithm=request.get("algorithm"), params=request["params"],
                        observers=[Recorder(names)], archives=archives)
        with master:
            results = master.run(request["stop_time"])
    except (SspError, CosimError, ValueError) as exc:
        return {"status": "failed", "error": f"{type(exc).__name__}: {exc}", "wall_time": _time.perf_counter() - t0}
    wall = _time.perf_counter() - t0
    out: dict[str, Any] = {"wall_time": wall, "sim_wall_time": results.meta.get("wall_time"),
                           "end_time": results.meta.get("end_time"), "step_size": results.meta.get("step_size"),
                           "algorithm": results.meta.get("algorithm"),
                           "real_time_factor": results.meta.get("real_time_factor")}
    if results.status != "completed":
        out.update(status="failed", error=str(results.error or results.meta.get("stop_reason")))
        return out
    fs = 1.0 / float(results.meta["step_size"])
    values: dict[str, float] = {}
    for name, output, weighting, k in metrics:
        try:
            computed = ride_metrics(results[output], fs, weighting, k=k)
        except ValueError as exc:  # e.g. a run too short for the 1 s MTVV window
            out.update(status="failed", error=f"metrics {name} of {output}: {exc}")
            return out
        for metric, value in computed.items():
            values[f"{name}.{metric}"] = float(value)
    out.update(status="completed", error="", metrics=values, cpu_time=_time.process_time() - c0)
    if request.get("record"):
        keep = results.names if record is None else list(record)
        out["series"] = {"time": np.asarray(results.time), "names": keep,
                         "data": {n: np.asarray(results[n]) for n in keep},
                         "units": {n: results.units.get(n) for n in keep},
                         "types": {n: results.types.get(n, "Real") for n in keep}}
    return out


def _die_with_parent(parent: int) -> None:
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(3)
            _time.sleep(0.5)

    threading.Thread(target=watch, daemon=True).start()
    if os.getppid() != parent:
        os._exit(3)


def main(argv: list[str]) -> None:
    from multiprocessing.connection import Connection

    read_fd, write_fd, parent = int(argv[0]), int(argv[1]), int(argv[2])
    _die_with_parent(parent)
    # Ctrl-C in a terminal reaches the whole process group: the client stops the sweep (unfinished runs stay
    # pending and run next time); a runner must not record that as a failed run
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    recv, send = Connection(read_fd, writable=False), Connection(write_fd, readable=False)
    systems: dict = {}
    archives: dict = {}
    try:
        while True:
            try:
                request = recv.recv()
            except EOFError:
                break
            if request is None:
                break
            if request.get("warm"):
                import numpy  # noqa: F401
                import scipy.signal  # noqa: F401

                import trailarm.cosim.master  # noqa: F401
                import trailarm.study.ride  # noqa: F401

                send.send({"warm": True, "pid": os.getpid()})
                continue
            done_loading: list[bool] = []

            def started(flag: list[bool] = done_loading) -> None:
                flag.append(True)
                send.send({"started": True, "pid": os.getpid()})

            try:
                result = _execute(request, systems, archives, started)
            except Exception as exc:  # a bug, not a simulation failure: report it, keep the sweep going
                import traceback

                result = {"status": "failed", "error": f"{type(exc).__name__}: {exc}; "
                          f"{' | '.join(traceback.format_exc().strip().splitlines()[-4:])}"}
            if not done_loading:
                started()
            result["runner_pid"] = os.getpid()
            send.send(result)
    finally:
        for archive in archives.values():
            archive.cleanup()
        for system in systems.values():
            system.close()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)


if __name__ == "__main__":
    main(sys.argv[1:])
