"""Small dense linear algebra for the ALQ controller, numpy only (control-spec §1.7, §8).

The FMU runtime may not import scipy, so this module provides what the controller needs for matrices of size ≤ ~10:

* :func:`expm` – matrix exponential by scaling and squaring with a diagonal [8/8] Padé approximant, in plain
  Python floats (the C port computes the same bits);
* :func:`zoh` / :func:`foh` – exact discretisation of ``x' = A x + B v`` for a held (ZOH) or linearly interpolated (FOH)
  input;
* :func:`lyap` – continuous Lyapunov equation by a Kronecker-product linear solve;
* :func:`care` – continuous algebraic Riccati equation (Hamiltonian eigenvector method + Newton/Kleinman refinement);
* :func:`kleinman_step` – one warm-started Newton (Kleinman) iteration of the CARE;
* scalar 3×3 kernels for the per-update LQ work of the default n = 2 error system (no numpy call overhead):
  :func:`lyap3` (6 unknowns of the symmetric P, Gaussian elimination with partial pivoting), :func:`hurwitz3`
  (Routh–Hurwitz with a stability margin), :func:`pd3` (leading principal minors) and :func:`kleinman3`.

References: N. J. Higham, *Functions of Matrices* (2008) §10.3 (Padé scaling and squaring); C. F. Van Loan, "Computing
integrals involving the matrix exponential", IEEE TAC 23 (1978) (block-triangular expm for ZOH/FOH); D. L. Kleinman,
IEEE TAC 13 (1968) (Newton iteration).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "expm", "zoh", "foh", "lyap", "care", "kleinman_step", "care_residual", "max_real_eig",
    "lyap3", "hurwitz3", "pd3", "kleinman3",
    "dot", "NMAX", "lyapN", "charpolyN", "routh", "hurwitzN", "pdN", "closed_loopN", "kleinmanN", "solveN", "careN",
]  # fmt: skip

# Diagonal [q/q] Padé coefficients c_k = (2q-k)! q! / ((2q)! k! (q-k)!), q = 8.
_PADE_Q = 8
_PADE_C = tuple(
    math.factorial(2 * _PADE_Q - k)
    * math.factorial(_PADE_Q)
    / (math.factorial(2 * _PADE_Q) * math.factorial(k) * math.factorial(_PADE_Q - k))
    for k in range(_PADE_Q + 1)
)
# Truncation error of the [8/8] approximant is below 1e-20 relative for ||A||_1 <= 0.5 (Higham 2008, Table 10.1 order).
_PADE_NORM = 0.5


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential ``e^A`` (scaling and squaring, [8/8] Padé).

    Computed in plain Python floats with a fixed operation order -- matrix products as sequential sums, Gaussian
    elimination with partial pivoting for the Padé quotient -- so the result does not depend on the BLAS/LAPACK build
    or the CPU, and the C port (``controller/native/alq_linalg.c``, ``alq_expm``) computes the same bits. Meant for
    the controller's small matrices (n ≲ 10; it is called only when a channel is built).

    Parameters
    ----------
    a : ndarray, shape (n, n)
        Real square matrix.

    Returns
    -------
    ndarray, shape (n, n)
        ``e^A``; agrees with ``scipy.linalg.expm`` to ~1e-15 relative for the controller's matrices.
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"expm needs a square matrix (got shape {a.shape})")
    if not np.all(np.isfinite(a)):
        raise ValueError("expm: matrix has non-finite entries")
    n = a.shape[0]
    rows = a.tolist()
    norm = 0.0
    for j in range(n):  # 1-norm: largest column sum
        col = 0.0
        for i in range(n):
            col += abs(rows[i][j])
        if col > norm:
            norm = col
    s = 0 if norm <= _PADE_NORM else int(math.ceil(math.log2(norm / _PADE_NORM)))
    scale = 2.0**s
    x = [[v / scale for v in row] for row in rows]
    power = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    num = [[_PADE_C[0] * v for v in row] for row in power]
    den = [row[:] for row in num]
    for k in range(1, _PADE_Q + 1):
        power = _matmul(power, x)
        ck = _PADE_C[k]
        for i in range(n):
            pi, ni, di = power[i], num[i], den[i]
            for j in range(n):
                term = ck * pi[j]
                ni[j] = ni[j] + term
                di[j] = di[j] + term if k % 2 == 0 else di[j] - term
    result = _solve(den, num)
    for _ in range(s):
        result = _matmul(result, result)
    return np.array(result, dtype=float).reshape(n, n)


def _matmul(p: list, q: list) -> list:
    """``p @ q`` for square lists of rows, each entry a sequential sum over k (the order of alq_linalg.c)."""
    n = len(p)
    out = []
    for i in range(n):
        pi = p[i]
        row = []
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += pi[k] * q[k][j]
            row.append(acc)
        out.append(row)
    return out


def _solve(d: list, rhs: list) -> list:
    """``D X = R`` (square, lists of rows; copies) by Gaussian elimination with partial pivoting (as alq_linalg.c)."""
    n = len(d)
    d = [row[:] for row in d]
    r = [row[:] for row in rhs]
    for c in range(n):
        piv = c
        best = abs(d[c][c])
        for i in range(c + 1, n):
            v = abs(d[i][c])
            if v > best:
                best = v
                piv = i
        if not best > 0.0:
            raise np.linalg.LinAlgError("expm: singular Padé denominator")
        if piv != c:
            d[c], d[piv] = d[piv], d[c]
            r[c], r[piv] = r[piv], r[c]
        dc, rc = d[c], r[c]
        for i in range(c + 1, n):
            di = d[i]
            f = di[c] / dc[c]
            if f == 0.0:
                continue
            for j in range(c, n):
                di[j] -= f * dc[j]
            ri = r[i]
            for j in range(n):
                ri[j] -= f * rc[j]
    out = [[0.0] * n for _ in range(n)]
    for j in range(n):
        for i in range(n - 1, -1, -1):
            acc = r[i][j]
            di = d[i]
            for c in range(i + 1, n):
                acc -= di[c] * out[c][j]
            out[i][j] = acc / di[i]
    return out


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ``x' = A x + B v``, v held over the step (control-spec §1.7, §8).

    Parameters
    ----------
    a : ndarray, shape (n, n)
    b : ndarray, shape (n,) or (n, p)
    dt : float
        Step [s], > 0.

    Returns
    -------
    phi, gamma : ndarray
        ``Φ = e^{A dt}`` and ``Γ = ∫_0^dt e^{Aσ} dσ · B`` (same trailing shape as ``b``), so ``x_{k+1} = Φ x_k + Γ
        v_k``. Computed from one block-triangular exponential (Van Loan), so ``A`` may be singular.
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b_in = np.asarray(b, dtype=float)
    b2 = b_in.reshape(a.shape[0], -1)
    n, p = b2.shape
    m = np.zeros((n + p, n + p))
    m[:n, :n] = a * dt
    m[:n, n:] = b2 * dt
    e = expm(m)
    return e[:n, :n], e[:n, n:].reshape(b_in.shape)


def foh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold (linear-interpolation) discretisation of ``x' = A x + B v`` (control-spec §1.7).

    With ``v(t_k + τ) = v_k + (v_{k+1} − v_k) τ/dt``: ``x_{k+1} = Φ x_k + Γ_0 v_k + Γ_1 v_{k+1}``.

    Returns
    -------
    phi, gamma0, gamma1 : ndarray
        ``Φ = e^{A dt}``, ``Γ_0 = F_0 − F_1``, ``Γ_1 = F_1`` with ``F_0 = ∫_0^dt e^{Aσ}dσ B`` and ``F_1 = ∫_0^dt
        e^{Aσ}(1 − σ/dt) dσ B``.
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b_in = np.asarray(b, dtype=float)
    b2 = b_in.reshape(a.shape[0], -1)
    n, p = b2.shape
    m = np.zeros((n + 2 * p, n + 2 * p))
    m[:n, :n] = a * dt
    m[:n, n : n + p] = b2 * dt
    m[n : n + p, n + p :] = np.eye(p)
    e = expm(m)
    f0 = e[:n, n : n + p]
    f1 = e[:n, n + p :]
    return e[:n, :n], (f0 - f1).reshape(b_in.shape), f1.reshape(b_in.shape)


def lyap(a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Solve the continuous Lyapunov equation ``Aᵀ P + P A + W = 0`` by a Kronecker-product linear solve.

    Parameters
    ----------
    a : ndarray, shape (n, n)
        Should be Hurwitz for a positive definite solution (not checked here).
    w : ndarray, shape (n, n)
        Symmetric right-hand side.

    Returns
    -------
    ndarray, shape (n, n)
        Symmetric ``P`` (symmetrised). Raises ``numpy.linalg.LinAlgError`` if ``A`` and ``−A`` share an eigenvalue.
    """
    a = np.asarray(a, dtype=float)
    n = a.shape[0]
    eye = np.eye(n)
    at = a.T
    # Row-major vec: vec(Aᵀ P) = (Aᵀ ⊗ I) vec P, vec(P A) = (I ⊗ Aᵀ) vec P  (Kronecker products by broadcasting: faster
    # than np.kron for the 3x3 case).
    k = (at[:, None, :, None] * eye[None, :, None, :] + eye[:, None, :, None] * at[None, :, None, :]).reshape(
        n * n, n * n
    )
    p = np.linalg.solve(k, -np.asarray(w, dtype=float).reshape(n * n)).reshape(n, n)
    return 0.5 * (p + p.T)


