"""Exit guard for pythonfmu 0.7.0 FMUs in any host: end the embedded interpreter *before* the C++ exit path that
frees it twice (docs/reliability.md, "FMUs in C hosts").

What goes wrong (read from pythonfmu's ``PySlaveInstance.cpp`` and seen with valgrind and gdb): the FMU binary keeps
its interpreter in a namespace-scope ``std::shared_ptr<PyState> pyState``. At process exit its C++ static destructor
runs first (an ``__cxa_atexit`` handler registered when the library was loaded): it destroys the ``PyState`` and
frees the block. Then ``_dl_fini`` runs the library's ``__attribute__((destructor)) onLibraryUnload``, which calls
``finalizePythonInterpreter()`` = ``pyState = nullptr`` on the already destroyed ``shared_ptr``: it decrements a
reference count inside the freed block (valgrind: "Invalid read of size 4 ... inside a block of size 128 free'd").
That write corrupts malloc's free lists; the next ``free`` aborts the process ("free(): corrupted unsorted chunks",
rc 134). With numpy loaded, that next ``free`` always comes: numpy's bundled libgfortran frees its units in its own
``_dl_fini`` destructor. Without numpy nothing frees after the corruption and the process exits 0 by luck.

The guard: when an instance is created by a host that is not Python (the call comes from a thread the interpreter did
not start: ``threading.current_thread()`` is a ``_DummyThread``), register ``finalizePythonInterpreter`` of this
FMU's own, already loaded library (``<id>_pythonfmu.so``, behind the status adapter) with ``__cxa_atexit``. Handlers
run in reverse order of registration, so it runs *before* the static destructor: ``pyState`` becomes null (in a C
host the interpreter is finalized there, in its own thread, as pythonfmu intends), the static destructor then has
nothing to free and the later ``pyState = nullptr`` touches no heap memory.
In a Python host (fmpy, this project's master) ``PyState`` never owned the interpreter, so
the handler would only drop the empty ``PyState`` after Python itself has finished; but holding the library open
for it keeps every unloaded FMU copy mapped (~300 kB per load), so Python hosts are left alone unless
``TRAILARM_EXIT_GUARD=1`` asks for the guard (there, the same double destruction happens at ``dlclose`` and usually
only overwrites malloc's tcache key of the freed block, which is why Python hosts abort rarely). Registered at most
once per library. Nothing here changes how the FMU computes.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

_REGISTERED: set[str] = set()
_KEEP: list = []  # the CDLL handles: the libraries stay loaded until exit, so the handler's address stays valid


def install(resources: str | Path | None, model_identifier: str) -> bool:
    """Register the exit handler for the FMU whose ``resources`` folder and model identifier are given.

    Returns True if registered (now or before), False in a Python host, outside a loaded FMU binary (e.g. pythonfmu's
    build step instantiating the class) or on a platform without ``__cxa_atexit``.
    """
    if not sys.platform.startswith("linux") or resources is None or os.environ.get("TRAILARM_NO_EXIT_GUARD"):
        return False  # (TRAILARM_NO_EXIT_GUARD=1: measure the unguarded behaviour)
    if not isinstance(threading.current_thread(), threading._DummyThread) and not os.environ.get(
            "TRAILARM_EXIT_GUARD"):
        return False  # a Python host (the call comes from a Python thread): see the module docstring
    binaries = Path(resources).resolve().parent / "binaries" / "linux64"
    # pythonfmu's library: <id>_pythonfmu.so behind the status adapter (fmus/pyfmu_status, which is <id>.so and does
    # not export finalizePythonInterpreter), <id>.so in an FMU built without the adapter
    handle = finalize = None
    for lib in (binaries / f"{model_identifier}_pythonfmu.so", binaries / f"{model_identifier}.so"):
        key = str(lib)
        if key in _REGISTERED:
            return True
        try:
            handle = ctypes.CDLL(key, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)  # only the copy the host already loaded
            finalize = handle.finalizePythonInterpreter
            break
        except (OSError, AttributeError):
            handle = finalize = None
    if finalize is None:
        return False
    try:
        cxa_atexit = ctypes.CDLL(None).__cxa_atexit
    except (OSError, AttributeError):
        return False
    cxa_atexit.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    cxa_atexit.restype = ctypes.c_int
    if cxa_atexit(ctypes.cast(finalize, ctypes.c_void_p), None, None) != 0:
        return False
    _KEEP.append(handle)
    _REGISTERED.add(key)
    return True


def python_host() -> bool:
    """Whether the FMU was instantiated by a Python host (the call arrives on a thread the interpreter started)."""
    return not isinstance(threading.current_thread(), threading._DummyThread)


class PythonThread:
    """Run calls on one thread the interpreter itself started, when the host is not Python.

    In a C host pythonfmu calls the slave on the host's thread under a thread state that is not the one
    ``PyGILState`` knows for that thread; pybind11's ``gil_scoped_acquire`` (Exudyn) then creates a second thread state
    and waits for the GIL this thread already holds: a deadlock (gdb: ``take_gil`` under
    ``pybind11::gil_scoped_acquire``). A thread started by ``threading`` has its thread state registered, so pybind11
    finds it and does not wait. The host thread waits in ``Future.result`` (the GIL released). In a Python host the
    call runs directly.
    """

    def __init__(self) -> None:
        self._executor: Any = None

    def call(self, fn: Callable[..., Any], *args: Any) -> Any:
        if python_host() or os.environ.get("TRAILARM_NO_PYTHON_THREAD"):
            return fn(*args)
        if self._executor is None:
            from concurrent.futures import ThreadPoolExecutor

            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="trailarm-fmu")
        return self._executor.submit(fn, *args).result()
