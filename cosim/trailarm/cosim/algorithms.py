"""The master's algorithms beyond its two built-in fixed-step loops (issue 20, docs/master-algorithms.md).

* ``iterative`` (:mod:`.iterative`): fixed-point iteration of the coupled inputs per step with rollback;
* multirate Jacobi / Gauss-Seidel (:mod:`.multirate`): a step per component, an integer multiple of the base step
  (options ``component_steps``, or the SSD annotation ``componentSteps``), and Jacobi with linear input
  extrapolation (option ``extrapolate``) on FMUs that declare ``canInterpolateInputs``.

:func:`select_loop` is the master's single dispatch point: it checks the options before any FMU is loaded and
returns the loop to run, or None for the built-in Jacobi / Gauss-Seidel loops (which stay untouched, so a run
without these options is bit for bit what it was).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .ssp import SspError

Master = Any  # a trailarm.cosim.master.Master (not imported: master imports this module)

#: the algorithms (of ``cosim.ssp.ALGORITHMS``, which the SSD annotation and the master accept) that run a loop of
#: this package instead of a built-in one
EXTRA_ALGORITHMS = ("iterative",)
_MULTIRATE_OPTIONS = {"component_steps", "extrapolate"}


def select_loop(master: Master) -> Callable[..., None] | None:
    """The loop function for ``master``'s algorithm and options (None: a built-in loop); it is called like the loops
    of :mod:`.stepping`: ``loop(master, slots_in_order, buses, observers, n_end)``."""
    options: dict[str, Any] = master.algorithm_options
    if master.algorithm == "iterative":
        from . import iterative

        if options.get("component_steps") or options.get("extrapolate"):
            raise SspError("--component-step and --extrapolate are not available with --algorithm iterative "
                           "(every FMU takes the base step there); use gauss-seidel or jacobi for multirate runs")
        iterative.check(master)
        return iterative.loop
    unknown = sorted(set(options) - _MULTIRATE_OPTIONS)
    if unknown:
        raise SspError(f"option(s) {', '.join(unknown)} apply to --algorithm iterative only, not to "
                       f"{master.algorithm}")
    from . import multirate

    if multirate.check(master):
        return multirate.loop
    return None


__all__ = ["EXTRA_ALGORITHMS", "select_loop"]