def care_residual(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: float, p: np.ndarray) -> np.ndarray:
    """Residual ``AᵀP + PA − r⁻¹ P b bᵀ P + Q`` of the single-input CARE (control-spec §1.3, test §7 item 2)."""
    pb = p @ b
    return a.T @ p + p @ a - np.outer(pb, pb) / r + q


def kleinman_step(
    a: np.ndarray, b: np.ndarray, q: np.ndarray, r: float, k: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One Newton (Kleinman) iteration of the single-input CARE from the gain ``k`` (control-spec §1.7 option 2).

    Solves ``(A − b k)ᵀ P + P (A − b k) + Q + r kᵀk = 0`` and returns ``(k_new, P)`` with ``k_new = bᵀP / r``.
    Converges quadratically to the stabilising solution while ``A − b k`` is Hurwitz (Kleinman 1968).

    Parameters
    ----------
    a : ndarray (n, n)
    b : ndarray (n,)
    q : ndarray (n, n)
        State weight, symmetric positive semidefinite.
    r : float
        Input weight λ > 0.
    k : ndarray (n,)
        Current (stabilising) gain.
    """
    ac = a - np.outer(b, k)
    p = lyap(ac, q + r * np.outer(k, k))
    return (b @ p) / r, p


def care(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: float, refine: int = 2, tol: float = 1e-11) -> np.ndarray:
    """Stabilising solution of the single-input CARE ``AᵀP + PA − r⁻¹ P b bᵀ P + Q = 0`` (control-spec §1.3, §1.7).

    Hamiltonian eigenvector method: the stable invariant subspace ``[X1; X2]`` of ``H = [[A, −b bᵀ/r], [−Q, −Aᵀ]]``
    gives ``P = X2 X1⁻¹``; while the relative residual exceeds ``tol``, up to ``refine`` Newton (Kleinman) steps polish
    the result.

    Parameters
    ----------
    a : ndarray (n, n)
    b : ndarray (n,)
    q : ndarray (n, n)
    r : float
        Input weight, > 0.
    refine : int
        Maximum number of Kleinman refinement steps (0 disables).
    tol : float
        Relative residual ``‖res‖_F/‖P‖_F`` below which no refinement is done.

    Returns
    -------
    ndarray (n, n)
        Symmetric ``P``. Raises ``numpy.linalg.LinAlgError`` if the Hamiltonian has eigenvalues on (or numerically at)
        the imaginary axis or the stable subspace is not a graph (no stabilising solution, e.g. ``(A, b)`` not
        stabilisable).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float).reshape(-1)
    n = a.shape[0]
    h = np.empty((2 * n, 2 * n))
    h[:n, :n] = a
    h[:n, n:] = -np.outer(b, b) / r
    h[n:, :n] = -q
    h[n:, n:] = -a.T
    w, v = np.linalg.eig(h)
    scale = max(1.0, float(np.max(np.abs(w))))
    stable = np.flatnonzero(w.real < -1e-12 * scale)
    if stable.size != n:
        raise np.linalg.LinAlgError(f"care: Hamiltonian has {stable.size} stable eigenvalues, expected {n}")
    x1 = v[:n, stable]
    x2 = v[n:, stable]
    p = np.linalg.solve(x1.T, x2.T).T.real  # X2 X1^{-1}
    p = 0.5 * (p + p.T)
    if not np.all(np.isfinite(p)):
        raise np.linalg.LinAlgError("care: non-finite solution")
    for _ in range(refine):
        if np.linalg.norm(care_residual(a, b, q, r, p)) <= tol * np.linalg.norm(p):
            break
        k = (b @ p) / r
        p = kleinman_step(a, b, q, r, k)[1]
    return p


