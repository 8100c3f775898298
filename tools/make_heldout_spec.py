"""Write ``studies/heldout.toml``: the FULL held-out set (studies/sets/heldout.toml) as a ``trailarm sweep`` spec.

Two ``[[case]]`` axes (docs/sweeps.md): ``scenario`` (each held-out scenario: its road and realism parameters, its
stop time, ``algorithm = "jacobi"`` for Jacobi-coupling scenarios) crossed with ``baseline`` (each baseline with
each actuator, as study/evaluation.py ``jobs_for`` runs them: the zero-torque baselines once). Every run's overrides
equal ``study.evaluation.ssp_parameters(scenario, baseline, actuator)`` (checked here before writing), so the sweep
runs exactly the evaluation's SSP jobs.

    .venv/bin/python tools/make_heldout_spec.py [--out studies/heldout.toml]
    # a small validation study: two scenarios, two baseline cases, 1.5 s each
    .venv/bin/python tools/make_heldout_spec.py --only jacobi_bump_h040_v50 lag_030_bump_h040_v50 \
        --baselines passive alq_anchored/limited_5kNm --stop-time 1.5 --out out/heldout_check.toml
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from trailarm.study import evaluation as ev  # noqa: E402


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"{v!r} cannot be written to TOML")
        return repr(v)  # shortest round-trip text: the same bits back
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"cannot write {type(v).__name__} {v!r}")


def _table(params: dict) -> str:
    return "{ " + ", ".join(f'"{k}" = {_value(v)}' for k, v in params.items()) + " }"


def baseline_cases(actuators, only=None) -> list[tuple[str, str, str]]:
    """(case name, baseline, actuator), in ``jobs_for`` order (``only``: these case names)."""
    out = []
    for b in ev.BASELINES:
        for a in ((actuators[0],) if b in ("passive", "passive_damped") else actuators):
            out.append((b if b in ("passive", "passive_damped") else f"{b}/{a}", b, a))
    if only:
        unknown = sorted(set(only) - {c[0] for c in out})
        if unknown:
            raise SystemExit(f"unknown baseline case(s) {unknown}; known: {', '.join(c[0] for c in out)}")
        out = [c for c in out if c[0] in only]
    return out


def spec_text(sset: ev.ScenarioSet, scenarios, system: str, baselines=None) -> str:
    lines = [
        "# The FULL held-out set of issue 10 as a `trailarm sweep` study (docs/evaluation.md, docs/sweeps.md).",
        f"# Generated from {sset.path.relative_to(REPO)} by tools/make_heldout_spec.py -- do not edit; regenerate.",
        f"# {len(scenarios)} scenarios x {len(baseline_cases(sset.actuators, baselines))} baseline/actuator cases "
        f"= {len(scenarios) * len(baseline_cases(sset.actuators, baselines))} runs.",
        "# An actuator's realism parameters (study.cases.ACTUATOR_REALISM, e.g. nominal_real) win over a scenario's of",
        "# the same name: such runs repeat the scenario's road with that actuator (the evaluation leaves them out).",
        f'description = "held-out set {sset.name}: every scenario with every baseline (evidence only, never tuning)"',
        f'system = "{system}"',
        "stop_time = 6.0  # each scenario case sets its own",
        "timeout = 900.0",
        "",
    ]
    for s in scenarios:
        lines += ["[[case]]", 'axis = "scenario"', f"name = {_value(s.name)}", f"stop_time = {_value(s.stop_time)}"]
        if s.coupling == "jacobi":
            lines.append('algorithm = "jacobi"')
        lines += [f"params = {_table(ev.scenario_parameters(s))}", ""]
    for name, b, a in baseline_cases(sset.actuators, baselines):
        lines += ["[[case]]", 'axis = "baseline"', f"name = {_value(name)}",
                  f"params = {_table(ev.baseline_parameters(b, a))}", ""]
    return "\n".join(lines)


def check(text: str, sset: ev.ScenarioSet, scenarios, baselines=None) -> None:
    """The written spec reads back to exactly the evaluation's SSP jobs (overrides, stop times, algorithms)."""
    import tomllib

    from trailarm.study.sweep_spec import parse_spec

    spec = parse_spec(tomllib.loads(text), None, REPO / "studies")
    by = {c.name: c for c in spec.cases["scenario"]}
    for s in scenarios:
        c = by[s.name]
        assert c.stop_time == s.stop_time and c.algorithm == ("jacobi" if s.coupling == "jacobi" else None), s.name
        for bname, b, a in baseline_cases(sset.actuators, baselines):
            bc = next(x for x in spec.cases["baseline"] if x.name == bname)
            merged = {**c.params, **bc.params}
            want = ev.ssp_parameters(s, b, a)
            assert merged == want and all(type(merged[k]) is type(want[k]) for k in want), (s.name, bname)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(REPO / "studies" / "heldout.toml"))
    ap.add_argument("--only", nargs="*", help="only these scenarios (a small validation study)")
    ap.add_argument("--baselines", nargs="*", help="only these baseline cases, e.g. passive alq/ideal")
    ap.add_argument("--stop-time", type=float, help="validation only: this stop time for every scenario [s]")
    args = ap.parse_args(argv)
    sset = ev.load_set(ev.HELDOUT_SET)
    try:
        scenarios = sset.subset(args.only) if args.only else list(sset.scenarios)
    except KeyError as exc:
        raise SystemExit(str(exc)) from None
    if args.stop_time is not None:
        if not (math.isfinite(args.stop_time) and args.stop_time > 0):
            raise SystemExit(f"--stop-time must be > 0 s (got {args.stop_time!r})")
        from dataclasses import replace

        scenarios = [replace(s, stop_time=args.stop_time) for s in scenarios]
    out = Path(args.out).resolve()
    # the all-native twin of vehicle.ssp (issue 19: no Python FMU, same results; TRAILARM_PYTHON_FMUS=1: vehicle.ssp)
    system = (Path("../build/ssp/vehicle_all_native.ssp") if out.parent == REPO / "studies"
              else ev.VEHICLE_SSP.with_name("vehicle_all_native.ssp"))
    text = spec_text(sset, scenarios, str(system), args.baselines)
    check(text, sset, scenarios, args.baselines)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".partial")
    tmp.write_text(text)
    tmp.replace(out)
    print(f"wrote {out}: {len(scenarios)} scenarios x {len(baseline_cases(sset.actuators, args.baselines))} "
          f"baseline cases")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
