"""Transfer matrices of realisations, and the one rule for which of their entries are zero.

A base module (numpy only; every layer may import it, it imports no ``tvcfdi`` module), so that
the FDI design layer (:func:`tvcfdi.fdi.fditspec` on a plain system) and the runtime layer (the
filter-file check of a structure matrix, :mod:`tvcfdi.runtime.structure`, which may import
neither :mod:`tvcfdi.lti` nor :mod:`tvcfdi.fdi`) judge a filter by the same definition:

entry ``(i, j)`` of ``H(s) = C (sI - A)^{-1} B + D`` is structurally nonzero when
``g_ij = max_k |H_ij(lam_k)|`` at the five complex points of :func:`sample_points` (on the
realisation's own frequency scale, off the imaginary axis and away from its eigenvalues)
exceeds ``fd_tol`` times the row's reference, by default its largest ``g_il``
(:func:`structure_rows`). A rational function that is not identically zero vanishes at finitely
many points, so a nonzero entry has a nonzero size; poles on the imaginary axis (an infinite
H-infinity norm) do not matter.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

__all__ = ["EPS", "STRUCTURE_TOL", "entry_sizes", "eval_ss", "freq_scale", "is_discrete",
           "sample_points", "structure_rows"]

#: Machine epsilon of float64.
EPS = float(np.finfo(float).eps)

#: The default weak-detection (structural zero) threshold ``fd_tol``: an entry below this
#: fraction of its row's reference is zero. :class:`tvcfdi.lti.TolerancePolicy` and the
#: filter-file check take their default from here.
STRUCTURE_TOL = 1e-4

#: Below this size a row's reference is round-off and the threshold is absolute.
_TINY_ROW = 1e3 * EPS


def is_discrete(dt: float | bool | None) -> bool:
    """Whether a python-control sampling time denotes discrete time.

    Examples
    --------
    >>> is_discrete(0), is_discrete(None), is_discrete(0.01), is_discrete(True)
    (False, False, True, True)
    """
    return not (dt is None or dt == 0 or dt is False)


def eval_ss(
    A: npt.ArrayLike, B: npt.ArrayLike, C: npt.ArrayLike, D: npt.ArrayLike, lam: complex
) -> np.ndarray:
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


def freq_scale(A: npt.ArrayLike, dt: float | bool | None = 0, ref: float | None = None) -> float:
    """Frequency scale of a state matrix: geometric mean of its nonzero ``|eig|``.

    Eigenvalues below ``sqrt(eps) ref`` count as zero (a computed zero eigenvalue is
    of the size of the rounding, ``eps^(1/k) ref`` for multiplicity ``k``, and must not
    drag the mean down); ``ref`` is the norm of the realisation ``A`` was reduced from
    (default ``||A||``). 1 when ``A`` has no nonzero eigenvalue, and 1 in discrete time
    (rad/sample).

    Examples
    --------
    >>> import numpy as np
    >>> round(freq_scale(np.diag([-1.0, -100.0])), 12), freq_scale(np.zeros((2, 2)))
    (10.0, 1.0)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if is_discrete(dt) or A.size == 0:
        return 1.0
    ev = np.abs(np.linalg.eigvals(A))
    ref = float(np.linalg.norm(A, 2)) if ref is None else float(ref)
    ev = ev[ev > np.sqrt(EPS) * max(ref, np.finfo(float).tiny)]
    return float(np.exp(np.mean(np.log(ev)))) if ev.size else 1.0


def sample_points(
    A: npt.ArrayLike, dt: float | bool | None = 0, ks: Iterable[int] = range(-2, 3)
) -> np.ndarray:
    """Fixed complex test points on the frequency scale of ``A``, away from its eigenvalues.

    Continuous time: ``(0.37 + 1j) wc 10^k``, ``wc = freq_scale(A)``; discrete time:
    ``0.5 e^{j(0.3 + 0.7k)}``. A point closer than ``0.1 |lam|`` to an eigenvalue is
    turned about the origin (by 0.3 rad steps) until it is not, so that no value is
    inflated by a nearby pole. None lies on the imaginary axis / unit circle, where
    poles on the stability boundary are.

    Examples
    --------
    >>> import numpy as np
    >>> pts = sample_points(np.array([[0.0]]))
    >>> pts.size, bool(np.all(pts.real > 0))
    (5, True)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    ev = np.linalg.eigvals(A) if A.size else np.zeros(0, dtype=complex)
    if is_discrete(dt):
        base = [0.5 * np.exp(1j * (0.3 + k * 0.7)) for k in ks]
    else:
        wc = freq_scale(A, dt)
        base = [(0.37 + 1.0j) * wc * 10.0**k for k in ks]
    out = []
    for lam in base:
        for t in range(12):
            cand = lam * np.exp(0.3j * t * (-1) ** t)
            if ev.size == 0 or np.min(np.abs(ev - cand)) >= 0.1 * abs(cand):
                break
        out.append(cand)
    return np.array(out)


def entry_sizes(A: npt.ArrayLike, B: npt.ArrayLike, C: npt.ArrayLike, D: npt.ArrayLike,
                dt: float | bool | None = 0) -> np.ndarray:
    """``g_ij = max_k |H_ij(lam_k)|`` over the points of :func:`sample_points`.

    Finite for poles on the imaginary axis too; nonzero for an entry that is not identically
    zero.

    Examples
    --------
    >>> import numpy as np
    >>> g = entry_sizes([[0.0]], [[1.0, 0.0]], [[1.0]], [[0.0, 0.0]])  # [1/s, 0]
    >>> bool(g[0, 0] > 0), float(g[0, 1])
    (True, 0.0)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    G = np.zeros(D.shape)
    for lam in sample_points(A, dt):
        G = np.maximum(G, np.abs(eval_ss(A, B, C, D, lam)))
    return G


def structure_rows(A: npt.ArrayLike, B: npt.ArrayLike, C: npt.ArrayLike, D: npt.ArrayLike,
                   dt: float | bool | None = 0, fd_tol: float = STRUCTURE_TOL,
                   ref: npt.ArrayLike | None = None) -> np.ndarray:
    """Weak structure of ``H(s) = C (sI - A)^{-1} B + D``: ``True`` where an entry is nonzero.

    Entry ``(i, j)`` counts when ``g_ij > fd_tol * ref_i`` (:func:`entry_sizes`), ``ref_i`` the
    row's largest ``g_il`` unless given (e.g. over more columns than are judged); a row whose
    reference is below ``1e3 eps`` is judged absolutely, ``g_ij > fd_tol``.

    Examples
    --------
    >>> structure_rows([[-1.0]], [[1.0, 1e-9]], [[1.0]], [[0.0, 0.0]]).tolist()
    [[True, False]]
    """
    G = entry_sizes(A, B, C, D, dt)
    r = G.max(axis=1) if ref is None and G.size else np.zeros(G.shape[0])
    if ref is not None:
        r = np.asarray(ref, dtype=float).reshape(G.shape[0])
    r = np.where(r > _TINY_ROW, r, 1.0)
    return np.asarray(G > fd_tol * r[:, None])
