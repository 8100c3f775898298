"""The shipped channel settings, their analysis over strut speeds and plant variations, the table, plots, CLI."""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.study.margins.analysis import freq_response, loop_margins, vehicle_margins
from trailarm.study.margins.lti import (
    PLANT_VARIATIONS,
    STRUT_SPEEDS,
    TARGETS,
    MarginsError,
    actuator_lti,
    channel_lti,
    open_loop,
    plant_lti,
)


# ------------------------------------------------------------------------------------------ settings
@dataclass(frozen=True)
class ChannelSetting:
    """A shipped channel parameter set and the corner quarter car it runs on."""

    name: str
    params: Any  # AlqParams
    plant: Any  # QuarterCarParams
    acc_note: str


def _vary(qc, variation: dict[str, float]):
    from trailarm.plant.quarter_car import vary_quarter_car
    from trailarm.plant.realism import Realism

    v: dict[str, Any] = dict(variation)
    frac = v.pop("payload_frac", 0.0)
    if frac:
        v["payload_mass"] = frac * qc.M_q
    return vary_quarter_car(qc, Realism(**v)) if v else qc


#: controller component of an SSP -> (label, which corner quarter car); FR/MR are the mirror images of FL/ML
_CHANNELS = {"controller": ("quarter car", "quarter_car"), "ctrl_FL": ("vehicle front", "front"),
             "ctrl_ML": ("vehicle middle", "mid")}


def _corner(which: str):
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.vehicle_params import VehicleParams, static_wheel_loads
    from trailarm.study.project import corner_quarter_car

    if which == "quarter_car":
        return QuarterCarParams()
    front, mid, _ = static_wheel_loads(VehicleParams())
    return corner_quarter_car(front if which == "front" else mid)


def _ssp_values(path: Path) -> dict[str, dict[str, Any]]:
    """Controller component -> its bound parameter values, read by the master's SSP reader (no FMU opened)."""
    from trailarm.cosim.ssp import load_system

    if not path.is_file():
        raise MarginsError(f"margins: {path} is not a file; build the SSP packages with `trailarm build` "
                           "(build/ssp/vehicle.ssp, quarter_car.ssp, vehicle_native.ssp)")
    if not zipfile.is_zipfile(path):
        raise MarginsError(f"margins: {path} is not an SSP archive (zip); pass a build/ssp/*.ssp file")
    try:
        loaded = load_system(path, validate=False)
    except Exception as exc:  # the reader's own error names the problem
        raise MarginsError(f"margins: {path}: cannot read the SSP ({exc})") from exc
    try:
        return {name: {p: pv.value for b in comp.bindings for p, pv in b.values.items()}
                for name, comp in loaded.components.items() if name in _CHANNELS}
    finally:
        loaded.close()


def channel_settings(ssp: Path | str) -> list[ChannelSetting]:
    """The channel settings an SSP package ships (its controller parameter bindings, with the build's computed θ0)
    and their corners; ``"defaults"``: the AlqController(Native) FMU's own defaults on the default quarter car."""
    from trailarm.controller.params import AlqParams
    from trailarm.study.inprocess import alq_params

    if str(ssp) == "defaults":
        return [ChannelSetting("FMU defaults", AlqParams(), _corner("quarter_car"), "body acceleration")]
    found = _ssp_values(Path(ssp))
    if not found:
        raise MarginsError(f"margins: {ssp} has no ALQ controller component ({', '.join(_CHANNELS)}); pass a "
                           "build/ssp/*.ssp file made by `trailarm build`")
    out = []
    for comp, values in found.items():
        label, which = _CHANNELS[comp]
        try:
            params = alq_params(values)
        except (TypeError, ValueError) as exc:
            raise MarginsError(f"margins: {ssp}:{comp}: invalid controller parameters ({exc})") from exc
        out.append(ChannelSetting(label, params, _corner(which), "body acceleration"))
    return sorted(out, key=lambda s: s.name)


