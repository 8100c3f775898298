"""Command line interface: ``trailarm build | simulate | info | demo | report`` (also ``python -m trailarm``)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from trailarm.study.paths import BUILD, OUT


def _parse_params(items: list[str]) -> dict[str, str]:
    params: dict[str, str] = {}
    for item in items or []:
        if "=" not in item:
            raise SystemExit(f"--param {item!r}: expected component.variable=value, e.g. controller.mode=passive")
        key, value = item.split("=", 1)
        if "." not in key:
            raise SystemExit(f"--param {item!r}: the name must be component.variable, e.g. plant.tau_max=5000")
        params[key.strip()] = value.strip()
    return params


def cmd_build(args: argparse.Namespace) -> int:
    from trailarm.study.project import build_all

    build_all(BUILD, fmus_only=args.fmus_only, names=args.only)
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import ProgressBar, Recorder
    from trailarm.cosim.ssp import load_system

    system = load_system(args.system)
    recorder = Recorder(args.record or None, decimation=args.decimation,
                        path=args.output if args.output else None)
    observers = [recorder]
    if not args.quiet:
        observers.append(ProgressBar())
    with Master(system, algorithm=args.algorithm, step_size=args.step, params=_parse_params(args.param),
                observers=observers) as master:
        results = master.run(args.stop_time)
    if args.output:  # the Recorder streamed the CSV and wrote its JSON sidecar
        print(f"wrote {args.output} and {args.output}.json")
    meta = results.meta
    print(f"{results.status}: {len(results.time)} samples to t = {results.time[-1]:.6g} s, "
          f"step {meta.get('step_size')} s, {meta.get('algorithm')}, wall {meta.get('wall_time', float('nan')):.3f} s, "
          f"real-time factor {meta.get('real_time_factor', float('nan')):.1f}")
    if results.status != "completed":
        print(f"error: {results.error}", file=sys.stderr)
        return 1
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from trailarm.cosim.ssp import load_system

    print(load_system(args.system).describe())
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from trailarm.study.report import demo

    return demo(out_dir=Path(args.out))


def cmd_report(args: argparse.Namespace) -> int:
    from trailarm.study.report import report

    return report(out_dir=Path(args.out), cases=args.case, actuators=args.actuator, plots=not args.no_plots,
                  heldout=False if args.no_heldout else None)


def build_parser() -> argparse.ArgumentParser:
    import trailarm

    parser = argparse.ArgumentParser(prog="trailarm", description=__doc__)
    parser.add_argument("--version", action="version",
                        version=f"trailarm {trailarm.__version__} (revision {trailarm.revision()})")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build and validate the FMUs (build/fmus) and SSP packages (build/ssp)")
    p.add_argument("--fmus-only", action="store_true", help="build the FMUs only")
    p.add_argument("--only", nargs="*", help="build only these FMUs (QuarterCar, AlqController, Vehicle)")
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("simulate", help="run an SSP 1.0 system of FMU 2.0 CS units with the fixed-step master")
    p.add_argument("system", help="SYSTEM.ssp archive, unpacked folder or SystemStructure.ssd")
    p.add_argument("--stop-time", type=float, default=None, help="stop time [s] (default: the SSD DefaultExperiment)")
    p.add_argument("--step", type=float, default=None, help="communication step [s] (default: from the SSD, 0.001)")
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], default=None,
                   help="coupling algorithm (default: from the SSD, else gauss-seidel)")
    p.add_argument("--param", action="append", default=[], metavar="COMP.NAME=VALUE",
                   help="override a parameter (repeatable), e.g. --param controller.mode=passive")
    p.add_argument("--output", default=None, help="results CSV (a JSON sidecar OUTPUT.json is written beside it)")
    p.add_argument("--record", nargs="*", default=None, metavar="COMP.VAR",
                   help="variables to record (default: all outputs)")
    p.add_argument("--decimation", type=int, default=1, help="record every N-th step")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("info", help="describe an SSP system: components, connections, parameters, units")
    p.add_argument("system")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("demo", help="the main job on its default case (full vehicle, bump 25 km/h, passive vs ALQ)")
    p.add_argument("--out", default=str(OUT))
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("report", help="all paper road cases, passive vs ALQ, ideal and 5 kN.m actuators")
    p.add_argument("--out", default=str(OUT))
    p.add_argument("--case", nargs="*", default=None, help="subset of cases (bump_25 ramp_25 sine_25 sine_70)")
    p.add_argument("--actuator", nargs="*", default=None, help="subset of actuators (ideal limited_5kNm)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-heldout", action="store_true", help="skip the held-out evaluation (issue 10; it runs with "
                   "the full report: representative subset of studies/sets/heldout.toml, every baseline)")
    p.set_defaults(func=cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f"trailarm {args.command}: error: {exc}", file=sys.stderr)
        return 2


def entry() -> None:
    """Console-script entry: ``main()``, then end the process without interpreter exit handlers.

    pythonfmu 0.7.0's library destructor can corrupt the heap at process exit and abort a finished run
    (docs/performance.md); everything the CLI writes is closed before ``main`` returns.
    """
    rc = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)


if __name__ == "__main__":
    entry()
