"""Tests of cosim.ride: ISO 2631-1 weightings and metrics (control-spec §4, §7 items 8–9)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import sosfilt, sosfreqz

from trailarm.study.ride import (
    RIDE_METRIC_KEYS,
    WEIGHTINGS,
    analog_weighting,
    comfort_bands,
    comfort_class,
    crest_factor,
    mtvv,
    peak,
    reduction_pct,
    ride_metrics,
    running_rms,
    vdv,
    weight,
    weighted_rms,
    weighting_sos,
)

FS = 1000.0
WHOLE_BODY = ["Wk", "We", "Wd", "Wc", "Wj", "Wb"]

# control-spec §4.3: (f nominal, f exact, Wk nominal, Wk exact, Wk dB nominal, We nominal, We exact, We dB nominal)
TABLE_43 = [
    (0.5, 10**-0.3, 0.4182, 0.4188, -7.57, 0.8624, 0.8635, -1.29),
    (1.0, 1.0, 0.4825, 0.4825, -6.33, 0.8798, 0.8798, -1.11),
    (2.0, 10**0.3, 0.5314, 0.5308, -5.49, 0.5115, 0.5127, -5.82),
    (4.0, 10**0.6, 0.9672, 0.9648, -0.29, 0.2531, 0.2543, -11.93),
    (5.0, 10**0.7, 1.0388, 1.0392, 0.33, 0.2017, 0.2012, -13.91),
    (6.3, 10**0.8, 1.0544, 1.0544, 0.46, 0.1596, 0.1594, -15.95),
    (8.0, 10**0.9, 1.0364, 1.0374, 0.31, 0.1254, 0.1263, -18.03),
    (10.0, 10.0, 0.9884, 0.9884, -0.10, 0.1002, 0.1002, -19.98),
    (16.0, 10**1.2, 0.7687, 0.7743, -2.28, 0.0625, 0.0631, -24.08),
    (31.5, 10**1.5, 0.4048, 0.4031, -7.86, 0.0316, 0.0315, -30.01),
    (63.0, 10**1.8, 0.1861, 0.1857, -14.61, 0.0148, 0.0147, -36.62),
]


def digital_magnitude(name: str, f, prewarp: bool = True) -> np.ndarray:
    _, h = sosfreqz(weighting_sos(name, FS, prewarp), worN=np.atleast_1d(np.asarray(f, dtype=float)), fs=FS)
    return np.abs(h)


# ---------------------------------------------------------------------------------------------------------------
# weightings


@pytest.mark.parametrize("name", WHOLE_BODY)
@pytest.mark.parametrize("prewarp", [True, False])
def test_digital_matches_analog(name: str, prewarp: bool) -> None:
    """§7 item 8 / §4.3: ≤ 2 % from 0.5 to 63 Hz and ≤ 4 % up to 80 Hz at fs = 1 kHz."""
    f = np.logspace(np.log10(0.5), np.log10(80.0), 600)
    err = np.abs(digital_magnitude(name, f, prewarp) / analog_weighting(name, f) - 1.0)
    assert err[f <= 63.0].max() <= 0.02
    assert err.max() <= 0.04
    if prewarp:  # §4.4: prewarped per stage ≈ 0.8 % (0.63–63 Hz), 1.4 % (0.5–80 Hz)
        assert err[(f >= 0.63) & (f <= 63.0)].max() <= 0.01


def test_motion_sickness_weighting_in_its_band() -> None:
    f = np.linspace(0.02, 2.0, 200)
    np.testing.assert_allclose(digital_magnitude("Wf", f), analog_weighting("Wf", f), rtol=1e-3)


@pytest.mark.parametrize("row", TABLE_43, ids=[f"{r[0]}Hz" for r in TABLE_43])
def test_table_43(row) -> None:
    f_nom, f_ex, wk_nom, wk_ex, wk_db, we_nom, we_ex, we_db = row
    for name, nom, ex, db in (("Wk", wk_nom, wk_ex, wk_db), ("We", we_nom, we_ex, we_db)):
        assert analog_weighting(name, f_nom) == pytest.approx(nom, abs=6e-5)
        assert analog_weighting(name, f_ex) == pytest.approx(ex, abs=6e-5)
        # the We dB entry at 6.3 Hz (−15.95) is the exact-frequency value; nominal gives −15.94
        assert 20.0 * math.log10(analog_weighting(name, f_nom)) == pytest.approx(db, abs=0.015)
        assert digital_magnitude(name, f_nom)[0] == pytest.approx(nom, rel=0.02)
        assert digital_magnitude(name, f_ex)[0] == pytest.approx(ex, rel=0.02)


def test_reference_values_at_100_rad_s() -> None:
    f = 100.0 / (2.0 * math.pi)
    assert digital_magnitude("Wk", f)[0] == pytest.approx(0.7718, rel=0.01)
    assert digital_magnitude("We", f)[0] == pytest.approx(0.0629, rel=0.01)
    # ISO 8041 values listed by ZETLAB (control-spec §4.1): analog to 4 digits, digital within 1 %
    for name, ref in (("Wb", 0.8126), ("Wc", 0.5145), ("Wd", 0.1261), ("We", 0.06287), ("Wj", 1.019), ("Wk", 0.7718)):
        assert analog_weighting(name, f) == pytest.approx(ref, rel=1e-3)
        assert digital_magnitude(name, f)[0] == pytest.approx(ref, rel=0.01)


def test_plant_spec_and_wb_checks() -> None:
    np.testing.assert_allclose(
        analog_weighting("Wk", [0.5, 1.0, 4.0, 8.0, 16.0]), [0.418, 0.482, 0.967, 1.036, 0.769], atol=6e-4
    )  # plant-spec §3.5
    assert analog_weighting("Wb", 1.0) == pytest.approx(0.385, abs=6e-4)  # control-spec §4.2
    assert analog_weighting("Wk", 0.0) == 0.0


def test_sos_structure() -> None:
    assert weighting_sos("Wk", FS).shape == (4, 6)  # HP, LP, a-v transition, upward step
    assert weighting_sos("We", FS).shape == (3, 6)
    assert weighting_sos("Wj", FS).shape == (3, 6)
    for name in WEIGHTINGS:
        sos = weighting_sos(name, FS)
        assert np.all(sos[:, 3] == 1.0)
        for a in sos[:, 3:]:
            assert np.all(np.abs(np.roots(a)) < 1.0)
    np.testing.assert_array_equal(weighting_sos("wk", FS), weighting_sos("Wk", FS))


def test_sine_6_31_hz_gives_0_745() -> None:
    """§7 item 8 / §4.4: 1 m/s² at 6.3096 Hz through Wk, RMS of the last 10 s of 20 s (the 0.4 Hz HP has settled)."""
    t = np.arange(20000) / FS
    f = 10**0.8
    a_w = weight(np.sin(2.0 * np.pi * f * t), FS, "Wk")
    rms = weighted_rms(a_w[10000:])
    assert rms == pytest.approx(0.745, abs=0.01)
    assert rms == pytest.approx(analog_weighting("Wk", f) / math.sqrt(2.0), rel=2e-3)


def test_weight_is_causal_from_zero_state() -> None:
    x = np.zeros(3000)
    x[1000] = 1.0
    y = weight(x, FS, "Wk")
    assert np.all(y[:1000] == 0.0)
    np.testing.assert_allclose(y, sosfilt(weighting_sos("Wk", FS), x), rtol=0, atol=0)
    assert np.abs(y[1000:]).max() > 0.0


# ---------------------------------------------------------------------------------------------------------------
# metrics


def test_vdv_of_a_sine() -> None:
    amp, f, T = 1.7, 3.0, 10.0
    t = np.arange(int(T * FS)) / FS
    x = amp * np.sin(2.0 * np.pi * f * t)
    assert vdv(x, FS) == pytest.approx((3.0 * amp**4 * T / 8.0) ** 0.25, rel=1e-9)


def test_mtvv_and_crest_factor_of_a_stationary_sine() -> None:
    amp = 0.8
    t = np.arange(10000) / FS
    x = amp * np.sin(2.0 * np.pi * 1.0 * t)  # the 1 kHz grid hits the crests
    rms = weighted_rms(x)
    assert rms == pytest.approx(amp / math.sqrt(2.0), rel=1e-9)
    assert mtvv(x, FS) == pytest.approx(rms, rel=0.01)
    assert crest_factor(x) == pytest.approx(math.sqrt(2.0), rel=1e-9)
    assert peak(x) == pytest.approx(amp, rel=1e-12)


def test_mtvv_of_a_burst_and_running_rms() -> None:
    x = np.zeros(5000)
    x[2000:2500] = 2.0  # 0.5 s burst of 2 m/s²
    r = running_rms(x, FS)
    assert r.shape == x.shape and np.all(r[:2000] == 0.0)
    assert mtvv(x, FS) == pytest.approx(math.sqrt(4.0 * 0.5 / 1.0), rel=1e-12)
    assert mtvv(x, FS, tau=0.25) == pytest.approx(2.0, rel=1e-12)
    assert weighted_rms(x) == pytest.approx(math.sqrt(4.0 * 500 / 5000), rel=1e-12)


def test_ride_metrics_keys_and_factor() -> None:
    t = np.arange(8000) / FS
    x = np.where(t < 1.0, np.sin(2 * np.pi * 2.0 * t) ** 2, 0.0)  # a transient from rest
    m1 = ride_metrics(x, FS, "We")
    m4 = ride_metrics(x, FS, "We", k=0.40)
    assert tuple(m1) == RIDE_METRIC_KEYS == ("weighted_rms", "peak_weighted", "peak", "vdv", "mtvv", "crest_factor")
    for key in ("weighted_rms", "peak_weighted", "peak", "vdv", "mtvv"):
        assert m4[key] == pytest.approx(0.40 * m1[key], rel=1e-12)
    assert m4["crest_factor"] == pytest.approx(m1["crest_factor"], rel=1e-12)
    a_w = weight(x, FS, "We")
    assert m1["weighted_rms"] == pytest.approx(weighted_rms(a_w))
    assert m1["peak_weighted"] == pytest.approx(np.abs(a_w).max())
    assert m1["peak"] == pytest.approx(1.0, rel=1e-6)
    assert m1["vdv"] == pytest.approx(vdv(a_w, FS))
    assert m1["mtvv"] == pytest.approx(mtvv(a_w, FS))
    assert m1["crest_factor"] == pytest.approx(crest_factor(a_w))
    assert all(isinstance(v, float) for v in m1.values())
    zero = ride_metrics(np.zeros(2000), FS, "Wk")
    assert zero["weighted_rms"] == 0.0 and math.isnan(zero["crest_factor"])


def test_comfort_scale() -> None:
    assert comfort_class(0.2) == "not uncomfortable"
    assert comfort_class(0.315) == "a little uncomfortable"
    assert comfort_class(0.4) == "a little uncomfortable"
    assert comfort_class(0.55) == "a little uncomfortable / fairly uncomfortable"
    assert comfort_bands(0.9) == ("fairly uncomfortable", "uncomfortable")
    assert comfort_bands(1.3) == ("uncomfortable", "very uncomfortable")
    assert comfort_bands(2.2) == ("very uncomfortable", "extremely uncomfortable")
    assert comfort_class(3.0) == "extremely uncomfortable"
    for v in np.linspace(0.0, 4.0, 401):
        assert 1 <= len(comfort_bands(v)) <= 2
    with pytest.raises(ValueError, match="a_w"):
        comfort_class(-0.1)
    with pytest.raises(ValueError, match="a_w"):
        comfort_class(math.nan)


def test_reduction_pct() -> None:
    assert reduction_pct(2.0, 1.0) == 50.0
    assert reduction_pct(1.0, 1.2) == pytest.approx(-20.0)
    with pytest.raises(ValueError, match="passive value is 0"):
        reduction_pct(0.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        reduction_pct(math.inf, 1.0)


def test_input_validation() -> None:
    good = np.zeros(2000)
    bad = good.copy()
    bad[7] = math.nan
    with pytest.raises(ValueError, match="NaN or inf.*index 7"):
        weight(bad, FS, "Wk")
    bad[7] = math.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        ride_metrics(bad, FS, "Wk")
    for fs in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="fs"):
            weighting_sos("Wk", fs)
        with pytest.raises(ValueError, match="fs"):
            vdv(good, fs)
    with pytest.raises(ValueError, match="unknown weighting 'Wz'; valid names: Wk, We"):
        weight(good, FS, "Wz")
    with pytest.raises(ValueError, match="too short"):
        weighted_rms([1.0])
    with pytest.raises(ValueError, match="too short"):
        mtvv(np.ones(999), FS)
    with pytest.raises(ValueError, match="too short"):
        ride_metrics(np.zeros(500), FS, "Wk")
    with pytest.raises(ValueError, match="1-D"):
        weight(np.zeros((10, 2)), FS, "Wk")
    with pytest.raises(ValueError, match="real numbers"):
        weight(np.ones(100, dtype=complex), FS, "Wk")
    with pytest.raises(ValueError, match="Nyquist"):
        weighting_sos("Wk", 150.0)
    with pytest.raises(ValueError, match="k"):
        ride_metrics(good, FS, "Wk", k=0.0)
    with pytest.raises(ValueError, match="crest factor undefined"):
        crest_factor(good)
    with pytest.raises(ValueError, match="f must be finite"):
        analog_weighting("Wk", -1.0)
