"""Confined ZIP extraction for SSP packages and FMUs: a size and count budget (declared and actual), no entry that
escapes its folder, only the members asked for, into a private temporary folder.

Both an ``.ssp`` and an ``.fmu`` are ZIP archives written by someone else. :func:`safe_extract` refuses

* an archive with more entries than ``limits.max_entries`` (the central directory is read before anything else);
* members whose *declared* uncompressed sizes add up to more than ``limits.max_bytes`` (checked before writing);
* members that *actually* inflate to more than declared or past the budget (counted while writing: a forged size
  in the central directory cannot fill the disk);
* absolute names, names with ``..``, drive letters, backslash paths, symbolic links and device entries.

Every refusal is an :class:`ArchiveError` (a ``ValueError``) naming the archive, the entry and the limit.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
import weakref
import zipfile
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from trailarm.errors import TrailarmError


class ArchiveError(TrailarmError, ValueError):
    """A ZIP archive that cannot be extracted safely; the message names the archive, the entry and the limit."""


@dataclass(frozen=True)
class Limits:
    """Extraction budget of one archive.

    max_entries : entries in the archive's central directory (all of them, extracted or not).
    max_bytes : uncompressed bytes extracted in total (declared sizes before, actual bytes during extraction).
    max_ssd_bytes : size of ``SystemStructure.ssd`` read from an SSP (it is parsed in memory).
    """

    max_entries: int = 10_000
    max_bytes: int = 1 << 30  # 1 GiB
    max_ssd_bytes: int = 16 << 20  # 16 MiB


DEFAULT_LIMITS = Limits()
_CHUNK = 1 << 20


def private_tempdir(prefix: str) -> Path:
    """A new temporary folder readable by its owner only (``mkdtemp`` creates it with mode 0700)."""
    return Path(tempfile.mkdtemp(prefix=prefix))


class TempDir:
    """A private temporary folder removed by :meth:`cleanup`, or when the last reference to this object goes
    (``weakref.finalize``, like ``tempfile.TemporaryDirectory``: shallow copies of an owner share it);
    :meth:`keep` leaves it on disk."""

    def __init__(self, prefix: str) -> None:
        self.path = private_tempdir(prefix)
        self._finalizer = weakref.finalize(self, remove_tree, self.path)

    def cleanup(self) -> None:
        self._finalizer()

    def keep(self) -> None:
        self._finalizer.detach()


def member_name(name: str, archive: Path | str) -> str:
    """The normalised, safe member name (POSIX, relative, no ``..``); raises ArchiveError otherwise."""
    if "\\" in name or "\x00" in name:
        raise ArchiveError(f"{archive}: unsafe archive entry {name!r} (backslash or NUL in the name)")
    pure = PurePosixPath(name)
    if pure.is_absolute() or ".." in pure.parts or (pure.parts and ":" in pure.parts[0]):
        raise ArchiveError(f"{archive}: unsafe archive entry {name!r} (absolute, with '..' or a drive letter)")
    return str(pure)


def open_zip(path: Path, limits: Limits = DEFAULT_LIMITS) -> zipfile.ZipFile:
    """Open a ZIP archive and check its entry count and names; raises ArchiveError."""
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise ArchiveError(f"{path}: broken ZIP archive: {exc}") from None
    except OSError as exc:
        raise ArchiveError(f"{path}: cannot read the archive: {exc.strerror or exc}") from None
    try:
        infos = zf.infolist()
        if len(infos) > limits.max_entries:
            raise ArchiveError(f"{path}: the archive has {len(infos)} entries, more than the limit of "
                               f"{limits.max_entries}; this is not an SSP/FMU the tool will unpack")
        for info in infos:
            member_name(info.filename, path)
            mode = info.external_attr >> 16
            if mode and (stat.S_ISLNK(mode) or stat.S_ISCHR(mode) or stat.S_ISBLK(mode) or stat.S_ISFIFO(mode)):
                raise ArchiveError(f"{path}: archive entry {info.filename!r} is a symbolic link or device; only "
                                   f"plain files and folders are extracted")
    except BaseException:
        zf.close()
        raise
    return zf


def read_member(zf: zipfile.ZipFile, name: str, max_bytes: int, archive: Path | str) -> bytes:
    """Read one member into memory, at most ``max_bytes`` (declared and actual); raises ArchiveError."""
    try:
        info = zf.getinfo(name)
    except KeyError:
        raise ArchiveError(f"{archive}: no entry {name!r}") from None
    if info.file_size > max_bytes:
        raise ArchiveError(f"{archive}: entry {name!r} declares {info.file_size} bytes, more than the limit of "
                           f"{max_bytes}")
    try:
        with zf.open(info) as fh:
            data = fh.read(max_bytes + 1)
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, NotImplementedError, RuntimeError) as exc:
        raise ArchiveError(f"{archive}: entry {name!r} cannot be decompressed: {exc}") from None
    if len(data) > max_bytes:
        raise ArchiveError(f"{archive}: entry {name!r} inflates to more than {max_bytes} bytes")
    return data


def safe_extract(zf: zipfile.ZipFile, dest: Path, archive: Path | str, members: Iterable[str] | None = None,
                 limits: Limits = DEFAULT_LIMITS) -> list[str]:
    """Extract ``members`` (normalised names; None = all) of an archive opened by :func:`open_zip` into ``dest``.

    Returns the names extracted (members that are not in the archive are skipped: the caller reports missing files
    with its own context). Raises ArchiveError for a budget overrun or a corrupt member; ``dest`` may then hold
    partial files (the caller removes its private folder).
    """
    by_name: dict[str, zipfile.ZipInfo] = {}
    for info in zf.infolist():
        by_name.setdefault(member_name(info.filename, archive), info)
    wanted = list(by_name) if members is None else [m for m in dict.fromkeys(members) if m in by_name]
    declared = sum(by_name[m].file_size for m in wanted)
    if declared > limits.max_bytes:
        raise ArchiveError(f"{archive}: the entries to extract declare {declared} bytes, more than the extraction "
                           f"limit of {limits.max_bytes} bytes")
    root = Path(dest).resolve()
    written = 0
    for name in wanted:
        info = by_name[name]
        target = (root / name).resolve()
        if target != root and root not in target.parents:
            raise ArchiveError(f"{archive}: archive entry {info.filename!r} would be written outside {root}")
        if info.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        size = 0
        try:
            with zf.open(info) as src, open(target, "wb") as out:
                while True:
                    block = src.read(_CHUNK)
                    if not block:
                        break
                    size += len(block)
                    written += len(block)
                    if size > info.file_size:
                        raise ArchiveError(f"{archive}: entry {info.filename!r} inflates to more than the "
                                           f"{info.file_size} bytes it declares (a forged size)")
                    if written > limits.max_bytes:
                        raise ArchiveError(f"{archive}: extraction passed the limit of {limits.max_bytes} bytes at "
                                           f"entry {info.filename!r}")
                    out.write(block)
        except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError) as exc:
            raise ArchiveError(f"{archive}: entry {info.filename!r} cannot be decompressed: {exc}") from None
        except OSError as exc:
            raise ArchiveError(f"{archive}: cannot write {target}: {exc.strerror or exc}") from None
        os.chmod(target, 0o700 if (info.external_attr >> 16) & 0o111 else 0o600)
    return wanted


def remove_tree(path: Path | str | None) -> None:
    """Remove a temporary folder (best effort, never raises)."""
    if path is not None:
        shutil.rmtree(path, ignore_errors=True)