def max_real_eig(a: np.ndarray) -> float:
    """Largest real part of the eigenvalues of a square matrix (closed-loop stability check, control-spec §7 item 3)."""
    return float(np.max(np.linalg.eigvals(a).real))


# -- scalar 3×3 kernels (control-spec §1.7 "Riccati", option 2; §8). Matrices are row-major tuples of 3 row tuples.

Mat3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def lyap3(m: Mat3 | list, w: Mat3 | list) -> Mat3 | None:
    """Solve ``Mᵀ P + P M + W = 0`` for a 3×3 ``M`` and symmetric ``W`` in plain Python floats.

    The six unknowns ``(p00, p01, p02, p11, p12, p22)`` of the symmetric ``P`` satisfy a 6×6 linear system (the
    equations ``(i, j)``, ``i ≤ j``), solved by Gaussian elimination with partial pivoting.

    Parameters
    ----------
    m : 3×3 nested sequence of float
        Should be Hurwitz for a positive definite solution (not checked here).
    w : 3×3 nested sequence of float
        Symmetric right-hand side (only the upper triangle is read).

    Returns
    -------
    tuple of 3 row tuples, or None
        Symmetric ``P``; ``None`` if the system is (numerically) singular, i.e. ``M`` and ``−M`` share an eigenvalue.
    """
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    (w00, w01, w02), (_, w11, w12), (_, _, w22) = w
    rows = [
        [2.0 * m00, 2.0 * m10, 2.0 * m20, 0.0, 0.0, 0.0, -w00],
        [m01, m00 + m11, m21, m10, m20, 0.0, -w01],
        [m02, m12, m00 + m22, 0.0, m10, m20, -w02],
        [0.0, 2.0 * m01, 0.0, 2.0 * m11, 2.0 * m21, 0.0, -w11],
        [0.0, m02, m01, m12, m11 + m22, m21, -w12],
        [0.0, 0.0, 2.0 * m02, 0.0, 2.0 * m12, 2.0 * m22, -w22],
    ]
    scale = max(abs(m00), abs(m01), abs(m02), abs(m10), abs(m11), abs(m12), abs(m20), abs(m21), abs(m22))
    tiny = 1e-14 * scale
    if not tiny > 0.0:  # zero or NaN matrix
        return None
    for c in range(6):
        piv = c
        best = abs(rows[c][c])
        for r in range(c + 1, 6):
            v = abs(rows[r][c])
            if v > best:
                best = v
                piv = r
        if not best > tiny:
            return None
        if piv != c:
            rows[c], rows[piv] = rows[piv], rows[c]
        rc = rows[c]
        inv = 1.0 / rc[c]
        for r in range(c + 1, 6):
            rr = rows[r]
            f = rr[c]
            if f != 0.0:
                f *= inv
                rows[r] = [u - f * v for u, v in zip(rr, rc, strict=True)]  # cols < c: ignored
    r0, r1, r2, r3, r4, r5 = rows
    p22 = r5[6] / r5[5]
    p12 = (r4[6] - r4[5] * p22) / r4[4]
    p11 = (r3[6] - r3[4] * p12 - r3[5] * p22) / r3[3]
    p02 = (r2[6] - r2[3] * p11 - r2[4] * p12 - r2[5] * p22) / r2[2]
    p01 = (r1[6] - r1[2] * p02 - r1[3] * p11 - r1[4] * p12 - r1[5] * p22) / r1[1]
    p00 = (r0[6] - r0[1] * p01 - r0[2] * p02 - r0[3] * p11 - r0[4] * p12 - r0[5] * p22) / r0[0]
    return ((p00, p01, p02), (p01, p11, p12), (p02, p12, p22))


