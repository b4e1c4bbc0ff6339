"""State-space utilities: conversion, scaling, evaluation, zeros, gains and norms.

Thin layers over python-control and slycot where those already provide the
routine (``tb01pd`` minimal realisation, ``tb01id`` balancing, ``ab08nd``
zeros and Kronecker structure, ``ab13dd`` H-infinity norm, ``sb01bd`` pole
placement through :func:`control.place_varga`).
"""

from __future__ import annotations

import warnings

import control as ct
import numpy as np
import scipy.linalg as sla
import slycot

from .tolerance import TolerancePolicy


def as_ss(sys) -> ct.StateSpace:
    """Return ``sys`` as a :class:`control.StateSpace`.

    A :class:`control.TransferFunction` is converted to a *minimal*
    realisation (``control.ss`` followed by slycot ``tb01pd``); signal names
    are kept.

    Examples
    --------
    >>> import control as ct
    >>> as_ss(ct.tf([1], [1, 1])).nstates
    1
    """
    if isinstance(sys, ct.StateSpace):
        return sys
    if isinstance(sys, ct.TransferFunction):
        s = ct.ss(sys)
        A, B, C, D = minreal(s.A, s.B, s.C, s.D)
        return ct.ss(A, B, C, D, sys.dt, inputs=sys.input_labels, outputs=sys.output_labels)
    raise TypeError(f"expected control.StateSpace or TransferFunction, got {type(sys).__name__}")


def minreal(A, B, C, D, tol: float = 0.0):
    """Minimal realisation with slycot ``tb01pd`` (balancing on).

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices.
    tol : float
        Rank tolerance passed to ``tb01pd`` (0 selects its default).

    Returns
    -------
    tuple of ndarray
        ``(A, B, C, D)`` of a minimal realisation.

    Examples
    --------
    >>> import numpy as np
    >>> A, B, C, D = minreal(np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]),
    ...                      np.array([[1.0, 1.0]]), np.zeros((1, 1)))
    >>> A.shape
    (1, 1)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    p, m = D.shape
    n = A.shape[0] if A.size else 0
    B = np.asarray(B, dtype=float).reshape(n, m)
    C = np.asarray(C, dtype=float).reshape(p, n)
    if n == 0 or m == 0 or p == 0:
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D.copy()
    mp = max(m, p)
    Bp = np.zeros((n, mp))
    Bp[:, :m] = B
    Cp = np.zeros((mp, n))
    Cp[:p, :] = C
    Ar, Br, Cr, nr = slycot.tb01pd(n, m, p, A.copy(), Bp, Cp, job="M", equil="S", tol=tol)
    return Ar[:nr, :nr].copy(), Br[:nr, :m].copy(), Cr[:p, :nr].copy(), D.copy()


def balance(A, B, C):
    """Diagonal balancing of ``[[A, B], [C, 0]]`` with slycot ``tb01id``.

    Returns ``(A_s, B_s, C_s, scale)`` with ``A_s = inv(Ds) A Ds``,
    ``B_s = inv(Ds) B``, ``C_s = C Ds`` and ``Ds = diag(scale)``.

    Examples
    --------
    >>> import numpy as np
    >>> A, B, C, sc = balance(np.array([[-1.0, 1e6], [0.0, -2.0]]), np.ones((2, 1)),
    ...                       np.ones((1, 2)))
    >>> bool(abs(A[0, 1]) < 1e6)
    True
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0] if A.size else 0
    B = np.asarray(B, dtype=float).reshape(n, -1)
    C = np.asarray(C, dtype=float).reshape(-1, n)
    if n == 0:
        return A, B, C, np.ones(0)
    m, p = B.shape[1], C.shape[0]
    Bp = B if m > 0 else np.zeros((n, 1))
    Cp = C if p > 0 else np.zeros((1, n))
    _, As, Bs, Cs, scale = slycot.tb01id(
        n, Bp.shape[1], Cp.shape[0], 0.0, A.copy(), Bp.copy(), Cp.copy(), job="A"
    )
    return As, Bs[:, :m], Cs[:p, :], scale


