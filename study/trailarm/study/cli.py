"""Command line interface: ``trailarm build | simulate | info | demo | report | sweep | margins | reference | compare
| master-bench`` (also ``python -m trailarm``)."""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import traceback
from pathlib import Path
from typing import Any

from trailarm.errors import TrailarmError
from trailarm.study.errors import UsageError
from trailarm.study.paths import BUILD, OUT


def _parse_params(items: list[str]) -> dict[str, object]:
    params: dict[str, object] = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"--param {item!r}: expected component.variable=value, e.g. controller.mode=passive")
        key, value = item.split("=", 1)
        if "." not in key:
            raise UsageError(f"--param {item!r}: the name must be component.variable, e.g. plant.tau_max=5000")
        params[key.strip()] = value.strip()
    return params


def cmd_build(args: argparse.Namespace) -> int:
    from trailarm.study.project import build_all

    build_all(BUILD, fmus_only=args.fmus_only, names=args.only)
    return 0


def _warn(text: str) -> None:
    print(f"warning: {text}", file=sys.stderr)


def cmd_simulate(args: argparse.Namespace) -> int:
    """Load, check and lock the output, run under SIGINT/SIGTERM protection, write CSV + sidecar atomically.

    Nothing is loaded as an FMU before the output was checked; the unpacked package and the FMU extractions are
    removed on every path out (unless --keep-temp). A signal stops the run at a step boundary: the results so far
    are written with sidecar status "interrupted" and the exit code is 128 + signal (130 SIGINT, 143 SIGTERM).
    """
    from trailarm.cosim.master import Master, StopOnSignals
    from trailarm.cosim.recorder import ProgressBar, Recorder
    from trailarm.cosim.ssp import load_system
    from trailarm.cosim.stale import clean as clean_stale
    from trailarm.study.console import say
    from trailarm.study.master_cli import algorithm_options

    params = _parse_params(args.param)
    if args.progress and args.quiet:
        raise UsageError("--progress and --quiet contradict each other; give one of them")
    if args.output is not None and not args.output.strip():
        raise UsageError("--output '' names no file; give a CSV path, e.g. --output out/run.csv, or leave out "
                            "--output to run without writing results")
    clean_stale([Path(args.output).parent] if args.output else [])  # what killed runs left (cosim/stale.py)
    if args.stop_time is not None and not math.isfinite(args.stop_time):
        raise UsageError(f"--stop-time {args.stop_time!r} is not finite; give the stop time in seconds, e.g. 5")
    if args.decimation < 1:
        raise UsageError(f"--decimation {args.decimation}: the decimation must be an integer >= 1 (1 = record every "
                         f"step)")
    system = recorder = None
    with StopOnSignals() as guard:
        try:
            system = load_system(args.system, allow_external=args.allow_external, keep_temp=args.keep_temp)
            recorder = Recorder(args.record or None, decimation=args.decimation,
                                path=args.output if args.output else None)
            observers: list[Any] = [recorder]
            if not args.quiet:
                observers.append(ProgressBar(enabled=True if args.progress else None))
            master = Master(system, algorithm=args.algorithm, step_size=args.step, params=params,
                            observers=observers, keep_temp=args.keep_temp,
                            log=lambda m: print(m, file=sys.stderr) if m.startswith("kept ") else None,
                            algorithm_options=algorithm_options(args))
            try:
                recorder.on_prepare(master)  # check and lock the output now: before any FMU is loaded
            except KeyError as exc:  # a --record name the system does not have (the message names it and the fix)
                raise UsageError(f"--record: {exc.args[0]}") from None
            for loop in master.algebraic_loops if master.algorithm != "iterative" else ():
                _warn(f"algebraic loop {' -> '.join([*loop, loop[0]])}: it is iterated at initialization and sees "
                      f"one step of delay while stepping")
            guard.attach(master)
            with master:
                results = master.run(args.stop_time)
            guard.attach(None)
        finally:
            if recorder is not None:
                recorder.abort()  # no-op after a successful commit
            if system is not None:
                if args.keep_temp and system.workdir is not None:
                    print(f"kept the unpacked package in {system.workdir}", file=sys.stderr)
                system.close(keep_temp=args.keep_temp)
    # the results are written: from here on a console failure (stdout closed or full) is a warning, never the exit
    # code (study/console.py)
    if args.output:  # the Recorder streamed the CSV and renamed it and its JSON sidecar into place
        say(f"wrote {args.output} and {args.output}.json (status {results.status})")
    meta = results.meta
    for text in meta.get("warnings") or []:
        say(f"warning: {text}", err=True)
    rtf = meta.get("real_time_factor")
    say(f"{results.status}: {len(results.time)} samples to t = {results.time[-1]:.6g} s, "
        f"step {meta.get('step_size')} s, {meta.get('algorithm')}, wall {meta.get('wall_time', float('nan')):.3f} s, "
        f"real-time factor {rtf if rtf is not None else float('nan'):.1f} (simulated time / stepping wall time)")
    if guard.signum is not None and results.status != "completed":
        say(f"interrupted by {signal.Signals(guard.signum).name} at t = {results.time[-1]:.6g} s: the results "
            f"up to there were kept (status {results.status!r})", err=True)
        return int(guard.exit_code if guard.exit_code is not None else 128 + guard.signum)
    if guard.signum is not None:  # after the last step: the result is complete, the signal changed nothing
        say(f"note: {signal.Signals(guard.signum).name} arrived after the last step; the results are complete",
            err=True)
    if results.status != "completed":
        say(f"trailarm simulate: error: {results.error}", err=True)
        return 1
    return 0


