"""Command-line faces of issue 20: the master's algorithm flags of ``trailarm simulate`` and the commands
``trailarm reference``, ``trailarm compare`` and ``trailarm master-bench`` (docs/master-algorithms.md)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from trailarm.study.console import say
from trailarm.study.errors import UsageError

ALGORITHM_CHOICES = ["gauss-seidel", "jacobi", "iterative"]


def add_algorithm_flags(p: argparse.ArgumentParser) -> None:
    """``--algorithm`` and the options of the iterative, multirate and extrapolating algorithms."""
    p.add_argument("--algorithm", choices=ALGORITHM_CHOICES, default=None,
                   help="coupling algorithm (default: from the SSD, else gauss-seidel); iterative: fixed-point "
                        "iteration per step with rollback (every FMU must support fmi2Get/SetFMUstate), which also "
                        "solves algebraic loops")
    p.add_argument("--rtol", type=float, default=None, help="iterative: relative tolerance of the WRMS test "
                                                              "(default 1e-8)")
    p.add_argument("--atol", type=float, default=None, help="iterative: absolute tolerance (default 1e-10)")
    p.add_argument("--max-iterations", type=int, default=None, help="iterative: iteration cap per step (50)")
    p.add_argument("--relaxation", choices=["none", "aitken"], default=None,
                   help="iterative: plain fixed point (none, default) or Aitken's dynamic relaxation")
    p.add_argument("--component-step", action="append", default=[], metavar="COMP=H",
                   help="multirate: component COMP steps by H seconds, an integer multiple of --step (repeatable)")
    p.add_argument("--extrapolate", action="store_true",
                   help="jacobi: extrapolate the inputs linearly over the step where the FMU declares "
                        "canInterpolateInputs")


def algorithm_options(args: argparse.Namespace) -> dict[str, Any]:
    """The ``Master(algorithm_options=...)`` of the parsed flags (only those given)."""
    from trailarm.cosim.multirate import parse_component_steps

    opts: dict[str, Any] = {}
    for key in ("rtol", "atol", "max_iterations", "relaxation"):
        value = getattr(args, key, None)
        if value is not None:
            opts[key] = value
    steps = parse_component_steps(getattr(args, "component_step", None))
    if steps:
        opts["component_steps"] = steps
    if getattr(args, "extrapolate", False):
        opts["extrapolate"] = True
    if opts and getattr(args, "algorithm", None) != "iterative":
        iterative_only = [k for k in ("rtol", "atol", "max_iterations", "relaxation") if k in opts]
        if iterative_only:
            raise UsageError(f"--{iterative_only[0].replace('_', '-')} applies to --algorithm iterative only")
    return opts


def cmd_reference(args: argparse.Namespace) -> int:
    from trailarm.study.reference import make_reference

    if args.stop_time is not None and not math.isfinite(args.stop_time):
        raise UsageError(f"--stop-time {args.stop_time!r} is not finite; give the stop time in seconds")
    out = Path(args.output)
    if out.exists() and out.is_dir():
        raise UsageError(f"--output {out} is a folder; give a CSV file name, e.g. ref.csv")
    if not out.parent.is_dir():
        raise UsageError(f"--output {out}: the folder {out.parent} does not exist")
    res, how = make_reference(args.system, args.stop_time, args.parse_params(args.param), method=args.method,
                              step=args.step, refine=args.refine, record=args.record or None)
    res.to_csv(out)
    say(f"wrote {out} and {out}.json: {how['method']} reference, {len(res.time)} samples to "
          f"t = {res.time[-1]:.6g} s ({how.get('description', '')})")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from trailarm.study.compare import compare_main

    return compare_main(args.result, args.reference, args.signals, args.tol, args.json)


def cmd_master_bench(args: argparse.Namespace) -> int:
    from trailarm.study.master_bench import master_bench_main

    libcosim = None if args.libcosim == "auto" else args.libcosim == "on"
    return master_bench_main(args.out, args.quick, args.systems, args.algorithms, libcosim)


def add_master_commands(sub: Any, parse_params: Callable[[list[str]], dict[str, object]]) -> None:
    """Add ``reference``, ``compare`` and ``master-bench``; ``parse_params`` reads ``--param`` lists (cli.py's)."""
    p = sub.add_parser("reference", help="a reference solution of an SSP (exact, in-process, or a converged "
                                         "iterative run at a fine step): CSV + JSON sidecar saying how it was made")
    p.add_argument("system", help="SYSTEM.ssp")
    p.add_argument("--stop-time", type=float, default=None, help="stop time [s] (default: the SSD's)")
    p.add_argument("--step", type=float, default=None, help="output grid [s] (default: the SSD's step)")
    p.add_argument("--param", action="append", default=[], metavar="COMP.NAME=VALUE", help="override a parameter")
    p.add_argument("--method", choices=["auto", "exact", "in-process", "iterative"], default="auto",
                   help="auto: exact for the master test systems, in-process for the project systems, else "
                        "iterative")
    p.add_argument("--refine", type=int, default=10, help="iterative: the fine step is --step / REFINE (10)")
    p.add_argument("--record", nargs="*", default=None, metavar="COMP.VAR", help="signals (default: all)")
    p.add_argument("--output", required=True, help="reference CSV (sidecar OUTPUT.json)")
    p.set_defaults(func=cmd_reference, parse_params=parse_params)

    p = sub.add_parser("compare", help="per-signal RMS/max error of a result against a reference, normalised by "
                                       "the reference's range; exit 1 over --tol")
    p.add_argument("result", help="RESULT.csv")
    p.add_argument("reference", help="REF.csv")
    p.add_argument("--signals", nargs="*", default=None, metavar="COMP.VAR", help="default: every common column")
    p.add_argument("--tol", type=float, default=None, help="largest allowed max error / reference range")
    p.add_argument("--json", default=None, metavar="FILE", help="write the JSON report to FILE ('-': stdout only)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("master-bench", help="work-precision study of the master algorithms on the test systems "
                                            "(error vs step, doStep calls, wall time; observed orders checked)")
    p.add_argument("--out", default="out/master_bench", help="results folder (CSV, JSON, PNG)")
    p.add_argument("--quick", action="store_true", help="3 steps, 2 s runs (seconds; what make test runs)")
    p.add_argument("--systems", nargs="*", default=None, help="subset of twomass_fd twomass_dd algebraic_loop")
    p.add_argument("--algorithms", nargs="*", default=None,
                   help="subset of jacobi gauss-seidel jacobi-extrapolated iterative")
    p.add_argument("--libcosim", choices=["auto", "on", "off"], default="auto",
                   help="also run libcosim on the same SSPs (auto: when libcosimpy is installed)")
    p.set_defaults(func=cmd_master_bench)


__all__ = ["add_algorithm_flags", "add_master_commands", "algorithm_options"]
