"""SIGINT/SIGTERM during a run: stop cleanly at a step boundary instead of dying inside an FMU.

:meth:`~trailarm.cosim.master.Master.interrupt` (what :class:`StopOnSignals` calls on SIGINT/SIGTERM) asks the
master's loop to stop at the next step boundary: no exception is raised inside an FMU's code, the instances are freed,
and the results recorded so far are kept with status ``"interrupted"``. Without a master attached (loading,
unpacking, writing), the signal raises :class:`Interrupted` so that the caller's ``finally`` blocks clean up.
"""

from __future__ import annotations

import signal
from typing import Any, Protocol


class Interruptible(Protocol):
    """What a signal interrupts: a master (its ``interrupt`` only sets a flag the step loop reads)."""

    def interrupt(self, signum: int | None = None) -> None: ...


class Interrupted(Exception):
    """SIGINT/SIGTERM arrived while no master was attached (loading, writing): ``signum`` tells which."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """The shell convention: 128 + signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


class StopOnSignals:
    """Context manager: SIGINT and SIGTERM stop a run cleanly instead of killing it.

    While a master is attached (:meth:`attach`, before its FMUs are loaded) a signal only calls its
    ``interrupt``: the loop ends at the next step boundary, the FMUs are freed, and the results so far are written
    with status ``"interrupted"`` -- no exception ever runs inside an FMU's code (where pythonfmu would turn it into
    fmi2Fatal). Without an attached master (loading, unpacking) the handler raises :class:`Interrupted`, so
    the caller's ``finally`` blocks remove temporary files. ``signum`` is the first signal received (None if none);
    the previous handlers are restored on exit. Main thread only.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self.master: Interruptible | None = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopOnSignals:
        for sig in self.SIGNALS:
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def attach(self, master: Interruptible | None) -> None:
        """From now on, signals interrupt ``master`` at a step boundary (None: raise Interrupted again)."""
        self.master = master
        if master is not None and self.signum is not None:
            master.interrupt(self.signum)

    def _handle(self, signum: int, frame: Any) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
        if self.master is not None:
            self.master.interrupt(signum)
        elif first:
            raise Interrupted(signum)

    @property
    def exit_code(self) -> int | None:
        return 128 + self.signum if self.signum is not None else None
