"""Certainty-equivalence construction and the guarded LQ gain (control-spec §1.2, §1.3, §1.5, §1.7 "Riccati", §8).

Notation (control-spec §1.2–1.5): plant model ``y = Ẑp/R̂p u``, ``Q_m = s``, ``Q1 = s + q1``, ``N = n + 1``. The error
system ``e1 = ẐpQ1/(R̂pQm) ū`` in observer-canonical form is

    Â = [−θ̂1 | I_{N−1}; 0],   B̂ = θ̂2 = coeff(ẐpQ1) (left-padded),   C = e_1,   K̂o = a* − θ̂1,

with ``θ̂1 = coeff(R̂pQm − s^N)`` and ``a* = coeff(A_o* − s^N)``. The LQ gain is ``K̂c = λ⁻¹B̂ᵀP`` with
``ÂᵀP + PÂ − λ⁻¹PB̂B̂ᵀP + CCᵀ = 0`` and ``ū = −K̂c ê``.

The parameter vector uses the reduced ordering of control-spec §1.4: ``θ = [b_m, …, b_0, a_{n−1}, …, a_0]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .linalg import care, care3, careN, closed_loopN, hurwitz3, hurwitzN, kleinman3, kleinman_step, kleinmanN, pd3, pdN

__all__ = [
    "poly_power",
    "e_system_vectors",
    "build",
    "safe_lq",
    "safe_lq3",
    "safe_lqN",
    "care_lqN",
    "LqResult",
    "LqGainScheduler",
]


def poly_power(pole: float, degree: int) -> tuple[float, ...]:
    """Coefficients of ``(s + pole)^degree`` after the leading 1, descending powers (``a*`` of ``A_o*``, ``ℓ`` of Λ).

    Parameters
    ----------
    pole : float
        ``p > 0`` for a Hurwitz polynomial [rad/s].
    degree : int
        Polynomial degree ≥ 1.
    """
    c = np.array([1.0])
    for _ in range(degree):
        c = np.convolve(c, [1.0, pole])
    return tuple(float(x) for x in c[1:])


def e_system_vectors(
    theta: tuple[float, ...] | list[float], n: int, m: int, q1: float, a_star: tuple[float, ...]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(B̂, K̂o)`` of the error system for the estimate ``θ̂`` (control-spec §1.5), in plain Python floats.

    Parameters
    ----------
    theta : sequence of float
        ``[b_m … b_0, a_{n−1} … a_0]`` (extra trailing entries, e.g. a bias, are ignored).
    n, m : int
        Model orders (deg R̂p = n, deg Ẑp = m ≤ n − 1).
    q1 : float
        ``Q1 = s + q1``.
    a_star : tuple of float
        ``coeff(A_o* − s^N)``, length ``N = n + 1``.

    Returns
    -------
    b_hat, k_o : tuple of float, length N
        ``B̂ = coeff(ẐpQ1)`` left-padded with zeros; ``K̂o = a* − θ̂1`` with ``θ̂1 = [a_{n−1}, …, a_0, 0]``.
        Worked default n = 2, m = 0: ``B̂ = [0, b0, b0 q1]``, ``K̂o = [α2 − a1, α1 − a0, α0]``.
    """
    nb = m + 1
    big_n = n + 1
    b_hat = [0.0] * big_n
    off = big_n - nb - 1
    for i in range(nb):
        bi = theta[i]
        b_hat[off + i] += bi
        b_hat[off + i + 1] += bi * q1
    k_o = tuple([a_star[i] - theta[nb + i] for i in range(n)] + [a_star[n]])
    return tuple(b_hat), k_o


