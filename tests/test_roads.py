"""Tests of plant.roads: [JL] eqs. (11)–(13), modes, axle delays, ISO 8608 roads (control-spec §5, §7 item 10)."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from scipy.signal import welch

from trailarm.plant.roads import (
    ISO8608_GD_N0,
    ROAD_KINDS,
    ROAD_MODES,
    V_REF,
    BumpRoad,
    FlatRoad,
    ISO8608Road,
    RampRoad,
    SineRoad,
    axle_delays,
    make_road,
)

H = 0.04
DT = 1e-3
T_SAMPLES = [k * DT for k in range(3001)]  # t = k·h, as the caller computes it
V70 = 70.0 / 3.6


def eq11(t: float) -> float:
    return H * (1.0 - math.cos(8.0 * math.pi * t)) / 2.0 if 0.0 <= t <= 0.25 else 0.0


def eq12(t: float) -> float:
    if t < 1.0:
        return 0.0
    return 10.0 * H * (t - 1.0) if t < 1.1 else H


def eq13(t: float) -> float:
    return (H / 2.0) * (1.0 + math.sin(math.pi * t - math.pi / 2.0)) if t >= 0.0 else 0.0


def heights(road, times, delay=0.0, side=0) -> np.ndarray:
    return np.array([road.z_zdot(t, delay, side)[0] for t in times])


def rates(road, times, delay=0.0, side=0) -> np.ndarray:
    return np.array([road.z_zdot(t, delay, side)[1] for t in times])


# ---------------------------------------------------------------------------------------------------------------
# deterministic roads: eqs. (11)–(13)


@pytest.mark.parametrize("mode", ["time", "space"])
def test_bump_reproduces_eq11(mode: str) -> None:
    road = BumpRoad(mode=mode)
    ref = np.array([eq11(t) for t in T_SAMPLES])
    np.testing.assert_allclose(heights(road, T_SAMPLES), ref, rtol=0.0, atol=1e-17)
    assert road.z_zdot(0.125)[0] == pytest.approx(H, rel=1e-15)  # crest at mid-bump
    assert road.z_zdot(-1e-9) == (0.0, 0.0) and road.z_zdot(0.2501) == (0.0, 0.0)


@pytest.mark.parametrize("mode", ["time", "space"])
def test_ramp_reproduces_eq12(mode: str) -> None:
    road = RampRoad(mode=mode)
    ref = np.array([eq12(t) for t in T_SAMPLES])
    np.testing.assert_allclose(heights(road, T_SAMPLES), ref, rtol=0.0, atol=1e-15)
    assert road.z_zdot(1.05)[1] == pytest.approx(10.0 * H, rel=1e-14)
    assert road.z_zdot(0.99)[1] == 0.0 and road.z_zdot(1.2)[1] == 0.0


@pytest.mark.parametrize("mode", ["time", "space"])
def test_sine_reproduces_eq13(mode: str) -> None:
    road = SineRoad(mode=mode)
    ref = np.array([eq13(t) for t in T_SAMPLES])
    np.testing.assert_allclose(heights(road, T_SAMPLES), ref, rtol=0.0, atol=1e-16)
    assert road.z_zdot(1.0)[0] == pytest.approx(H, rel=1e-15)  # peak-to-peak h, period 2 s
    assert road.z_zdot(2.0)[0] == pytest.approx(0.0, abs=1e-18)


def _central_difference(road, times, delay, side, eps=1e-6) -> np.ndarray:
    return np.array(
        [(road.z_zdot(t + eps, delay, side)[0] - road.z_zdot(t - eps, delay, side)[0]) / (2.0 * eps) for t in times]
    )


@pytest.mark.parametrize(
    ("road", "kinks"),
    [
        (BumpRoad(), [0.0, 0.25]),
        (BumpRoad(mode="space", speed=V70), [0.0, 0.25 * 25 / 70]),
        (RampRoad(), [1.0, 1.1]),
        (RampRoad(mode="space", speed=V70), [25 / 70, 1.1 * 25 / 70]),
        (SineRoad(), [0.0]),
        (SineRoad(mode="space", speed=V70, h=-0.03), [0.0]),
    ],
)
def test_analytic_derivative_matches_central_difference(road, kinks) -> None:
    delay = 0.374
    times = np.linspace(-0.2, 2.5, 1201) + delay
    keep = np.array([min(abs(t - delay - k) for k in kinks) > 1e-4 for t in times])
    times = times[keep]
    fd = _central_difference(road, times, delay, 0)
    np.testing.assert_allclose(rates(road, times, delay), fd, rtol=0.0, atol=1e-7)


def test_time_and_space_modes_coincide_at_v_ref() -> None:
    delay = 0.576
    times = [k * DT for k in range(4000)]
    for cls in (BumpRoad, RampRoad, SineRoad):
        a, b = cls(mode="time"), cls(mode="space", speed=V_REF)
        for t in times:
            assert a.z_zdot(t, delay, 1) == b.z_zdot(t, delay, 1)  # same bits


def test_space_mode_scales_with_speed_time_mode_does_not() -> None:
    times = np.arange(0, 3001) * DT
    # sine: space mode at 70 km/h has period 2·25/70 s (1.4 Hz); time mode keeps 2 s
    period = 2.0 * 25.0 / 70.0
    ref = (H / 2.0) * (1.0 - np.cos(2.0 * np.pi * times / period))
    np.testing.assert_allclose(heights(SineRoad(mode="space", speed=V70), times), ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        heights(SineRoad(mode="time", speed=V70), times), [eq13(t) for t in times], rtol=0, atol=1e-16
    )
    # bump: 1.736 m long, so 0.25·25/70 s at 70 km/h
    bump = BumpRoad(mode="space", speed=V70)
    d = 0.25 * 25.0 / 70.0
    assert bump.z_zdot(d / 2)[0] == pytest.approx(H, rel=1e-12)
    assert bump.z_zdot(d * 1.001) == (0.0, 0.0)
    assert BumpRoad(mode="time", speed=V70).z_zdot(0.2)[0] == pytest.approx(eq11(0.2), abs=1e-17)
    # ramp: starts at 6.944 m, rises over 0.694 m
    ramp = RampRoad(mode="space", speed=V70)
    assert ramp.z_zdot(25 / 70 * 0.999)[0] == 0.0
    assert ramp.z_zdot(25 / 70 * 1.05)[0] == pytest.approx(H / 2, rel=1e-9)
    assert ramp.z_zdot(25 / 70 * 1.05)[1] == pytest.approx(H / (0.1 * 25 / 70), rel=1e-12)
    # derivative scales with speed/v_ref
    s25, s70 = SineRoad(mode="space"), SineRoad(mode="space", speed=V70)
    assert s70.z_zdot(0.3 * 25 / 70)[1] == pytest.approx(s25.z_zdot(0.3)[1] * 70 / 25, rel=1e-12)


def test_delay_shifts_the_profile_and_road_is_zero_before_it() -> None:
    for road in (BumpRoad(), RampRoad(), SineRoad(), BumpRoad(mode="space", speed=V70)):
        for t in np.linspace(0.0, 3.0, 301):
            assert road.z_zdot(t, 0.374) == road.z_zdot(t - 0.374)
            if t < 0.374:
                assert road.z_zdot(t, 0.374) == (0.0, 0.0)


def test_axle_delays() -> None:
    x = [2.20, -0.40, -1.80]
    d = axle_delays(x, 25 / 3.6)
    assert d[0] == 0.0
    assert d[1] == pytest.approx(2.6 / (25 / 3.6), rel=1e-14) and round(d[1], 3) == 0.374
    assert d[2] == pytest.approx(4.0 / (25 / 3.6), rel=1e-14) and round(d[2], 3) == 0.576
    d70 = axle_delays(x, V70)
    assert (round(d70[1], 3), round(d70[2], 3)) == (0.134, 0.206)
    with pytest.raises(ValueError, match="speed"):
        axle_delays(x, 0.0)
    with pytest.raises(ValueError, match="front to rear"):
        axle_delays([-0.4, 2.2], 5.0)
    with pytest.raises(ValueError, match="x_axles"):
        axle_delays([], 5.0)


def test_left_only_bump_is_zero_on_the_right() -> None:
    road = BumpRoad(sides=(True, False))
    left = heights(road, T_SAMPLES, 0.2, 0)
    right = np.array([road.z_zdot(t, 0.2, 1) for t in T_SAMPLES])
    assert np.all(right == 0.0)
    assert left.max() == pytest.approx(H)
    both = BumpRoad()
    np.testing.assert_array_equal(heights(both, T_SAMPLES, 0.2, 0), heights(both, T_SAMPLES, 0.2, 1))


def test_flat_road() -> None:
    assert FlatRoad().z_zdot(1.0, 0.3, 1) == (0.0, 0.0)


def test_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match=r"BumpRoad\.h must be finite"):
        BumpRoad(h=math.nan)
    with pytest.raises(ValueError, match=r"BumpRoad\.speed must be > 0"):
        BumpRoad(speed=0.0)
    with pytest.raises(ValueError, match=r"BumpRoad\.duration"):
        BumpRoad(duration=-0.1)
    with pytest.raises(ValueError, match=r"RampRoad\.t_rise"):
        RampRoad(t_rise=0.0)
    with pytest.raises(ValueError, match=r"RampRoad\.t_start"):
        RampRoad(t_start=-1.0)
    with pytest.raises(ValueError, match=r"SineRoad\.period"):
        SineRoad(period=math.inf)
    with pytest.raises(ValueError, match=r"SineRoad\.v_ref"):
        SineRoad(v_ref=-1.0)
    with pytest.raises(ValueError, match=r"SineRoad\.mode"):
        SineRoad(mode="distance")
    with pytest.raises(ValueError, match=r"BumpRoad\.sides"):
        BumpRoad(sides=(True,))
    with pytest.raises(ValueError, match="side must be 0"):
        BumpRoad().z_zdot(0.1, 0.0, 2)
    with pytest.raises(ValueError, match="side must be 0"):
        FlatRoad().z_zdot(0.1, 0.0, -1)


def test_factory_and_codes() -> None:
    assert ROAD_KINDS == {0: "flat", 1: "bump", 2: "ramp", 3: "sine", 4: "iso8608"}
    assert ROAD_MODES == {0: "time", 1: "space"}
    assert make_road("bump", h=0.05) == BumpRoad(h=0.05)
    assert make_road(3, mode=1, speed=V70) == SineRoad(mode="space", speed=V70)
    assert isinstance(make_road("FLAT"), FlatRoad)
    assert isinstance(make_road("iso8608", n_waves=300, length=100.0), ISO8608Road)
    with pytest.raises(ValueError, match="valid kinds: flat, bump, ramp, sine, iso8608"):
        make_road("pothole")
    with pytest.raises(ValueError, match="valid codes"):
        make_road(7)
    with pytest.raises(ValueError, match="no parameter"):
        make_road("ramp", duration=0.3)


def test_roads_are_immutable_and_picklable() -> None:
    road = RampRoad(mode="space", speed=V70)
    with pytest.raises(AttributeError):
        road.h = 1.0  # type: ignore[misc]
    back = pickle.loads(pickle.dumps(road))
    assert back == road and back.z_zdot(0.37) == road.z_zdot(0.37)


# ---------------------------------------------------------------------------------------------------------------
# ISO 8608


@pytest.fixture(scope="module")
def iso_c() -> ISO8608Road:
    return ISO8608Road(road_class="C", seed=7)


@pytest.fixture(scope="module")
def iso_record(iso_c: ISO8608Road) -> tuple[float, np.ndarray]:
    """4096 m of the left track sampled through z_zdot (the runtime path), dx = 0.125 m, after the fade-in."""
    dx = 0.125
    x = iso_c.fade_in + np.arange(32768) * dx
    z = np.array([iso_c.z_zdot(xi / iso_c.speed)[0] for xi in x])
    return dx, z


def test_iso_class_table() -> None:
    expected = {"A": 16, "B": 64, "C": 256, "D": 1024, "E": 4096, "F": 16384, "G": 65536, "H": 262144}
    for c, gd in expected.items():
        assert ISO8608_GD_N0[c] == pytest.approx(gd * 1e-6, rel=1e-15)
    rms_mm = {"A": 3.8, "B": 7.6, "C": 15.2, "D": 30.5, "E": 60.9, "F": 121.8, "G": 243.6, "H": 487.2}
    for c, mm in rms_mm.items():
        road = ISO8608Road(road_class=c, n_waves=300, length=100.0)
        assert road.rms_theory * 1e3 == pytest.approx(mm, abs=0.051)
        assert road.rms_theory == pytest.approx(math.sqrt(ISO8608_GD_N0[c] * 0.01 * (1 / 0.011 - 1 / 2.83)))


def test_iso_rms_matches_theory(iso_c: ISO8608Road, iso_record) -> None:
    _, z = iso_record
    sigma = math.sqrt(256e-6 * 0.1**2 * (1 / 0.011 - 1 / 2.83))
    assert np.sqrt(np.mean(z**2)) == pytest.approx(sigma, rel=0.03)


def test_iso_psd_per_octave(iso_c: ISO8608Road, iso_record) -> None:
    dx, z = iso_record
    n, psd = welch(z, fs=1.0 / dx, nperseg=8192)  # one-sided spatial PSD [m^3]
    for j in range(8):  # octaves n1·2^j … n1·2^(j+1), 0.011 … 2.816 cycles/m
        lo, hi = 0.011 * 2**j, 0.011 * 2 ** (j + 1)
        band = (n >= lo) & (n < hi)
        gd_mean = 256e-6 * 0.1**2 * (1 / lo - 1 / hi) / (hi - lo)  # band average of Gd(n) = Gd(n0)(n/n0)^-2
        assert psd[band].mean() == pytest.approx(gd_mean, rel=0.30), f"octave {lo:.3f}-{hi:.3f} cycles/m"


def test_iso_runtime_path_matches_direct_sum(iso_c: ISO8608Road) -> None:
    rng = np.random.default_rng(3)
    x = np.concatenate([np.linspace(0.0, 12.0, 241), rng.uniform(0.0, 3500.0, 700), [999.99, 1000.0, 1000.01]])
    ref = iso_c.profile(x)
    got = np.array([iso_c.z_zdot(xi / iso_c.speed)[0] for xi in x])
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=2e-7)  # 0.2 µm: Hermite table vs direct sum


def test_iso_derivative_and_start(iso_c: ISO8608Road) -> None:
    v = iso_c.speed
    times = np.linspace(0.01, 200.0, 400) + 0.3
    fd = _central_difference(iso_c, times, 0.3, 0, eps=1e-5)
    np.testing.assert_allclose(rates(iso_c, times, 0.3), fd, rtol=0.0, atol=1e-5 * v)
    assert iso_c.z_zdot(0.2, 0.3) == (0.0, 0.0)
    z0, zd0 = iso_c.z_zdot(1e-9)
    assert abs(z0) < 1e-12 and abs(zd0) < 1e-6  # fade-in: starts at 0 with zero slope


def test_iso_determinism_and_lateral() -> None:
    a = ISO8608Road(seed=11, n_waves=600, length=200.0)
    b = ISO8608Road(seed=11, n_waves=600, length=200.0)
    c = ISO8608Road(seed=12, n_waves=600, length=200.0)
    ind = ISO8608Road(seed=11, n_waves=600, length=200.0, lateral="independent")
    times = np.linspace(0.0, 60.0, 2000)
    za = heights(a, times)
    np.testing.assert_array_equal(za, heights(b, times))  # same seed, same bits
    np.testing.assert_array_equal(za, heights(a, times, side=1))  # identical tracks
    np.testing.assert_array_equal(za, heights(ind, times, side=0))  # left does not depend on `lateral`
    assert np.max(np.abs(za - heights(c, times))) > 1e-3
    zr = heights(ind, times, side=1)
    tail = times > 2.0
    corr = np.corrcoef(za[tail], zr[tail])[0, 1]
    assert abs(corr) < 0.5 and np.std(zr) == pytest.approx(np.std(za), rel=0.5)
    back = pickle.loads(pickle.dumps(ind))
    assert back == ind and back.z_zdot(12.3, 0.1, 1) == ind.z_zdot(12.3, 0.1, 1)


def test_iso_validation() -> None:
    assert ISO8608Road().n_waves == math.ceil((2.83 - 0.011) * 1000.0)
    with pytest.raises(ValueError, match=r"road_class"):
        ISO8608Road(road_class="Z")
    with pytest.raises(ValueError, match=r"n_waves = 100 repeats"):
        ISO8608Road(n_waves=100)
    with pytest.raises(ValueError, match=r"n2 must be > n1"):
        ISO8608Road(n1=3.0)
    with pytest.raises(ValueError, match=r"seed"):
        ISO8608Road(seed=-1)
    with pytest.raises(ValueError, match=r"lateral"):
        ISO8608Road(lateral="coherent")
    with pytest.raises(ValueError, match=r"speed"):
        ISO8608Road(speed=math.nan)
    with pytest.raises(ValueError, match=r"table_dx"):
        ISO8608Road(table_dx=0.5)
