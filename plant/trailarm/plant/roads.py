"""Road profiles under the wheels: the [JL] deterministic inputs and ISO 8608 random roads.

Spec: control-spec §5 (eqs. (11)–(13) of [JL], ISO 8608 synthesis method 1) and plant-spec §3.3.

Every road has the same per-wheel interface, called by the quarter-car and the 9-DOF vehicle models at every
integrator stage (1 kHz)::

    z, z_dot = road.z_zdot(t, delay=0.0, side=0)

``z`` is the road height [m] under a wheel whose axle is ``delay`` seconds behind the front axle (``delay = L_i/v``,
see :func:`axle_delays`), ``z_dot`` its *analytic* time derivative [m/s] (the ramp has kinks: never difference
across them), ``side`` 0 = left, 1 = right. The road is zero before the wheel reaches it: ``z(t − delay < 0) = 0``.

Time mode and space mode (control-spec §5.1, plant-spec §3.3 ambiguity). Eqs. (11)–(13) are written in time at the
front wheel. In ``mode="time"`` they are applied as written, at every speed (the bump *length* then scales with
speed, the sine is 0.5 Hz at every speed). In ``mode="space"`` the road is the fixed spatial profile that eq. (11)–(13)
describe at the reference speed ``v_ref`` (25 km/h): ``h(x) = y0(x / v_ref)``, evaluated at ``x = speed·(t − delay)``.
It is computed as ``y0((t − delay)·speed/v_ref)``, so at ``speed == v_ref`` both modes give the same bits.

The per-call path of the deterministic roads is scalar ``math`` only (no numpy). The ISO 8608 road evaluates a
precomputed sum of sinusoids with numpy. Only numpy and the standard library are imported: this module runs inside
FMUs (docs/design.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

import numpy as np

from ..constants import V_PAPER_LOW
from ..validate import finite, nonnegative, positive

#: Integer codes of the road kinds, for FMU Integer parameters (``make_road(ROAD_KINDS[code], ...)``).
ROAD_KINDS: dict[int, str] = {0: "flat", 1: "bump", 2: "ramp", 3: "sine", 4: "iso8608"}
#: Integer codes of the deterministic-road modes, for FMU Integer parameters.
ROAD_MODES: dict[int, str] = {0: "time", 1: "space"}

#: [JL] reference speed, 25 km/h [m/s] (control-spec §5.1).
V_REF: float = V_PAPER_LOW

#: ISO 8608 displacement PSD at n0 = 0.1 cycles/m, geometric mean of each class [m^3] (control-spec §5.2 table).
ISO8608_GD_N0: dict[str, float] = {c: 16e-6 * 4.0**k for k, c in enumerate("ABCDEFGH")}
#: ISO 8608 reference spatial frequency [cycles/m].
ISO8608_N0: float = 0.1


class Road(Protocol):
    """What a vehicle model needs from a road (see the module docstring)."""

    def z_zdot(self, t: float, delay: float = 0.0, side: int = 0) -> tuple[float, float]:
        """Road height [m] and its analytic time derivative [m/s] under one wheel.

        Parameters
        ----------
        t : float
            Time [s].
        delay : float
            Delay of the wheel's axle behind the front axle [s] (``L_i / v``).
        side : int
            0 = left, 1 = right.

        Returns
        -------
        tuple of float
            ``(z, z_dot)``, zero while ``t − delay < 0``.
        """
        ...


# --------------------------------------------------------------------------------------------------------------
# validation helpers (construction time only)


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _mode(owner: str, value: Any) -> str:
    if _is_int(value) and int(value) in ROAD_MODES:
        return ROAD_MODES[int(value)]
    if isinstance(value, str) and value.lower() in ROAD_MODES.values():
        return value.lower()
    raise ValueError(f"{owner}.mode must be 'time' or 'space' (or the codes {ROAD_MODES}) (got {value!r})")


def _sides(owner: str, value: Any) -> tuple[bool, bool]:
    try:
        left, right = value
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.sides must be a pair (left, right) of booleans (got {value!r})") from None
    return (bool(left), bool(right))


def _bad_side(side: Any) -> ValueError:
    return ValueError(f"side must be 0 (left) or 1 (right) (got {side!r})")


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)  # frozen dataclass: normalise / cache in __post_init__


# --------------------------------------------------------------------------------------------------------------
# deterministic roads


@dataclass(frozen=True)
class FlatRoad:
    """A flat road: ``z = 0``, ``z_dot = 0`` under every wheel (static equilibrium, controller tests)."""

    def z_zdot(self, t: float, delay: float = 0.0, side: int = 0) -> tuple[float, float]:
        """Road height [m] and its time derivative [m/s]: always ``(0.0, 0.0)``.

        Parameters
        ----------
        t : float
            Time [s].
        delay : float
            Axle delay behind the front axle [s].
        side : int
            0 = left, 1 = right.
        """
        if side != 0 and side != 1:
            raise _bad_side(side)
        return (0.0, 0.0)


class _ShapedRoad:
    """Shared per-call path of the deterministic roads: time/space mode scaling, delay and side selection.

    Subclasses set ``_scale`` (1 in time mode, ``speed/v_ref`` in space mode) and ``_on`` (per-side switch), and
    implement ``_shape(tau) -> (y0(tau), y0'(tau)·_scale)`` for the eq. (11)–(13) time profile ``y0``.
    """

    _scale: float
    _on: tuple[bool, bool]

    def _shape(self, tau: float) -> tuple[float, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _setup(self, owner: str) -> None:
        _set(self, "mode", _mode(owner, self.mode))  # type: ignore[attr-defined]
        speed = positive(owner, "speed", self.speed, "m/s")  # type: ignore[attr-defined]
        v_ref = positive(owner, "v_ref", self.v_ref, "m/s")  # type: ignore[attr-defined]
        _set(self, "speed", speed)
        _set(self, "v_ref", v_ref)
        _set(self, "sides", _sides(owner, self.sides))  # type: ignore[attr-defined]
        _set(self, "_scale", 1.0 if self.mode == "time" else speed / v_ref)  # type: ignore[attr-defined]
        _set(self, "_on", self.sides)  # type: ignore[attr-defined]

    def z_zdot(self, t: float, delay: float = 0.0, side: int = 0) -> tuple[float, float]:
        """Road height [m] and its analytic time derivative [m/s] under one wheel.

        Parameters
        ----------
        t : float
            Time [s] (the caller's ``t0 + k·h``).
        delay : float
            Delay of the wheel's axle behind the front axle [s], ``L_i / v`` (plant-spec §3.3).
        side : int
            0 = left, 1 = right.

        Returns
        -------
        tuple of float
            ``(z, z_dot)``; ``(0.0, 0.0)`` before the wheel reaches the profile (``t − delay < 0``) and on a side
            switched off in ``sides``.
        """
        if side != 0 and side != 1:
            raise _bad_side(side)
        if not self._on[side]:
            return (0.0, 0.0)
        return self._shape((t - delay) * self._scale)


@dataclass(frozen=True)
class BumpRoad(_ShapedRoad):
    """One-cycle cosine bump, [JL] eq. (11): ``y0(t) = h(1 − cos(2πt/duration))/2`` for ``0 ≤ t ≤ duration``, else 0.

    With the defaults ``duration = 0.25 s`` this is ``h(1 − cos 8πt)/2`` (a 4 Hz cosine); in space mode the bump is
    ``v_ref·duration = 1.736 m`` long (control-spec §5.1).

    Parameters
    ----------
    h : float
        Bump height [m] (negative: a dip).
    duration : float
        Bump duration at the front wheel [s] (time mode) or at ``v_ref`` (space mode).
    mode : str or int
        ``"time"`` or ``"space"`` (or a :data:`ROAD_MODES` code); see the module docstring.
    speed : float
        Vehicle speed [m/s]; used in space mode only.
    v_ref : float
        Speed at which the time profile defines the spatial one [m/s] (25 km/h).
    sides : tuple of bool
        ``(left, right)``: which wheel tracks carry the bump (``(True, False)`` = left only, a roll input).
    """

    h: float = 0.04  # m
    duration: float = 0.25  # s
    mode: str = "time"
    speed: float = V_REF  # m/s
    v_ref: float = V_REF  # m/s
    sides: tuple[bool, bool] = (True, True)
    _omega: float = field(init=False, repr=False, compare=False)
    _rate: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _set(self, "h", finite(owner, "h", self.h, "m"))
        _set(self, "duration", positive(owner, "duration", self.duration, "s"))
        self._setup(owner)
        omega = 2.0 * math.pi / self.duration  # == 8π exactly for 0.25 s
        _set(self, "_omega", omega)
        _set(self, "_rate", self.h / 2.0 * omega * self._scale)

    def _shape(self, tau: float) -> tuple[float, float]:
        if tau < 0.0 or tau > self.duration:
            return (0.0, 0.0)
        arg = self._omega * tau
        return (self.h * (1.0 - math.cos(arg)) / 2.0, self._rate * math.sin(arg))


@dataclass(frozen=True)
class RampRoad(_ShapedRoad):
    """Limited ramp, [JL] eq. (12): 0 for ``t < t_start``; ``h(t − t_start)/t_rise`` up to ``t_start + t_rise``; then h.

    With the defaults this is ``10h(t − 1)`` for ``1 ≤ t < 1.1 s``. [JL] does not give h; 0.04 m is assumed
    (control-spec §5.1 [A]). The derivative is piecewise (``h/t_rise`` on ``[t_start, t_start + t_rise)``, 0 elsewhere).

    Parameters
    ----------
    h : float
        Final elevation [m].
    t_start : float
        Start of the rise at the front wheel [s] (at ``v_ref`` in space mode: the ramp starts at ``v_ref·t_start``).
    t_rise : float
        Rise time [s] (space mode: rise length ``v_ref·t_rise`` = 0.694 m).
    mode, speed, v_ref, sides
        As in :class:`BumpRoad`.
    """

    h: float = 0.04  # m
    t_start: float = 1.0  # s
    t_rise: float = 0.1  # s
    mode: str = "time"
    speed: float = V_REF  # m/s
    v_ref: float = V_REF  # m/s
    sides: tuple[bool, bool] = (True, True)
    _t_end: float = field(init=False, repr=False, compare=False)
    _slope: float = field(init=False, repr=False, compare=False)
    _rate: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _set(self, "h", finite(owner, "h", self.h, "m"))
        _set(self, "t_start", nonnegative(owner, "t_start", self.t_start, "s"))
        _set(self, "t_rise", positive(owner, "t_rise", self.t_rise, "s"))
        self._setup(owner)
        _set(self, "_t_end", self.t_start + self.t_rise)
        _set(self, "_slope", self.h / self.t_rise)
        _set(self, "_rate", self.h / self.t_rise * self._scale)

    def _shape(self, tau: float) -> tuple[float, float]:
        if tau < self.t_start:
            return (0.0, 0.0)
        if tau < self._t_end:
            return (self._slope * (tau - self.t_start), self._rate)
        return (self.h, 0.0)


@dataclass(frozen=True)
class SineRoad(_ShapedRoad):
    """Sinusoid, [JL] eq. (13): ``y0(t) = (h/2)(1 − cos(2πt/period))`` for ``t ≥ 0`` (= ``(h/2)(1 + sin(πt − π/2))``).

    Peak-to-peak h, period 2 s at the front wheel; in space mode the wavelength is ``v_ref·period`` = 13.89 m, so at
    70 km/h the period is ``2·25/70`` s (1.4 Hz). Zero before the wheel reaches it (it starts at a trough, with zero
    slope, so the start is smooth).

    Parameters
    ----------
    h : float
        Peak-to-peak amplitude [m].
    period : float
        Period at the front wheel [s] (at ``v_ref`` in space mode).
    mode, speed, v_ref, sides
        As in :class:`BumpRoad`.
    """

    h: float = 0.04  # m
    period: float = 2.0  # s
    mode: str = "time"
    speed: float = V_REF  # m/s
    v_ref: float = V_REF  # m/s
    sides: tuple[bool, bool] = (True, True)
    _omega: float = field(init=False, repr=False, compare=False)
    _rate: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _set(self, "h", finite(owner, "h", self.h, "m"))
        _set(self, "period", positive(owner, "period", self.period, "s"))
        self._setup(owner)
        omega = 2.0 * math.pi / self.period  # == π exactly for 2 s
        _set(self, "_omega", omega)
        _set(self, "_rate", self.h / 2.0 * omega * self._scale)

    def _shape(self, tau: float) -> tuple[float, float]:
        if tau < 0.0:
            return (0.0, 0.0)
        arg = self._omega * tau
        return (self.h * (1.0 - math.cos(arg)) / 2.0, self._rate * math.sin(arg))


# --------------------------------------------------------------------------------------------------------------
# ISO 8608 random road


def _smooth_size(n: int) -> int:
    """Smallest 2^a·3^b·5^c >= n (a fast FFT length)."""
    best = 1 << max(0, (n - 1).bit_length())
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


@dataclass(frozen=True)
class ISO8608Road:
    """ISO 8608 random road, sum of sinusoids (control-spec §5.2, synthesis method 1).

    ``h(x) = Σ_i sqrt(2·Gd(n_i)·Δn)·cos(2π n_i x + φ_i)``, ``n_i = n1 + (i − ½)Δn``, ``Δn = (n2 − n1)/N``,
    ``Gd(n) = Gd(n0)(n/n0)^−2`` with the class geometric mean ``Gd(n0)`` (:data:`ISO8608_GD_N0`), ``n0 = 0.1``
    cycles/m, and phases ``φ_i ~ U[0, 2π)`` from ``numpy.random.default_rng(seed)`` (the right-track phases are the
    generator's second draw, so the left track does not depend on ``lateral``). The theoretical rms is
    ``sqrt(Gd(n0) n0² (1/n1 − 1/n2))`` (15.2 mm for class C).

    A wheel sees ``z(t) = w(x)·h(x)`` at ``x = speed·(t − delay)``, where ``w`` is a raised-cosine fade-in over the
    first ``fade_in`` metres (the road starts at 0 with zero slope, like the deterministic roads, so the static
    equilibrium on a flat road is the right initial state) and ``z = 0`` for ``x < 0``.

    Evaluation. A direct sum costs about 2N trigonometric terms per call (≈ 0.1 ms for N = 2819), too slow for
    several wheels × integrator stages at 1 kHz. The construction therefore tabulates the exact sum and its exact
    slope on a uniform grid over one repeat period ``P = 1/Δn`` (one inverse FFT each, as the analytic signal
    ``g(x) = Σ A_i e^{j(2π n_i x + φ_i)}``, ``h = Re g``), and ``z_zdot`` evaluates a cubic Hermite interpolant of
    ``g`` (scalar math, ~2 µs); beyond one period ``g(x + P) = e^{j2π c P} g(x)`` with ``c = n1 + Δn/2`` continues it
    exactly. ``z_dot = speed·d(w·h)/dx`` is the exact derivative of the returned height. With ``table_dx = 0.02 m``
    the interpolant differs from the direct sum (:meth:`profile`) by ≈ 5e-8 m for class C (∝ class amplitude).

    The envelope repeats every ``P = 1/Δn``; ``length`` is the distance over which the profile must not repeat.
    With ``n_waves=None`` the number of waves is ``ceil((n2 − n1)·length)``; an explicit ``n_waves`` that repeats
    within ``length`` is refused.

    Parameters
    ----------
    road_class : str
        ISO 8608 class "A" … "H".
    speed : float
        Vehicle speed [m/s].
    seed : int
        Seed of the phase generator (same seed, same road, same bits).
    n_waves : int or None
        Number of sinusoids N (the resolved value is stored).
    n1, n2 : float
        Spatial band [cycles/m] (0.011–2.83: wavelengths 0.35–90 m).
    lateral : str
        ``"identical"`` (left = right: pure heave/pitch) or ``"independent"`` (right track with its own phases).
    length : float
        Non-repeating road length [m].
    fade_in : float
        Length of the raised-cosine fade-in at the start [m] (0: none, the road then steps at x = 0).
    table_dx : float
        Largest grid spacing of the interpolation table [m] (≤ 0.1/n2; the actual spacing is P/M for an FFT size M).
    """

    road_class: str = "C"
    speed: float = V_REF  # m/s
    seed: int = 0
    n_waves: int | None = None
    n1: float = 0.011  # cycles/m
    n2: float = 2.83  # cycles/m
    lateral: str = "identical"
    length: float = 1000.0  # m
    fade_in: float = 5.0  # m
    table_dx: float = 0.02  # m
    _n: np.ndarray = field(init=False, repr=False, compare=False)  # n_i [cycles/m]
    _amp: np.ndarray = field(init=False, repr=False, compare=False)  # A_i = sqrt(2 Gd(n_i) Δn) [m]
    _phase: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)  # φ_i [rad]
    _dx: float = field(init=False, repr=False, compare=False)  # table spacing [m]
    _period: float = field(init=False, repr=False, compare=False)  # P = 1/Δn [m]
    _cells: int = field(init=False, repr=False, compare=False)  # M
    _wrap: float = field(init=False, repr=False, compare=False)  # 2π c P mod 2π [rad]
    _g: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)  # g(x_m), M+1 nodes
    _dg: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)  # g'(x_m)·dx

    def __post_init__(self) -> None:
        owner = type(self).__name__
        cls = str(self.road_class).upper()
        if cls not in ISO8608_GD_N0:
            raise ValueError(f"{owner}.road_class must be one of {sorted(ISO8608_GD_N0)} (got {self.road_class!r})")
        _set(self, "road_class", cls)
        _set(self, "speed", positive(owner, "speed", self.speed, "m/s"))
        if not _is_int(self.seed) or self.seed < 0:
            raise ValueError(f"{owner}.seed must be an integer >= 0 (got {self.seed!r})")
        _set(self, "seed", int(self.seed))
        n1 = positive(owner, "n1", self.n1, "cycles/m")
        n2 = positive(owner, "n2", self.n2, "cycles/m")
        if n2 <= n1:
            raise ValueError(f"{owner}.n2 must be > n1 = {n1} cycles/m (got {self.n2!r})")
        _set(self, "n1", n1)
        _set(self, "n2", n2)
        if self.lateral not in ("identical", "independent"):
            raise ValueError(f"{owner}.lateral must be 'identical' or 'independent' (got {self.lateral!r})")
        length = positive(owner, "length", self.length, "m")
        _set(self, "length", length)
        _set(self, "fade_in", nonnegative(owner, "fade_in", self.fade_in, "m"))
        table_dx = positive(owner, "table_dx", self.table_dx, "m")
        if table_dx > 0.1 / n2:
            raise ValueError(f"{owner}.table_dx must be <= 0.1/n2 = {0.1 / n2:.4g} m (got {self.table_dx!r})")
        _set(self, "table_dx", table_dx)
        if self.n_waves is None:
            n_waves = math.ceil((n2 - n1) * length)
        else:
            if not _is_int(self.n_waves) or self.n_waves < 1:
                raise ValueError(f"{owner}.n_waves must be an integer >= 1 or None (got {self.n_waves!r})")
            n_waves = int(self.n_waves)
            repeat = n_waves / (n2 - n1)
            if repeat < length * (1.0 - 1e-12):
                need = math.ceil((n2 - n1) * length)
                raise ValueError(
                    f"{owner}.n_waves = {n_waves} repeats the profile every {repeat:.4g} m < length = {length:.4g} m; "
                    f"use n_waves >= {need} or a shorter length"
                )
        _set(self, "n_waves", n_waves)

        dn = (n2 - n1) / n_waves
        n = n1 + (np.arange(n_waves) + 0.5) * dn
        amp = np.sqrt(2.0 * self.psd(n) * dn)
        rng = np.random.default_rng(self.seed)
        phases = rng.uniform(0.0, 2.0 * np.pi, size=(2, n_waves))  # row 1 always drawn: left is lateral-independent
        left = np.ascontiguousarray(phases[0])
        right = np.ascontiguousarray(phases[1]) if self.lateral == "independent" else left
        _set(self, "_n", n)
        _set(self, "_amp", amp)
        _set(self, "_phase", (left, right))

        # table over one envelope period P = 1/Δn: g(x_m) = e^{j2π c x_m} Σ_i C_i e^{j2π i m/M}, x_m = m P/M
        period = 1.0 / dn
        cells = _smooth_size(max(n_waves, math.ceil(period / table_dx)))
        dx = period / cells
        c0 = n1 + 0.5 * dn
        x = np.arange(cells + 1) * dx
        carrier = np.exp(2j * np.pi * c0 * x)
        tables = []
        for ph in (left, right) if right is not left else (left,):
            coef = np.zeros(cells, dtype=complex)
            coef[:n_waves] = amp * np.exp(1j * ph)
            s = np.fft.ifft(coef) * cells
            coef[:n_waves] *= 2j * np.pi * n
            d = np.fft.ifft(coef) * cells
            s = np.append(s, s[0])  # node M: the envelope is P-periodic
            d = np.append(d, d[0])
            tables.append((carrier * s, carrier * d * dx))
        g = (tables[0][0], tables[-1][0])
        dg = (tables[0][1], tables[-1][1])
        _set(self, "_dx", dx)
        _set(self, "_period", period)
        _set(self, "_cells", cells)
        _set(self, "_wrap", math.fmod(2.0 * math.pi * c0 * period, 2.0 * math.pi))
        _set(self, "_g", g)
        _set(self, "_dg", dg)

    @property
    def gd_n0(self) -> float:
        """Displacement PSD at n0 = 0.1 cycles/m of this class [m^3]."""
        return ISO8608_GD_N0[self.road_class]

    @property
    def rms_theory(self) -> float:
        """Theoretical rms of the band-limited profile, ``sqrt(Gd(n0) n0² (1/n1 − 1/n2))`` [m] (control-spec §5.2)."""
        return math.sqrt(self.gd_n0 * ISO8608_N0**2 * (1.0 / self.n1 - 1.0 / self.n2))

    def psd(self, n: Any) -> np.ndarray:
        """One-sided displacement PSD ``Gd(n) = Gd(n0)(n/n0)^−2`` of this class (control-spec §5.2).

        Parameters
        ----------
        n : array_like
            Spatial frequencies [cycles/m], > 0.

        Returns
        -------
        numpy.ndarray
            ``Gd(n)`` [m^3].
        """
        n = np.asarray(n, dtype=float)
        return self.gd_n0 * (n / ISO8608_N0) ** -2.0

    def z_zdot(self, t: float, delay: float = 0.0, side: int = 0) -> tuple[float, float]:
        """Road height [m] and its analytic time derivative [m/s] under one wheel, at ``x = speed·(t − delay)``.

        Parameters
        ----------
        t : float
            Time [s].
        delay : float
            Delay of the wheel's axle behind the front axle [s].
        side : int
            0 = left, 1 = right.

        Returns
        -------
        tuple of float
            ``(z, z_dot)``; ``(0.0, 0.0)`` for ``x < 0``.
        """
        if side != 0 and side != 1:
            raise _bad_side(side)
        x = self.speed * (t - delay)
        if x < 0.0:
            return (0.0, 0.0)
        q, r = divmod(x, self._period)
        u = r / self._dx
        m = int(u)
        if m >= self._cells:  # r rounded up to P
            m = self._cells - 1
        u -= m
        g = self._g[side]
        dg = self._dg[side]
        y0 = complex(g[m])
        y1 = complex(g[m + 1])
        s0 = complex(dg[m])
        s1 = complex(dg[m + 1])
        # cubic Hermite in u on [x_m, x_m+1] (slopes already scaled by dx)
        u2 = u * u
        u3 = u2 * u
        val = (2.0 * u3 - 3.0 * u2 + 1.0) * y0 + (u3 - 2.0 * u2 + u) * s0 + (3.0 * u2 - 2.0 * u3) * y1 + (u3 - u2) * s1
        der = (
            (6.0 * u2 - 6.0 * u) * (y0 - y1) + (3.0 * u2 - 4.0 * u + 1.0) * s0 + (3.0 * u2 - 2.0 * u) * s1
        ) / self._dx
        if q:
            rot = complex(math.cos(self._wrap * q), math.sin(self._wrap * q))
            val *= rot
            der *= rot
        h = val.real
        dh = der.real
        if x >= self.fade_in:
            return (h, self.speed * dh)
        a = math.pi / self.fade_in
        w = 0.5 * (1.0 - math.cos(a * x))
        dw = 0.5 * a * math.sin(a * x)
        return (w * h, self.speed * (dw * h + w * dh))

    def profile(self, x: Any, side: int = 0) -> np.ndarray:
        """Road height [m] at distances ``x`` [m] by the direct sum of sinusoids (offline reference, vectorised).

        For tests, plots and PSD checks; :meth:`z_zdot` agrees with it to interpolation accuracy (≈ 5e-8 m for
        class C at the default ``table_dx``). Evaluates the sum in blocks of about 2·10⁶ terms.

        Parameters
        ----------
        x : array_like
            Distances from the start of the road [m].
        side : int
            0 = left, 1 = right.

        Returns
        -------
        numpy.ndarray
            Heights, same shape as ``x`` (0 for ``x < 0``, fade-in applied).
        """
        if side != 0 and side != 1:
            raise _bad_side(side)
        xa = np.asarray(x, dtype=float)
        flat = xa.ravel()
        out = np.empty_like(flat)
        k = 2.0 * np.pi * self._n
        block = max(1, 2_000_000 // int(self.n_waves or 1))  # (n_waves is resolved to an int at construction)
        for i in range(0, flat.size, block):
            xb = flat[i : i + block]
            out[i : i + block] = np.cos(np.outer(xb, k) + self._phase[side]) @ self._amp
        if self.fade_in > 0.0:
            ramp = 0.5 * (1.0 - np.cos(np.pi * np.clip(flat, 0.0, None) / self.fade_in))
            out *= np.where(flat >= self.fade_in, 1.0, ramp)
        out[flat < 0.0] = 0.0
        return out.reshape(xa.shape)


# --------------------------------------------------------------------------------------------------------------
# factory and axle delays

_ROAD_CLASSES: dict[str, type] = {
    "flat": FlatRoad,
    "bump": BumpRoad,
    "ramp": RampRoad,
    "sine": SineRoad,
    "iso8608": ISO8608Road,
}


def make_road(kind: str | int, **kw: Any) -> Road:
    """Build a road from its kind name (or :data:`ROAD_KINDS` code) and keyword parameters.

    Parameters
    ----------
    kind : str or int
        ``"flat"``, ``"bump"``, ``"ramp"``, ``"sine"``, ``"iso8608"`` (case-insensitive) or the integer code.
    **kw
        Parameters of the road class (e.g. ``h``, ``mode``, ``speed``; ``mode`` may be a :data:`ROAD_MODES` code).

    Returns
    -------
    Road
        The validated road object.

    Raises
    ------
    ValueError
        Unknown kind (the message lists the valid kinds) or a parameter the kind does not have.
    """
    if _is_int(kind):
        if int(kind) not in ROAD_KINDS:
            raise ValueError(f"unknown road kind code {kind!r}; valid codes: {ROAD_KINDS}")
        name = ROAD_KINDS[int(kind)]
    elif isinstance(kind, str) and kind.lower() in _ROAD_CLASSES:
        name = kind.lower()
    else:
        raise ValueError(f"unknown road kind {kind!r}; valid kinds: {', '.join(_ROAD_CLASSES)} (or codes {ROAD_KINDS})")
    cls = _ROAD_CLASSES[name]
    allowed = [f.name for f in fields(cls) if f.init]
    unknown = sorted(set(kw) - set(allowed))
    if unknown:
        raise ValueError(f"road kind {name!r} has no parameter(s) {unknown}; valid: {allowed or 'none'}")
    return cls(**kw)


def axle_delays(x_axles: Any, speed: float) -> tuple[float, ...]:
    """Road delays of each axle behind the first one, ``(x_1 − x_i)/v`` [s] (plant-spec §3.3, control-spec §5.1).

    Parameters
    ----------
    x_axles : sequence of float
        Axle x positions in the hull frame [m], x forward, ordered front to rear (e.g. ``[2.20, -0.40, -1.80]``).
    speed : float
        Vehicle speed [m/s] (> 0).

    Returns
    -------
    tuple of float
        One delay per axle, the first being 0 (0, 0.374, 0.576 s at 25 km/h for the example).
    """
    v = positive("axle_delays", "speed", speed, "m/s")
    xs = [finite("axle_delays", f"x_axles[{i}]", x, "m") for i, x in enumerate(x_axles)]
    if not xs:
        raise ValueError("axle_delays.x_axles must hold at least one axle position (got an empty sequence)")
    for i in range(1, len(xs)):
        if xs[i] > xs[i - 1]:
            raise ValueError(f"axle_delays.x_axles must be ordered front to rear (x non-increasing), got {xs}")
    return tuple((xs[0] - x) / v for x in xs)
