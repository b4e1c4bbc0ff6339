"""State-space utilities: conversion, scaling, evaluation, zeros, gains and norms.

Thin layers over python-control and slycot where those already provide the
routine (``tb01pd`` minimal realisation, ``tb01id`` balancing, ``ab08nd``
zeros and Kronecker structure, ``ab13dd`` H-infinity norm, ``sb01bd`` pole
placement through :func:`control.place_varga`).
"""

from __future__ import annotations

import warnings
from typing import TypeAlias

import control as ct
import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
import slycot

# evaluation, frequency scale and test points live in the base module so that the runtime layer's
# structure check uses the same ones (re-exported here: they are part of this module's API)
from tvcfdi.transfer import eval_ss as eval_ss
from tvcfdi.transfer import freq_scale as freq_scale
from tvcfdi.transfer import is_discrete
from tvcfdi.transfer import sample_points as sample_points

from .tolerance import TolerancePolicy

#: A python-control system, as the conversions accept it.
System: TypeAlias = "ct.StateSpace | ct.TransferFunction"
#: A sampling time as python-control keeps it: 0 (or None, False) in continuous time, a
#: period or True in discrete time.
TimeStep: TypeAlias = "float | bool | None"
#: ``(A, B, C, D)`` of a standard state-space realisation.
Realization: TypeAlias = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def as_ss(sys: System) -> ct.StateSpace:
    """Return ``sys`` as a :class:`control.StateSpace`.

    A :class:`control.TransferFunction` is converted to a *minimal*
    realisation (``control.ss`` followed by slycot ``tb01pd``); signal names
    are kept.

    Examples
    --------
    >>> import control as ct
    >>> as_ss(ct.tf([1], [1, 1])).nstates
    1

    Raises
    ------
    ValueError
        For an improper transfer function (python-control has no descriptor realisation).
    """
    if isinstance(sys, ct.StateSpace):
        return sys
    if isinstance(sys, ct.TransferFunction):
        try:
            s = ct.ss(sys)
        except ValueError as exc:
            # python-control has no descriptor systems, so an improper plant has no realisation
            # to hand to the pencils; say so rather than let its conversion error surface
            raise ValueError(f"only proper systems are supported (no descriptor/improper plants): "
                             f"{exc}") from None
        A, B, C, D = minreal(s.A, s.B, s.C, s.D)
        return ct.ss(A, B, C, D, sys.dt, inputs=sys.input_labels, outputs=sys.output_labels)
    raise TypeError(f"expected control.StateSpace or TransferFunction, got {type(sys).__name__}")


def minreal(
    A: npt.ArrayLike, B: npt.ArrayLike, C: npt.ArrayLike, D: npt.ArrayLike, tol: float = 0.0
) -> Realization:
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