def build(
    theta: tuple[float, ...] | list[float] | np.ndarray, n: int, m: int, q1: float, a_star: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Certainty-equivalence ``(Â, B̂, K̂o)`` as numpy arrays (control-spec §1.5, §8 ``build``).

    Parameters are those of :func:`e_system_vectors`. ``Â`` has first column ``−θ̂1`` and an identity in the upper-right
    ``(N−1)×(N−1)`` block, so ``Â − K̂oCᵀ = [−a* | I; 0]`` for every ``θ̂`` (§1.3).
    """
    theta = [float(x) for x in theta]
    b_hat, k_o = e_system_vectors(theta, n, m, q1, a_star)
    big_n = n + 1
    theta1 = [theta[m + 1 + i] for i in range(n)] + [0.0]
    a_hat = np.zeros((big_n, big_n))
    a_hat[:, 0] = -np.asarray(theta1)
    a_hat[: big_n - 1, 1:] = np.eye(big_n - 1)
    return a_hat, np.asarray(b_hat), np.asarray(k_o)


@dataclass(frozen=True)
class LqResult:
    """Outcome of :func:`safe_lq`.

    Attributes
    ----------
    k : ndarray (N,)
        Gain to use (the new one if accepted, else the previous one).
    p : ndarray (N, N)
        Riccati solution belonging to ``k``.
    accepted : bool
        Whether the new solution passed all guards.
    reason : str
        ``"ok"`` or why the new solution was rejected.
    """

    k: np.ndarray
    p: np.ndarray
    accepted: bool
    reason: str


def _check(a: np.ndarray, b: np.ndarray, k: np.ndarray, p: np.ndarray, gain_bound: float, margin: float) -> str:
    """Guards of control-spec §1.7: finite, P ≻ 0, ``‖K‖ ≤ gain_bound``, ``max Re eig(Â − B̂K) < −margin``."""
    if not math.isfinite(float(k.sum()) + float(p.sum())):  # any NaN/inf entry makes the sum non-finite
        return "non-finite solution"
    try:
        np.linalg.cholesky(p)
    except np.linalg.LinAlgError:
        return "P not positive definite"
    if math.sqrt(float(k @ k)) > gain_bound:
        return "gain bound exceeded"
    if float(np.max(np.linalg.eigvals(a - np.outer(b, k)).real)) >= -margin:
        return "closed loop not Hurwitz"
    return "ok"


def safe_lq(
    a: np.ndarray,
    b: np.ndarray,
    lam: float,
    k_prev: np.ndarray,
    p_prev: np.ndarray,
    method: str = "are",
    gain_bound: float = np.inf,
    margin: float = 1e-6,
) -> LqResult:
    """Guarded LQ gain update (control-spec §1.7 "Guards for every option", §8 ``safe_lq``).

    Parameters
    ----------
    a, b : ndarray
        ``Â`` (N×N) and ``B̂`` (N,) from :func:`build`.
    lam : float
        LQ input weight λ > 0 (cost ``∫ e1² + λ ū² dt``).
    k_prev, p_prev : ndarray
        Last good gain and Riccati solution (kept on failure; ``k_prev`` warm-starts ``method="newton"``).
    method : {"are", "newton"}
        ``"are"``: full CARE solve (:func:`controller.linalg.care`). ``"newton"``: one Kleinman step from ``k_prev``;
        falls back to the full solve if ``Â − B̂ k_prev`` is not Hurwitz (then the Lyapunov solution is not positive
        definite).
    gain_bound : float
        Reject gains with ``‖K‖₂`` above this.
    margin : float
        Reject if ``max Re eig(Â − B̂K) ≥ −margin``.

    Returns
    -------
    LqResult
        Never raises for numerical failures (``LinAlgError``/``ValueError``): the previous gain is returned with
        ``accepted=False``.
    """
    if method not in ("are", "newton"):
        raise ValueError(f"safe_lq: unknown method {method!r} (use 'are' or 'newton')")
    big_n = a.shape[0]
    q = np.zeros((big_n, big_n))
    q[0, 0] = 1.0  # C Cᵀ with C = e_1
    try:
        reason = "not solved"
        if method == "newton":
            # P from the warm gain is positive definite iff A − B k_prev is Hurwitz ((C, A) is always observable here).
            k_new, p_new = kleinman_step(a, b, q, lam, k_prev)
            reason = _check(a, b, k_new, p_new, gain_bound, margin)
        if reason != "ok":
            p_new = care(a, b, q, lam)
            k_new = (b @ p_new) / lam
            reason = _check(a, b, k_new, p_new, gain_bound, margin)
    except (np.linalg.LinAlgError, ValueError) as exc:
        reason = f"solver failed: {exc}"
    if reason == "ok":
        return LqResult(k_new, p_new, True, reason)
    return LqResult(k_prev, p_prev, False, reason)


# Kleinman iteration of the scalar path: stop when ‖ΔK‖ ≤ tol·‖K‖; with quadratic convergence the returned iterate
# is then off by ≈ tol² relative. At most _NEWTON_MAX_ITER iterations, else the full CARE.
_NEWTON_TOL = 1e-10
_NEWTON_MAX_ITER = 8


def safe_lq3(
    a: tuple | list,
    b: tuple | list,
    lam: float,
    k_prev: tuple[float, ...],
    p_prev: tuple,
    method: str = "are",
    gain_bound: float = math.inf,
    margin: float = 1e-6,
    tol: float = _NEWTON_TOL,
    max_iter: int = _NEWTON_MAX_ITER,
) -> tuple[tuple[float, ...], tuple, bool, str, str]:
    """Scalar (numpy-free) :func:`safe_lq` for a 3-state error system (default n = 2), control-spec §1.7 "Riccati".

    ``"are"``: Kleinman/Newton iterations warm-started at ``k_prev`` (the last good gain) until the relative change
    of the gain is ``≤ tol`` (quadratic convergence: the result solves the CARE to rounding), at most ``max_iter``.
    ``"newton"``: exactly one Kleinman step (control-spec §1.7 option 2). Each Lyapunov equation is solved by
    :func:`controller.linalg.lyap3`. Guards (§1.7): finite, P ≻ 0 by leading principal minors, ``‖K‖₂ ≤
    gain_bound``, ``Â − B̂K`` Hurwitz with margin by Routh–Hurwitz of the shifted characteristic cubic.

    Falls back to the numpy :func:`safe_lq` (full CARE, Hamiltonian method) when ``Â − B̂ k_prev`` is not Hurwitz,
    the iteration does not converge or the Lyapunov system is singular, or a guard fails on the scalar result (so a
    rejection always comes from the full solve, exactly as in :func:`safe_lq`).

    Parameters
    ----------
    a : 3×3 nested sequence of float
        ``Â`` (row-major).
    b : sequence of 3 float
        ``B̂``.
    lam, gain_bound, margin, method
        As :func:`safe_lq`.
    k_prev : tuple of 3 float
        Last good gain (warm start; returned on rejection).
    p_prev : 3×3 nested tuple
        Its Riccati solution (returned on rejection).
    tol, max_iter
        Convergence test of the ``"are"`` iteration.

    Returns
    -------
    k, p, accepted, reason, path
        Gain and P (row tuples) to use, whether the new solution was accepted, ``"ok"`` or the rejection reason, and
        ``"scalar"`` or ``"care"`` (which solver produced the result).
    """
    if method not in ("are", "newton"):
        raise ValueError(f"safe_lq: unknown method {method!r} (use 'are' or 'newton')")
    k = k_prev
    if hurwitz3(_closed_loop3(a, b, k)):
        n_iter = 1 if method == "newton" else max_iter
        k0, k1, k2 = k
        for _ in range(n_iter):
            step = kleinman3(a, b, 1.0, lam, k)
            if step is None:
                break
            k_new, p = step
            n0, n1, n2 = k_new
            d0 = n0 - k0
            d1 = n1 - k1
            d2 = n2 - k2
            kk = n0 * n0 + n1 * n1 + n2 * n2
            k = k_new
            k0, k1, k2 = n0, n1, n2
            if method == "newton" or d0 * d0 + d1 * d1 + d2 * d2 <= tol * tol * kk:
                if (
                    math.isfinite(kk + p[0][0] + p[0][1] + p[0][2] + p[1][1] + p[1][2] + p[2][2])
                    and pd3(p)
                    and math.sqrt(kk) <= gain_bound
                    and hurwitz3(_closed_loop3(a, b, k), margin)
                ):
                    return k, p, True, "ok", "scalar"
                break
    res = safe_lq(np.array(a, dtype=float), np.array(b, dtype=float), lam, np.array(k_prev), np.array(p_prev), "are",
                  gain_bound, margin)  # fmt: skip
    if res.accepted:
        return tuple(res.k.tolist()), _rows(res.p), True, res.reason, "care"
    return k_prev, p_prev, False, res.reason, "care"


def _initial_lq3(a, b, lam: float, gain_bound: float, margin: float) -> tuple[tuple, tuple] | None:
    """Initial LQ design of a 3-state error system in plain floats (``alq_safe_lq_care`` of the C port): ``P`` from
    :func:`care3`, ``k = bᵀP/λ``, guards finite, ``P ≻ 0``, ``‖k‖ ≤ gain_bound``, Hurwitz with ``margin``. ``(k, P)`` or
    ``None`` (solver failed or a guard refused)."""
    p = care3(a, b, lam)
    if p is None:
        return None
    b0, b1, b2 = b
    (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = p
    k = ((b0 * p00 + b1 * p10 + b2 * p20) / lam, (b0 * p01 + b1 * p11 + b2 * p21) / lam,
         (b0 * p02 + b1 * p12 + b2 * p22) / lam)
    ps = 0.0
    for v in (p00, p01, p02, p10, p11, p12, p20, p21, p22):
        ps += v
    if not math.isfinite(k[0] + k[1] + k[2] + ps) or not pd3(p):
        return None
    if math.sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]) > gain_bound or not hurwitz3(_closed_loop3(a, b, k), margin):
        return None
    return k, p


def _closed_loop3(a, b, k):
    k0, k1, k2 = k
    b0, b1, b2 = b
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    return (
        (a00 - b0 * k0, a01 - b0 * k1, a02 - b0 * k2),
        (a10 - b1 * k0, a11 - b1 * k1, a12 - b1 * k2),
        (a20 - b2 * k0, a21 - b2 * k1, a22 - b2 * k2),
    )


def _checkN(a, b, k, p, gain_bound: float, margin: float) -> str:
    """Guards of control-spec §1.7 in plain floats (``check`` of the C port): finite, ``P ≻ 0`` (:func:`pdN`),
    ``‖K‖ ≤ gain_bound``, ``Â − B̂K`` Hurwitz with ``margin`` (:func:`hurwitzN`)."""
    n = len(k)
    ks = k[0]
    kk = k[0] * k[0]
    for i in range(1, n):
        ks += k[i]
        kk += k[i] * k[i]
    ps = 0.0
    for row in p:
        for v in row:
            ps += v
    if not math.isfinite(ks + ps):
        return "non-finite solution"
    if not pdN(p):
        return "P not positive definite"
    if math.sqrt(kk) > gain_bound:
        return "gain bound exceeded"
    if not hurwitzN(closed_loopN(a, b, k), margin):
        return "closed loop not Hurwitz"
    return "ok"


def care_lqN(a, b, lam: float, gain_bound: float, margin: float) -> tuple[tuple[float, ...], tuple, str]:
    """Full LQ design of an N-state error system in plain floats (``alq_safe_lq_careN`` of the C port): ``P`` by
    :func:`controller.linalg.careN` (Bass gain + Kleinman, capped), ``k = bᵀP/λ``, the guards of :func:`_checkN`.
    Returns ``(k, P, reason)``; ``reason`` is ``"ok"`` or why the design is refused."""
    p = careN(a, b, lam)
    if p is None:
        return (), (), "solver failed: Kleinman iteration (careN) did not converge"
    n = len(b)
    k = []
    for j in range(n):
        acc = b[0] * p[0][j]
        for i in range(1, n):
            acc += b[i] * p[i][j]
        k.append(acc / lam)
    return tuple(k), tuple(tuple(row) for row in p), _checkN(a, b, k, p, gain_bound, margin)


def safe_lqN(
    a, b, lam: float, k_prev: tuple[float, ...], p_prev: tuple, method: str = "are", gain_bound: float = math.inf,
    margin: float = 1e-6, tol: float = _NEWTON_TOL, max_iter: int = _NEWTON_MAX_ITER,
) -> tuple[tuple[float, ...], tuple, bool, str, str]:
    """Plain-float guarded LQ update of an N-state error system (N ≠ 3; the general-order twin of :func:`safe_lq3`).

    Kleinman iterations (:func:`controller.linalg.kleinmanN`, Lyapunov by Gaussian elimination on the N(N+1)/2
    unknowns) warm-started at ``k_prev`` while ``Â − B̂k_prev`` is Hurwitz, at most ``max_iter`` (``"newton"``: one);
    the guards of :func:`_checkN` on the result. Fallback: the full plain-float design :func:`care_lqN` (not numpy's
    ``care``: the C port computes exactly this, so the native FMU follows the same bits). Returns ``(k, p, accepted,
    reason, path)`` like :func:`safe_lq3`; on rejection ``k_prev, p_prev``.
    """
    if method not in ("are", "newton"):
        raise ValueError(f"safe_lq: unknown method {method!r} (use 'are' or 'newton')")
    n = len(b)
    k: tuple[float, ...] | list[float] = k_prev
    if hurwitzN(closed_loopN(a, b, k), 0.0):
        n_iter = 1 if method == "newton" else max_iter
        for _ in range(n_iter):
            step = kleinmanN(a, b, 1.0, lam, k)
            if step is None:
                break
            k_new, p = step
            d = 0.0
            kk = 0.0
            for i in range(n):
                di = k_new[i] - k[i]
                d += di * di
                kk += k_new[i] * k_new[i]
            k = k_new
            if method == "newton" or d <= tol * tol * kk:
                if _checkN(a, b, k, p, gain_bound, margin) == "ok":
                    return tuple(k), tuple(tuple(row) for row in p), True, "ok", "scalar"
                break
    k_c, p_c, reason = care_lqN(a, b, lam, gain_bound, margin)
    if reason == "ok":
        return k_c, p_c, True, reason, "care"
    return k_prev, p_prev, False, reason, "care"


def _rows(p: np.ndarray) -> tuple:
    return tuple(tuple(row) for row in p.tolist())


class LqGainScheduler:
    """Holds the last good LQ gain and updates it every ``every`` samples (control-spec §1.7 step 6).

    For a 3-state error system (the default n = 2) the update runs in scalar Python floats (:func:`safe_lq3`:
    warm-started Kleinman iterations, Routh–Hurwitz and leading-minor guards, full numpy CARE as fallback); other
    orders (N ≤ ``linalg.NMAX``) run the plain-float general path :func:`safe_lqN` / :func:`care_lqN` (the C port's
    algorithm, same bits; no numpy).

    Parameters
    ----------
    lam : float
        LQ weight λ.
    method : {"are", "newton"}
        Full CARE solve (for N = 3: Newton iterated to convergence from the last gain) or one warm-started Kleinman
        step per update (see :func:`safe_lq`).
    every : int
        Update period in samples (``gain_update_steps``); 10 → 100 Hz at dt = 1 ms.
    gain_bound, margin : float
        Guards of :func:`safe_lq`.

    Attributes
    ----------
    k : ndarray
        Current gain ``K̂c`` (N,) (a fresh array per access; ``k_list`` is the tuple used per sample).
    p : ndarray
        Current Riccati solution (fresh array per access).
    accepted, rejected : int
        Counters of gain updates.
    last_path : str
        ``"scalar"`` or ``"care"``: the solver of the last update (diagnostics).
    """

    #: True: orders N != 3 use the numpy safe_lq (Hamiltonian CARE) as before the plain-float path (comparisons only)
    numpy_general = False

    def __init__(self, lam: float, method: str, every: int, gain_bound: float, margin: float) -> None:
        self.lam = lam
        self.method = method
        self.every = every
        self.gain_bound = gain_bound
        self.margin = margin
        self.k_list: tuple[float, ...] = ()
        self.p_rows: tuple = ()
        self.accepted = 0
        self.rejected = 0
        self.last_reason = ""
        self.last_path = ""

    @property
    def k(self) -> np.ndarray:
        """Current gain as an array (copy)."""
        return np.array(self.k_list, dtype=float)

    @property
    def p(self) -> np.ndarray:
        """Current Riccati solution as an array (copy)."""
        return np.array(self.p_rows, dtype=float).reshape(len(self.k_list), len(self.k_list))

    def initialise(self, a: np.ndarray, b: np.ndarray) -> None:
        """Solve the CARE for the initial model; raise ``ValueError`` if the initial design is not acceptable.

        For a 3-state error system the scalar :func:`controller.linalg.care3` (the C port's algorithm, same bits) with
        the guards of :func:`safe_lq3`; the numpy :func:`safe_lq` if it fails or a guard refuses its result (so a
        refusal always comes from the full solve).
        """
        n = a.shape[0]
        if n == 3:
            res3 = _initial_lq3(a.tolist(), b.tolist(), self.lam, self.gain_bound, self.margin)
            if res3 is not None:
                self.k_list, self.p_rows = res3
                self.last_reason = "ok"
                self.last_path = "scalar"
                self.accepted = 0
                self.rejected = 0
                return
        # general order: the plain-float design of the C port (no numpy fallback: same bits, same refusal)
        if n != 3 and not self.numpy_general:
            k, p, reason = care_lqN(a.tolist(), b.tolist(), self.lam, self.gain_bound, self.margin)
            if reason != "ok":
                raise ValueError(
                    f"initial LQ design failed ({reason}); check theta0 (b0 must be non-zero), lq_weight > 0 "
                    "and gain_bound"
                )
            self.k_list, self.p_rows = k, p
            self.last_reason = reason
            self.last_path = "care"
            self.accepted = 0
            self.rejected = 0
            return
        res = safe_lq(a, b, self.lam, np.zeros(n), np.zeros((n, n)), "are", self.gain_bound, self.margin)
        if not res.accepted:
            raise ValueError(
                f"initial LQ design failed ({res.reason}); check theta0 (b0 must be non-zero), lq_weight > 0 "
                "and gain_bound"
            )
        self.k_list = tuple(res.k.tolist())
        self.p_rows = _rows(res.p)
        self.last_reason = res.reason
        self.last_path = "care"
        self.accepted = 0
        self.rejected = 0

    def update(self, a, b) -> bool:
        """One guarded gain update for the current ``(Â, B̂)``; returns whether it was accepted.

        ``a``, ``b`` may be numpy arrays or (for N = 3, the scalar path) nested sequences of floats.
        """
        if len(b) != 3 and self.numpy_general:
            return self._update_numpy(a, b)
        if isinstance(a, np.ndarray):
            a = a.tolist()
            b = b.tolist()
        solve = safe_lq3 if len(b) == 3 else safe_lqN  # the N = 3 scalar path, or the plain-float general one
        k, p, ok, reason, path = solve(a, b, self.lam, self.k_list, self.p_rows, self.method, self.gain_bound,
                                       self.margin)  # fmt: skip
        self.last_path = path
        self.last_reason = reason
        if ok:
            self.accepted += 1
            self.k_list = k
            self.p_rows = p
        else:
            self.rejected += 1
        return ok

    def _update_numpy(self, a, b) -> bool:
        """The numpy :func:`safe_lq` update (before the plain-float general path; kept for comparisons)."""
        res = safe_lq(np.asarray(a, dtype=float), np.asarray(b, dtype=float), self.lam, self.k, self.p, self.method,
                      self.gain_bound, self.margin)  # fmt: skip
        self.last_path = "care"
        self.last_reason = res.reason
        if res.accepted:
            self.accepted += 1
            self.k_list = tuple(res.k.tolist())
            self.p_rows = _rows(res.p)
        else:
            self.rejected += 1
        return res.accepted

    def get_state(self) -> dict:
        """Copy of the mutable state."""
        return {
            "k": self.k,
            "p": self.p,
            "k_list": self.k_list,
            "accepted": self.accepted,
            "rejected": self.rejected,
            "last_reason": self.last_reason,
        }

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state`."""
        self.k_list = tuple(float(x) for x in state["k_list"])
        self.p_rows = _rows(np.asarray(state["p"], dtype=float))
        self.accepted = int(state["accepted"])
        self.rejected = int(state["rejected"])
        self.last_reason = str(state["last_reason"])
