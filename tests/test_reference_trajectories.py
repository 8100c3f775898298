"""Stored reference trajectories: the performance work (docs/performance.md) must not change any result.

``tests/data/reference_trajectories.npz`` holds decimated signals (every 10th 1 ms step) of six runs, generated from
the code *before* it was optimised, with explicit, frozen parameters (no ``.ssv`` tuning values):

* ``qc_open`` / ``veh_open``: the quarter car / the 9-DOF vehicle on the paper's bump (eq. 11, h = 0.04 m, 25 km/h,
  time mode) under prescribed torques -- plant only, independent of the controller code;
* ``qc_alq`` / ``veh_alq``: the same plants in closed loop with ALQ channels built from the explicit
  :data:`FROZEN_ALQ` values, stepped in-process (sample -> compute -> actuate, the Gauss-Seidel order);
* the same closed loops through ``build/ssp/quarter_car.ssp`` and ``build/ssp/vehicle.ssp`` with our master, every
  controller and road parameter overridden with the frozen values (fresh subprocess: fmi-notes §1.3), compared
  with the in-process references: the FMU faces, the SSP and the master add nothing but data transport.

Tolerance: 1e-12 relative to each signal's peak magnitude (``|x - x_ref| <= 1e-12 max|x_ref|``) -- in practice the
optimised code reproduces the bits.

Regenerate (only when a change is *meant* to alter results, e.g. a new controller algorithm or plant model; say why
in the commit)::

    .venv/bin/python tests/test_reference_trajectories.py --regenerate

The closed-loop references depend on the controller code (``controller/``); the open-loop ones only on the plant.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:  # also runnable as a script (--regenerate)
    sys.path.insert(0, str(REPO))

DATA = Path(__file__).resolve().parent / "data" / "reference_trajectories.npz"
REGENERATE = ".venv/bin/python tests/test_reference_trajectories.py --regenerate"
DECIMATION = 10
RTOL = 1e-12
H = 1e-3
QC_STOP = 4.0
VEH_STOP = 3.0
V25 = 6.944444444444445  # 25 km/h
ROAD = {"kind": "bump", "h": 0.04, "mode": "time", "speed": V25}
CORNERS = ("FL", "FR", "ML", "MR")
CHANNEL_ACC = {"FL": "acc_driver", "FR": "acc_driver", "ML": "acc_hull_mid", "MR": "acc_hull_mid"}

#: Every ``AlqParams`` field, frozen at the values the references were generated with (theta0 per case below).
FROZEN_ALQ: dict[str, object] = {
    "dt": 0.001, "mode": "alq", "r_min": 0.25, "r_max": 0.7, "r_init": 0.45, "k_ref": 1.0, "acc_scale": 1.5,
    "lpf_cutoff": 2.0, "hf_cutoff": 20.0, "tau_max": math.inf, "tau0": 0.0, "n": 2, "m": 0, "lq_weight": 0.0001,
    "q1": 5.0, "observer_pole": 30.0, "filter_pole": 60.0, "gamma": 1000.0, "alpha_n": 1.0, "b0_min_frac": 0.2,
    "box_frac": 0.9, "sigma0": 0.0, "sigma_m0": 0.5, "dead_zone": 0.0, "gain_update_steps": 10, "gain_update": "are",
    "gain_bound": math.inf, "stability_margin": 1e-06, "foh": True, "torque_scale": None, "ref_change_tol": 0.0,
}
#: initial plant models (b0, a1, a0): the quarter car's, and the vehicle's front / middle corners'
THETA0 = {
    "quarter_car": (0.0029226441165525517, 7.182116235129779, 123.73765395545448),
    "front": (0.002910818616347975, 7.154115872355238, 123.16211924960577),
    "mid": (0.0029330163961385487, 7.206673319311828, 124.23962134758158),
}
#: AlqParams fields the AlqController FMU does not expose (its defaults must equal the frozen values)
_NOT_FMU = ("dt", "n", "m", "gain_bound")

QC_SIGNALS = ("arm_angle", "acc_body", "body_z", "tyre_force", "strut_pressure", "tau_applied")
VEH_SIGNALS = ("acc_heave", "acc_pitch", "acc_roll", "acc_driver", "acc_hull_mid", "a_FL", "a_FR", "a_ML", "a_MR",
               "defl_RL", "tyre_FL", "tyre_RR", "p_ML", "tau_app_FL", "tau_app_MR")


# ---------------------------------------------------------------------------------------------- the runs
def _road():
    from trailarm.plant.roads import make_road

    return make_road(ROAD["kind"], h=ROAD["h"], mode=ROAD["mode"], speed=ROAD["speed"])


def _channel(theta0: tuple[float, ...]):
    from trailarm.controller.channel import AlqChannel
    from trailarm.controller.params import AlqParams

    return AlqChannel(AlqParams(**{**FROZEN_ALQ, "theta0": tuple(theta0)}))


def _open_torque(t: float, i: int) -> float:
    """Prescribed torque [N m] of channel i (multi-sine, different per corner so that roll is excited)."""
    return (600.0 + 150.0 * i) * math.sin(2.0 * math.pi * (2.0 + 0.7 * i) * t) + 250.0 * math.sin(
        2.0 * math.pi * 9.0 * t + i)


def run_qc(closed_loop: bool) -> dict[str, np.ndarray]:
    """Quarter car on the bump: prescribed torque, or the frozen ALQ channel (measured torque fed back)."""
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import QuarterCar

    qc = QuarterCar(QuarterCarParams(tau_max=math.inf), road=_road())
    ch = _channel(THETA0["quarter_car"]) if closed_loop else None
    if ch is not None:
        ch.reset(qc.arm_angle)
    n_steps = round(QC_STOP / H)
    names = QC_SIGNALS + (("reference",) if closed_loop else ())
    out = {k: np.empty(n_steps + 1) for k in names}

    def sample(i: int) -> None:
        for k in QC_SIGNALS:
            out[k][i] = getattr(qc, k)
        if ch is not None:
            out["reference"][i] = ch.reference

    sample(0)
    for n in range(n_steps):
        t = n * H
        tau = ch.step(qc.arm_angle, qc.acc_body, qc.tau_applied) if ch is not None else _open_torque(t, 0)
        qc.step(t, H, tau)
        sample(n + 1)
    return {k: v[::DECIMATION].copy() for k, v in out.items()}


def run_vehicle(closed_loop: bool) -> dict[str, np.ndarray]:
    """Vehicle on the bump: prescribed torques, or four frozen ALQ channels (front: driver seat acceleration,
    middle: hull above the middle axle; measured torque fed back)."""
    from trailarm.plant.vehicle import Vehicle
    from trailarm.plant.vehicle_params import VehicleParams

    road = _road()
    veh = Vehicle(VehicleParams(tau_max=math.inf), road=road, speed=ROAD["speed"])
    channels = []
    if closed_loop:
        for c in CORNERS:
            ch = _channel(THETA0["front" if c.startswith("F") else "mid"])
            ch.reset(veh.outputs[f"a_{c}"])
            channels.append((c, ch))
    n_steps = round(VEH_STOP / H)
    names = VEH_SIGNALS + (tuple(f"ref_{c}" for c in CORNERS) if closed_loop else ())
    out = {k: np.empty(n_steps + 1) for k in names}

    def sample(i: int) -> None:
        o = veh.outputs
        for k in VEH_SIGNALS:
            out[k][i] = o[k]
        for c, ch in channels:
            out[f"ref_{c}"][i] = ch.reference

    sample(0)
    taus = [0.0] * 4
    for n in range(n_steps):
        t = n * H
        o = veh.outputs
        if closed_loop:
            for i, (c, ch) in enumerate(channels):
                taus[i] = ch.step(o[f"a_{c}"], o[CHANNEL_ACC[c]], o[f"tau_app_{c}"])
        else:
            taus = [_open_torque(t, i) for i in range(4)]
        veh.step(t, H, taus)
        sample(n + 1)
    return {k: v[::DECIMATION].copy() for k, v in out.items()}


def fmu_controller_values(theta0: tuple[float, ...]) -> dict[str, object]:
    """The frozen ALQ parameters as AlqController FMU parameter values."""
    values: dict[str, object] = {}
    for k, v in FROZEN_ALQ.items():
        if k in _NOT_FMU:
            continue
        if k == "tau_max":
            v = 1e30 if math.isinf(v) else v
        elif k == "torque_scale":
            v = 0.0 if v is None else v
        values[k] = v
    for name, v in zip(("b0", "a1", "a0"), theta0, strict=True):
        values[f"theta0_{name}"] = v
    values["use_measured_torque"] = True
    return values


def cosim_overrides(system: str) -> dict[str, object]:
    """Master parameter overrides pinning every controller and road parameter of ``system`` to the frozen values."""
    params: dict[str, object] = {}
    if system == "quarter_car":
        plant, ctrls = "plant", {"controller": THETA0["quarter_car"]}
    else:
        plant, ctrls = "vehicle", {f"ctrl_{c}": THETA0["front" if c.startswith("F") else "mid"] for c in CORNERS}
    params.update({f"{plant}.road_kind": ROAD["kind"], f"{plant}.road_h": ROAD["h"], f"{plant}.road_mode": ROAD["mode"],
                   f"{plant}.road_speed": ROAD["speed"], f"{plant}.road_t0": 0.0, f"{plant}.road_sides": "both",
                   f"{plant}.tau_max": 1e30, f"{plant}.n_sub": 1})
    for comp, theta0 in ctrls.items():
        params.update({f"{comp}.{k}": v for k, v in fmu_controller_values(theta0).items()})
    return params


_COSIM = r"""
import json, sys
sys.path.insert(0, {repo!r})
from trailarm.cosim.master import Master
from trailarm.cosim.recorder import Recorder
names = {names!r}
rec = Recorder(names, decimation={dec})
with Master({ssp!r}, params=json.loads({params!r}), observers=[rec], algorithm="gauss-seidel") as m:
    res = m.run({stop!r})
