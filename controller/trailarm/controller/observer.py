"""Reference-switching observer bank of [JL] §III.B in Ioannou notation (control-spec §1.3, §2, §1.7 steps 7 and 10).

Every observer shares ``(Â, B̂, K̂o)`` and the applied ``ū`` ([JL] eq (5)) and differs only in its reference ``r_j``:

    dX_j/dt = Â X_j + B̂ ū − K̂o (Cᵀ X_j − (y − r_j)) = A_o X_j + B̂ ū + K̂o (y − r_j)
    A_o     = Â − K̂oCᵀ = [−a* | I; 0]

``A_o`` is constant (its characteristic polynomial is ``A_o*(s)`` for every θ̂), so the exact ZOH discretisation
``X_{k+1} = Φ_o X_k + Γ_o (B̂ ū_k + K̂o (y_k − r_j))`` is precomputed once (control-spec §1.7).

Interpolation, eq (2), with ``x1 ≡ X_min``, ``x2 ≡ X_mid``, ``x3 ≡ X_max`` (r clamped to ``[r_min, r_max]``), and the
corrected reset rule eq (3) (control-spec §2.4): when the reference changes, ``ê ← F(X; r_new)``; otherwise ê is
propagated like the others. Because the observer is affine in ``e1``, F is exact: it returns the state of an observer
that had seen the constant reference r from t = 0 (control-spec §2.3).
"""

from __future__ import annotations

import numpy as np

from .linalg import dot, zoh

__all__ = ["ObserverBank", "steady_state_direction"]


def steady_state_direction(theta: tuple[float, ...] | list[float], n: int, m: int) -> tuple[float, ...]:
    """``v = [1, â_{n−1}, …, â_0]`` with ``A_o v = −K̂o`` (null vector of Â; control-spec §2.3 Corollary 3).

    A plant at rest with tracking error ``e1`` has observer state ``v·e1``, and ``X_i − X_j → v (r_j − r_i)`` for
    constant θ̂.
    """
    return (1.0,) + tuple(float(theta[m + 1 + i]) for i in range(n))


