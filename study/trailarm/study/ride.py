"""ISO 2631-1 ride evaluation: frequency weightings, weighted RMS, peak, VDV, MTVV, crest factor, comfort scale.

Spec: control-spec §4 (weightings §4.1, factors §4.2, metrics §4.5, comfort scale §4.6) and §8 (weighting filter as
SOS); plant-spec §3.5. Runs in the master / report process (numpy + scipy), never inside an FMU.

Weightings are the ISO 2631-1 / ISO 8041 analog cascades ``W(s) = K·H_h·H_l·H_t·H_s`` (parameters
:data:`WEIGHTINGS`), realised per stage with the bilinear transform (prewarped at each stage's characteristic
frequency by default) and filtered causally with ``scipy.signal.sosfilt`` from zero state. ``filtfilt`` is never used:
it would apply ``|W|²`` with zero phase and change peak, VDV and MTVV (control-spec §4.4).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class WeightingParameters:
    """Parameters of one ISO 8041 weighting (control-spec §4.1 table); ``math.inf`` marks a missing stage."""

    f1: float  # Hz, band-limiting high-pass
    f2: float  # Hz, band-limiting low-pass
    f3: float  # Hz, a-v transition zero
    f4: float  # Hz, a-v transition pole pair
    q4: float
    f5: float  # Hz, upward step zero pair
    q5: float
    f6: float  # Hz, upward step pole pair
    q6: float
    k: float  # gain K


_INF = math.inf
#: ISO 2631-1 / ISO 8041 weighting parameters (HVM200 Table 3.1, control-spec §4.1).
WEIGHTINGS: dict[str, WeightingParameters] = {
    "Wk": WeightingParameters(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0),
    "We": WeightingParameters(0.4, 100.0, 1.0, 1.0, 0.63, _INF, math.nan, _INF, math.nan, 1.0),
    "Wd": WeightingParameters(0.4, 100.0, 2.0, 2.0, 0.63, _INF, math.nan, _INF, math.nan, 1.0),
    "Wc": WeightingParameters(0.4, 100.0, 8.0, 8.0, 0.63, _INF, math.nan, _INF, math.nan, 1.0),
    "Wj": WeightingParameters(0.4, 100.0, _INF, _INF, math.nan, 3.75, 0.91, 5.32, 0.91, 1.0),
    "Wb": WeightingParameters(0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024),
    "Wf": WeightingParameters(0.08, 0.63, _INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, 1.0),
}

#: Keys of :func:`ride_metrics`, in order.
RIDE_METRIC_KEYS: tuple[str, ...] = ("weighted_rms", "peak_weighted", "peak", "vdv", "mtvv", "crest_factor")

#: ISO 2631-1:1997 Annex C / [JL] Table 1 comfort bands ``(lower, upper, reaction)`` [m/s² RMS], control-spec §4.6.
#: Each band is half-open ``[lower, upper)``. The bands overlap in the standard itself.
COMFORT_BANDS: tuple[tuple[float, float, str], ...] = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)


# --------------------------------------------------------------------------------------------------------------
# validation helpers


def _parameters(name: Any) -> tuple[str, WeightingParameters]:
    if isinstance(name, str):
        key = "W" + name[1:].lower() if name[:1] in "wW" and len(name) == 2 else name
        if key in WEIGHTINGS:
            return key, WEIGHTINGS[key]
    raise ValueError(f"unknown weighting {name!r}; valid names: {', '.join(WEIGHTINGS)}")


def _rate(fs: Any) -> float:
    try:
        v = float(fs)
    except (TypeError, ValueError):
        raise ValueError(f"fs must be a sampling rate in Hz (got {fs!r})") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"fs must be finite and > 0 Hz (got {fs!r})")
    return v


def _signal(signal: Any, name: str = "signal", min_samples: int = 2) -> np.ndarray:
    try:
        raw = np.asarray(signal)
        if np.iscomplexobj(raw):
            raise TypeError("complex")
        x = raw.astype(float, copy=False)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-D array of real numbers") from None
    if x.ndim != 1:
        raise ValueError(f"{name} must be 1-D (got shape {x.shape})")
    if x.size < min_samples:
        raise ValueError(f"{name} is too short: {x.size} samples, need at least {min_samples}")
    bad = ~np.isfinite(x)
    if bad.any():
        raise ValueError(f"{name} contains NaN or inf ({int(bad.sum())} samples, first at index {int(bad.argmax())})")
    return x


# --------------------------------------------------------------------------------------------------------------
# weighting filters


def _stages(p: WeightingParameters) -> list[tuple[list[float], list[float], float]]:
    """Analog stages ``(b, a, f_c)`` in descending powers of s (control-spec §8)."""
    w1, w2 = 2.0 * math.pi * p.f1, 2.0 * math.pi * p.f2
    stages = [
        ([1.0, 0.0, 0.0], [1.0, math.sqrt(2.0) * w1, w1 * w1], p.f1),
        ([w2 * w2], [1.0, math.sqrt(2.0) * w2, w2 * w2], p.f2),
    ]
    if math.isfinite(p.f4):
        w4 = 2.0 * math.pi * p.f4
        b = [w4 * w4 / (2.0 * math.pi * p.f3), w4 * w4] if math.isfinite(p.f3) else [w4 * w4]
        stages.append((b, [1.0, w4 / p.q4, w4 * w4], p.f4))
    if math.isfinite(p.f5):
        w5, w6 = 2.0 * math.pi * p.f5, 2.0 * math.pi * p.f6
        stages.append(([1.0, w5 / p.q5, w5 * w5], [1.0, w6 / p.q6, w6 * w6], p.f6))
    return stages


def weighting_sos(name: str, fs: float, prewarp: bool = True) -> np.ndarray:
    """Digital ISO 2631-1 weighting filter as second-order sections (control-spec §4.4, §8).

    Each analog stage (band-limiting high-pass f1 and low-pass f2, a-v transition f3/f4, upward step f5/f6) is
    mapped with ``scipy.signal.bilinear``; with ``prewarp`` the stage's characteristic frequency ``f_c`` (f1, f2, f4,
    f6) is matched exactly by using ``fs_eff = ω_c / (2 tan(ω_c / (2 fs)))``. The gain K multiplies the first
    section's numerator.

    Parameters
    ----------
    name : str
        Weighting name, one of :data:`WEIGHTINGS` ("Wk", "We", "Wd", "Wc", "Wj", "Wb", "Wf"; case-insensitive).
    fs : float
        Sampling rate [Hz].
    prewarp : bool
        Prewarp each stage at its characteristic frequency (default; ≤ 0.8 % error 0.63–63 Hz at 1 kHz).

    Returns
    -------
    numpy.ndarray
        SOS array, shape ``(n_sections, 6)``, rows ``[b0, b1, b2, 1, a1, a2]``.

    Raises
    ------
    ValueError
        Unknown name, ``fs <= 0``, or (with ``prewarp``) a stage frequency at or above Nyquist.
    """
    key, p = _parameters(name)
    fs = _rate(fs)
    return _weighting_sos(key, fs, bool(prewarp)).copy()


@functools.lru_cache(maxsize=64)
def _weighting_sos(key: str, fs: float, prewarp: bool) -> np.ndarray:
    """:func:`weighting_sos` of a checked name and rate, designed once per (name, rate, prewarp): a sweep evaluates
    thousands of signals at one rate, and the design (scipy ``bilinear``) costs more than the filtering."""
    from scipy.signal import bilinear

    p = WEIGHTINGS[key]
    rows = []
    for b, a, fc in _stages(p):
        fs_eff = fs
        if prewarp:
            if fc >= fs / 2.0:
                raise ValueError(
                    f"{key}: stage frequency {fc} Hz is at or above Nyquist (fs = {fs} Hz); "
                    f"raise fs above {2.0 * fc} Hz or use prewarp=False"
                )
            wc = 2.0 * math.pi * fc
            fs_eff = wc / (2.0 * math.tan(wc / (2.0 * fs)))
        bz, az = bilinear(b, a, fs_eff)
        bz = np.concatenate([np.zeros(3 - len(bz)), bz]) if len(bz) < 3 else np.asarray(bz, dtype=float)
        az = np.concatenate([np.zeros(3 - len(az)), az]) if len(az) < 3 else np.asarray(az, dtype=float)
        rows.append(np.concatenate([bz / az[0], az / az[0]]))
    sos = np.array(rows)
    sos[0, :3] *= p.k
    return sos


def analog_weighting(name: str, f: Any) -> float | np.ndarray:
    """Magnitude of the analog weighting ``|W(j2πf)|`` (control-spec §4.1 formulas; the reference for tests).

    Parameters
    ----------
    name : str
        Weighting name (see :data:`WEIGHTINGS`).
    f : float or array_like
        Frequencies [Hz], finite and >= 0.

    Returns
    -------
    float or numpy.ndarray
        ``|W|`` (a float for scalar ``f``).
    """
    _, p = _parameters(name)
    fa = np.asarray(f, dtype=float)
    if not np.all(np.isfinite(fa)) or np.any(fa < 0.0):
        raise ValueError(f"f must be finite and >= 0 Hz (got {f!r})")
    s = 2j * np.pi * fa
    w1, w2 = 2.0 * np.pi * p.f1, 2.0 * np.pi * p.f2
    r2 = np.sqrt(2.0)
    w = s**2 / (s**2 + r2 * w1 * s + w1**2)  # H_h
    w = w * w2**2 / (s**2 + r2 * w2 * s + w2**2)  # H_l
    if math.isfinite(p.f4):
        w4 = 2.0 * np.pi * p.f4
        num = 1.0 + s / (2.0 * np.pi * p.f3) if math.isfinite(p.f3) else 1.0
        w = w * num / (1.0 + s / (p.q4 * w4) + (s / w4) ** 2)  # H_t
    if math.isfinite(p.f5):
        w5, w6 = 2.0 * np.pi * p.f5, 2.0 * np.pi * p.f6
        w = w * (1.0 + s / (p.q5 * w5) + (s / w5) ** 2) / (1.0 + s / (p.q6 * w6) + (s / w6) ** 2) * (w5 / w6) ** 2
    mag = p.k * np.abs(w)
    return float(mag) if mag.ndim == 0 else mag


def weight(signal: Any, fs: float, name: str) -> np.ndarray:
    """Frequency-weighted signal: causal ``sosfilt`` of :func:`weighting_sos` from zero state (never ``filtfilt``).

    Start the record with the signal at rest; the 0.4 Hz high-pass settles in about 3 s (control-spec §4.4).

    Parameters
    ----------
    signal : array_like
        Acceleration samples (1-D, finite) [m/s² or rad/s²].
    fs : float
        Sampling rate [Hz].
    name : str
        Weighting name (see :data:`WEIGHTINGS`).

    Returns
    -------
    numpy.ndarray
        Weighted signal, same length and unit.
    """
    from scipy.signal import sosfilt

    x = _signal(signal)
    return sosfilt(weighting_sos(name, fs), x)


# --------------------------------------------------------------------------------------------------------------
# metrics (control-spec §4.5, §8)


def weighted_rms(a_w: Any) -> float:
    """RMS of an (already weighted) signal, [JL] eq. (10): ``sqrt(mean(a_w²))``.

    Parameters
    ----------
    a_w : array_like
        Weighted acceleration [m/s²].

    Returns
    -------
    float
        RMS over the whole record [m/s²].
    """
    x = _signal(a_w, "a_w")
    return float(np.sqrt(np.mean(x * x)))


def peak(x: Any) -> float:
    """Peak value ``max |x|`` of a signal (weighted or not).

    Parameters
    ----------
    x : array_like
        Signal samples (1-D, finite).

    Returns
    -------
    float
        ``max |x|`` in the signal's unit.
    """
    return float(np.max(np.abs(_signal(x, "x"))))


def vdv(a_w: Any, fs: float) -> float:
    """Vibration dose value ``(Σ a_w⁴·dt)^(1/4)`` [m/s^1.75] (control-spec §4.5).

    Parameters
    ----------
    a_w : array_like
        Weighted acceleration [m/s²].
    fs : float
        Sampling rate [Hz] (dt = 1/fs).

    Returns
    -------
    float
        VDV [m/s^1.75].
    """
    x = _signal(a_w, "a_w")
    dt = 1.0 / _rate(fs)
    return float(np.sum(x**4) * dt) ** 0.25


def running_rms(a_w: Any, fs: float, tau: float = 1.0) -> np.ndarray:
    """Linear running RMS with integration time ``tau``: causal boxcar mean of ``a_w²`` over the last ``n`` samples.

    ``n = round(tau·fs)``; the first ``n − 1`` outputs average over the record so far padded with zeros (output
    truncated to the signal length, control-spec §8).

    Parameters
    ----------
    a_w : array_like
        Weighted acceleration [m/s²].
    fs : float
        Sampling rate [Hz].
    tau : float
        Integration time [s] (1 s, "slow").

    Returns
    -------
    numpy.ndarray
        Running RMS [m/s²], same length as ``a_w``.
    """
    fs = _rate(fs)
    if not math.isfinite(tau) or tau <= 0.0:
        raise ValueError(f"tau must be finite and > 0 s (got {tau!r})")
    n = round(tau * fs)
    if n < 1:
        raise ValueError(f"tau = {tau} s is shorter than one sample at fs = {fs} Hz")
    x = _signal(a_w, "a_w", min_samples=n)
    c = np.cumsum(x * x)
    sums = c.copy()
    sums[n:] -= c[:-n]
    return np.sqrt(np.maximum(sums, 0.0) / n)  # cumsum differences can round to −0


def mtvv(a_w: Any, fs: float, tau: float = 1.0) -> float:
    """Maximum transient vibration value: ``max`` of the linear running RMS, ``tau = 1 s`` (control-spec §4.5).

    Parameters
    ----------
    a_w : array_like
        Weighted acceleration [m/s²]; at least ``round(tau·fs)`` samples.
    fs : float
        Sampling rate [Hz].
    tau : float
        Integration time [s].

    Returns
    -------
    float
        MTVV [m/s²].
    """
    return float(np.max(running_rms(a_w, fs, tau)))


def crest_factor(a_w: Any) -> float:
    """Crest factor ``max |a_w| / a_w,rms`` (ISO 2631-1 §6.2.1; basic RMS method adequate for CF ≤ 9).

    Parameters
    ----------
    a_w : array_like
        Weighted acceleration [m/s²].

    Returns
    -------
    float
        Crest factor [-] (√2 for a sine).

    Raises
    ------
    ValueError
        For an all-zero signal (CF undefined).
    """
    x = _signal(a_w, "a_w")
    rms = float(np.sqrt(np.mean(x * x)))
    if rms == 0.0:
        raise ValueError("crest factor undefined: a_w is identically zero")
    return float(np.max(np.abs(x))) / rms


def ride_metrics(signal: Any, fs: float, weighting: str, k: float = 1.0) -> dict[str, float]:
    """ISO 2631-1 ride metrics of one channel (control-spec §4.2, §4.5).

    The signal is weighted (:func:`weight`) and multiplied by the multiplying factor ``k`` (e.g. pitch: We with
    k = 0.40 m/rad, roll: We with k = 0.63 m/rad, giving m/s²-equivalents; vertical: Wk with k = 1).

    Parameters
    ----------
    signal : array_like
        Unweighted acceleration [m/s² or rad/s²], starting at rest, at least ``fs`` samples (1 s, for MTVV).
    fs : float
        Sampling rate [Hz].
    weighting : str
        Weighting name (see :data:`WEIGHTINGS`).
    k : float
        Multiplying factor (> 0).

    Returns
    -------
    dict
        ``weighted_rms`` = RMS of ``k·a_w``; ``peak_weighted`` = ``max|k·a_w|``; ``peak`` = ``max|k·a|`` (unweighted,
        scaled by k so all entries share one unit); ``vdv``; ``mtvv`` (τ = 1 s); ``crest_factor`` =
        peak_weighted / weighted_rms (``nan`` when the weighted signal is identically zero).
    """
    try:
        kf = float(k)
    except (TypeError, ValueError):
        kf = math.nan
    if not math.isfinite(kf) or kf <= 0.0:
        raise ValueError(f"k (multiplying factor) must be finite and > 0 (got {k!r})")
    x = _signal(signal)
    fs = _rate(fs)
    if x.size < round(fs):
        raise ValueError(f"signal is too short: {x.size} samples, need at least {round(fs)} (1 s, for MTVV)")
    a_w = kf * weight(x, fs, weighting)
    rms = weighted_rms(a_w)
    pk_w = peak(a_w)
    return {
        "weighted_rms": rms,
        "peak_weighted": pk_w,
        "peak": kf * peak(x),
        "vdv": vdv(a_w, fs),
        "mtvv": mtvv(a_w, fs),
        "crest_factor": pk_w / rms if rms > 0.0 else math.nan,
    }


# --------------------------------------------------------------------------------------------------------------
# comfort scale and reductions


def comfort_bands(a_w: float) -> tuple[str, ...]:
    """All ISO 2631-1 Annex C comfort reactions whose band contains ``a_w`` (control-spec §4.6).

    The standard's bands overlap (e.g. 0.55 m/s² is both "a little uncomfortable" and "fairly uncomfortable"), so
    one or two reactions are returned, mildest first. Bands are half-open ``[lower, upper)``
    (:data:`COMFORT_BANDS`).

    Parameters
    ----------
    a_w : float
        Overall weighted acceleration (total value a_v) [m/s² RMS], finite and >= 0.

    Returns
    -------
    tuple of str
        Matching reactions, mildest first.
    """
    try:
        v = float(a_w)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v) or v < 0.0:
        raise ValueError(f"a_w must be a finite weighted RMS >= 0 m/s² (got {a_w!r})")
    return tuple(text for lo, hi, text in COMFORT_BANDS if lo <= v < hi)


def comfort_class(a_w: float) -> str:
    """ISO 2631-1 Annex C / [JL] Table 1 comfort reaction for ``a_w`` as text, overlaps joined by " / ".

    Examples: ``comfort_class(0.2) == "not uncomfortable"``,
    ``comfort_class(0.55) == "a little uncomfortable / fairly uncomfortable"``. See :func:`comfort_bands`.

    Parameters
    ----------
    a_w : float
        Overall weighted acceleration [m/s² RMS], finite and >= 0.

    Returns
    -------
    str
        The matching reaction(s).
    """
    return " / ".join(comfort_bands(a_w))


def reduction_pct(passive: float, active: float) -> float:
    """Percent reduction ``100·(passive − active)/passive`` (control-spec §4.5); negative = active is worse.

    Parameters
    ----------
    passive : float
        Metric of the passive vehicle (non-zero).
    active : float
        The same metric of the controlled vehicle.

    Returns
    -------
    float
        Reduction [%].

    Raises
    ------
    ValueError
        If ``passive == 0`` or either value is not finite.
    """
    p, a = float(passive), float(active)
    if not (math.isfinite(p) and math.isfinite(a)):
        raise ValueError(f"passive and active must be finite (got {passive!r}, {active!r})")
    if p == 0.0:
        raise ValueError("reduction_pct: passive value is 0, the percent reduction is undefined")
    return 100.0 * (p - a) / p