def eval_ss(A, B, C, D, lam: complex) -> np.ndarray:
    """Evaluate ``C (lam I - A)^{-1} B + D`` (complex).

    Examples
    --------
    >>> import numpy as np
    >>> complex(eval_ss(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]),
    ...                 np.array([[0.0]]), 0.0)[0, 0])
    (1+0j)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    D = np.atleast_2d(np.asarray(D))
    n = A.shape[0] if A.size else 0
    if n == 0:
        return D.astype(complex)
    B = np.asarray(B).reshape(n, -1)
    C = np.asarray(C).reshape(-1, n)
    return C @ np.linalg.solve(lam * np.eye(n) - A, B) + D


def freq_point(freq: float, dt) -> complex:
    """Map a frequency (rad/s, or rad/sample for ``dt``) to ``s = j w`` or ``z = e^{j w}``.

    Examples
    --------
    >>> freq_point(0.0, 0)
    0j
    >>> freq_point(0.0, True)
    (1+0j)
    """
    if dt is None or dt == 0 or dt is False:
        return 1j * float(freq)
    return complex(np.exp(1j * float(freq)))


def is_continuous(sys) -> bool:
    """True for continuous-time systems (``dt`` is 0 or None).

    Examples
    --------
    >>> import control as ct
    >>> is_continuous(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]))
    True
    """
    return sys.dt is None or sys.dt == 0


def controllable_basis(A, b, thr: float) -> np.ndarray:
    """Orthonormal basis of the controllable subspace of ``(A, b)`` (orthogonal Krylov).

    Examples
    --------
    >>> import numpy as np
    >>> controllable_basis(np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]), 1e-12).shape
    (2, 1)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0] if A.size else 0
    b = np.asarray(b, dtype=float).reshape(n, -1)
    if n == 0:
        return np.zeros((0, 0))
    Kb = np.zeros((n, 0))
    W = b
    for _ in range(n + 1):
        if W.shape[1] == 0:
            break
        W = W - Kb @ (Kb.T @ W)
        W = W - Kb @ (Kb.T @ W)
        u, s, _ = np.linalg.svd(W, full_matrices=False)
        r = int(np.sum(s > thr))
        if r == 0:
            break
        new = u[:, :r]
        Kb = np.hstack([Kb, new])
        if Kb.shape[1] >= n:
            break
        W = A @ new
    return Kb


