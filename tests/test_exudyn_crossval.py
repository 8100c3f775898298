"""Cross-validation of the Exudyn plant against our plant (issue 14, docs/plants.md), cheap versions.

Independent references: Exudyn's own multibody kinematics, dynamics and static solver against our Kane model; the
modes of both plants identified by one procedure (ERA on free responses), checked first against the eigenvalues of
our model's Jacobian; plant-spec §3.6 reference numbers. Tolerances are the issue's agreement targets (static arm
angles 0.01 rad, mode frequencies 10 %, passive weighted RMS 20 %) plus tighter checks where the models must agree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("exudyn")

from trailarm.study import plant_crossval as cv  # noqa: E402
from trailarm.study.plant_crossval import TARGETS  # noqa: E402


def test_static_equilibrium_found_by_exudyn_from_a_perturbed_guess():
    res = cv.static_comparison(guess_dz=-0.01)  # tyres pressed 10 mm into the road: +7 kN each
    o, e = res["ours"], res["exudyn"]
    assert res["ours_residual"] < 1e-9  # our design state is our equilibrium (plant-spec §6 test 1)
    for c in ("FL", "FR", "ML", "MR"):
        assert abs(e[f"a_{c}"] - o[f"a_{c}"]) < TARGETS["static_arm_angle_rad"], c
        assert abs(e[f"a_{c}"] - o[f"a_{c}"]) < 1e-6, c  # same statics: both hold the design state
        assert e[f"p_{c}"] == pytest.approx(o[f"p_{c}"], rel=1e-6), c
    assert e["hull_height"] == pytest.approx(o["hull_height"], abs=1e-6)
    assert abs(e["pitch"]) < 1e-6 and abs(e["defl_RL"]) < 1e-6
    total = 2 * (e["tyre_FL"] + e["tyre_ML"] + e["tyre_RL"])
    assert total == pytest.approx(16000.0 * 9.81, rel=1e-9)  # the engine's tyres carry the whole weight


@pytest.fixture(scope="module")
def modes():
    patterns = ("heave", "pitch", "roll", "RL", "RR")  # cheap version: 5 of the 7 experiments of docs/plants.md
    ours_resp, dt = cv.free_responses("ours", duration=1.2, patterns=patterns)
    ex_resp, _ = cv.free_responses("exudyn", duration=1.2, patterns=patterns)
    return {"ours": cv.summarise(cv.classify(cv.era_modes(ours_resp, dt, rows=40))),
            "exudyn": cv.summarise(cv.classify(cv.era_modes(ex_resp, dt, rows=40))),
            "jacobian": cv.summarise(cv.classify(cv.jacobian_modes()))}


def test_mode_identification_reproduces_our_jacobian_eigenvalues(modes):
    for name in cv.MODE_NAMES:
        assert modes["ours"][name]["f_hz"] == pytest.approx(modes["jacobian"][name]["f_hz"], rel=0.05), name
    # plant-spec §3.6 (c_s = c1 only): pitch 0.78, roll 0.95, heave 1.04, arm hop 6.97, rear hop 7.34/7.38 Hz
    spec = {"pitch": 0.78, "roll": 0.95, "heave": 1.04, "arm hop": 6.97, "rear hop": 7.36}
    for name, f in spec.items():
        assert modes["jacobian"][name]["f_hz"] == pytest.approx(f, rel=0.01), name


def test_exudyn_modes_within_ten_percent(modes):
    o, e = modes["ours"], modes["exudyn"]
    for name in cv.MODE_NAMES:
        assert e[name]["f_hz"] == pytest.approx(o[name]["f_hz"], rel=TARGETS["mode_frequency_rel"]), name
        assert 0.5 * o[name]["zeta"] < e[name]["zeta"] < 2.0 * o[name]["zeta"], name
    # the known difference (docs/plants.md): exact rotations in Exudyn add the weight's destabilising moment, so
    # roll and pitch come out lower than in our small-angle model; heave and wheel hop agree closely
    assert e["roll"]["f_hz"] < o["roll"]["f_hz"] and e["pitch"]["f_hz"] < o["pitch"]["f_hz"]
    for name in ("heave", "arm hop", "rear hop"):
        assert e[name]["f_hz"] == pytest.approx(o[name]["f_hz"], rel=0.01), name


def test_passive_bump_within_twenty_percent_and_against_the_spec_reference():
    o = cv.passive_run("ours", "bump_25", stop_time=3.0)
    e = cv.passive_run("exudyn", "bump_25", stop_time=3.0)
    for sig in ("driver", "heave"):
        assert e.rms[sig] == pytest.approx(o.rms[sig], rel=TARGETS["passive_rms_rel"]), sig
        assert e.rms[sig] == pytest.approx(o.rms[sig], rel=0.03), sig
    # plant-spec §3.6, bump (11) at 25 km/h: peak heave 1.77 m/s2, driver 3.87 m/s2 (verification model)
    assert e.peak["heave"] == pytest.approx(1.77, rel=0.03)
    assert e.peak["driver"] == pytest.approx(3.87, rel=0.03)
    assert math.isfinite(e.rms["pitch"]) and e.rms["crew"] > 0.0


def test_exudyn_left_bump_rolls_the_hull_left_side_up():
    """plant-spec §6 test 9 on the engine: a bump under the left wheels gives phi > 0 (left side up) first."""
    from trailarm.plant.exudyn_vehicle import ExudynVehicle
    from trailarm.plant.roads import BumpRoad

    v = ExudynVehicle(road=BumpRoad(h=0.04, speed=25 / 3.6, sides=(True, False)), speed=25 / 3.6)
    roll = []
    for k in range(150):
        v.step(k * 1e-3, 1e-3, [0.0] * 4)
        roll.append(v.outputs["roll"])
    roll = np.array(roll)
    first = roll[np.argmax(np.abs(roll) > 1e-6)]
    assert first > 0.0 and roll.max() > 1e-4


def test_static_equilibria_with_constant_torque():
    """Away from the design state (plant-spec §3.6: -5 kN.m on both front arms -> a_front 0.339 rad, z -22 mm,
    theta +0.018 rad): Exudyn's static solver against Newton on our model, arm angles within 0.01 rad."""
    res = cv.static_torque_comparison({k: cv.TORQUE_CASES[k] for k in ("-5 kN.m front", "-5 kN.m all")})
    for name, r in res.items():
        assert r["max_arm_diff"] < TARGETS["static_arm_angle_rad"], name
        assert r["exudyn"]["heave"] == pytest.approx(r["ours"]["heave"], abs=1e-3), name
    front = res["-5 kN.m front"]["exudyn"]
    assert front["arm_angles"][0] == pytest.approx(0.339, abs=0.005)
    assert front["heave"] == pytest.approx(-0.022, abs=0.001) and front["pitch"] == pytest.approx(0.018, abs=0.002)