assert res.status == "completed", res.error
print(json.dumps({{n: res[n].tolist() for n in names}}), flush=True)
import os
os._exit(0)  # skip exit handlers: pythonfmu 0.7.0 can corrupt the heap at exit (docs/performance.md)
"""


def run_cosim(system: str) -> dict[str, np.ndarray]:
    """The closed loop of ``build/ssp/<system>.ssp`` through our master, in a fresh interpreter."""
    ssp = REPO / "build" / "ssp" / f"{system}.ssp"
    if not ssp.is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    if system == "quarter_car":
        names = {f"plant.{k}": k for k in QC_SIGNALS} | {"controller.reference": "reference"}
        stop = QC_STOP
    else:
        names = {f"vehicle.{k}": k for k in VEH_SIGNALS} | {f"ctrl_{c}.reference": f"ref_{c}" for c in CORNERS}
        stop = VEH_STOP
    code = _COSIM.format(repo=str(REPO), names=list(names), dec=DECIMATION, ssp=str(ssp), stop=stop,
                         params=json.dumps(cosim_overrides(system)))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=REPO)
    if proc.returncode != 0:
        raise AssertionError(f"co-simulation of {ssp.name} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    return {short: np.asarray(data[full]) for full, short in names.items()}


CASES = {"qc_open": lambda: run_qc(False), "qc_alq": lambda: run_qc(True),
         "veh_open": lambda: run_vehicle(False), "veh_alq": lambda: run_vehicle(True)}


# ---------------------------------------------------------------------------------------------- comparison
def _reference(case: str) -> dict[str, np.ndarray]:
    if not DATA.is_file():
        pytest.fail(f"{DATA} is missing; generate it with `{REGENERATE}`")
    with np.load(DATA) as z:
        keys = [k for k in z.files if k.startswith(case + "/")]
        return {k.split("/", 1)[1]: z[k] for k in keys}


def assert_matches(case: str, actual: dict[str, np.ndarray], what: str) -> None:
    ref = _reference(case)
    assert ref, f"no stored reference for {case!r}; regenerate with `{REGENERATE}`"
    assert set(actual) == set(ref), f"{what}: signals {sorted(actual)} != stored {sorted(ref)}"
    bad = []
    for name, r in ref.items():
        a = np.asarray(actual[name])
        assert a.shape == r.shape, f"{what}: {name} has {a.shape} samples, the reference {r.shape}"
        scale = float(np.max(np.abs(r))) or 1.0
        dev = float(np.max(np.abs(a - r))) / scale
        if not dev <= RTOL:
            first = int(np.argmax(np.abs(a - r) > RTOL * scale))
            bad.append(f"{name}: max deviation {dev:.3g} x peak (first at t = {first * DECIMATION * H:.3f} s)")
    assert not bad, (f"{what} differs from the stored reference {case!r} beyond {RTOL:g} relative: "
                     + "; ".join(bad) + f". If the change is meant to alter results, regenerate: `{REGENERATE}`")


@pytest.mark.parametrize("case", list(CASES))
def test_in_process_matches_reference(case):
    assert_matches(case, CASES[case](), f"in-process run {case}")


@pytest.mark.fmu
@pytest.mark.parametrize("system, case", [("quarter_car", "qc_alq"), ("vehicle", "veh_alq")])
def test_cosimulation_matches_reference(system, case):
    assert_matches(case, run_cosim(system), f"co-simulation of build/ssp/{system}.ssp")


def regenerate() -> Path:
    """Recompute every in-process case and write :data:`DATA` (the co-simulations are checked, not stored)."""
    arrays = {}
    for case, fn in CASES.items():
        for name, values in fn().items():
            arrays[f"{case}/{name}"] = values
    DATA.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(DATA, **arrays)
    return DATA


if __name__ == "__main__":
    if "--regenerate" in sys.argv[1:]:
        path = regenerate()
        print(f"wrote {path.relative_to(REPO)} ({path.stat().st_size / 1024:.0f} KiB)")
    else:
        print(f"usage: {REGENERATE}")