def hurwitz3(m: Mat3 | list, margin: float = 0.0) -> bool:
    """Whether every eigenvalue of the 3×3 ``M`` has real part ``< −margin`` (Routh–Hurwitz, control-spec §1.7).

    With ``M_s = M + margin·I`` and ``det(sI − M_s) = s³ + c2 s² + c1 s + c0``: ``c2 > 0``, ``c1 > 0``, ``c0 > 0``
    and ``c2 c1 > c0``. NaN entries give ``False``.
    """
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    m00 += margin
    m11 += margin
    m22 += margin
    c2 = -(m00 + m11 + m22)
    c1 = (m00 * m11 - m01 * m10) + (m00 * m22 - m02 * m20) + (m11 * m22 - m12 * m21)
    c0 = -(m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20) + m02 * (m10 * m21 - m11 * m20))
    return c2 > 0.0 and c1 > 0.0 and c0 > 0.0 and c2 * c1 > c0


def pd3(p: Mat3 | list) -> bool:
    """Whether the symmetric 3×3 ``P`` is positive definite (leading principal minors > 0; NaN → ``False``)."""
    (p00, p01, p02), (_, p11, p12), (_, _, p22) = p
    d2 = p00 * p11 - p01 * p01
    d3 = p00 * (p11 * p22 - p12 * p12) - p01 * (p01 * p22 - p12 * p02) + p02 * (p01 * p12 - p11 * p02)
    return p00 > 0.0 and d2 > 0.0 and d3 > 0.0


def kleinman3(
    a: Mat3 | list, b: tuple[float, float, float] | list, q00: float, r: float, k: tuple[float, ...] | list
) -> tuple[tuple[float, float, float], Mat3] | None:
    """One Kleinman step of the single-input 3-state CARE with ``Q = q00·e1e1ᵀ`` in scalar floats (cf. kleinman_step).

    Solves ``(A − b k)ᵀ P + P (A − b k) + Q + r kᵀk = 0`` by :func:`lyap3` and returns ``(k_new, P)`` with
    ``k_new = bᵀP / r``, or ``None`` if the Lyapunov system is singular.
    """
    k0, k1, k2 = k
    b0, b1, b2 = b
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    ac = (
        (a00 - b0 * k0, a01 - b0 * k1, a02 - b0 * k2),
        (a10 - b1 * k0, a11 - b1 * k1, a12 - b1 * k2),
        (a20 - b2 * k0, a21 - b2 * k1, a22 - b2 * k2),
    )
    rk0 = r * k0
    rk1 = r * k1
    w = ((q00 + rk0 * k0, rk0 * k1, rk0 * k2), (0.0, r * k1 * k1, rk1 * k2), (0.0, 0.0, r * k2 * k2))
    p = lyap3(ac, w)
    if p is None:
        return None
    (p00, p01, p02), (_, p11, p12), (_, _, p22) = p
    k_new = (
        (b0 * p00 + b1 * p01 + b2 * p02) / r,
        (b0 * p01 + b1 * p11 + b2 * p12) / r,
        (b0 * p02 + b1 * p12 + b2 * p22) / r,
    )
    return k_new, p