def test_reset_and_state_snapshot_replay_in_process():
    """reset() returns to the engine's equilibrium at rest; set_state(get_state()) replays the same bits."""
    from trailarm.plant.exudyn_vehicle import ExudynVehicle
    from trailarm.plant.roads import SineRoad

    v = ExudynVehicle(road=SineRoad(h=0.04, speed=70 / 3.6, mode="space"))
    start = dict(v.outputs)
    for k in range(60):
        v.step(k * 1e-3, 1e-3, [800.0, -800.0, 0.0, 300.0])
    snap = v.get_state()
    run = []
    for k in range(60, 90):
        v.step(k * 1e-3, 1e-3, [-500.0, 0.0, 200.0, 0.0])
        run.append(dict(v.outputs))
    v.set_state(snap)
    for k, ref in zip(range(60, 90), run, strict=True):
        v.step(k * 1e-3, 1e-3, [-500.0, 0.0, 200.0, 0.0])
        assert v.outputs == ref
    v.reset()
    assert v.outputs == start
    from trailarm.plant.exudyn_vehicle import OUTPUT_NAMES

    assert tuple(start) == OUTPUT_NAMES  # every declared output is computed, in order
    assert abs(start["acc_heave"]) < 1e-9 and start["tau_app_FL"] == 0.0 and start["heave"] == 0.0