def balance(
    A: npt.ArrayLike, B: npt.ArrayLike, C: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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


def freq_point(freq: float, dt: TimeStep) -> complex:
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


def is_continuous(sys: System) -> bool:
    """True for continuous-time systems (``dt`` is 0 or None).

    Examples
    --------
    >>> import control as ct
    >>> is_continuous(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]))
    True
    """
    return sys.dt is None or sys.dt == 0


def controllable_basis(A: npt.ArrayLike, b: npt.ArrayLike, thr: float) -> np.ndarray:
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


def _ab08nd_ldwork(n: int, m: int, p: int) -> int:
    # slycot's default (n + 3 max(m, p)) is below the LAPACK minimum for some shapes
    s = n + max(m, p)
    return max(1, 4 * s * s + 8 * (n + m + p) + 64)


def gzero(sys: System, tol: TolerancePolicy | None = None) -> np.ndarray:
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


def ab08nd_kronecker(
    A: npt.ArrayLike, B: npt.ArrayLike, C: npt.ArrayLike, D: npt.ArrayLike, tol: float = 0.0
) -> tuple[list[int], list[int], int]:
    """Left and right Kronecker indices and normal rank reported by slycot ``ab08nd``.

    ``tol`` is ab08nd's relative tolerance of its rank decisions (``0``: its default,
    about ``n eps``). Returns ``(kronl, kronr, rank)``.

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
    out = slycot.ab08nd(n, m, p, A, B, C, D, tol=tol, ldwork=_ab08nd_ldwork(n, m, p))
    rank, nkror, nkrol, kronr, kronl = out[1], out[3], out[4], out[6], out[7]
    return (
        sorted(int(k) for k in kronl[:nkrol]),
        sorted(int(k) for k in kronr[:nkror]),
        int(rank),
    )


def dcgain(sys: System) -> np.ndarray:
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


def hinfnorm(sys: System, tol: float = 1e-10) -> float:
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


def hinfminus(sys: System, freqs: npt.ArrayLike | None = None, npts: int = 400) -> float:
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

    def smin(w: float) -> float:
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


#: Contour shift for the peak gain of a channel with poles on the stability boundary,
#: relative to its frequency scale: the peak is taken on ``Re s = 0.1 wc`` (continuous) or
#: on ``|z| = e^0.1`` (discrete) instead of the imaginary axis / unit circle, where it is
#: infinite (see :func:`peak_gain`).
BOUNDARY_SHIFT = 0.1


_discrete = is_discrete


def _unit(X: np.ndarray, axis: int) -> np.ndarray:
    nrm = np.linalg.norm(X, axis=axis, keepdims=True)
    return X / np.where(nrm > 0, nrm, 1.0)


def minimal_part(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    C: npt.ArrayLike,
    D: npt.ArrayLike,
    tol: TolerancePolicy | None = None,
) -> Realization:
    """Controllable and observable part of ``(A, B, C, D)`` by orthogonal Krylov bases.

    The controllable subspace of ``(A, B)`` and then the observable subspace of the
    result are computed with :func:`controllable_basis` on unit-norm input columns
    (output rows), every rank decided by the tolerance policy with the norm of the whole
    ``[A, B]`` (``[A^T, C^T]``) as reference. Only orthogonal transformations are used:
    unlike a balanced ``tb01pd``, a coupling at the rounding level (a structurally
    uncontrollable mode in a realisation of a transfer matrix) is not scaled up into a
    spurious state. This is the realisation on which the structure tests judge a
    channel (its poles, its peak gain).

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[-2.0, 6.5e-17], [1.5e-16, 0.0]])  # 1/(s+2) beside an integrator
    >>> Am, Bm, Cm, Dm = minimal_part(A, np.array([[1.0], [0.0]]), np.array([[1.0, -1.0]]),
    ...                               np.zeros((1, 1)))
    >>> Am.round(12).tolist()
    [[-2.0]]
    """
    pol = TolerancePolicy() if tol is None else tol
    A = np.atleast_2d(np.asarray(A, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    p, m = D.shape
    n = A.shape[0] if A.size else 0
    B = np.asarray(B, dtype=float).reshape(n, m)
    C = np.asarray(C, dtype=float).reshape(p, n)
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D.copy()
    Bn = _unit(B, 0)
    thr = pol.threshold(float(np.linalg.norm(np.hstack([A, Bn]), 2)), n + m)
    K = controllable_basis(A, Bn, thr).reshape(n, -1)
    A1, B1, C1 = K.T @ A @ K, K.T @ B, C @ K
    n1 = A1.shape[0]
    if n1 == 0:
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D.copy()
    Cn = _unit(C1, 1)
    thr = pol.threshold(float(np.linalg.norm(np.hstack([A1.T, Cn.T]), 2)), n1 + p)
    L = controllable_basis(A1.T, Cn.T, thr).reshape(n1, -1)
    return L.T @ A1 @ L, L.T @ B1, C1 @ L, D.copy()


def pole_at(
    A: npt.ArrayLike, lam: complex, tol: TolerancePolicy | None = None, ref: float | None = None
) -> bool:
    """Whether ``lam`` is an eigenvalue of ``A`` by the rank rule: ``rank(lam I - A) < n``.

    The rank is decided by the tolerance policy with the reference ``ref + |lam|``, the
    norm of the whole pencil ``lam I - A`` (``ref`` defaults to ``||A||``; for a minimal
    realisation reduced from a larger one, pass the norm of that one, so that a mode at
    its rounding level is not taken for a genuine slow pole). Apply it to a minimal
    realisation to ask whether ``lam`` is a pole of the transfer function.

    Examples
    --------
    >>> import numpy as np
    >>> pole_at(np.array([[0.0, 1.0], [0.0, 0.0]]), 0.0), pole_at(np.array([[-1e-9]]), 0.0)
    (True, False)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0] if A.size else 0
    if n == 0 or not np.isfinite(lam):
        return False
    pol = TolerancePolicy() if tol is None else tol
    ref = (float(np.linalg.norm(A, 2)) if ref is None else float(ref)) + abs(lam)
    return pol.rank(lam * np.eye(n) - A, ref=ref) < n


