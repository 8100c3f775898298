"""Parametric model and normalised gradient adaptive law with projection (control-spec §1.4, §1.7, §1.8).

Parametric model (control-spec §1.4), from ``R̂p y = Ẑp u`` filtered by ``1/Λ(s)``, ``Λ = (s + ℓ)^n``:

    z = θ*ᵀφ,   z = s^n/Λ · y = y − ℓᵀ ξ_y,   φ = [ξ_u(b-part) ; −ξ_y],   ξ = [s^{n−1}, …, 1]ᵀ/Λ · (input)

with controllable-canonical filter states (highest derivative first). Only the structurally non-zero numerator
coefficients are kept: ``θ = [b_m … b_0, a_{n−1} … a_0]`` (default n = 2, m = 0: ``φ = [1/Λ·u, −s/Λ·y, −1/Λ·y]``).

Signals are deviation variables about the operating point (control-spec §1.7 "Operating-point bias"): ``ỹ = y − y_op``
[rad] and ``ũ = (u − u_op)/torque_scale`` (normalised torque). θ here is in those units: ``b_i = b_i,SI·torque_scale``.

Adaptive law, per sample (control-spec §1.7 steps 2–4):

    m² = 1 + α_n φᵀφ + dt·φᵀΓφ                (self-limiting: κ = dt φᵀΓφ/m² < 1 for any Γ)
    ε  = (z − θ̂ᵀφ)/m²
    θ̂ ← Proj_box(θ̂ + dt·(Γ φ (ε + g) − σ_s (θ̂ − θ0)))        Γ = γ·diag(θ0²)

``g`` is the dead-zone correction and ``σ_s`` the switching-σ leakage of §1.8 (both optional). The projection set is the
box ``|θ̂_i − θ0_i| ≤ box_frac |θ0_i|`` intersected with ``sgn(b0)·b̂0 ≥ b0_min_frac·|b0(θ0)|``; with a diagonal Γ it is
a clip.

Filter discretisation: exact ZOH for the ``u`` branch (u really is piecewise constant) and exact FOH (linear
interpolation between samples) for the ``y`` branch; a ZOH on y adds a half-sample lag that biases θ̂ by ≈ 2.5 %
(control-spec §1.7, §1.9 item 6). All per-step arithmetic uses Python floats (small-array numpy overhead would
dominate).
"""

from __future__ import annotations

import math

import numpy as np

from .linalg import dot, zoh
from .linalg import foh as foh_discretisation
from .lq import poly_power

__all__ = ["GradientEstimator", "projection_bounds"]