def shipped_settings() -> list[ChannelSetting]:
    """Every channel setting the project ships, from the SSP sources and the build's computed θ0 (no build
    needed): quarter car, vehicle front and middle (also those of vehicle_native.ssp) and the FMU defaults."""
    from trailarm.study.inprocess import alq_params, quarter_car_values, vehicle_channel_values

    return [ChannelSetting("quarter car", alq_params(quarter_car_values()[1]), _corner("quarter_car"),
                           "body acceleration"),
            ChannelSetting("vehicle front", alq_params(vehicle_channel_values("FL")), _corner("front"),
                           "driver acceleration ~ corner body acceleration"),
            ChannelSetting("vehicle middle", alq_params(vehicle_channel_values("ML")), _corner("mid"),
                           "mid-hull acceleration ~ corner body acceleration")] + channel_settings("defaults")


def analyse(setting: ChannelSetting, strut_speeds=STRUT_SPEEDS, variations: dict | None = None) -> list[dict]:
    """Margins of ``setting`` on every (strut speed, plant variation) linearisation: one row each."""
    from trailarm.plant.quarter_car import static_equilibrium

    variations = {"nominal": {}} if variations is None else variations
    rows = []
    for vname, var in variations.items():
        qc = _vary(setting.plant, var)
        a_static = static_equilibrium(qc, 0.0)[0]
        ctrl = channel_lti(setting.params, a_static)
        for v in strut_speeds:
            m = loop_margins(ctrl, plant_lti(qc, v))
            rows.append({"channel": setting.name, "variation": vname, "v_hat": v, **m.as_dict(),
                         "misses": m.meets()})
    return rows


def format_table(rows: list[dict]) -> str:
    """Plain-text table of :func:`analyse` rows."""
    head = (f"{'channel':<15} {'plant':<15} {'v_hat':>5} {'GM dB':>6} {'PM deg':>6} {'f_c Hz':>6} {'DM ms':>6} "
            f"{'DM st':>5} {'T_crit ms':>9} {'R_min kN.m/s':>12} {'pole ideal':>17} {'pole 15ms+1':>17}  targets")
    lines = [head, "-" * len(head)]

    def pole(p):
        return f"{p[0]:+7.2f}@{p[1]:5.2f}Hz"

    for r in rows:
        t = "inf" if math.isinf(r["lag_crit_s"]) else f"{1e3 * r['lag_crit_s']:.1f}"
        rm = "<=50" if math.isinf(r["lag_crit_s"]) else ("inf" if math.isinf(r["rate_min"])
                                                         else f"{r['rate_min'] / 1e3:.0f}")
        ok = "met" if not r["misses"] else "MISSED: " + "; ".join(r["misses"])
        lines.append(f"{r['channel']:<15} {r['variation']:<15} {r['v_hat']:5.2f} {r['gain_margin_db']:6.1f} "
                     f"{r['phase_margin_deg']:6.1f} {r['crossover_hz']:6.2f} {1e3 * r['delay_margin_s']:6.1f} "
                     f"{r['delay_margin_steps']:5d} {t:>9} {rm:>12} {pole(r['pole_ideal']):>17} "
                     f"{pole(r['pole_nominal']):>17}  {ok}")
    return "\n".join(lines)


