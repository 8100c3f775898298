"""Initial controller model θ0 from the plant's linearised a/τ (offline helper; control-spec §1.1, plant-spec §2.5).

The quarter car's a/τ is 4th order with two zeros (plant-spec §2.5):

    G(s) = (b2 s² + b1 s + b0) / (s⁴ + a3 s³ + a2 s² + a1 s + a0)

poles = body mode (≈ 1 Hz) and wheel hop (≈ 7 Hz), zeros = the lightly damped "arm locked" mode (≈ 2.6 Hz, ζ ≈ 0.01).
The default controller model is ``n = 2, m = 0``: ``b0/(s² + a1 s + a0)``. Reductions offered (``method``):

``"eqerr"`` (default)
    The fixed point of the controller's own normalised-gradient law (control-spec §1.4) under white torque excitation:
    least squares of the equation error ``[(s^n + Σ a_j s^j) G(jω) − Σ b_i (jω)^i] / Λ_id(jω)`` over a flat band
    ``0 < f ≤ f_max`` with ``Λ_id = (s + filter_pole)^n``. This is the "online estimator driven by a white-noise-like
    torque" identification that [JL] §II-B describes, done in closed form, so the adaptive law does not pull θ̂ away
    from θ0 under broadband excitation when the controller uses the same Λ. Works for any (n, m). With
    filter_pole = 60 rad/s, f_max = 50 Hz and the describing-function damping (v̂ = 0.15 m/s) it gives a 1.77 Hz,
    ζ ≈ 0.32 model whose high-frequency gain is ≈ 0.32·b2 and DC gain ≈ 0.72·G(0): a compromise between the body mode
    and the arm-locked mode, the frequency region where the closed loop crosses over.
``"dc_hf"``
    DC gain and the first two Markov parameters (``b = b2``, ``a1 = a3 − b1/b2``, ``a0 = b/G(0)``): exact at s = 0
    and s → ∞.
``"dc_body"``
    DC gain and the dominant (lowest-frequency) pole pair, the ≈ 1 Hz body mode.
``"hop_hf"``
    The wheel-hop pole pair with the high-frequency gain b2 (≈ the arm with the body held fixed).
``"exact"``
    The transfer function itself (requires ``n = len(den) − 1`` and ``m = len(num) − 1``).

Closed-loop comparison on the nonlinear quarter car with the default tuning (controller/README.md "Initial model"):
``"eqerr"`` gives the lowest body-acceleration RMS on the bump (0.233 m/s² vs 0.252 ``"dc_hf"``, 0.265 ``"dc_body"``;
passive 0.715) and is the only reduction whose pure arm-angle regulator (k_ref = 0, observer pole 15 rad/s) is stable;
``"hop_hf"`` leaves a persistent oscillation of the arm-locked mode.

Only :func:`theta0_from_quarter_car` / :func:`initial_model_from_quarter_car` import the plant package (absolute
import, lazily): this module is not loaded inside the controller FMU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..plant.params import QuarterCarParams

__all__ = [
    "REDUCTIONS",
    "InitialModel",
    "reduce_transfer_function",
    "initial_model",
    "theta0_from_quarter_car",
    "initial_model_from_quarter_car",
    "lq_weight_for_crossover",
    "hop_model_from_quarter_car",
    "fmu_model_values",
]

REDUCTIONS = ("eqerr", "dc_hf", "dc_body", "hop_hf", "exact")


@dataclass(frozen=True)
class InitialModel:
    """Initial controller model and its operating point.

    Attributes
    ----------
    theta0 : tuple of float
        ``(b_m … b_0, a_{n−1} … a_0)`` in SI units (rad, N m, s).
    r_init : float
        Static arm angle at the operating point [rad] (the channel's ``r_init`` and deviation-variable origin).
    tau0 : float
        Static torque at the operating point [N m].
    n, m : int
        Model orders.
    method : str
        Reduction used.
    """

    theta0: tuple[float, ...]
    r_init: float
    tau0: float
    n: int
    m: int
    method: str

    def as_params_kwargs(self) -> dict:
        """Keyword arguments for :class:`controller.params.AlqParams` (``theta0``, ``r_init``, ``tau0``, ``n``,
        ``m``)."""
        return {"theta0": self.theta0, "r_init": self.r_init, "tau0": self.tau0, "n": self.n, "m": self.m}


def _check_tf(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    if den.size < 2 or den[0] == 0.0:
        raise ValueError("reduce_transfer_function: den must have degree >= 1 with a non-zero leading coefficient")
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise ValueError("reduce_transfer_function: num/den must be finite")
    num = num / den[0]
    den = den / den[0]
    num = np.trim_zeros(num, "f")
    if num.size == 0 or num.size >= den.size:
        raise ValueError("reduce_transfer_function: need a strictly proper, non-zero transfer function")
    return num, den


def _pole_pairs(den: np.ndarray) -> list[np.ndarray]:
    roots = np.roots(den)
    roots = roots[np.argsort(np.abs(roots))]
    return [roots[i : i + 2] for i in range(0, roots.size - 1, 2)]


def reduce_transfer_function(
    num: np.ndarray,
    den: np.ndarray,
    n: int = 2,
    m: int = 0,
    method: str = "eqerr",
    filter_pole: float = 60.0,
    f_max: float = 50.0,
    n_freq: int = 5000,
) -> tuple[float, ...]:
    """Reduce the plant transfer function ``num/den`` to the controller model ``Zp/Rp`` of orders (n, m).

    The methods are described in the module docstring.

    Parameters
    ----------
    num, den : array_like
        Plant a/τ, descending powers (den need not be monic).
    n, m : int
        Controller model orders (deg Rp = n, deg Zp = m ≤ n − 1).
    method : str
        One of :data:`REDUCTIONS`.
    filter_pole, f_max, n_freq : float, float, int
        ``"eqerr"`` only: identification filter ``Λ_id = (s + filter_pole)^n`` [rad/s], band edge [Hz], grid size.

    Returns
    -------
    tuple of float
        ``θ0 = (b_m … b_0, a_{n−1} … a_0)``.
    """
    num, den = _check_tf(num, den)
    if method not in REDUCTIONS:
        raise ValueError(f"reduce_transfer_function: method must be one of {REDUCTIONS} (got {method!r})")
    if n < 1 or not 0 <= m <= n - 1:
        raise ValueError(f"reduce_transfer_function: need n >= 1 and 0 <= m <= n-1 (got n={n}, m={m})")
    dc = num[-1] / den[-1]
    if method == "exact":
        if den.size - 1 != n or num.size - 1 != m:
            raise ValueError(f"'exact' needs n = {den.size - 1} and m = {num.size - 1} (got n={n}, m={m})")
        return tuple(float(x) for x in num) + tuple(float(x) for x in den[1:])
    if method == "eqerr":
        if filter_pole <= 0.0 or f_max <= 0.0 or n_freq < 10:
            raise ValueError("reduce_transfer_function: filter_pole and f_max must be > 0, n_freq >= 10")
        w = np.linspace(0.0, 2.0 * math.pi * f_max, int(n_freq) + 1)[1:]
        s = 1j * w
        g = np.polyval(num, s) / np.polyval(den, s)
        lam = (s + filter_pole) ** n
        cols = [s**i / lam for i in range(m, -1, -1)] + [-(s**j) * g / lam for j in range(n - 1, -1, -1)]
        phi = np.stack(cols, axis=1)
        z = s**n * g / lam
        a_mat = np.concatenate([phi.real, phi.imag])
        rhs = np.concatenate([z.real, z.imag])
        scale = np.max(np.abs(a_mat), axis=0)
        theta = np.linalg.lstsq(a_mat / scale, rhs, rcond=None)[0] / scale
        return tuple(float(x) for x in theta)
    if (n, m) != (2, 0):
        raise ValueError(f"method {method!r} is defined for n = 2, m = 0 only (use 'eqerr')")
    if method == "dc_hf":
        if num.size != den.size - 2:
            raise ValueError("'dc_hf' needs a plant of relative degree 2")
        b = num[0]
        a1 = den[1] - (num[1] / num[0] if num.size > 1 else 0.0)
        return (float(b), float(a1), float(b / dc))
    pairs = _pole_pairs(den)
    pair = pairs[0] if method == "dc_body" else pairs[-1]
    c = np.real(np.poly(pair))
    if method == "dc_body":
        return (float(dc * c[2]), float(c[1]), float(c[2]))
    return (float(num[0]), float(c[1]), float(c[2]))  # hop_hf


def initial_model(
    num: np.ndarray,
    den: np.ndarray,
    arm_angle: float,
    tau0: float = 0.0,
    n: int = 2,
    m: int = 0,
    method: str = "eqerr",
    **kwargs: Any,
) -> InitialModel:
    """θ0 from the plant transfer function plus the static operating point (arm angle, torque) it was linearised about.

    Parameters
    ----------
    num, den : array_like
        Plant a/τ at the operating point.
    arm_angle : float
        Static arm angle [rad] → ``r_init`` and the deviation-variable origin.
    tau0 : float
        Static torque [N m].
    n, m, method, **kwargs
        See :func:`reduce_transfer_function`.
    """
    theta0 = reduce_transfer_function(num, den, n=n, m=m, method=method, **kwargs)
    return InitialModel(theta0, float(arm_angle), float(tau0), n, m, method)


def initial_model_from_quarter_car(
    params: QuarterCarParams | None = None,
    tau0: float = 0.0,
    n: int = 2,
    m: int = 0,
    method: str = "eqerr",
    v_hat: float = 0.15,
    **kwargs: Any,
) -> InitialModel:
    """Initial model of ``plant.quarter_car`` (plant-spec §2.5) at its static equilibrium for the torque ``tau0``.

    Parameters
    ----------
    params : plant.params.QuarterCarParams, optional
        Plant parameters (default ``QuarterCarParams()``).
    tau0 : float
        Static torque [N m].
    n, m, method, **kwargs
        See :func:`reduce_transfer_function`.
    v_hat : float
        Strut velocity amplitude for the describing-function damping [m/s] (plant-spec §2.5; 0.15 → c_s ≈ 5.2 kN s/m).
        ``None``: c1 only.
    """
    from ..plant.params import QuarterCarParams  # lazy: offline design only, never bundled into an FMU

    # (the name at module level is for the annotations only, under TYPE_CHECKING)
    from ..plant.quarter_car import static_equilibrium, transfer_function

    qp = QuarterCarParams() if params is None else params
    a_static, _ = static_equilibrium(qp, tau0)
    num, den = transfer_function(qp, a0=a_static, v_hat=v_hat)
    return initial_model(num, den, a_static, tau0, n=n, m=m, method=method, **kwargs)


def theta0_from_quarter_car(params: QuarterCarParams | None = None, **kwargs: Any) -> tuple[float, ...]:
    """``θ0`` of :func:`initial_model_from_quarter_car` (same arguments)."""
    return initial_model_from_quarter_car(params, **kwargs).theta0


def lq_weight_for_crossover(
    theta0: tuple[float, ...], q1: float, f_c: float, n: int = 2, m: int = 0, torque_scale: float | None = None
) -> float:
    """LQ weight from the return-difference rule ``λ = |G_e(jω_c)|²``, ``G_e = ZpQ1/(RpQm)`` (control-spec §1.7
    "Default tuning").

    Parameters
    ----------
    theta0 : tuple of float
        Model in SI units.
    q1 : float
        ``Q1 = s + q1``.
    f_c : float
        Target LQ crossover [Hz].
    n, m : int
        Model orders.
    torque_scale : float, optional
        Normalisation used by the channel (default ``|a0/b0|``), so the result is in the units of
        ``AlqParams.lq_weight``.
    """
    b = np.asarray(theta0[: m + 1], dtype=float)
    a = np.asarray(theta0[m + 1 : m + 1 + n], dtype=float)
    us = abs(theta0[-1] / theta0[m]) if torque_scale is None else torque_scale
    s = 2j * math.pi * f_c
    ge = np.polyval(b * us, s) * (s + q1) / (np.polyval(np.r_[1.0, a], s) * s)
    return float(abs(ge) ** 2)


def hop_model_from_quarter_car(
    params: QuarterCarParams | None = None, tau0: float = 0.0, v_hat: float = 0.15
) -> InitialModel:
    """The n = 4, m = 2 design model of issue 18: θ0 = the corner's exact linearised a/τ (plant-spec §2.5).

    ``G(s) = (b2 s² + b1 s + b0)/(s⁴ + a3 s³ + a2 s² + a1 s + a0)``: the body mode (≈ 1 Hz), the wheel hop (≈ 7 Hz)
    and the lightly damped arm-locked zero pair (≈ 2.6 Hz) are all in the controller's model, so the LQ design no
    longer believes in phase it does not have (controller/README.md, "Issue 18"). ``θ0 = (b2, b1, b0, a3, a2, a1,
    a0)`` in SI units; strut damping by describing function at ``v_hat`` (the linearisation the margins study uses).
    For a vehicle corner pass ``study.project.corner_quarter_car(wheel_load)``.

    Returns
    -------
    InitialModel
        ``n = 4``, ``m = 2``, ``method = "exact"``; ``as_params_kwargs()`` gives the AlqParams fields and
        :func:`fmu_model_values` the controller FMU's parameters.
    """
    return initial_model_from_quarter_car(params, tau0=tau0, n=4, m=2, method="exact", v_hat=v_hat)


def fmu_model_values(theta0: tuple[float, ...], n: int, m: int) -> dict[str, float | int]:
    """The controller FMUs' model parameters for ``θ0 = (b_m … b_0, a_{n−1} … a_0)``: ``model_n``, ``model_m`` and
    every ``theta0_b0 … theta0_b3``, ``theta0_a0 … theta0_a3`` (0 where the model has no such coefficient), as an
    SSV or a RecurDyn/Simulink parameter dialog takes them (docs/controller-fmu.md)."""
    if not 1 <= n <= 4 or not 0 <= m <= n - 1 or len(theta0) != n + m + 1:
        raise ValueError(f"fmu_model_values: need 1 <= n <= 4, 0 <= m <= n-1 and n+m+1 = {n + m + 1} entries "
                         f"(got n={n}, m={m}, {len(theta0)} entries)")
    out: dict[str, float | int] = {"model_n": int(n), "model_m": int(m)}
    out.update({f"theta0_b{i}": 0.0 for i in range(4)})
    out.update({f"theta0_a{j}": 0.0 for j in range(4)})
    for i in range(m + 1):
        out[f"theta0_b{m - i}"] = float(theta0[i])
    for j in range(n):
        out[f"theta0_a{n - 1 - j}"] = float(theta0[m + 1 + j])
    return out