def projection_bounds(
    theta0: tuple[float, ...], m: int, box_frac: float, b0_min_frac: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Box bounds of the projection (control-spec §1.4).

    Parameters
    ----------
    theta0 : tuple of float
        Initial model ``[b_m … b_0, a_{n−1} … a_0]``.
    m : int
        Numerator degree; ``theta0[m]`` is b0.
    box_frac : float
        Half-width of the box relative to ``|θ0_i|``.
    b0_min_frac : float
        ``sgn(b0)·b̂0 ≥ b0_min_frac·|b0|``.

    Returns
    -------
    lower, upper : tuple of float
    """
    lo = [t - box_frac * abs(t) for t in theta0]
    hi = [t + box_frac * abs(t) for t in theta0]
    b0 = theta0[m]
    bmin = b0_min_frac * abs(b0)
    if b0 > 0:
        lo[m] = max(lo[m], bmin)
        hi[m] = max(hi[m], lo[m])
    else:
        hi[m] = min(hi[m], -bmin)
        lo[m] = min(lo[m], hi[m])
    return tuple(lo), tuple(hi)


class GradientEstimator:
    """Filtered-regressor normalised gradient estimator (control-spec §1.4, §1.7 steps 2–4, 10–11).

    Parameters
    ----------
    n, m : int
        Model orders.
    theta0 : tuple of float
        Initial (and leakage target) estimate in normalised units.
    filter_pole : float
        ``Λ(s) = (s + filter_pole)^n`` [rad/s].
    dt : float
        Sample time [s].
    gamma : float
        ``Γ = γ·diag(θ0²)``.
    alpha_n : float
        Static normalisation weight.
    lower, upper : tuple of float
        Projection box (see :func:`projection_bounds`).
    foh : bool
        FOH (True) or ZOH (False) on the y branch.
    sigma0, sigma_m0 : float
        Switching-σ leakage: ``σ_s = 0`` if ``d ≤ M0``, ``σ0(d/M0 − 1)`` if ``M0 < d ≤ 2M0``, ``σ0`` otherwise, with
        ``d = max_i |θ̂_i − θ0_i|/|θ0_i|`` (control-spec §1.8, leakage towards θ0 [A]).
    dead_zone : float
        Dead-zone width g0 on ``ε m`` (control-spec §1.8).

    Attributes
    ----------
    theta : list of float
        Current estimate θ̂ (normalised units).
    eps : float
        Last normalised estimation error ε.
    """

    def __init__(
        self,
        n: int,
        m: int,
        theta0: tuple[float, ...],
        filter_pole: float,
        dt: float,
        gamma: float,
        alpha_n: float,
        lower: tuple[float, ...],
        upper: tuple[float, ...],
        foh: bool = True,
        sigma0: float = 0.0,
        sigma_m0: float = 0.5,
        dead_zone: float = 0.0,
    ) -> None:
        self.n = n
        self.m = m
        self.theta0 = tuple(float(t) for t in theta0)
        self.dt = dt
        self.lower = tuple(lower)
        self.upper = tuple(upper)
        self.alpha_n = alpha_n
        self.sigma0 = sigma0
        self.sigma_m0 = sigma_m0
        self.dead_zone = dead_zone
        self.foh = foh
        self._gain = tuple(gamma * t * t for t in self.theta0)
        self._inv_abs_theta0 = tuple(1.0 / abs(t) if t != 0.0 else 0.0 for t in self.theta0)
        lam = poly_power(filter_pole, n)  # ℓ_{n−1} … ℓ_0
        self.lam = lam
        a_l = np.zeros((n, n))
        a_l[0, :] = -np.asarray(lam)
        a_l[1:, :-1] = np.eye(n - 1)
        e1 = np.zeros(n)
        e1[0] = 1.0
        phi_l, gam_u = zoh(a_l, e1, dt)
        self._phi = tuple(tuple(float(x) for x in row) for row in phi_l)
        self._gam_u = tuple(float(x) for x in gam_u)
        if foh:
            _, g0, g1 = foh_discretisation(a_l, e1, dt)
        else:
            g0, g1 = gam_u, np.zeros(n)
        self._gam_y0 = tuple(float(x) for x in g0)
        self._gam_y1 = tuple(float(x) for x in g1)
        self._ib = n - 1 - m  # ξ index of s^m/Λ
        self._n2 = n == 2  # unrolled filter updates
        self._n4 = n == 4  # unrolled filter updates of the hop-mode design model (issue 18)
        self._n2m0 = n == 2 and m == 0  # unrolled regressor
        self._ss = 1.0 / lam[-1]  # steady-state ξ_n per unit input (1/ℓ_0)
        self.xi_u = [0.0] * n
        self.xi_y = [0.0] * n
        self.theta = list(self.theta0)
        self.y_prev = 0.0
        self.eps = 0.0

    # -- state
    def reset(self, y_dev: float, u_dev: float) -> None:
        """Filters at steady state for a plant at rest (``ỹ``, ``ũ`` constant since −∞); ``θ̂ = θ0``."""
        n = self.n
        self.xi_u = [0.0] * (n - 1) + [u_dev * self._ss]
        self.xi_y = [0.0] * (n - 1) + [y_dev * self._ss]
        self.theta = list(self.theta0)
        self.y_prev = float(y_dev)
        self.eps = 0.0

    def get_state(self) -> dict:
        """Copy of the mutable state (picklable)."""
        return {
            "xi_u": list(self.xi_u),
            "xi_y": list(self.xi_y),
            "theta": list(self.theta),
            "y_prev": self.y_prev,
            "eps": self.eps,
        }

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state`."""
        self.xi_u = list(state["xi_u"])
        self.xi_y = list(state["xi_y"])
        self.theta = list(state["theta"])
        self.y_prev = float(state["y_prev"])
        self.eps = float(state["eps"])

    # -- per-sample updates
    def propagate_u(self, u_dev: float) -> None:
        """``ξ_u ← Φ_Λ ξ_u + Γ_Λ ũ`` with the torque applied over the last interval (exact ZOH, §1.7 step 10)."""
        x = self.xi_u
        if self._n2:
            (p00, p01), (p10, p11) = self._phi
            g0, g1 = self._gam_u
            x0, x1 = x
            self.xi_u = [p00 * x0 + p01 * x1 + g0 * u_dev, p10 * x0 + p11 * x1 + g1 * u_dev]
            return
        if self._n4:  # unrolled n = 4: linalg.dot written as 0.0 + … (the same operations, same bits)
            (p00, p01, p02, p03), (p10, p11, p12, p13), (p20, p21, p22, p23), (p30, p31, p32, p33) = self._phi
            g0, g1, g2, g3 = self._gam_u
            x0, x1, x2, x3 = x
            self.xi_u = [
                0.0 + p00 * x0 + p01 * x1 + p02 * x2 + p03 * x3 + g0 * u_dev,
                0.0 + p10 * x0 + p11 * x1 + p12 * x2 + p13 * x3 + g1 * u_dev,
                0.0 + p20 * x0 + p21 * x1 + p22 * x2 + p23 * x3 + g2 * u_dev,
                0.0 + p30 * x0 + p31 * x1 + p32 * x2 + p33 * x3 + g3 * u_dev,
            ]
            return
        self.xi_u = [dot(row, x) + g * u_dev for row, g in zip(self._phi, self._gam_u, strict=True)]

    def propagate_y(self, y_dev: float) -> None:
        """``ξ_y`` from ``t_{k−1}`` to ``t_k`` after measuring ``y_k`` (FOH or ZOH, control-spec §1.7 step 11)."""
        x = self.xi_y
        yp = self.y_prev
        if self._n2:
            (p00, p01), (p10, p11) = self._phi
            a0, a1 = self._gam_y0
            c0, c1 = self._gam_y1
            x0, x1 = x
            self.xi_y = [p00 * x0 + p01 * x1 + a0 * yp + c0 * y_dev, p10 * x0 + p11 * x1 + a1 * yp + c1 * y_dev]
            self.y_prev = y_dev
            return
        if self._n4:
            (p00, p01, p02, p03), (p10, p11, p12, p13), (p20, p21, p22, p23), (p30, p31, p32, p33) = self._phi
            a0, a1, a2, a3 = self._gam_y0
            c0, c1, c2, c3 = self._gam_y1
            x0, x1, x2, x3 = x
            self.xi_y = [
                0.0 + p00 * x0 + p01 * x1 + p02 * x2 + p03 * x3 + a0 * yp + c0 * y_dev,
                0.0 + p10 * x0 + p11 * x1 + p12 * x2 + p13 * x3 + a1 * yp + c1 * y_dev,
                0.0 + p20 * x0 + p21 * x1 + p22 * x2 + p23 * x3 + a2 * yp + c2 * y_dev,
                0.0 + p30 * x0 + p31 * x1 + p32 * x2 + p33 * x3 + a3 * yp + c3 * y_dev,
            ]
            self.y_prev = y_dev
            return
        self.xi_y = [
            dot(row, x) + g0 * yp + g1 * y_dev
            for row, g0, g1 in zip(self._phi, self._gam_y0, self._gam_y1, strict=True)
        ]
        self.y_prev = y_dev

    def adapt(self, y_dev: float) -> float:
        """One gradient step with projection (control-spec §1.7 steps 2–4); returns ε. Call after ``propagate_y``."""
        xi_y = self.xi_y
        th = self.theta
        gain = self._gain
        if self._n2m0:  # unrolled, same operations and order as the general branch
            l0, l1 = self.lam
            y0, y1 = xi_y
            z = y_dev - (l0 * y0 + l1 * y1)
            f0 = self.xi_u[1]
            f1 = -y0
            f2 = -y1
            phi = [f0, f1, f2]
            t0, t1, t2 = th
            pred = t0 * f0 + t1 * f1 + t2 * f2
            g0, g1, g2 = gain
            pp = f0 * f0 + f1 * f1 + f2 * f2
            pgp = g0 * f0 * f0 + g1 * f1 * f1 + g2 * f2 * f2
        else:
            z = y_dev - dot(self.lam, xi_y)
            phi = self.xi_u[self._ib :] + [-v for v in xi_y]
            pred = dot(th, phi)
            pp = 0.0
            pgp = 0.0
            for p, g in zip(phi, gain, strict=True):
                pp += p * p
                pgp += g * p * p
        dt = self.dt
        m2 = 1.0 + self.alpha_n * pp + dt * pgp
        eps = (z - pred) / m2
        self.eps = eps
        drive = eps
        if self.dead_zone > 0.0:
            mm = math.sqrt(m2)
            em = eps * mm
            g0 = self.dead_zone
            if em > g0:
                drive = eps - g0 / mm
            elif em < -g0:
                drive = eps + g0 / mm
            else:
                drive = 0.0
        sigma = 0.0
        if self.sigma0 > 0.0:
            d = max(abs(t - t0) * w for t, t0, w in zip(th, self.theta0, self._inv_abs_theta0, strict=True))
            mz = self.sigma_m0
            if d > 2.0 * mz:
                sigma = self.sigma0
            elif d > mz:
                sigma = self.sigma0 * (d / mz - 1.0)
        new = []
        for t, t0, g, p, lo, hi in zip(th, self.theta0, gain, phi, self.lower, self.upper, strict=True):
            t = t + dt * (g * p * drive - sigma * (t - t0))
            new.append(lo if t < lo else (hi if t > hi else t))
        self.theta = new
        return eps