def plot_loops(settings: list[ChannelSetting], out_dir: Path, v_hats=(0.05, 0.15, 0.5)) -> list[Path]:
    """One Bode + Nyquist PNG per channel (ideal actuator, nominal plant, several strut speeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from trailarm.plant.quarter_car import static_equilibrium

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    w = 2 * math.pi * np.logspace(-2, math.log10(499.0), 3000)
    for s in settings:
        ctrl = channel_lti(s.params, static_equilibrium(s.plant, 0.0)[0])
        fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
        for v in v_hats:
            g = freq_response(open_loop(ctrl, plant_lti(s.plant, v), actuator_lti()), w)
            f = w / (2 * math.pi)
            ax[0].semilogx(f, 20 * np.log10(np.abs(g)), label=f"v_hat {v:g} m/s")
            ax[1].semilogx(f, np.degrees(np.unwrap(np.angle(g))))
            ax[2].plot(g.real, g.imag)
        ax[0].axhline(0, color="k", lw=0.5)
        ax[0].set(xlabel="f [Hz]", ylabel="|L| [dB]", title=f"{s.name}: loop at the torque input")
        ax[0].legend()
        ax[1].set(xlabel="f [Hz]", ylabel="arg L [deg]")
        ax[2].plot([-1], [0], "r+", ms=12)
        ax[2].set(xlim=(-3, 1), ylim=(-2, 2), xlabel="Re L", ylabel="Im L", title="Nyquist (zoom at -1)")
        fig.tight_layout()
        p = out_dir / f"margins_{s.name.replace(' ', '_')}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)
    return paths


def with_overrides(settings: list[ChannelSetting], overrides: dict[str, str] | None) -> list[ChannelSetting]:
    """The settings with controller parameters replaced (``name -> value`` text, typed like the AlqParams field).

    ``theta0=hop`` (issue 18) selects the n = 4, m = 2 design model of each setting's own corner
    (``controller.design.hop_model_from_quarter_car``: the exact linearised a/τ, hop mode and zero pair included).
    """
    if not overrides:
        return settings
    from dataclasses import fields

    from trailarm.controller.design import hop_model_from_quarter_car

    out = []
    for s in settings:
        types = {f.name: type(getattr(s.params, f.name)) for f in fields(s.params)}
        kw: dict[str, Any] = {}
        for name, text in overrides.items():
            if name == "theta0":
                if text != "hop":
                    raise MarginsError(f"margins: --param theta0={text!r}: only theta0=hop (the corner's n = 4, "
                                       "m = 2 model) can be given on the command line")
                kw.update(theta0=hop_model_from_quarter_car(s.plant).theta0, n=4, m=2)
                continue
            if name not in types:
                raise MarginsError(f"margins: --param {name}: not a controller parameter (AlqParams field); "
                                   f"e.g. lq_weight, observer_pole, reference_form")
            kind = types[name]
            try:
                kw[name] = text if kind is str else (int(text) if kind is int else float(text))
            except ValueError as exc:
                raise MarginsError(f"margins: --param {name}={text!r}: not a {kind.__name__}") from exc
        try:
            out.append(replace(s, params=replace(s.params, **kw)))
        except (TypeError, ValueError) as exc:
            raise MarginsError(f"margins: --param: invalid controller parameters for {s.name} ({exc})") from exc
    return out


def main(ssp: str, plot_dir: str | None = None, as_json: str | None = None, variations: bool = True,
         overrides: dict[str, str] | None = None, vehicle: bool = False) -> int:
    """``trailarm margins SSP``: the table (+ plots, + JSON); exit 1 when a setting misses a target."""
    settings = with_overrides(channel_settings(ssp), overrides)
    rows = []
    for s in settings:
        rows += analyse(s, variations=PLANT_VARIATIONS if variations else None)
    print(f"loop at the torque input, linearised corner quarter car, 1 ms step; channel = {ssp}"
          + (f" with {overrides}" if overrides else ""))
    print(f"targets: GM >= {TARGETS['gain_margin_db']:g} dB, PM >= {TARGETS['phase_margin_deg']:g} deg, "
          f"DM >= {1e3 * TARGETS['delay_margin_s']:g} ms, stable for lags 0-{1e3 * TARGETS['lag_s']:g} ms")
    print(format_table(rows))
    if vehicle:
        byname = {s.name: s for s in settings}
        if not {"vehicle front", "vehicle middle"} <= set(byname):
            raise MarginsError(f"margins --vehicle: {ssp} has no vehicle front and middle channels (a vehicle SSP)")
        vrows = []
        for corner in ("FL", "ML"):
            for v in STRUT_SPEEDS[::2]:
                m = vehicle_margins(byname["vehicle front"].params, byname["vehicle middle"].params, v, corner)
                vrows.append({"channel": f"vehicle {corner}", "variation": "whole vehicle", "v_hat": v,
                              **m.as_dict(), "misses": m.meets()})
        print("\nwhole linearised vehicle (9 DOF), loop at one corner's torque input with the other three closed; "
              "the lag acts on all four actuators:")
        print(format_table(vrows))
        rows += vrows
    if plot_dir:
        for p in plot_loops(settings, Path(plot_dir)):
            print(f"wrote {p}")
    if as_json:
        Path(as_json).parent.mkdir(parents=True, exist_ok=True)
        Path(as_json).write_text(json.dumps(rows, indent=1, default=str))
        print(f"wrote {as_json}")
    return 1 if any(r["misses"] for r in rows) else 0