def _bass_gain3(a: Mat3 | list, b: tuple[float, float, float] | list) -> tuple[float, float, float] | None:
    """Bass's stabilising gain of a controllable single-input 3-state ``(A, b)`` in plain floats.

    With ``β > max |eig(A)|`` the Lyapunov equation ``(A + βI) Z + Z (A + βI)ᵀ = 2 b bᵀ`` has ``Z ≻ 0`` and
    ``k = bᵀ Z⁻¹`` makes ``A − b k`` Hurwitz. Same operations in the same order as ``bass_gain3`` of the C port
    (``controller/native/alq_linalg.c``), so both give the same bits. ``None`` if ``Z`` is singular.
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    b0, b1, b2 = b
    beta = 1.0
    for v in (a00, a01, a02, a10, a11, a12, a20, a21, a22):  # >= 1 + max |eig| (entrywise norm bounds it)
        beta += abs(v)
    mt = ((a00 + beta, a10 + 0.0, a20 + 0.0), (a01 + 0.0, a11 + beta, a21 + 0.0), (a02 + 0.0, a12 + 0.0, a22 + beta))
    w = ((-2.0 * b0 * b0, -2.0 * b0 * b1, -2.0 * b0 * b2), (-2.0 * b1 * b0, -2.0 * b1 * b1, -2.0 * b1 * b2),
         (-2.0 * b2 * b0, -2.0 * b2 * b1, -2.0 * b2 * b2))
    z = lyap3(mt, w)
    if z is None:
        return None
    (z0, z1, z2), (z3, z4, z5), (z6, z7, z8) = z
    inv = (z4 * z8 - z5 * z7, z2 * z7 - z1 * z8, z1 * z5 - z2 * z4,
           z5 * z6 - z3 * z8, z0 * z8 - z2 * z6, z2 * z3 - z0 * z5,
           z3 * z7 - z4 * z6, z1 * z6 - z0 * z7, z0 * z4 - z1 * z3)
    det = z0 * inv[0] + z1 * inv[3] + z2 * inv[6]
    if not abs(det) > 0.0 or not math.isfinite(det):
        return None
    g = [(b0 * inv[j] + b1 * inv[3 + j] + b2 * inv[6 + j]) / det for j in range(3)]
    return g[0], g[1], g[2]


def care3(a: Mat3 | list, b: tuple[float, float, float] | list, r: float) -> Mat3 | None:
    """CARE ``AᵀP + PA − PbbᵀP/r + e1e1ᵀ = 0`` of a single-input 3-state system in plain floats.

    Kleinman iterations (:func:`kleinman3`) from Bass's stabilising gain until the gain has converged to rounding
    (``‖ΔK‖² ≤ 1e-28 ‖K‖²``), then one polishing step; at most 100 iterations. The same operations in the same order
    as ``alq_care3`` of the C port, so the initial LQ design of the Python channel and of the native FMU are the same
    bits (the numpy Hamiltonian solver :func:`care` agrees to rounding, not to the last bit). ``None`` if the
    iteration fails (singular Lyapunov system, ``A − b k`` of the Bass gain not Hurwitz, non-finite, no
    convergence).
    """
    k = _bass_gain3(a, b)
    if k is None:
        return None
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    b0, b1, b2 = b
    k0, k1, k2 = k
    ac = ((a00 - b0 * k0, a01 - b0 * k1, a02 - b0 * k2), (a10 - b1 * k0, a11 - b1 * k1, a12 - b1 * k2),
          (a20 - b2 * k0, a21 - b2 * k1, a22 - b2 * k2))
    if not hurwitz3(ac, 0.0):
        return None
    for _ in range(100):
        step = kleinman3(a, b, 1.0, r, k)
        if step is None:
            return None
        k_new, _p = step
        d0 = k_new[0] - k[0]
        d1 = k_new[1] - k[1]
        d2 = k_new[2] - k[2]
        kk = k_new[0] * k_new[0] + k_new[1] * k_new[1] + k_new[2] * k_new[2]
        k = k_new
        if not math.isfinite(kk):
            return None
        if d0 * d0 + d1 * d1 + d2 * d2 <= 1e-28 * kk:  # converged to rounding: one polishing step
            step = kleinman3(a, b, 1.0, r, k)
            return None if step is None else step[1]
    return None


def dot(a, b) -> float:
    """``Σ a_i b_i`` as a sequential sum from 0.0, the order of the C port's loops (``s = 0.0; s += a[i] * b[i]``).

    The channel's general-order code uses this instead of ``sum(map(mul, a, b))``: the same bits on CPython ≤ 3.11,
    but CPython ≥ 3.12 compensates the rounding of ``sum()`` over floats, which the C port does not."""
    acc = 0.0
    for x, y in zip(a, b, strict=True):
        acc += x * y
    return acc


# -- scalar N×N kernels for the general model order (N ≠ 3; control-spec §1.7 "Riccati", §8). Plain Python floats in
# the loop order of the C port (``native/alq_linalg.c``, ``alq_*N``), so both compute the same bits. Matrices are
# lists (or tuples) of N row sequences, N ≤ NMAX.

#: largest error-system order of the plain-float path: n ≤ 4 (the hop-mode design model) plus the Q1 integral state
NMAX = 5


def _sym_index(n: int) -> list[list[int]]:
    """Index of the unknown ``p_ij`` (``i ≤ j``, row-major upper triangle) in the Lyapunov system of order ``n``."""
    idx = [[0] * n for _ in range(n)]
    u = 0
    for i in range(n):
        for j in range(i, n):
            idx[i][j] = u
            idx[j][i] = u
            u += 1
    return idx


_SYM = {n: _sym_index(n) for n in range(1, NMAX + 1)}


#: pivot threshold of :func:`lyapN` relative to max|m_ij|: a companion-form closed loop of N = 5 with poles near
#: 64 rad/s has entries ~1e9 and legitimate pivots ~1e-9 of them (1e-14, the threshold of lyap3, refused it); a truly
#: singular system (eigenvalues of M and −M shared) is excluded before by the Hurwitz tests of the callers
LYAPN_TINY = 1e-20


def lyapN(m, w) -> list[list[float]] | None:
    """Solve ``Mᵀ P + P M + W = 0`` for an N×N ``M`` and symmetric ``W`` (upper triangle read) in plain floats.

    The ``N(N+1)/2`` unknowns ``p_ij`` (``i ≤ j``, row-major) satisfy the equations ``(i, j)``, ``i ≤ j``:
    ``Σ_k m_ki p_kj + Σ_k p_ik m_kj = −w_ij``; Gaussian elimination with partial pivoting (a pivot ≤
    LYAPN_TINY·max|m_ij| means singular: ``M`` and ``−M`` share an eigenvalue). For N = 3 this is the system of
    :func:`lyap3`, built and eliminated in the same order (the pivot threshold is :data:`LYAPN_TINY`, not lyap3's
    1e-14). Returns the symmetric ``P`` (list of rows) or ``None``.
    """
    n = len(m)
    idx = _SYM[n] if n in _SYM else _sym_index(n)
    nu = n * (n + 1) // 2
    rows = []
    for i in range(n):
        for j in range(i, n):
            row = [0.0] * (nu + 1)
            for k in range(n):
                row[idx[k][j]] += m[k][i]
            for k in range(n):
                row[idx[i][k]] += m[k][j]
            row[nu] = -w[i][j]
            rows.append(row)
    scale = abs(m[0][0])
    for i in range(n):
        mi = m[i]
        for j in range(n):
            v = abs(mi[j])
            if v > scale:
                scale = v
    tiny = LYAPN_TINY * scale
    if not tiny > 0.0:  # zero or NaN matrix
        return None
    for c in range(nu):
        piv = c
        best = abs(rows[c][c])
        for r in range(c + 1, nu):
            v = abs(rows[r][c])
            if v > best:
                best = v
                piv = r
        if not best > tiny:
            return None
        if piv != c:
            rows[c], rows[piv] = rows[piv], rows[c]
        rc = rows[c]
        inv = 1.0 / rc[c]
        tail = rc[c + 1 :]
        for r in range(c + 1, nu):
            rr = rows[r]
            f = rr[c]
            if f != 0.0:
                f *= inv
                rr[c + 1 :] = [u - f * v for u, v in zip(rr[c + 1 :], tail, strict=True)]  # cols ≤ c: not read again
    x = [0.0] * nu
    for i in range(nu - 1, -1, -1):
        ri = rows[i]
        acc = ri[nu]
        for c in range(i + 1, nu):
            acc -= ri[c] * x[c]
        x[i] = acc / ri[i]
    return [[x[idx[i][j]] for j in range(n)] for i in range(n)]


def charpolyN(m) -> list[float]:
    """Characteristic polynomial ``det(sI − M) = s^N + c_1 s^{N−1} + … + c_N`` of an N×N ``M``: ``[1, c_1, …, c_N]``.

    Similarity reduction to upper Hessenberg form by stabilised elementary transformations (Gaussian elimination with
    partial pivoting, EISPACK ``elmhes``; Wilkinson 1965 §6.8), then the recurrence of the Hessenberg determinant
    ``p_k = (s − h_kk) p_{k−1} − Σ_{i<k} h_ik (Π_{j=i+1..k} h_{j,j−1}) p_{i−1}``. Plain floats, order of the C port.
    """
    n = len(m)
    h = [[float(v) for v in row] for row in m]
    for c in range(n - 2):
        piv = c + 1
        best = abs(h[c + 1][c])
        for r in range(c + 2, n):
            v = abs(h[r][c])
            if v > best:
                best = v
                piv = r
        if not best > 0.0:
            continue
        if piv != c + 1:
            h[c + 1], h[piv] = h[piv], h[c + 1]
            for row in h:
                row[c + 1], row[piv] = row[piv], row[c + 1]
        hp = h[c + 1]
        for r in range(c + 2, n):
            hr = h[r]
            f = hr[c] / hp[c]
            if f == 0.0:
                continue
            for j in range(c, n):
                hr[j] -= f * hp[j]
            for row in h:
                row[c + 1] += f * row[r]
    # p[k]: coefficients (descending, leading 1) of the characteristic polynomial of the leading k×k block
    p = [[1.0]]
    for k in range(n):
        hk = h[k][k]
        prev = p[k]
        cur = prev + [0.0]
        for i in range(k + 1):
            cur[i + 1] -= hk * prev[i]
        prod = 1.0
        for i in range(k - 1, -1, -1):  # rows i < k of column k, with Π_{j=i+1..k} h_{j,j-1}
            prod *= h[i + 1][i]
            t = h[i][k] * prod
            if t != 0.0:
                q = p[i]
                off = k + 1 - len(q) + 1
                for j in range(len(q)):
                    cur[off + j] -= t * q[j]
        p.append(cur)
    return p[n]


def routh(c) -> bool:
    """Routh–Hurwitz: whether every root of ``c[0] s^N + … + c[N]`` (``c[0] > 0``) has a negative real part.

    All ``N + 1`` entries of the first column of the Routh array must be ``> 0`` (a zero or NaN entry gives ``False``).
    """
    n = len(c) - 1
    r0 = [c[i] for i in range(0, n + 1, 2)]
    r1 = [c[i] for i in range(1, n + 1, 2)]
    if not r0[0] > 0.0:
        return False
    for _ in range(n):
        a = r1[0] if r1 else 0.0
        if not a > 0.0:
            return False
        b0 = r0[0]
        nxt = []
        for j in range(len(r0) - 1):
            u = r1[j + 1] if j + 1 < len(r1) else 0.0
            nxt.append((a * r0[j + 1] - b0 * u) / a)
        r0, r1 = r1, nxt
    return True


def hurwitzN(m, margin: float = 0.0) -> bool:
    """Whether every eigenvalue of the N×N ``M`` has real part ``< −margin``: Routh–Hurwitz on the characteristic
    polynomial (:func:`charpolyN`) of ``M + margin·I`` (the test of :func:`hurwitz3`, general N). NaN → ``False``."""
    n = len(m)
    ms = [list(row) for row in m]
    for i in range(n):
        ms[i][i] += margin
    for row in ms:
        for v in row:
            if not math.isfinite(v):
                return False
    return routh(charpolyN(ms))


def pdN(p) -> bool:
    """Whether the symmetric N×N ``P`` is positive definite: Gaussian elimination without pivoting (the pivots are
    ratios of the leading principal minors, cf. :func:`pd3`); every pivot must be ``> 0`` (NaN → ``False``)."""
    n = len(p)
    a = [list(row) for row in p]
    for c in range(n):
        ac = a[c]
        d = ac[c]
        if not d > 0.0:
            return False
        for r in range(c + 1, n):
            ar = a[r]
            f = ar[c] / d
            for j in range(c + 1, n):
                ar[j] -= f * ac[j]
    return True


def closed_loopN(a, b, k) -> list[list[float]]:
    """``A − b kᵀ`` (N×N, plain floats)."""
    return [[aij - bi * kj for aij, kj in zip(ai, k, strict=True)] for ai, bi in zip(a, b, strict=True)]


def kleinmanN(a, b, q00: float, r: float, k) -> tuple[list[float], list[list[float]]] | None:
    """One Kleinman step of the single-input N-state CARE with ``Q = q00·e1e1ᵀ`` in plain floats (cf.
    :func:`kleinman3`): ``(A − b k)ᵀ P + P (A − b k) + Q + r kᵀk = 0`` by :func:`lyapN`, ``k_new = bᵀP/r``."""
    n = len(k)
    ac = closed_loopN(a, b, k)
    w = [[0.0] * n for _ in range(n)]
    for i in range(n):
        rki = r * k[i]
        wi = w[i]
        for j in range(i, n):
            wi[j] = rki * k[j]
    w[0][0] = q00 + w[0][0]
    p = lyapN(ac, w)
    if p is None:
        return None
    k_new = []
    for j in range(n):
        acc = b[0] * p[0][j]
        for i in range(1, n):
            acc += b[i] * p[i][j]
        k_new.append(acc / r)
    return k_new, p


def solveN(a, rhs) -> list[float] | None:
    """``A x = rhs`` (N×N, one right-hand side) by Gaussian elimination with partial pivoting; ``None`` if singular."""
    n = len(a)
    rows = [list(row) + [v] for row, v in zip(a, rhs, strict=True)]
    for c in range(n):
        piv = c
        best = abs(rows[c][c])
        for r in range(c + 1, n):
            v = abs(rows[r][c])
            if v > best:
                best = v
                piv = r
        if not best > 0.0:
            return None
        if piv != c:
            rows[c], rows[piv] = rows[piv], rows[c]
        rc = rows[c]
        for r in range(c + 1, n):
            rr = rows[r]
            f = rr[c] / rc[c]
            if f == 0.0:
                continue
            for j in range(c + 1, n + 1):
                rr[j] -= f * rc[j]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        ri = rows[i]
        acc = ri[n]
        for c in range(i + 1, n):
            acc -= ri[c] * x[c]
        x[i] = acc / ri[i]
    for v in x:
        if not math.isfinite(v):
            return None
    return x


def _bass_gainN(a, b) -> list[float] | None:
    """Bass's stabilising gain of a controllable single-input N-state ``(A, b)`` (cf. :func:`_bass_gain3`).

    ``(A + βI) Z + Z (A + βI)ᵀ = 2 b bᵀ`` has ``Z ≻ 0`` when every eigenvalue of ``A`` has real part ``> −β``; then
    ``k = bᵀ Z⁻¹`` places every eigenvalue of ``A − b k`` on ``Re s = −β``. β is the smallest power of two ≥ 2 with
    ``Re λ(A) > −β/2`` (doubling, tested by :func:`hurwitzN` on ``−A``; exact arithmetic, at most 64 doublings):
    ``care3``'s entrywise bound ``1 + Σ|a_ij|`` is ≈ 7e4 rad/s for the n = 4 corner model (poles ≤ 45 rad/s) and gives
    a gain so large that the first Lyapunov system is numerically singular. ``Z g = b`` by :func:`solveN` (Z is
    symmetric). ``None`` if no β was found or ``Z`` is singular.
    """
    n = len(b)
    neg = [[-v for v in row] for row in a]
    beta = 1.0
    for _ in range(64):
        if hurwitzN(neg, -beta):  # every Re λ(−A) < β
            break
        beta *= 2.0
    else:
        return None
    beta *= 2.0
    mt = [[a[j][i] + (beta if i == j else 0.0) for j in range(n)] for i in range(n)]
    w = [[-2.0 * b[i] * b[j] for j in range(n)] for i in range(n)]
    z = lyapN(mt, w)
    if z is None:
        return None
    return solveN(z, list(b))


#: cap of the Kleinman iterations of :func:`careN` (Bass start; the C port has the same cap)
CARE_MAX_ITER = 100


def careN(a, b, r: float) -> list[list[float]] | None:
    """CARE ``AᵀP + PA − PbbᵀP/r + e1e1ᵀ = 0`` of a single-input N-state system in plain floats (cf. :func:`care3`).

    Kleinman iterations (:func:`kleinmanN`) from Bass's stabilising gain until ``‖ΔK‖² ≤ 1e-28 ‖K‖²`` (or, for an
    ill-conditioned system, until the change stops shrinking once ``‖ΔK‖² ≤ 1e-16 ‖K‖²``: the rounding floor), then one
    polishing step; at most :data:`CARE_MAX_ITER` iterations. The same operations in the same order as ``alq_careN``
    of the C port. ``None`` if the iteration fails (singular Lyapunov system, Bass gain not stabilising,
    non-finite, no convergence).
    """
    k = _bass_gainN(a, b)
    if k is None or not hurwitzN(closed_loopN(a, b, k), 0.0):
        return None
    n = len(k)
    d_prev = math.inf
    for _ in range(CARE_MAX_ITER):
        step = kleinmanN(a, b, 1.0, r, k)
        if step is None:
            return None
        k_new, _p = step
        d = 0.0
        kk = 0.0
        for i in range(n):
            di = k_new[i] - k[i]
            d += di * di
            kk += k_new[i] * k_new[i]
        k = k_new
        if not math.isfinite(kk):
            return None
        # converged to rounding, or at the rounding floor (the change no longer shrinks once below 1e-8 relative)
        if d <= 1e-28 * kk or (d <= 1e-16 * kk and d >= d_prev):
            step = kleinmanN(a, b, 1.0, r, k)
            return None if step is None else step[1]
        d_prev = d
    return None