def boundary_poles(A: npt.ArrayLike, dt: TimeStep = 0, tol: TolerancePolicy | None = None,
                   ref: float | None = None) -> np.ndarray:
    """Eigenvalues of ``A`` on the stability boundary (imaginary axis / unit circle).

    An eigenvalue ``p`` counts when its projection on the boundary (``j Im p``, or
    ``p / |p|``) is an eigenvalue by :func:`pole_at` (with the same ``ref``).

    Examples
    --------
    >>> import numpy as np
    >>> boundary_poles(np.array([[0.0, 2.0], [-2.0, 0.0]])).imag.round(12).tolist()
    [2.0, -2.0]
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if A.size == 0:
        return np.zeros(0, dtype=complex)
    out = []
    for p in np.linalg.eigvals(A):
        if _discrete(dt):
            b = p / abs(p) if abs(p) > 0 else None
        else:
            b = 1j * p.imag
        if b is not None and pole_at(A, b, tol, ref):
            out.append(b)
    return np.array(out, dtype=complex)


def _norm(A: npt.ArrayLike) -> float:
    A = np.atleast_2d(np.asarray(A, dtype=float))
    return float(np.linalg.norm(A, 2)) if A.size else 0.0


def peak_gain(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    C: npt.ArrayLike,
    D: npt.ArrayLike,
    dt: TimeStep = 0,
    tol: TolerancePolicy | None = None,
    ref: float | None = None,
) -> float:
    """A finite peak gain of ``C (sI - A)^{-1} B + D``: its size over frequency.

    The L-infinity norm (slycot ``ab13dd``) of the minimal realisation
    (:func:`minimal_part`),
    i.e. the H-infinity norm for a stable system. If the minimal realisation has poles
    on the stability boundary, where that norm is infinite, the peak is taken on a
    contour just outside: ``sup_w |G(sigma + jw)|`` with ``sigma = BOUNDARY_SHIFT * wc``
    (``wc`` = :func:`freq_scale` of the minimal realisation), or
    ``sup |G(rho e^{jw})|`` with ``rho = e^BOUNDARY_SHIFT`` in discrete time. This is
    the per-channel scale of the strong structure tests. Rank decisions (poles on the
    boundary, zero eigenvalues) are relative to ``ref``, default ``||A||`` of the given
    realisation.

    Examples
    --------
    >>> import numpy as np
    >>> one = np.ones((1, 1))
    >>> round(peak_gain(-one, one, one, 0 * one), 12)  # 1/(s+1)
    1.0
    >>> round(peak_gain(0 * one, one, one, 0 * one), 12)  # 1/s: peak on Re s = 0.1
    10.0
    """
    ref = _norm(A) if ref is None else float(ref)
    Am, Bm, Cm, Dm = minimal_part(A, B, C, D, tol)
    n = Am.shape[0]
    if n == 0:
        return float(np.linalg.norm(Dm, 2)) if Dm.size else 0.0
    disc = _discrete(dt)
    dts = dt if disc else 0
    if boundary_poles(Am, dt, tol, ref).size == 0:
        return hinfnorm(ct.ss(Am, Bm, Cm, Dm, dts))
    for t in (1.0, 2.0, 3.0):  # a pole on the shifted contour itself: shift further
        shift = BOUNDARY_SHIFT * t
        if disc:
            rho = float(np.exp(shift))
            As, Bs = Am / rho, Bm / rho
        else:
            As, Bs = Am - shift * freq_scale(Am, dt, ref) * np.eye(n), Bm
        if boundary_poles(As, dt, tol, ref).size == 0:
            return hinfnorm(ct.ss(As, Bs, Cm, Dm, dts))
    return float("inf")  # pragma: no cover - three shifted contours all hit a pole


def channel_gains(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    C: npt.ArrayLike,
    D: npt.ArrayLike,
    lams: npt.ArrayLike,
    dt: TimeStep = 0,
    tol: TolerancePolicy | None = None,
) -> tuple[np.ndarray, float, np.ndarray]:
    """Gains of one channel (a SISO entry or one column) at points and its peak gain.

    Returns ``(values, peak, poles)`` for the minimal realisation
    (:func:`minimal_part`): ``values[k] =
    ||G(lam_k)||_2`` (``inf`` where ``lam_k`` is a pole), ``peak`` from
    :func:`peak_gain` and ``poles[k]`` whether ``lam_k`` is a pole (:func:`pole_at`).
    ``lam = inf`` (continuous time) gives ``||D||``. Rank decisions are relative to
    ``||A||`` of the given realisation.

    Examples
    --------
    >>> import numpy as np
    >>> one = np.ones((1, 1))
    >>> vals, peak, poles = channel_gains(0 * one, one, one, 0 * one, [0.0, 1.0j])
    >>> vals.tolist(), peak, poles.tolist()
    ([inf, 1.0], 10.0, [True, False])
    """
    ref = _norm(A)
    Am, Bm, Cm, Dm = minimal_part(A, B, C, D, tol)
    lams = list(np.atleast_1d(lams))
    vals = np.zeros(len(lams))
    poles = np.zeros(len(lams), dtype=bool)
    for k, lam in enumerate(lams):
        if np.isinf(lam):
            if _discrete(dt):
                raise ValueError("an infinite frequency has no meaning in discrete time")
            vals[k] = float(np.linalg.norm(Dm, 2)) if Dm.size else 0.0
            continue
        if pole_at(Am, lam, tol, ref):
            poles[k] = True
            vals[k] = np.inf
            continue
        G = eval_ss(Am, Bm, Cm, Dm, complex(lam))
        vals[k] = float(np.linalg.norm(G, 2)) if G.size else 0.0
    return vals, peak_gain(Am, Bm, Cm, Dm, dt, tol, ref), poles


def glcf(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    C: npt.ArrayLike,
    D: npt.ArrayLike,
    poles: npt.ArrayLike | None = None,
    smarg: float | None = None,
    dt: TimeStep = None,
    sdeg: float | None = None,
) -> tuple[Realization, Realization, np.ndarray]:
    """Left coprime factorisation ``G = M^{-1} N`` with pole assignment.

    Output injection ``K`` (slycot ``sb01bd`` on the dual pair) places the
    eigenvalues of ``A + K C``: all of them at ``poles`` when given (cycled if
    fewer than the order), or otherwise only those with real part (modulus,
    discrete) above ``smarg`` (a pole at ``smarg`` is inside the margin, as in
    Varga's tools), which are moved to ``sdeg`` (default ``smarg - 1``, discrete
    ``smarg / 2``). ``N = (A + KC, B + KD, C, D)`` and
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
            bad = np.abs(ev) > smarg if discrete else ev.real > smarg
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