class ObserverBank:
    """Active observer ê plus the three reference observers ``X_min, X_mid, X_max`` (control-spec §2.2).

    Parameters
    ----------
    a_star : tuple of float
        ``coeff(A_o* − s^N)``, length N.
    dt : float
        Sample time [s].
    r_min, r_max : float
        Observer grid; ``r_mid = (r_min + r_max)/2``.

    Attributes
    ----------
    x : list of list of float
        ``[X_min, X_mid, X_max]``.
    x_hat : list of float
        Active observer state ê.
    phi_o, gamma_o : ndarray
        ``Φ_o = e^{A_o dt}``, ``Γ_o = ∫_0^dt e^{A_o σ} dσ`` (N×N; the input vector is ``B̂ū + K̂o e1``).
    """

    def __init__(self, a_star: tuple[float, ...], dt: float, r_min: float, r_max: float) -> None:
        big_n = len(a_star)
        a_o = np.zeros((big_n, big_n))
        a_o[:, 0] = -np.asarray(a_star, dtype=float)
        a_o[: big_n - 1, 1:] = np.eye(big_n - 1)
        self.a_o = a_o
        self.phi_o, self.gamma_o = zoh(a_o, np.eye(big_n), dt)
        self._phi = tuple(tuple(float(v) for v in row) for row in self.phi_o)
        self._gam = tuple(tuple(float(v) for v in row) for row in self.gamma_o)
        self.big_n = big_n
        self.r_min = float(r_min)
        self.r_max = float(r_max)
        self.r_mid = 0.5 * (self.r_min + self.r_max)
        self.r_grid = (self.r_min, self.r_mid, self.r_max)
        self.x = [[0.0] * big_n for _ in range(3)]
        self.x_hat = [0.0] * big_n

    def reset(self, v: tuple[float, ...], y: float, r: float) -> None:
        """Consistent initial states for a plant at rest at ``y`` (control-spec §2.3).

        ``X_j = v (y − r_j)`` and ``ê = v (y − r)``.
        """
        self.x = [[vi * (y - rj) for vi in v] for rj in self.r_grid]
        self.x_hat = [vi * (y - r) for vi in v]

    def propagate(self, u_bar: float, y: float, r: float, b_hat: tuple[float, ...], k_o: tuple[float, ...]) -> None:
        """Propagate all four observers over one sample (applied ``ū``, measurement ``y``, active reference ``r``).

        ``X_j ← Φ_o X_j + Γ_o(B̂ū + K̂o y) − (Γ_o K̂o) r_j`` (the shared terms are computed once).
        """
        if self.big_n == 3:
            self._propagate3(u_bar, y, r, b_hat, k_o)
            return
        if self.big_n == 5:
            self._propagate5(u_bar, y, r, b_hat, k_o)
            return
        gam = self._gam
        drive = [b * u_bar + k * y for b, k in zip(b_hat, k_o, strict=True)]
        g = [dot(row, drive) for row in gam]
        h = [dot(row, k_o) for row in gam]
        phi = self._phi
        new = []
        for xj, rj in zip(self.x, self.r_grid, strict=True):
            new.append([dot(row, xj) + gi - hi * rj for row, gi, hi in zip(phi, g, h, strict=True)])
        self.x = new
        xh = self.x_hat
        self.x_hat = [dot(row, xh) + gi - hi * r for row, gi, hi in zip(phi, g, h, strict=True)]

    def _propagate3(self, u_bar: float, y: float, r: float, b_hat: tuple[float, ...], k_o: tuple[float, ...]) -> None:
        """:meth:`propagate` unrolled for N = 3 (the same floating-point operations in the same order)."""
        (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = self._gam
        (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = self._phi
        b0, b1, b2 = b_hat
        k0, k1, k2 = k_o
        d0 = b0 * u_bar + k0 * y
        d1 = b1 * u_bar + k1 * y
        d2 = b2 * u_bar + k2 * y
        c0 = g00 * d0 + g01 * d1 + g02 * d2
        c1 = g10 * d0 + g11 * d1 + g12 * d2
        c2 = g20 * d0 + g21 * d1 + g22 * d2
        h0 = g00 * k0 + g01 * k1 + g02 * k2
        h1 = g10 * k0 + g11 * k1 + g12 * k2
        h2 = g20 * k0 + g21 * k1 + g22 * k2
        new = []
        for (x0, x1, x2), rj in zip(self.x, self.r_grid, strict=True):
            new.append([
                p00 * x0 + p01 * x1 + p02 * x2 + c0 - h0 * rj,
                p10 * x0 + p11 * x1 + p12 * x2 + c1 - h1 * rj,
                p20 * x0 + p21 * x1 + p22 * x2 + c2 - h2 * rj,
            ])  # fmt: skip
        self.x = new
        x0, x1, x2 = self.x_hat
        self.x_hat = [
            p00 * x0 + p01 * x1 + p02 * x2 + c0 - h0 * r,
            p10 * x0 + p11 * x1 + p12 * x2 + c1 - h1 * r,
            p20 * x0 + p21 * x1 + p22 * x2 + c2 - h2 * r,
        ]

    def _propagate5(self, u_bar: float, y: float, r: float, b_hat: tuple[float, ...], k_o: tuple[float, ...]) -> None:
        """:meth:`propagate` unrolled for N = 5 (the n = 4 design model): the operations of the general branch in its
        order, ``linalg.dot`` written as ``0.0 + a0*b0 + …`` (the same bits; alq_observer.c propagate_general)."""
        (
            (g00, g01, g02, g03, g04),
            (g10, g11, g12, g13, g14),
            (g20, g21, g22, g23, g24),
            (g30, g31, g32, g33, g34),
            (g40, g41, g42, g43, g44),
        ) = self._gam
        (
            (p00, p01, p02, p03, p04),
            (p10, p11, p12, p13, p14),
            (p20, p21, p22, p23, p24),
            (p30, p31, p32, p33, p34),
            (p40, p41, p42, p43, p44),
        ) = self._phi
        b0, b1, b2, b3, b4 = b_hat
        k0, k1, k2, k3, k4 = k_o
        d0 = b0 * u_bar + k0 * y
        d1 = b1 * u_bar + k1 * y
        d2 = b2 * u_bar + k2 * y
        d3 = b3 * u_bar + k3 * y
        d4 = b4 * u_bar + k4 * y
        c0 = 0.0 + g00 * d0 + g01 * d1 + g02 * d2 + g03 * d3 + g04 * d4
        c1 = 0.0 + g10 * d0 + g11 * d1 + g12 * d2 + g13 * d3 + g14 * d4
        c2 = 0.0 + g20 * d0 + g21 * d1 + g22 * d2 + g23 * d3 + g24 * d4
        c3 = 0.0 + g30 * d0 + g31 * d1 + g32 * d2 + g33 * d3 + g34 * d4
        c4 = 0.0 + g40 * d0 + g41 * d1 + g42 * d2 + g43 * d3 + g44 * d4
        h0 = 0.0 + g00 * k0 + g01 * k1 + g02 * k2 + g03 * k3 + g04 * k4
        h1 = 0.0 + g10 * k0 + g11 * k1 + g12 * k2 + g13 * k3 + g14 * k4
        h2 = 0.0 + g20 * k0 + g21 * k1 + g22 * k2 + g23 * k3 + g24 * k4
        h3 = 0.0 + g30 * k0 + g31 * k1 + g32 * k2 + g33 * k3 + g34 * k4
        h4 = 0.0 + g40 * k0 + g41 * k1 + g42 * k2 + g43 * k3 + g44 * k4
        new = []
        for (x0, x1, x2, x3, x4), rj in zip(self.x, self.r_grid, strict=True):
            new.append([
                0.0 + p00 * x0 + p01 * x1 + p02 * x2 + p03 * x3 + p04 * x4 + c0 - h0 * rj,
                0.0 + p10 * x0 + p11 * x1 + p12 * x2 + p13 * x3 + p14 * x4 + c1 - h1 * rj,
                0.0 + p20 * x0 + p21 * x1 + p22 * x2 + p23 * x3 + p24 * x4 + c2 - h2 * rj,
                0.0 + p30 * x0 + p31 * x1 + p32 * x2 + p33 * x3 + p34 * x4 + c3 - h3 * rj,
                0.0 + p40 * x0 + p41 * x1 + p42 * x2 + p43 * x3 + p44 * x4 + c4 - h4 * rj,
            ])  # fmt: skip
        self.x = new
        x0, x1, x2, x3, x4 = self.x_hat
        self.x_hat = [
            0.0 + p00 * x0 + p01 * x1 + p02 * x2 + p03 * x3 + p04 * x4 + c0 - h0 * r,
            0.0 + p10 * x0 + p11 * x1 + p12 * x2 + p13 * x3 + p14 * x4 + c1 - h1 * r,
            0.0 + p20 * x0 + p21 * x1 + p22 * x2 + p23 * x3 + p24 * x4 + c2 - h2 * r,
            0.0 + p30 * x0 + p31 * x1 + p32 * x2 + p33 * x3 + p34 * x4 + c3 - h3 * r,
            0.0 + p40 * x0 + p41 * x1 + p42 * x2 + p43 * x3 + p44 * x4 + c4 - h4 * r,
        ]  # fmt: skip

    def interpolate(self, r: float) -> list[float]:
        """``F(X_min, X_mid, X_max; r)`` of eq (2); r is clamped to ``[r_min, r_max]``, the branches agree at r_mid."""
        r_min, r_mid, r_max = self.r_grid
        r = r_min if r < r_min else (r_max if r > r_max else r)
        x_min, x_mid, x_max = self.x
        if self.big_n == 3:  # unrolled, same operations
            if r >= r_mid:
                w_hi = (r - r_mid) / (r_max - r_mid)
                w_mid = (r_max - r) / (r_max - r_mid)
                a0, a1, a2 = x_max
            else:
                w_hi = (r_mid - r) / (r_mid - r_min)
                w_mid = (r - r_min) / (r_mid - r_min)
                a0, a1, a2 = x_min
            b0, b1, b2 = x_mid
            return [w_hi * a0 + w_mid * b0, w_hi * a1 + w_mid * b1, w_hi * a2 + w_mid * b2]
        if r >= r_mid:
            w_hi = (r - r_mid) / (r_max - r_mid)
            w_mid = (r_max - r) / (r_max - r_mid)
            return [w_hi * a + w_mid * b for a, b in zip(x_max, x_mid, strict=True)]
        w_lo = (r_mid - r) / (r_mid - r_min)
        w_mid = (r - r_min) / (r_mid - r_min)
        return [w_lo * a + w_mid * b for a, b in zip(x_min, x_mid, strict=True)]

    def switch_reference(self, r: float) -> None:
        """Reset rule eq (3), "reference changes" branch: ``ê ← F(X; r)``."""
        self.x_hat = self.interpolate(r)

    def get_state(self) -> dict:
        """Copy of the mutable state (picklable)."""
        return {"x": [list(xj) for xj in self.x], "x_hat": list(self.x_hat)}

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state`."""
        self.x = [list(map(float, xj)) for xj in state["x"]]
        self.x_hat = list(map(float, state["x_hat"]))
