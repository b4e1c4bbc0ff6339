"""Least-order left nullspace vectors with prescribed poles.

Given the system pencil ``S(s) = M0 - s N0`` with ``M0 = [[A, B], [C, D]]``
and ``N0 = [[E, 0], [0, 0]]``, every proper row vector of McMillan degree at
most ``eta`` whose poles are the roots of a fixed polynomial ``d(s)`` of degree
``eta`` can be written ``w(s) = c (sI - L)^{-1} beta + delta`` with ``(L, c)``
a fixed observable pair whose characteristic polynomial is ``d``. Using
``s (sI - L)^{-1} = I + L (sI - L)^{-1}`` the identity ``w(s) S(s) = 0`` is
equivalent to the *constant* linear equations::

    beta M0 - L beta N0 = 0,   delta M0 - c beta N0 = 0,   delta N0 = 0.

Their solution space is computed with one SVD (rank by the tolerance policy).
It contains exactly the rows ``sum_i a_i(s) p_i(s) / d(s)`` where ``p_i`` are
the minimal polynomial basis rows (degrees = left minimal indices ``eta_i``)
and ``deg a_i <= eta - eta_i``. This is the effect of a (type 1) minimum
dynamic cover: a combination of basis vectors of degrees ``<= eta`` realised
with only ``eta`` states, and its poles are assigned at the same time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .tolerance import TolerancePolicy


def observable_pair(poles) -> tuple[np.ndarray, np.ndarray]:
    """Real observable pair ``(L, c)`` with ``eig(L) = poles``.

    A cascade of first-order blocks (real poles) and 2x2 rotation blocks
    (complex pairs, which must appear with their conjugates) coupled in a
    chain; ``c`` reads the end of the chain, so the pair is observable and
    the links introduce no zeros.

    Examples
    --------
    >>> L, c = observable_pair([-1.0, -2.0])
    >>> sorted(np.linalg.eigvals(L).real.round(12).tolist())
    [-2.0, -1.0]
    """
    pl = list(np.atleast_1d(np.asarray(poles, dtype=complex))) if len(poles) else []
    blocks: list[np.ndarray] = []
    used = [False] * len(pl)
    for i, p in enumerate(pl):
        if used[i]:
            continue
        used[i] = True
        if abs(p.imag) <= 1e-12 * max(1.0, abs(p)):
            blocks.append(np.array([[p.real]]))
            continue
        j = next(
            (
                k
                for k in range(i + 1, len(pl))
                if not used[k] and abs(pl[k] - np.conj(p)) <= 1e-9 * max(1.0, abs(p))
            ),
            None,
        )
        if j is None:
            raise ValueError(f"complex pole {p} given without its conjugate")
        used[j] = True
        a, b = p.real, abs(p.imag)
        blocks.append(np.array([[a, b], [-b, a]]))
    eta = sum(b.shape[0] for b in blocks)
    L = np.zeros((eta, eta))
    pos = 0
    prev_out = None
    for blk in blocks:
        k = blk.shape[0]
        L[pos : pos + k, pos : pos + k] = blk
        if prev_out is not None:
            L[pos, prev_out] = 1.0
        prev_out = pos + k - 1
        pos += k
    c = np.zeros((1, eta))
    if eta:
        c[0, prev_out] = 1.0
    return L, c


@dataclass
class PoleNullspace:
    """Solution space of the pole-constrained nullspace equations.

    Each solution ``i`` is ``w_i(s) = c (sI - L)^{-1} betas[i] + deltas[i]``.

    Examples
    --------
    >>> import numpy as np
    >>> sol = pole_nullspace(np.zeros((2, 1)), np.zeros((2, 1)), [])  # everything annihilates
    >>> sol.dim
    2
    """

    L: np.ndarray
    c: np.ndarray
    betas: np.ndarray  # (q, eta, n+p)
    deltas: np.ndarray  # (q, n+p)
    #: pole-free numerators (polynomial route): ``w_i(s) = n_i(s) / d'(s/scale)``
    #: with ``n_i(s) = sum_k coefs[i, k] (s/scale)^k`` and ``d'`` monic with roots
    #: ``poles/scale``; ``None`` for solutions computed with ``extra`` constraints.
    coefs: np.ndarray | None = None
    scale: float = 1.0

    @property
    def dim(self) -> int:
        """Number of independent solutions (over the constants)."""
        return self.deltas.shape[0]

    def numerators(self, lam) -> np.ndarray:
        """``n_i(lam)`` for every solution (q x r); pole-independent."""
        if self.coefs is None:
            raise ValueError("no polynomial numerators stored")
        z = complex(lam) / self.scale
        pw = z ** np.arange(self.coefs.shape[1])
        return np.einsum("k,qkr->qr", pw, self.coefs)


@dataclass
class PolyNullspace:
    """Polynomial left annihilators of ``M0 - s N0`` of degree at most ``eta``.

    Solution ``i`` is ``n_i(s) = sum_k coefs[i, k] (s/scale)^k`` (``scale`` a
    fixed frequency scale, e.g. the plant's). The space does not depend on any
    filter poles: every proper annihilator with denominator ``d`` of degree
    ``eta`` is ``n(s)/d(s)`` for exactly one ``n`` in it.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.diag([-1.0, -2.0]); B = np.ones((2, 1)); C = np.eye(2); D = np.zeros((2, 1))
    >>> M0 = np.block([[A, B], [C, D]]); N0 = np.block([[np.eye(2), np.zeros((2, 1))],
    ...                                               [np.zeros((2, 3))]])
    >>> poly_nullspace(M0, N0, 1).dim
    1
    """

    coefs: np.ndarray  # (q, eta+1, r)
    scale: float = 1.0

    @property
    def dim(self) -> int:
        """Number of independent solutions."""
        return self.coefs.shape[0]

    @property
    def eta(self) -> int:
        """Degree bound."""
        return self.coefs.shape[1] - 1

    def realize(self, poles) -> PoleNullspace:
        """The same space as proper rows ``n_i(s)/d(s)`` realised on ``observable_pair(poles)``.

        An exact linear change of coordinates (no rank decision): with ``s' = s/scale``,
        ``L' = L/scale`` and ``d'(s') = det(s'I - L')``, ``w_i = n_i/d' =
        c (s'I - L')^{-1} beta' + delta'`` with ``delta' = n_{i,eta}`` and
        ``beta'`` from ``adj(s'I - L') = sum_k s'^k B_k`` (``B_{eta-1} = I``,
        ``B_{k-1} = L' B_k + a_k I``); then ``beta = scale * beta'``.
        """
        L, c = observable_pair(poles)
        eta = L.shape[0]
        if eta != self.eta:
            raise ValueError(f"{len(poles)} poles given for degree {self.eta}")
        q, _, r = self.coefs.shape
        if eta == 0:
            return PoleNullspace(L=L, c=c, betas=np.zeros((q, 0, r)),
                                 deltas=self.coefs[:, 0, :].copy(), coefs=self.coefs,
                                 scale=self.scale)
        Ls = L / self.scale
        a = np.real(np.poly(Ls))[::-1]  # a[k] = coefficient of s'^k, a[eta] = 1
        B = [None] * eta
        B[eta - 1] = np.eye(eta)
        for k in range(eta - 1, 0, -1):
            B[k - 1] = Ls @ B[k] + a[k] * np.eye(eta)
        T = np.vstack([c @ B[k] for k in range(eta)])  # m_k = (c B_k) beta'
        deltas = self.coefs[:, eta, :]
        m = self.coefs[:, :eta, :] - a[None, :eta, None] * deltas[:, None, :]
        betas = np.einsum("ek,qkr->qer", np.linalg.inv(T), m) * self.scale
        return PoleNullspace(L=L, c=c, betas=betas, deltas=deltas.copy(), coefs=self.coefs,
                             scale=self.scale)


def poly_constraint(b: np.ndarray, lam, eta: int, scale: float = 1.0) -> np.ndarray:
    """Rows on ``vec(coefs)`` (length ``(eta+1) r``) expressing ``n(lam) b = 0``.

    Real and imaginary parts (one row if the constraint is real).

    Examples
    --------
    >>> poly_constraint(np.array([1.0, 2.0]), 0.0, 1).tolist()
    [[1.0, 2.0, 0.0, 0.0]]
    """
    b = np.asarray(b).ravel()
    z = complex(lam) / scale
    row = np.concatenate([z**k * b.astype(complex) for k in range(eta + 1)])
    if not np.any(row.imag):
        return row.real.reshape(1, -1)
    return np.vstack([row.real, row.imag])


def poly_nullspace(M0, N0, eta: int, tol: TolerancePolicy | None = None,
                   extra: np.ndarray | None = None, scale: float = 1.0) -> PolyNullspace:
    """All polynomial rows ``n(s)`` of degree ``<= eta`` with ``n(s)(M0 - s N0) = 0``.

    In the scaled variable ``s' = s/scale`` the coefficients ``n_0..n_eta`` solve
    ``n_k M0 - n_{k-1} (scale N0) = 0`` (``k = 0..eta+1``), one SVD whose rank
    decision uses the norm of ``[M0, scale N0]``: nothing here depends on filter
    poles. ``extra`` rows (e.g. :func:`poly_constraint`) are scaled to that norm.

    Examples
    --------
    >>> import numpy as np
    >>> poly_nullspace(np.zeros((2, 1)), np.zeros((2, 1)), 0).dim
    2
    """
    tol = tol or TolerancePolicy()
    M0 = np.atleast_2d(np.asarray(M0, dtype=float))
    N0 = np.atleast_2d(np.asarray(N0, dtype=float)) * float(scale)
    r, k = M0.shape
    nx = (eta + 1) * r
    K = np.zeros(((eta + 2) * k, nx))
    for j in range(eta + 1):  # coefficient n_j appears in equations j (M0) and j+1 (-N0)
        K[j * k : (j + 1) * k, j * r : (j + 1) * r] = M0.T
        K[(j + 1) * k : (j + 2) * k, j * r : (j + 1) * r] = -N0.T
    ref = np.linalg.norm(np.hstack([M0, N0]), 2) if M0.size else 0.0
    X = _null_rows(K, ref, extra, tol)
    return PolyNullspace(coefs=X.reshape(X.shape[0], eta + 1, r), scale=float(scale))


def constraint_is_active(space: PolyNullspace, M0, N0, extra: np.ndarray,
                         tol: TolerancePolicy | None = None) -> bool:
    """Whether the ``extra`` rows lower the dimension of ``space`` (the degree-``eta`` space
    of :func:`poly_nullspace` for ``M0 - s N0``), without a new SVD of the stacked system.

    ``poly_nullspace(M0, N0, eta, tol, extra=extra).dim < space.dim`` asks whether the rows,
    scaled as there (unit rows times ``max(ref, 1)``, ``ref = ||[M0, scale N0]||``), have a
    component in the null space of the pencil equations above the same threshold
    (``tol.threshold(ref, size)`` of the stacked system); here that component is measured
    directly, as the largest singular value of the scaled rows on an orthonormal basis of
    the space: one small product instead of an SVD of a matrix ``(eta + 2)`` pencils high.

    Examples
    --------
    >>> import numpy as np
    >>> sp = poly_nullspace(np.zeros((2, 1)), np.zeros((2, 1)), 0)  # every constant row
    >>> constraint_is_active(sp, np.zeros((2, 1)), np.zeros((2, 1)), np.array([[1.0, 0.0]]))
    True
    """
    tol = tol or TolerancePolicy()
    q, e1, r = space.coefs.shape
    ex = np.atleast_2d(np.asarray(extra, dtype=float))
    nrm = np.linalg.norm(ex, axis=1)
    keep = nrm > 0
    if q == 0 or not keep.any():
        return False
    M0 = np.atleast_2d(np.asarray(M0, dtype=float))
    N0 = np.atleast_2d(np.asarray(N0, dtype=float)) * float(space.scale)
    ref = np.linalg.norm(np.hstack([M0, N0]), 2) if M0.size else 0.0
    ex = ex[keep] / nrm[keep, None] * max(ref, 1.0)
    basis = np.linalg.qr(space.coefs.reshape(q, e1 * r).T)[0]  # orthonormal, (e1 r) x q
    k = M0.shape[1]
    size = max((e1 + 1) * k + ex.shape[0], e1 * r)
    return bool(np.linalg.norm(ex @ basis, 2) > tol.threshold(ref, size))


def _null_rows(K, ref: float, extra, tol: TolerancePolicy) -> np.ndarray:
    """Orthonormal rows spanning ``{x : K x = 0, extra x = 0}`` (one SVD, one rank decision).

    ``extra`` rows are scaled to ``max(ref, 1)`` so that one threshold (reference
    ``ref``, the norm of the pencil equations) covers all rows. Without ``extra`` the
    null vectors are polished by :func:`_refine_null`; with it only the dimension is
    used by the callers.
    """
    if extra is not None and len(extra):
        ex = np.atleast_2d(np.asarray(extra, dtype=float))
        nrm = np.linalg.norm(ex, axis=1)
        keep = nrm > 0
        K = np.vstack([K, ex[keep] / nrm[keep, None] * max(ref, 1.0)])
    if K.shape[0] == 0 or K.shape[1] == 0:
        return np.eye(K.shape[1])
    u, sv, vt = np.linalg.svd(K, full_matrices=True)
    rank = int(np.sum(sv > tol.threshold(ref, max(K.shape))))
    if extra is None or not len(extra):
        return _refine_null(K, u, sv, vt, rank)
    return vt[rank:]


def _refine_null(K, u, sv, vt, rank, steps: int = 2) -> np.ndarray:
    """Null vectors ``vt[rank:]`` of ``K`` polished by iterative refinement.

    ``X <- X - K^+ (K X)`` with the residual ``K X`` accumulated in extended precision
    (``np.longdouble``) and ``K^+`` from the SVD already computed (its rank-``rank``
    part). The SVD null vectors are accurate to ``eps ||K|| / sigma_rank`` *normwise*,
    so entries that are exactly zero (a signal the filter must not use) come out at
    that level; after refinement they are at the rounding level of the data. The rank
    decision is unchanged (same space, same dimension).
    """
    X = vt[rank:].T.copy()
    if X.shape[1] == 0 or rank == 0:
        return X.T
    return refine_toward_null(K, X, u[:, :rank], sv[:rank], vt[:rank], steps).T


def refine_toward_null(K, X, U1, s1, V1, steps: int = 2) -> np.ndarray:
    """Iterative refinement ``X <- X - K^+ (K X)`` of approximate solutions of ``K X = 0``.

    ``K^+ = V1^T diag(1/s1) U1^T`` from a truncated SVD already computed (the rank part);
    the residual ``K X`` is accumulated in extended precision (``np.longdouble``), so each
    step removes the component of ``X`` in the row space of ``K`` down to the rounding level
    of the data. ``X`` is a vector or a matrix of columns. Shared by the null vectors of
    :func:`_null_rows` and the least-squares polish of the synthesis.

    Examples
    --------
    >>> import numpy as np
    >>> K = np.array([[1.0, 1.0]])
    >>> u, sv, vt = np.linalg.svd(K, full_matrices=False)
    >>> refine_toward_null(K, np.array([1.0, -0.9]), u, sv, vt).round(12).tolist()
    [0.95, -0.95]
    """
    Kl = K.astype(np.longdouble)
    X = np.array(X, dtype=float, copy=True)
    for _ in range(steps):
        res = np.asarray(Kl @ X.astype(np.longdouble), dtype=float)
        corr = (U1.T @ res) / (s1[:, None] if X.ndim == 2 else s1)
        X = X - V1.T @ corr
    return X


def pole_nullspace(M0, N0, poles, tol: TolerancePolicy | None = None,
                   scale: float = 1.0) -> PoleNullspace:
    """All proper left annihilators of ``M0 - s N0`` with denominator ``prod(s - poles)``.

    Parameters
    ----------
    M0, N0 : ndarray
        Pencil matrices (rows = equations the row vector multiplies).
    poles : sequence
        The ``eta`` prescribed poles (``eta = 0`` gives constant vectors).
    tol : TolerancePolicy, optional
        Rank policy; reference is the norm of the assembled linear system.
    scale : float
        Frequency scale of the pole-free route (below).

    The space is computed pole-free, as the polynomial solutions of degree
    ``<= eta`` (:func:`poly_nullspace`, rank decision independent of ``poles``)
    mapped exactly to ``n(s)/d(s)`` (:meth:`PolyNullspace.realize`); so its
    dimension does not depend on the poles. Constraints are imposed on the
    polynomial space (:func:`poly_nullspace` ``extra``, :func:`constraint_is_active`).

    Returns
    -------
    PoleNullspace

    Examples
    --------
    >>> import numpy as np
    >>> # pencil of G = [1/(s+1); 1/(s+2)]  ->  one solution of degree 1
    >>> A = np.diag([-1.0, -2.0]); B = np.ones((2, 1)); C = np.eye(2); D = np.zeros((2, 1))
    >>> M0 = np.block([[A, B], [C, D]]); N0 = np.block([[np.eye(2), np.zeros((2, 1))],
    ...                                               [np.zeros((2, 3))]])
    >>> pole_nullspace(M0, N0, [-3.0]).dim
    1
    """
    tol = tol or TolerancePolicy()
    pl = list(poles) if len(poles) else []
    return poly_nullspace(M0, N0, len(pl), tol, scale=scale).realize(pl)