def entry_is_zero(A, b, c, d, fd_tol: float = 1e-4, row_ref: float | None = None) -> bool:
    """Structural zero test for a SISO channel ``c (sI-A)^{-1} b + d``.

    The input column ``[b; d]`` is normalised to unit norm; the channel is
    zero when both ``|d|`` and ``||c K||`` (``K`` an orthonormal basis of the
    controllable subspace) are at most ``fd_tol * row_ref`` (``row_ref``
    defaults to ``||[c, d]||``). This is the weak-detection test of the
    tolerance policy.

    Examples
    --------
    >>> import numpy as np
    >>> entry_is_zero(np.diag([-1.0, -2.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0]), 0.0)
    True
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0] if A.size else 0
    b = np.asarray(b, dtype=float).reshape(n)
    c = np.asarray(c, dtype=float).reshape(n)
    d = float(np.asarray(d).reshape(()))
    scale = float(np.sqrt(b @ b + d * d))
    if scale == 0.0:
        return True
    b = b / scale
    d = d / scale
    ref = row_ref if row_ref is not None else float(np.sqrt(c @ c + d * d))
    if ref == 0.0:
        return True
    if abs(d) > fd_tol * ref:
        return False
    if n == 0:
        return True
    thr = 1e3 * np.finfo(float).eps * max(1.0, np.linalg.norm(A, 2))
    K = controllable_basis(A, b.reshape(n, 1), thr)
    if K.shape[1] == 0:
        return True
    return bool(np.linalg.norm(c @ K) <= fd_tol * ref)


def _ab08nd_ldwork(n: int, m: int, p: int) -> int:
    # slycot's default (n + 3 max(m, p)) is below the LAPACK minimum for some shapes
    s = n + max(m, p)
    return max(1, 4 * s * s + 8 * (n + m + p) + 64)


def gzero(sys, tol: TolerancePolicy | None = None) -> np.ndarray:
    """Transmission (invariant) zeros with slycot ``ab08nd``.

    Examples
    --------
    >>> import control as ct
    >>> gzero(ct.ss(ct.tf([1, 2], [1, 3, 1])))
    array([-2.+0.j])
    """
    s = as_ss(sys)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n == 0:
        return np.zeros(0, dtype=complex)
    tolv = 0.0 if tol is None or tol.rtol is None else float(tol.rtol)
    out = slycot.ab08nd(n, m, p, A, B, C, D, equil="S", tol=tolv,
                        ldwork=_ab08nd_ldwork(n, m, p))
    nu, Af, Bf = out[0], out[8], out[9]
    if nu == 0:
        return np.zeros(0, dtype=complex)
    z = sla.eigvals(Af[:nu, :nu], Bf[:nu, :nu])
    return np.sort_complex(z.astype(complex))


def ab08nd_kronecker(A, B, C, D):
    """Left and right Kronecker indices and normal rank reported by slycot ``ab08nd``.

    Returns ``(kronl, kronr, rank)``.

    Examples
    --------
    >>> import numpy as np
    >>> ab08nd_kronecker(np.diag([-1.0, -2.0]), np.ones((2, 1)), np.eye(2), np.zeros((2, 1)))
    ([1], [], 1)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    p, m = D.shape
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, m)
    C = np.asarray(C, dtype=float).reshape(p, n)
    out = slycot.ab08nd(n, m, p, A, B, C, D, ldwork=_ab08nd_ldwork(n, m, p))
    rank, nkror, nkrol, kronr, kronl = out[1], out[3], out[4], out[6], out[7]
    return (
        sorted(int(k) for k in kronl[:nkrol]),
        sorted(int(k) for k in kronr[:nkror]),
        int(rank),
    )


def dcgain(sys) -> np.ndarray:
    """DC gain (``s = 0`` or ``z = 1``); ``inf`` entries where a pole sits there.

    Examples
    --------
    >>> import control as ct
    >>> float(dcgain(ct.tf([2], [1, 4]))[0, 0])
    0.5
    """
    s = as_ss(sys)
    lam = 0.0 if is_continuous(s) else 1.0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            return np.real_if_close(eval_ss(s.A, s.B, s.C, s.D, lam))
    except (np.linalg.LinAlgError, RuntimeWarning):
        return np.full((s.noutputs, s.ninputs), np.inf)


def hinfnorm(sys, tol: float = 1e-10) -> float:
    """H-infinity (L-infinity) norm with slycot ``ab13dd``.

    Examples
    --------
    >>> import control as ct
    >>> round(hinfnorm(ct.tf([1], [1, 1])), 8)
    1.0
    """
    s = as_ss(sys)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if m == 0 or p == 0:
        return 0.0
    if n == 0:
        return float(np.linalg.norm(D, 2))
    dico = "C" if is_continuous(s) else "D"
    gpeak, _ = slycot.ab13dd(dico, "I", "N", "D", n, m, p, A, np.eye(n), B, C, D, tol=tol)
    return float(gpeak)


