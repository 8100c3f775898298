"""Sweeps as robust as ``simulate`` (issue 21, item 6; docs/reliability.md R44).

* :func:`check_out` -- ``--out`` must be a folder (or creatable): checked before anything is written.
* :func:`check_scheduler` -- a ``--scheduler`` address is parsed and reached (TCP) *before* the output folder is
  created, so a typo never leaves a ``sweep.json`` stuck at ``running``.
* :class:`SweepLock` -- ``DIR/.sweep.lock`` held with ``flock`` for the whole sweep: a second sweep on the same
  ``--out`` is refused at once, naming the first one's pid. The lock dies with its process.
* :func:`repair_journal` -- a journal whose last line was torn (a sweep killed while appending, a full disk) is cut
  back to its last complete line before anything is appended, so no resumed row is glued onto the torn one.
* :func:`write_failure` -- an OS failure while recording names the path and says the sweep is resumable.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path
from urllib.parse import urlparse

from trailarm.study.errors import StudyError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]


class SweepError(StudyError):
    """A sweep that cannot start or go on for a reason the user can fix; the message names the path or option."""


def check_out(out: Path) -> None:
    """``--out`` is a folder or can become one."""
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out} is a file, not a folder; give a folder for the sweep's results (it is created "
                         f"if missing), e.g. --out out/sweep")
    parent = out if out.exists() else next((p for p in out.parents if p.exists()), Path("."))
    if not os.access(parent, os.W_OK | os.X_OK):
        raise SweepError(f"--out {out}: the folder {parent} is not writable; choose a folder you can write to")


def check_scheduler(address: str, timeout: float = 5.0) -> None:
    """A Dask scheduler address that parses and accepts a TCP connection (raises :class:`SweepError`)."""
    url = urlparse(address if "://" in address else f"tcp://{address}")
    try:
        port = url.port
    except ValueError:
        port = None
    if url.scheme not in ("tcp", "tls") or not url.hostname or port is None:
        raise SweepError(f"--scheduler {address!r} is not a Dask scheduler address; write tcp://HOST:PORT, e.g. "
                         f"tcp://127.0.0.1:8786")
    if url.scheme == "tcp":
        try:
            with socket.create_connection((url.hostname, port), timeout=timeout):
                pass
        except OSError as exc:
            raise SweepError(f"--scheduler {address}: cannot reach the Dask scheduler ({exc.strerror or exc}); start "
                             f"one with `dask scheduler` and workers with `dask worker {address} --nthreads 1` "
                             f"(docs/sweeps.md); nothing was written") from None


class SweepLock:
    """``flock`` on ``DIR/.sweep.lock`` for the whole sweep (a second sweep on ``DIR`` is refused)."""

    def __init__(self, out: Path) -> None:
        self.path = out / ".sweep.lock"
        self.fd: int | None = None

    def __enter__(self) -> SweepLock:
        for _ in range(10):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    try:
                        owner = os.read(fd, 64).decode("ascii", "replace").strip() or "?"
                    finally:
                        os.close(fd)
                    raise SweepError(f"--out {self.path.parent} is being used by another sweep (pid {owner}); wait "
                                     f"for it to finish or choose another --out") from None
            try:  # removed by its previous owner between open and flock: retry
                if os.fstat(fd).st_ino != os.stat(self.path).st_ino:
                    os.close(fd)
                    continue
            except FileNotFoundError:
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self.fd = fd
            return self
        raise SweepError(f"could not take the lock {self.path}")  # pragma: no cover

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            try:
                self.path.unlink(missing_ok=True)
            finally:
                os.close(self.fd)
                self.fd = None


def repair_journal(path: Path) -> int:
    """Cut a torn last line off ``path`` (bytes after the last newline); returns the bytes removed."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        return 0
    if size == 0:
        return 0
    with open(path, "rb+") as fh:
        fh.seek(max(0, size - 1))
        if fh.read(1) == b"\n":
            return 0
        keep, pos, block = 0, size, 1 << 16
        while pos > 0:  # find the last newline, reading backwards
            start = max(0, pos - block)
            fh.seek(start)
            chunk = fh.read(pos - start)
            i = chunk.rfind(b"\n")
            if i >= 0:
                keep = start + i + 1
                break
            pos = start
        fh.truncate(keep)
        fh.flush()
        os.fsync(fh.fileno())
    return size - keep


def write_failure(path: Path, exc: OSError) -> SweepError:
    """The error for a failed write of ``path`` during a sweep (disk full, quota, file-size limit)."""
    from trailarm.cosim.output import os_error_text

    return SweepError(f"writing {path} failed: {os_error_text(exc)}; the runs finished so far are kept in "
                      f"journal.jsonl: run the same sweep again to go on (they are not run again)")