def cmd_clean(args: argparse.Namespace) -> int:
    """Remove what killed runs left: temp folders of dead processes, their partial files and unheld locks."""
    from trailarm.cosim.stale import clean
    from trailarm.study.sweep_runner import cache_dir

    removed = clean(args.folder, temp_folders=[cache_dir(create=False)])
    for path in removed:
        print(f"removed {path}")
    print(f"{len(removed)} leftover(s) of dead runs removed" if removed else "nothing to clean")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from trailarm.cosim.master import Master
    from trailarm.cosim.ssp import load_system

    system = load_system(args.system, allow_external=args.allow_external)
    try:
        master = Master(system, params=_parse_params(args.param), log=lambda m: None)  # overrides only, no FMU load
        print(system.describe(master.parameters, master.parameter_origins))
    finally:
        system.close()
    return 0


def _check_out_dir(path: Path) -> Path:
    """A results folder that exists (or can be created) and is writable: checked before minutes of simulation."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {path}: cannot create the folder: {exc.strerror or exc}; choose a folder you can "
                         f"write to") from None
    if not path.is_dir():
        raise UsageError(f"--out {path} is not a folder; give a folder for the report files, e.g. out")
    probe = path / f".trailarm-write-test-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"--out {path} is not writable: {exc.strerror or exc}; choose a folder you can write to") \
            from None
    return path


def cmd_demo(args: argparse.Namespace) -> int:
    from trailarm.study.report import demo

    return demo(out_dir=_check_out_dir(Path(args.out)))


def cmd_report(args: argparse.Namespace) -> int:
    from trailarm.study.report import report

    return report(out_dir=_check_out_dir(Path(args.out)), cases=args.case, actuators=args.actuator,
                  plots=not args.no_plots, params=_parse_params(args.param) if args.param else None,
                  heldout=False if args.no_heldout else None,
                  swap=False if args.no_swap else None)


def _add_package_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-external", action="store_true",
                   help="allow the SSP to reference files outside its package (FMUs, .ssv); off: refused")


def cmd_sweep(args: argparse.Namespace) -> int:
    from trailarm.study.sweep import sweep_main

    return sweep_main(args.spec, args.out, args.workers, args.scheduler, args.force, args.plot, args.quiet,
                      max_runs=args.max_runs)


def build_parser() -> argparse.ArgumentParser:
    from trailarm.version import __version__, revision

    parser = argparse.ArgumentParser(prog="trailarm", description=__doc__)
    parser.add_argument("--version", action="version", version=f"trailarm {__version__} (revision {revision()})")
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error (exit code 3), print the full traceback")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build and validate the FMUs (build/fmus) and SSP packages (build/ssp)")
    p.add_argument("--fmus-only", action="store_true", help="build the FMUs only")
    p.add_argument("--only", nargs="*", help="build only these FMUs (QuarterCar, AlqController, Vehicle)")
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("simulate", help="run an SSP 1.0 system of FMU 2.0 CS units with the fixed-step master")
    p.add_argument("system", help="SYSTEM.ssp archive, unpacked folder or SystemStructure.ssd")
    p.add_argument("--stop-time", type=float, default=None, help="stop time [s] (default: the SSD DefaultExperiment)")
    p.add_argument("--step", type=float, default=None, help="communication step [s] (default: from the SSD, 0.001)")
    from trailarm.study.master_cli import add_algorithm_flags, add_master_commands  # issue 20

    add_algorithm_flags(p)
    p.add_argument("--param", action="append", default=[], metavar="COMP.NAME=VALUE",
                   help="override a parameter (repeatable), e.g. --param controller.mode=passive")
    p.add_argument("--output", default=None, help="results CSV (a JSON sidecar OUTPUT.json is written beside it)")
    p.add_argument("--record", nargs="*", default=None, metavar="COMP.VAR",
                   help="variables to record (default: all outputs)")
    p.add_argument("--decimation", type=int, default=1, help="record every N-th step")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--progress", action="store_true",
                   help="always show the progress bar (default: on a terminal, for runs longer than ~2 s)")
    _add_package_flags(p)
    p.add_argument("--keep-temp", action="store_true",
                   help="keep the unpacked package and the FMU extractions (debugging; their folders are printed)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("info", help="describe an SSP system: components, FMUs, connections, every parameter "
                                    "(value, unit, origin)")
    p.add_argument("system")
    p.add_argument("--param", action="append", default=[], metavar="COMP.NAME=VALUE",
                   help="show the effect of an override (repeatable)")
    _add_package_flags(p)
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("demo", help="the main job on its default case (full vehicle, bump 25 km/h, passive vs ALQ)")
    p.add_argument("--out", default=str(OUT))
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("report", help="all paper road cases, passive vs ALQ, ideal, 5 kN.m and nominal real "
                       "(5 kN.m, lag 15 ms, 200 kN.m/s, 1 ms delay) actuators")
    p.add_argument("--out", default=str(OUT))
    p.add_argument("--case", nargs="*", default=None, help="subset of cases (bump_25 ramp_25 sine_25 sine_70)")
    p.add_argument("--actuator", nargs="*", default=None,
                   help="subset of actuators (ideal limited_5kNm nominal_real)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--param", action="append", default=[], metavar="COMP.NAME=VALUE",
                   help="override a parameter in every run (repeatable), e.g. --param vehicle.road_h=0.05")
    p.add_argument("--no-swap", action="store_true", help="skip the swap (issue 14: the same cases on the Exudyn "
                   "plant, out/swap.json; it runs with the full report when exudyn is installed)")
    p.add_argument("--no-heldout", action="store_true", help="skip the held-out evaluation (issue 10; it runs with "
                   "the full report: representative subset of studies/sets/heldout.toml, every baseline)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("clean", help="remove what killed runs left: temporary folders in $TMPDIR, partial files "
                       "and unheld locks beside outputs (only those of dead processes)")
    p.add_argument("folder", nargs="*", help="output folders to clean too (partial files and locks)")
    p.set_defaults(func=cmd_clean)

    p = sub.add_parser("sweep", help="a parameter study or Monte Carlo from a TOML spec, on Dask (docs/sweeps.md)")
    p.add_argument("spec", nargs="?", help="SPEC.toml (see studies/)")
    p.add_argument("--out", default=None, help="results folder (results.parquet/.csv, runs/, sweep.json)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: the CPU count)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing Dask cluster, tcp://host:8786")
    p.add_argument("--force", action="store_true", help="run again the runs that are already finished")
    p.add_argument("--plot", default=None, metavar="DIR", help="plot the results in DIR (no runs)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--max-runs", type=int, default=100_000, metavar="N",
                   help="refuse a study of more than N runs before expanding it (default 100000)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("margins", help="stability margins of each ALQ channel of an SSP (loop at the torque input)")
    p.add_argument("ssp", help="build/ssp/*.ssp, or 'defaults' (the controller FMU's own defaults)")
    p.add_argument("--plot", default=None, metavar="DIR", help="write a Bode/Nyquist PNG per channel into DIR")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the rows as JSON")
    p.add_argument("--nominal-only", action="store_true", help="the nominal plant only (no held-out variations)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="override a controller parameter of every channel (e.g. lq_weight=0.3); repeatable")
    p.add_argument("--vehicle", action="store_true",
                   help="also the whole linearised vehicle (vehicle SSPs; ~10 s per linearisation)")
    p.set_defaults(func=lambda a: __import__("trailarm.study.margins", fromlist=["main"]).main(
        a.ssp, a.plot, a.json, not a.nominal_only, dict(x.split("=", 1) for x in a.param if "=" in x), a.vehicle))

    add_master_commands(sub, _parse_params)  # reference, compare, master-bench (issue 20)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; a user error is one line ``trailarm CMD: error: ...`` and exit code 2, never a traceback.

    Exit codes: 0 done, 1 the simulation stopped on an FMU failure, 2 a user error (a
    :class:`trailarm.errors.TrailarmError`: bad input, unwritable output, refused package, a named failure), 130/143
    interrupted by SIGINT/SIGTERM, 3 anything else: an internal error (a bug; the one-line message says so, and
    ``trailarm --debug CMD`` or ``TRAILARM_DEBUG=1`` prints the traceback).
    """
    from trailarm.cosim.master import Interrupted

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except Interrupted as exc:
        print(f"trailarm {args.command}: {exc}; nothing was written", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"trailarm {args.command}: interrupted", file=sys.stderr)
        return 130
    except TrailarmError as exc:
        text = exc.args[0] if isinstance(exc, KeyError) and exc.args else (
            f"{exc.filename}: {exc.strerror}" if isinstance(exc, OSError) and exc.strerror and exc.filename else exc)
        print(f"trailarm {args.command}: error: {text}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug, not a user error: still one clear line
        if args.debug or os.environ.get("TRAILARM_DEBUG"):
            traceback.print_exc()
        print(f"trailarm {args.command}: internal error: {type(exc).__name__}: {one_line(str(exc))} (a bug: please "
              f"report it; run `trailarm --debug {args.command} ...` for the traceback)", file=sys.stderr)
        return 3


def one_line(text: str) -> str:
    """``text`` on one line (a multi-line message keeps its first line and says how many more it had)."""
    lines = text.strip().splitlines() or [""]
    return lines[0] if len(lines) == 1 else f"{lines[0]} (+{len(lines) - 1} more lines)"


def entry() -> None:
    """Console-script entry: ``main()``, then end the process without interpreter exit handlers.

    pythonfmu 0.7.0's library destructor can corrupt the heap at process exit and abort a finished run
    (docs/performance.md); everything the CLI writes is closed before ``main`` returns.
    """
    from trailarm.study.console import flush_all

    rc = main()
    flush_all()  # a closed or full console never turns the exit code into a traceback (study/console.py)
    os._exit(rc)


if __name__ == "__main__":
    entry()