def hinfminus(sys, freqs=None, npts: int = 400) -> float:
    """H-minus index ``inf_w sigma_min(G(jw))`` (smallest singular value).

    If ``freqs`` is given the infimum is over those frequencies only;
    otherwise over a logarithmic grid (``npts`` points spanning the pole and
    zero magnitudes, plus ``w = 0``), refined locally with a bounded scalar
    search. This is a grid-based evaluation (documented approximation).

    Examples
    --------
    >>> import control as ct
    >>> round(hinfminus(ct.tf([1], [1, 1]), freqs=[0.0, 1.0]), 6)
    0.707107
    """
    import scipy.optimize as so

    s = as_ss(sys)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    dt = s.dt

    def smin(w):
        G = eval_ss(A, B, C, D, freq_point(w, dt))
        sv = np.linalg.svd(G, compute_uv=False)
        k = min(G.shape)
        return float(sv[k - 1]) if k > 0 else 0.0

    if freqs is not None:
        return min(smin(w) for w in np.atleast_1d(freqs))
    mags = np.abs(np.linalg.eigvals(A)) if A.size else np.array([1.0])
    mags = mags[mags > 0]
    lo = np.log10(mags.min()) - 2 if mags.size else -2
    hi = np.log10(mags.max()) + 2 if mags.size else 2
    if not is_continuous(s):
        grid = np.linspace(0, np.pi, npts)
    else:
        grid = np.concatenate([[0.0], np.logspace(lo, hi, npts)])
    vals = np.array([smin(w) for w in grid])
    k = int(np.argmin(vals))
    best = vals[k]
    a = grid[max(k - 1, 0)]
    b = grid[min(k + 1, grid.size - 1)]
    if b > a:
        res = so.minimize_scalar(smin, bounds=(a, b), method="bounded")
        best = min(best, float(res.fun))
    return float(best)


def glcf(A, B, C, D, poles=None, smarg=None, dt=None, sdeg=None):
    """Left coprime factorisation ``G = M^{-1} N`` with pole assignment.

    Output injection ``K`` (slycot ``sb01bd`` on the dual pair) places the
    eigenvalues of ``A + K C``: all of them at ``poles`` when given (cycled if
    fewer than the order), or otherwise only those with real part (modulus,
    discrete) at or above ``smarg``, which are moved to ``sdeg`` (default
    ``smarg - 1``, discrete ``smarg / 2``). ``N = (A + KC, B + KD, C, D)`` and
    ``M = (A + KC, K, C, I)``.

    Returns
    -------
    tuple
        ``(AN, BN, CN, DN), (AM, BM, CM, DM), K``.

    Examples
    --------
    >>> import numpy as np
    >>> (AN, BN, CN, DN), _, K = glcf(np.array([[1.0]]), np.array([[1.0]]),
    ...                               np.array([[1.0]]), np.array([[0.0]]), poles=[-2.0])
    >>> float(AN[0, 0])
    -2.0
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0] if A.size else 0
    D = np.atleast_2d(np.asarray(D, dtype=float))
    p = D.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1)
    C = np.asarray(C, dtype=float).reshape(p, n)
    K = np.zeros((n, p))
    if n > 0 and p > 0:
        discrete = not (dt is None or dt == 0)
        if poles is not None:
            pl = list(np.atleast_1d(poles))
            pl = [pl[i % len(pl)] for i in range(n)]
            Kt = ct.place_varga(A.T, C.T, pl, dtime=discrete)
            K = -np.asarray(Kt).T
        elif smarg is not None:
            ev = np.linalg.eigvals(A)
            bad = np.abs(ev) >= smarg if discrete else ev.real >= smarg
            if np.any(bad):
                if sdeg is not None:
                    target = float(sdeg)
                else:
                    target = smarg * 0.5 if discrete else smarg - 1.0
                pl = [target] * n
                Kt = ct.place_varga(A.T, C.T, pl, dtime=discrete, alpha=smarg)
                K = -np.asarray(Kt).T
    AK = A + K @ C
    N = (AK, B + K @ D, C, D)
    Mf = (AK, K, C, np.eye(p))
    return N, Mf, K
