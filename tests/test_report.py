"""The ride report end to end (issue #5): every paper case, passive vs ALQ, ideal and 5 kN.m actuators, through
build/ssp/vehicle.ssp and our master; JSON shape, run CSVs, plots, and the headline claim that the ALQ beats passive
on weighted RMS of heave, pitch and driver acceleration in every case with the ideal actuator."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tests.isolated import BUILD_SSP, REPO

CASES = ("bump_25", "ramp_25", "sine_25", "sine_70")
ACTUATORS = ("ideal", "limited_5kNm")  # the paper's two columns
ALL_ACTUATORS = ACTUATORS + ("nominal_real",)  # + the nominal real actuator (issue 18)
SIGNALS = ("heave", "pitch", "driver", "crew")
METRICS = ("weighted_rms", "peak_weighted", "peak", "vdv", "mtvv")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    if not (BUILD_SSP / "vehicle.ssp").is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    out = tmp_path_factory.mktemp("report")
    # the paper cases only: the held-out evaluation and the swap have their own tests (test_evaluation*.py,
    # test_exudyn_*.py); the swap alone is ~10 min of Exudyn runs on a loaded 2-core machine
    proc = subprocess.run([sys.executable, "-m", "trailarm", "report", "--out", str(out), "--no-heldout", "--no-swap"],
                          capture_output=True,
                          text=True, cwd=REPO, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, json.loads((out / "ride_report.json").read_text()), proc.stdout


def test_json_has_the_documented_shape(report):
    out, rep, _ = report
    assert rep["revision"] is None or len(rep["revision"]) >= 7
    assert set(rep["cases"]) == set(CASES)
    for case in CASES:
        assert set(rep["cases"][case]) == set(ALL_ACTUATORS)
        for actuator in ALL_ACTUATORS:
            block = rep["cases"][case][actuator]
            assert set(block) == set(SIGNALS)
            for sig in SIGNALS:
                assert set(METRICS) <= set(block[sig])
                for metric in METRICS:
                    v = block[sig][metric]
                    assert set(v) == {"passive", "active", "reduction_pct"}
                    assert np.isfinite([v["passive"], v["active"], v["reduction_pct"]]).all()
                    assert v["reduction_pct"] == pytest.approx(100 * (v["passive"] - v["active"]) / v["passive"])
            runs = rep["runs"][case][actuator]
            assert set(runs) == {"passive", "alq"}


def test_run_csvs_hold_the_raw_signals(report):
    out, rep, _ = report
    csv = rep["runs"]["bump_25"]["ideal"]["alq"]
    path = REPO / csv if not csv.startswith("/") else csv
    header = open(path).readline().strip().split(",")
    assert header[0] == "time"
    for name in ("acc_heave", "acc_pitch", "acc_driver", "acc_crew", "a_FL", "a_FR", "a_ML", "a_MR", "ref_FL",
                 "ref_ML", "tau_app_FL", "tau_cmd_MR"):
        assert name in header, name
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape[0] == 8001 and np.all(np.diff(data[:, 0]) > 0)


def test_plots_are_written(report):
    out, _, _ = report
    pngs = sorted(p.name for p in (out / "plots").glob("*.png"))
    for case in CASES:
        for kind in ("time", "arm_reference", "deflection", "bars"):
            assert f"{case}_ideal_{kind}.png" in pngs
            assert f"{case}_nominal_real_{kind}.png" in pngs
    assert "reductions.png" in pngs


def test_torque_limit_is_respected_and_arms_stay_in_range(report):
    _, rep, _ = report
    for case in CASES:
        lim = rep["summary"][case]["limited_5kNm"]["alq"]
        assert lim["max_abs_tau_app"] <= 5000.0 + 1e-9
        for actuator in ACTUATORS:
            s = rep["summary"][case][actuator]["alq"]
            assert 0.25 - 0.05 < s["arm_min"] and s["arm_max"] < 0.70 + 0.05
            assert s["min_tyre_load"] > 0.0


def test_alq_beats_passive_in_every_case_with_the_ideal_actuator(report):
    _, rep, stdout = report
    for case in CASES:
        for sig in ("heave", "pitch", "driver"):
            red = rep["cases"][case]["ideal"][sig]["weighted_rms"]["reduction_pct"]
            assert red > 0.0, f"{case} {sig}: ALQ weighted RMS reduction {red:.1f} %"
    assert "[JL]" in stdout  # the paper's reductions are printed beside ours


def test_nominal_real_actuator_column_is_bounded_and_its_stability_verdict_holds(report):
    """The third column (5 kN.m, lag 15 ms, 200 kN.m/s, 1 ms delay): the plant is given the actuator (the applied
    torque is not the command), the torque stays within 5 kN.m whatever the loop does, and the stability probe's
    verdict (5 mm bump) agrees with what the loop does after the paper's bump and ramp (independent runs)."""
    _, rep, stdout = report
    assert rep["actuators"]["nominal_real"] == {"tau_max": 5000.0, "actuator_lag": 0.015,
                                                "actuator_rate_max": 200000.0, "actuator_delay": 0.001}
    probe = rep["stability"]
    assert probe["ideal"]["settles"] and probe["limited_5kNm"]["settles"]  # stable with an ideal actuator
    settles = probe["nominal_real"]["settles"]
    for case in CASES:
        s = rep["summary"][case]["nominal_real"]["alq"]
        assert s["max_abs_tau_app"] <= 5000.0 + 1e-9
        assert np.isfinite([rep["cases"][case]["nominal_real"][sig]["weighted_rms"]["active"]
                            for sig in SIGNALS]).all()
    for case in ("bump_25", "ramp_25"):  # transient roads: a stable loop's torque dies out, a limit cycle's not
        s = rep["summary"][case]["nominal_real"]["alq"]
        assert (s["tail_tau_rms"] < 0.1 * s["max_abs_tau_app"]) == settles, (case, s["tail_tau_rms"])
    def applied_is_saturated_command(actuator):
        csv = rep["runs"]["bump_25"][actuator]["alq"]
        data = np.genfromtxt(REPO / csv if not csv.startswith("/") else csv, delimiter=",", names=True)
        return np.array_equal(data["tau_app_FL"], np.clip(data["tau_cmd_FL"], -5000.0, 5000.0))

    # without dynamics the plant applies the saturated command; the nominal real actuator's dynamics act
    assert applied_is_saturated_command("limited_5kNm") and not applied_is_saturated_command("nominal_real")
    assert ("loop UNSTABLE" in stdout) == (not settles)  # the table says it
