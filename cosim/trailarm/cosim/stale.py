"""Leftovers of killed runs: find and remove what a dead process left behind (issue 21, item 5; R42).

A run killed with SIGKILL (or SIGHUP without a handler, an OOM kill, a power cut) cannot clean up. Everything it
creates carries its pid, so the next run -- or ``trailarm clean`` -- can tell its own and live runs' files from a
dead run's:

* temporary folders ``cosim_ssp_pid<PID>_*`` (the unpacked package) and ``cosim_<model>_pid<PID>_*`` (FMU
  extractions) in the temporary directory (``$TMPDIR``), owned by this user;
* ``.<name>.<PID>.partial`` files beside an output (the streamed CSV and its sidecar before their rename);
* ``.<name>.lock`` files beside an output that no process holds any more (taken with ``flock``, the lock dies with
  its process; the file is removed while holding the lock, which the lock protocol of
  :class:`~cosim.output.OutputFile` tolerates: it re-checks the inode after taking it).

A pid that is alive (or that another user's process now has) is never touched. Generic: nothing of the application.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

TEMP_PATTERN = re.compile(r"^cosim_.+?_pid(\d+)_")
RUNNER_PATTERN = re.compile(r"^runner-(\d+)-")  # a sweep worker's run folder (study/sweep_runner.py)
PARTIAL_PATTERN = re.compile(r"^\..+\.(\d+)\.partial$")
LOCK_PATTERN = re.compile(r"^\..+\.lock$")


#: a folder kept on purpose (``--keep-temp``) holds this file and is never removed as a leftover
KEPT_MARKER = ".trailarm-kept"


def mark_kept(folder: Path) -> bool:
    """Mark ``folder`` as kept on purpose; True if it was not marked before."""
    marker = Path(folder) / KEPT_MARKER
    if marker.exists():
        return False
    try:
        marker.write_text("kept with --keep-temp; remove the folder yourself when done\n")
    except OSError:
        pass
    return True


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists (ours or another user's)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie (killed, not yet reaped: an orphan in a container whose init does not reap) is dead
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat[stat.rindex(")") + 2:][:1] not in ("Z", "X")
    except (OSError, ValueError):
        return True


def _dead(pid_text: str) -> bool:
    pid = int(pid_text)
    return pid != os.getpid() and not pid_alive(pid)


def _mine(path: Path) -> bool:
    try:
        return path.lstat().st_uid == os.getuid()
    except (OSError, AttributeError):
        return False


def stale_temp_dirs(tmp: str | Path | None = None, patterns=(TEMP_PATTERN,)) -> list[Path]:
    """This user's temporary folders of dead processes in ``tmp`` (default: the temporary directory)."""
    folder = Path(tmp or tempfile.gettempdir())
    out = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return []
    for entry in entries:
        m = next((m for m in (p.match(entry.name) for p in patterns) if m), None)
        if m and _dead(m.group(1)) and entry.is_dir() and not entry.is_symlink() and _mine(entry) and not (
                entry / KEPT_MARKER).exists():
            out.append(entry)
    return sorted(out)


def _lock_is_free(path: Path) -> bool:
    if fcntl is None:
        return False
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return False
    try:  # held: remove it while holding (a run that opened it meanwhile re-checks the inode and retries)
        if os.fstat(fd).st_ino == os.stat(path).st_ino:
            path.unlink()
            return True
    except OSError:
        pass
    finally:
        os.close(fd)
    return False


def clean_folder(folder: str | Path) -> list[Path]:
    """Remove dead processes' ``.*.<pid>.partial`` files and unheld ``.*.lock`` files in ``folder``."""
    folder = Path(folder)
    removed = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return []
    for entry in entries:
        m = PARTIAL_PATTERN.match(entry.name)
        if m and _dead(m.group(1)) and entry.is_file() and _mine(entry):
            try:
                entry.unlink()
                removed.append(entry)
            except OSError:
                pass
        elif LOCK_PATTERN.match(entry.name) and entry.is_file() and _mine(entry) and _lock_is_free(entry):
            removed.append(entry)
    return removed


def clean(folders: Iterable[str | Path] = (), tmp: str | Path | None = None,
          temp_folders: Iterable[str | Path] = ()) -> list[Path]:
    """Remove every leftover of dead processes: temporary folders in ``tmp`` (and in ``temp_folders``, e.g. the
    sweep workers' cache with its ``runner-<pid>-*`` folders), and partial/lock files in ``folders`` (e.g. the
    output's folder). Returns what was removed."""
    removed = []
    stale = stale_temp_dirs(tmp)
    for extra in temp_folders:
        stale += stale_temp_dirs(extra, (TEMP_PATTERN, RUNNER_PATTERN))
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
        if not path.exists():
            removed.append(path)
    for folder in folders:
        removed += clean_folder(folder)
    return removed
