"""Results files that are never lost, corrupted or written where they must not be.

:class:`OutputFile` is the life of one results CSV and its JSON sidecar ``<csv>.json``:

1. **checks, before anything runs** -- the output is not a folder, not a device or pipe, not the input itself and
   not inside the input package or its unpacked folder (``protect``), and its folder exists or can be created and is
   writable;
2. **a lock** -- ``.<name>.lock`` beside the output, held with ``flock`` for the whole run: a second run writing the
   same output is refused at once (the lock dies with its process, so a killed run never blocks the next one);
3. **temporary files in the output's folder** -- rows go to ``.<name>.<pid>.partial``; :meth:`commit` writes the
   sidecar the same way and renames both into place (same file system: each rename is atomic), so a reader sees the
   old pair or the new pair, never a half-written file; :meth:`abort` removes the temporary files.

Every refusal is an :class:`OutputError` (a ``ValueError``) naming the path and the fix.
"""

from __future__ import annotations

import errno
import json
import os
import stat
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TextIO

from trailarm.errors import TrailarmError

if sys.platform == "win32":  # pragma: no cover - not POSIX: no advisory lock (the lock file still names the owner)
    fcntl = None
else:
    import fcntl


class OutputError(TrailarmError, ValueError):
    """A results file that cannot be written; the message names the path and says what to do."""


def sidecar_path(path: str | Path) -> Path:
    """The JSON metadata file written next to a results CSV: ``<path>.json``."""
    return Path(f"{path}.json")


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def os_error_text(exc: OSError) -> str:
    """``No space left on device`` etc., with a hint for the common cases."""
    text = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return f"{text} (free some space or write elsewhere)"
    if exc.errno == errno.EFBIG:
        return f"{text} (the file-size limit was reached: decimate the recording or record fewer variables)"
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"{text} (choose a folder you can write to)"
    return text


class OutputFile:
    """A results CSV (+ sidecar) written atomically under a lock; see the module docstring.

    Parameters
    ----------
    path : the CSV to produce.
    protect : files and folders the output must not be or lie in (the input package, its unpacked folder, the FMUs
        and parameter files it references).
    """

    def __init__(self, path: str | Path, protect: Iterable[str | Path | None] = ()) -> None:
        self.path = Path(path)
        self.sidecar = sidecar_path(self.path)
        self._fd: int | None = None
        self._lock_path: Path | None = None
        self.committed = False
        self._check(protect)
        self._lock()
        self.tmp = self.folder / f".{self.path.name}.{os.getpid()}.partial"
        try:
            self.fh: TextIO = open(self.tmp, "w", newline="")  # noqa: SIM115 - closed by commit/abort
        except OSError as exc:
            self._unlock()
            raise OutputError(f"output {self.path}: cannot create a file in {self.folder}: {os_error_text(exc)}") \
                from None

    # -------------------------------------------------------------- checks
    def _check(self, protect: Iterable[str | Path | None]) -> None:
        path = self.path
        if path.name in ("", ".", ".."):
            raise OutputError(f"output {str(path)!r} names no file; give a CSV file name, e.g. out/results.csv")
        for target in (path, self.sidecar):
            try:
                st = os.stat(target)
            except FileNotFoundError:
                continue
            except OSError as exc:
                raise OutputError(f"output {target}: {os_error_text(exc)}") from None
            if stat.S_ISDIR(st.st_mode):
                raise OutputError(f"output {target} is a folder; name a CSV file in it, e.g. {target}/results.csv")
            if not stat.S_ISREG(st.st_mode):
                raise OutputError(f"output {target} is not a regular file (a device, pipe or socket); name a CSV "
                                  f"file, e.g. out/results.csv")
        resolved = path.resolve()
        items = [Path(item) for item in protect if item is not None]
        for item in items:
            other = item.resolve()
            if resolved == other or self.sidecar.resolve() == other:
                raise OutputError(f"output {path} is the input {item}" + (" (its sidecar would overwrite it)" if
                                  resolved != other else "") + "; writing the results there would destroy it: "
                                  "choose another --output, e.g. out/results.csv")
        for item in items:
            other = item.resolve()
            if other.is_dir() and _inside(resolved, other):
                raise OutputError(f"output {path} is inside the input folder {item}; writing the results there "
                                  f"could destroy the package: choose another --output, e.g. out/results.csv")
        folder = resolved.parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"output {path}: cannot create its folder {path.parent}: {os_error_text(exc)}") \
                from None
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputError(f"output {path}: the folder {path.parent} is not writable; choose a folder you can "
                              f"write to")
        if path.exists() and not os.access(path, os.W_OK) and not os.access(folder, os.W_OK):
            raise OutputError(f"output {path} is read-only")
        self.folder = folder

    # -------------------------------------------------------------- lock
    def _lock(self) -> None:
        lock = self.folder / f".{self.path.name}.lock"
        for _ in range(10):
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(f"output {self.path}: cannot write in the folder {self.path.parent} (lock file "
                                  f"{lock.name}): {os_error_text(exc)}; choose a folder you can write to") from None
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    try:
                        owner = os.read(fd, 64).decode("ascii", "replace").strip() or "?"
                    finally:
                        os.close(fd)
                    raise OutputError(f"output {self.path} is being written by another run (pid {owner}); wait for "
                                      f"it to finish or choose another --output") from None
            try:  # the lock file may have been removed by its previous owner between open and flock: retry
                if os.fstat(fd).st_ino != os.stat(lock).st_ino:
                    os.close(fd)
                    continue
            except FileNotFoundError:
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self._fd, self._lock_path = fd, lock
            return
        raise OutputError(f"output {self.path}: could not take the lock {lock}")  # pragma: no cover

    def _unlock(self) -> None:
        if self._fd is not None:
            try:
                if self._lock_path is not None:
                    self._lock_path.unlink(missing_ok=True)
            finally:
                os.close(self._fd)
                self._fd = None

    # -------------------------------------------------------------- writing
    def write(self, text: str) -> None:
        """Append text to the temporary CSV; an OS failure becomes an OutputError naming the output."""
        try:
            self.fh.write(text)
        except OSError as exc:
            raise OutputError(f"writing {self.path} failed: {os_error_text(exc)}; nothing was written to "
                              f"{self.path}") from None

    def flush(self) -> None:
        try:
            self.fh.flush()
        except OSError as exc:
            raise OutputError(f"writing {self.path} failed: {os_error_text(exc)}; nothing was written to "
                              f"{self.path}") from None

    def commit(self, metadata: dict[str, Any]) -> None:
        """Close the CSV, write the sidecar, rename both into place, release the lock."""
        if self.committed:
            return
        tmp_side = self.folder / f".{self.sidecar.name}.{os.getpid()}.partial"
        try:
            self.fh.flush()
            os.fsync(self.fh.fileno())
            self.fh.close()
            with open(tmp_side, "w") as fh:
                fh.write(json.dumps(metadata, indent=2, sort_keys=True) + "\n")
            os.replace(self.tmp, self.path)
            os.replace(tmp_side, self.sidecar)
        except OSError as exc:
            tmp_side.unlink(missing_ok=True)
            self.abort()
            raise OutputError(f"writing {self.path} failed: {os_error_text(exc)}") from None
        self.committed = True
        self._unlock()

    def abort(self) -> None:
        """Remove the temporary files and release the lock (idempotent; the previous output stays untouched)."""
        if not self.fh.closed:
            try:
                self.fh.close()
            except OSError:
                pass
        if not self.committed:
            self.tmp.unlink(missing_ok=True)
        self._unlock()
