"""Write the evaluation scenario sets studies/sets/tuning.toml and studies/sets/heldout.toml (issue 10).

The TOML files in the repository are the definition (docs/evaluation.md); this script only documents how they were
laid out and rewrites them identically.  Run: ``.venv/bin/python tools/make_eval_sets.py``.

Design rules: the tuning set is small (every tuning run costs CPU) and uses its own values -- bump/pothole heights
and speeds, ISO 8608 seeds 100-199, sensor/actuator levels -- that never occur in the held-out set, so no held-out
configuration can be tuned on (tests/test_evaluation_sets.py).  The held-out set covers the issue's list; each
scenario runs with the 5 kN.m and the ideal actuator.
"""

from __future__ import annotations

from pathlib import Path

SETS = Path(__file__).resolve().parent.parent / "studies" / "sets"


def _fmt(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _table(d: dict) -> str:
    return "{ " + ", ".join(f"{k} = {_fmt(v)}" for k, v in d.items()) + " }"


def bump(h, v):
    return {"kind": "bump", "h": h, "speed_kmh": v}


def ramp(h, v):
    return {"kind": "ramp", "h": h, "speed_kmh": v}


def sine(h, v):
    return {"kind": "sine", "h": h, "speed_kmh": v}


def iso(cls, v, seed):
    return {"kind": "iso8608", "road_class": cls, "speed_kmh": v, "seed": seed}


def scenario(name, group, road, stop_time, realism=None, coupling=None):
    s = {"name": name, "group": group, "road": road, "stop_time": stop_time}
    if realism:
        s["realism"] = realism
    if coupling:
        s["coupling"] = coupling
    return s


def tuning() -> list[dict]:
    out = [
        scenario("paper_bump_25", "paper", bump(0.04, 25.0), 8.0),
        scenario("paper_ramp_25", "paper", ramp(0.04, 25.0), 9.0),
        scenario("paper_sine_25", "paper", sine(0.04, 25.0), 12.0),
        scenario("paper_sine_70", "paper", sine(0.04, 70.0), 12.0),
        scenario("bump_h030_v40", "bump", bump(0.03, 40.0), 6.0),
        scenario("bump_h050_v60", "bump", bump(0.05, 60.0), 6.0),
        scenario("pothole_h030_v35", "pothole", bump(-0.03, 35.0), 6.0),
        scenario("iso_C_v30_s100", "iso8608", iso("C", 30.0, 100), 6.0),
        scenario("iso_D_v40_s101", "iso8608", iso("D", 40.0, 101), 6.0),
        scenario("iso_B_v60_s102", "iso8608", iso("B", 60.0, 102), 6.0),
        scenario("bias_p010_iso_C_v30_s103", "sensor", iso("C", 30.0, 103), 6.0, {"acc_bias": 0.1}),
        scenario("lag_010_bump_h030_v40", "actuator", bump(0.03, 40.0), 6.0, {"actuator_lag": 0.010}),
        scenario("payload_p10_iso_C_v30_s104", "plant", iso("C", 30.0, 104), 6.0,
                 {"payload_mass": 1356.0, "payload_x": 0.25}),
    ]
    # issue 18: actuator dynamics to tune on (values disjoint from the held-out 5/15/30 ms lags, 50/200 kN.m/s
    # rates and 1/5 ms delays; tuning roads and seeds)
    b, d = bump(0.03, 40.0), iso("D", 40.0, 101)
    out += [
        scenario("lag_008_iso_D_v40_s101", "actuator", d, 6.0, {"actuator_lag": 0.008}),
        scenario("lag_020_bump_h030_v40", "actuator", b, 6.0, {"actuator_lag": 0.020}),
        scenario("lag_040_iso_D_v40_s101", "actuator", d, 6.0, {"actuator_lag": 0.040}),
        scenario("rate_100k_bump_h030_v40", "actuator", b, 6.0, {"actuator_rate_max": 100000.0}),
        scenario("rate_300k_iso_D_v40_s101", "actuator", d, 6.0, {"actuator_rate_max": 300000.0}),
        scenario("delay_002_bump_h030_v40", "actuator", b, 6.0, {"actuator_delay": 0.002}),
        scenario("delay_003_iso_D_v40_s101", "actuator", d, 6.0, {"actuator_delay": 0.003}),
        scenario("real_012_150k_002_bump_h030_v40", "actuator", b, 6.0,
                 {"actuator_lag": 0.012, "actuator_rate_max": 150000.0, "actuator_delay": 0.002}),
    ]
    return out


#: plant variations of the held-out set (issue: payload +-25 % of the hull mass with a shifted CG, precharge
#: +-20 %, damping x0.5-x4, tyre stiffness +-20 %); hull mass M_s = 13 560 kg
PLANT = {
    "payload_p25": {"payload_mass": 3390.0, "payload_x": 0.5},
    "payload_m25": {"payload_mass": -3390.0, "payload_x": -0.5},  # a lighter hull (mass removed behind the CG)
    "precharge_p20": {"gas_precharge_scale": 1.2},
    "precharge_m20": {"gas_precharge_scale": 0.8},
    "damping_x05": {"damping_scale": 0.5},
    "damping_x2": {"damping_scale": 2.0},
    "damping_x4": {"damping_scale": 4.0},
    "tyre_p20": {"tyre_stiffness_scale": 1.2},
    "tyre_m20": {"tyre_stiffness_scale": 0.8},
}
SENSOR = {
    "bias_p050": {"acc_bias": 0.5},
    "bias_m050": {"acc_bias": -0.5},
    "bias_p020": {"acc_bias": 0.2},
    "noise_002": {"acc_noise_rms": 0.02, "sensor_seed": 1},
    "noise_005": {"acc_noise_rms": 0.05, "sensor_seed": 2},
    "quant_1mrad": {"angle_resolution": 0.001},
    "grade_p010": {"road_grade": 0.1},
    "grade_m010": {"road_grade": -0.1},
}
ACTUATOR = {
    "lag_005": {"actuator_lag": 0.005},
    "lag_015": {"actuator_lag": 0.015},
    "lag_030": {"actuator_lag": 0.030},
    "rate_50k": {"actuator_rate_max": 5.0e4},
    "rate_200k": {"actuator_rate_max": 2.0e5},
    "delay_1ms": {"actuator_delay": 0.001},
    "delay_5ms": {"actuator_delay": 0.005},
}


def heldout() -> list[dict]:
    out = []
    for h in (0.02, 0.04, 0.06, 0.08):
        for v in (15.0, 30.0, 50.0, 70.0):
            out.append(scenario(f"bump_h{int(h * 1000):03d}_v{int(v)}", "bump", bump(h, v), 6.0))
    for h in (0.02, 0.05, 0.08):
        for v in (20.0, 50.0):
            out.append(scenario(f"pothole_h{int(h * 1000):03d}_v{int(v)}", "pothole", bump(-h, v), 6.0))
    for h in (0.04, 0.08):
        for v in (15.0, 50.0):
            out.append(scenario(f"ramp_up_h{int(h * 1000):03d}_v{int(v)}", "ramp", ramp(h, v), 8.0))
            out.append(scenario(f"ramp_down_h{int(h * 1000):03d}_v{int(v)}", "ramp", ramp(-h, v), 8.0))
    for cls, speeds in (("B", (45.0, 70.0)), ("C", (20.0, 45.0, 70.0)), ("D", (20.0, 45.0)), ("E", (20.0,))):
        for v in speeds:
            for seed in (0, 1, 2):
                out.append(scenario(f"iso_{cls}_v{int(v)}_s{seed}", "iso8608", iso(cls, v, seed), 6.0))
    for h in (0.02, 0.06):
        for v in (15.0, 40.0, 55.0):
            out.append(scenario(f"sine_h{int(h * 1000):03d}_v{int(v)}", "sine", sine(h, v), 10.0))
    for tag, rl in PLANT.items():
        out.append(scenario(f"{tag}_bump_h040_v40", "plant", bump(0.04, 40.0), 6.0, rl))
        out.append(scenario(f"{tag}_iso_C_v45_s5", "plant", iso("C", 45.0, 5), 6.0, rl))
    for tag, rl in SENSOR.items():
        out.append(scenario(f"{tag}_iso_C_v45_s6", "sensor", iso("C", 45.0, 6), 6.0, rl))
        out.append(scenario(f"{tag}_bump_h040_v50", "sensor", bump(0.04, 50.0), 6.0, rl))
    for tag, rl in ACTUATOR.items():
        out.append(scenario(f"{tag}_bump_h040_v50", "actuator", bump(0.04, 50.0), 6.0, rl))
        out.append(scenario(f"{tag}_iso_D_v45_s7", "actuator", iso("D", 45.0, 7), 6.0, rl))
    for road_name, road in (("bump_h040_v50", bump(0.04, 50.0)), ("iso_D_v45_s7", iso("D", 45.0, 7)),
                            ("bump_h060_v30", bump(0.06, 30.0))):
        out.append(scenario(f"jacobi_{road_name}", "coupling", road, 6.0, coupling="jacobi"))
    return out


REPRESENTATIVE = [
    "bump_h040_v50", "bump_h080_v30", "pothole_h050_v50", "ramp_down_h080_v15", "iso_C_v45_s0", "iso_D_v20_s0",
    "sine_h020_v40", "payload_p25_iso_C_v45_s5", "damping_x4_bump_h040_v40", "bias_p050_iso_C_v45_s6",
    "lag_030_bump_h040_v50", "jacobi_bump_h040_v50",
]


def write(path: Path, name: str, description: str, scenarios: list[dict], representative=None,
          actuators=("limited_5kNm", "ideal")) -> None:
    lines = [f"# {name} scenario set (issue 10) -- the definition; docs/evaluation.md. Written by "
             "tools/make_eval_sets.py.", "",
             f'name = "{name}"', f'description = "{description}"',
             'actuators = [' + ", ".join(f'"{a}"' for a in actuators) + ']',
             'road_mode = "space"  # bump/ramp/sine: the fixed spatial profiles of eqs. 11-13 (as the report)']
    if representative:
        lines.append("# the representative subset that `trailarm report` runs (10-minute budget)")
        lines.append("representative = [" + ", ".join(f'"{r}"' for r in representative) + "]")
    for s in scenarios:
        lines += ["", "[[scenario]]"]
        for k, v in s.items():
            lines.append(f"{k} = {_table(v) if isinstance(v, dict) else _fmt(v)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    write(SETS / "tuning.toml", "tuning", "the only scenarios any tuning may use (controller, skyhook gain, passive "
          "damping)", tuning())
    # the held-out set also runs the nominal real actuator (issue 18: 5 kN.m, lag 15 ms, 200 kN.m/s, 1 ms delay)
    write(SETS / "heldout.toml", "heldout", "scenarios kept out of every tuning run; evidence only", heldout(),
          REPRESENTATIVE, actuators=("limited_5kNm", "ideal", "nominal_real"))


if __name__ == "__main__":
    main()
