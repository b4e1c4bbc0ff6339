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

import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla

from .tolerance import TolerancePolicy

#: Prescribed (or reference) poles: a sequence of real or complex values, complex ones
#: with their conjugates.
Poles: TypeAlias = "Sequence[complex] | np.ndarray"
#: ``(M0, N0, degrees, discrete)`` of a system pencil (:attr:`StateNullspace.pencil`).
PencilData: TypeAlias = tuple[np.ndarray, np.ndarray, list[int], bool]


def observable_pair(poles: Poles) -> tuple[np.ndarray, np.ndarray]:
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
    #: the pole-free space these rows realise (:class:`StateNullspace`; the rows of
    #: :meth:`PolyNullspace.realize` keep ``coefs`` instead); its numerators are this
    #: solution's
    source: StateNullspace | None = None

    @property
    def dim(self) -> int:
        """Number of independent solutions (over the constants)."""
        return self.deltas.shape[0]

    def numerators(self, lam: complex) -> np.ndarray:
        """``n_i(lam)`` for every solution (q x r); pole-independent."""
        if self.source is not None:
            return self.source.numerators(lam)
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

    def realize(self, poles: Poles) -> PoleNullspace:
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
        B = [np.eye(eta)] * eta  # B[eta - 1] = I; the others are set below
        for k in range(eta - 1, 0, -1):
            B[k - 1] = Ls @ B[k] + a[k] * np.eye(eta)
        T = np.vstack([c @ B[k] for k in range(eta)])  # m_k = (c B_k) beta'
        deltas = self.coefs[:, eta, :]
        m = self.coefs[:, :eta, :] - a[None, :eta, None] * deltas[:, None, :]
        betas = np.einsum("ek,qkr->qer", np.linalg.inv(T), m) * self.scale
        return PoleNullspace(L=L, c=c, betas=betas, deltas=deltas.copy(), coefs=self.coefs,
                             scale=self.scale)


def poly_constraint(b: npt.ArrayLike, lam: complex, eta: int, scale: float = 1.0) -> np.ndarray:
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


def poly_nullspace(M0: npt.ArrayLike, N0: npt.ArrayLike, eta: int,
                   tol: TolerancePolicy | None = None, extra: np.ndarray | None = None,
                   scale: float = 1.0) -> PolyNullspace:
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
    ref = float(np.linalg.norm(np.hstack([M0, N0]), 2)) if M0.size else 0.0
    X = _null_rows(K, ref, extra, tol)
    return PolyNullspace(coefs=X.reshape(X.shape[0], eta + 1, r), scale=float(scale))


def constraint_is_active(space: PolyNullspace, M0: npt.ArrayLike, N0: npt.ArrayLike,
                         extra: npt.ArrayLike,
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
    ref = float(np.linalg.norm(np.hstack([M0, N0]), 2)) if M0.size else 0.0
    ex = ex[keep] / nrm[keep, None] * max(ref, 1.0)
    basis = np.linalg.qr(space.coefs.reshape(q, e1 * r).T)[0]  # orthonormal, (e1 r) x q
    k = M0.shape[1]
    size = max((e1 + 1) * k + ex.shape[0], e1 * r)
    return bool(np.linalg.norm(ex @ basis, 2) > tol.threshold(ref, size))


def _null_rows(K: np.ndarray, ref: float, extra: np.ndarray | None,
               tol: TolerancePolicy) -> np.ndarray:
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


def _refine_null(K: np.ndarray, u: np.ndarray, sv: np.ndarray, vt: np.ndarray, rank: int,
                 steps: int = 2) -> np.ndarray:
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


def refine_toward_null(K: np.ndarray, X: np.ndarray, U1: np.ndarray, s1: np.ndarray,
                       V1: np.ndarray, steps: int = 2) -> np.ndarray:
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


def pole_nullspace(M0: npt.ArrayLike, N0: npt.ArrayLike, poles: Poles,
                   tol: TolerancePolicy | None = None,
                   scale: float = 1.0) -> PoleNullspace:
    """All proper left annihilators of ``M0 - s N0`` with denominator ``prod(s - poles)``.

    Parameters
    ----------
    M0, N0 : array_like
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


# ---------------------------------------------------------------------------------------------
# State-space route (issue 10): the degree-eta solution space from a reduced linear system
# ---------------------------------------------------------------------------------------------


class SylvesterSolver:
    """Batched solutions of ``A X - X Ap = Y`` (Bartels-Stewart on complex Schur forms).

    Both Schur forms are computed once (``O(na^3 + np^3)``); each right-hand side then costs
    ``O(na np (na + np))``, and a batch of ``m`` right-hand sides is solved with one
    triangular solve of ``m`` columns per row of ``A`` (Golub, Nash and Van Loan's row
    recursion). ``sep`` is the smallest distance between the eigenvalues of ``A`` and ``Ap``
    (the equation is singular when it is zero).

    Examples
    --------
    >>> import numpy as np
    >>> S = SylvesterSolver(np.array([[-1.0]]), np.array([[2.0]]))
    >>> S.solve(np.ones((1, 1, 1))).round(12).tolist()  # -1 x - 2 x = 1
    [[[-0.333333333333]]]
    """

    def __init__(self, A: npt.ArrayLike, Ap: npt.ArrayLike) -> None:
        A = np.atleast_2d(np.asarray(A, dtype=float)) if np.size(A) else np.zeros((0, 0))
        Ap = np.atleast_2d(np.asarray(Ap, dtype=float)) if np.size(Ap) else np.zeros((0, 0))
        self.na, self.np_ = A.shape[0], Ap.shape[0]
        if self.na:
            self.T1, self.U = sla.schur(A.astype(complex), output="complex")
        else:
            self.T1, self.U = np.zeros((0, 0), complex), np.zeros((0, 0), complex)
        if self.np_:
            self.T2, self.V = sla.schur(Ap.astype(complex), output="complex")
        else:
            self.T2, self.V = np.zeros((0, 0), complex), np.zeros((0, 0), complex)
        d1, d2 = np.diag(self.T1), np.diag(self.T2)
        self.sep = float(np.abs(d1[:, None] - d2[None, :]).min()) if d1.size and d2.size \
            else np.inf

    def solve(self, Y: npt.ArrayLike) -> np.ndarray:
        """``X`` with ``A X_k - X_k Ap = Y_k`` for each ``Y_k`` of the batch ``Y`` (m, na, np)."""
        Y = np.asarray(Y, dtype=float)
        m = Y.shape[0]
        if self.na == 0 or self.np_ == 0:
            return np.zeros((m, self.na, self.np_))
        Yt = np.ascontiguousarray(np.transpose(self.U.conj().T @ Y @ self.V, (1, 0, 2)))
        X = np.zeros_like(Yt)  # (na, m, np): row i of every solution, contiguous
        eye = np.eye(self.np_)
        for i in range(self.na - 1, -1, -1):
            rhs = Yt[i]
            if i + 1 < self.na:  # one matrix-vector product over the rows already solved
                rhs = rhs - (self.T1[i, i + 1:] @ X[i + 1:].reshape(self.na - i - 1, -1)
                             ).reshape(m, self.np_)
            # X_i (t_ii I - T2) = rhs  <=>  (t_ii I - T2)^T X_i^T = rhs^T (lower triangular)
            X[i] = sla.solve_triangular((self.T1[i, i] * eye - self.T2).T, rhs.T,
                                        lower=True).T
        return (self.U @ np.transpose(X, (1, 0, 2)) @ self.V.conj().T).real


def system_pencil_states(M0: npt.ArrayLike, N0: npt.ArrayLike) -> int | None:
    """``nc`` if ``N0 = [[I_nc, 0], [0, 0]]`` (a system pencil with ``E = I``), else ``None``.

    Examples
    --------
    >>> import numpy as np
    >>> N0 = np.zeros((3, 2)); N0[0, 0] = 1.0
    >>> system_pencil_states(np.ones((3, 2)), N0)
    1
    """
    N0 = np.atleast_2d(np.asarray(N0, dtype=float))
    r, k = N0.shape
    nc = int(round(np.trace(N0[: min(r, k), : min(r, k)]))) if N0.size else 0
    if nc < 0 or nc > min(r, k):
        return None
    E = np.zeros_like(N0)
    E[:nc, :nc] = np.eye(nc)
    return nc if np.array_equal(N0, E) else None


@dataclass
class AnnihilatorEquations:
    """The conditions ``w(s) (M0 - s N0) = 0`` on rows ``w = C (sI - A)^{-1} B + D`` with fixed
    ``(A, C)``, reduced to the unknowns ``z = [vec(B_o), vec(D_o)]``.

    For a system pencil ``M0 = [[Ap, Bp], [Cp, Dp]]``, ``N0 = [[I, 0], [0, 0]]`` (``nc``
    state rows and columns) split ``B = [B_x, B_o]``, ``D = [D_x, D_o]`` along the rows of the
    pencil. The constant equations ``B M0 - A B N0 = 0``, ``D N0 = 0``, ``D M0 - C B N0 = 0``
    (module docstring) read ``A B_x - B_x Ap = B_o Cp`` (a Sylvester equation: ``B_x`` is a
    linear function of ``B_o`` when ``A`` and ``Ap`` have no common eigenvalue), ``D_x = 0``
    and the small system ``K z = 0``::

        B_x Bp + B_o Dp = 0,   D_o Cp - C B_x = 0,   D_o Dp = 0.

    ``K`` has ``nf k_in + q (nc + k_in)`` rows and ``(nf + q) r_o`` columns (``nf`` the order
    of ``A``, ``q`` its outputs, ``k_in`` the input columns and ``r_o`` the output rows of the
    pencil): for a plant of order ``n`` it is ``O(eta)`` pencils wide instead of the
    ``(eta + 1) (n + r_o)`` of the block-Toeplitz system, and is built with one Sylvester
    solver (``O(n^3)`` Schur forms, then ``O(eta^2 r_o n^2)``). ``X[m]`` is ``B_x`` for the
    ``m``-th unit ``B_o`` unknown.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.diag([-1.0, -2.0]); B = np.ones((2, 1)); C = np.eye(2); D = np.zeros((2, 1))
    >>> M0 = np.block([[A, B], [C, D]])
    >>> eq = annihilator_equations(np.array([[-3.0]]), np.ones((1, 1)), M0, 2)
    >>> eq.K.shape  # 1 + 1*(2 + 1) equations on (1 + 1) * 2 unknowns
    (4, 4)
    """

    K: np.ndarray
    X: np.ndarray  # (nf * r_o, nf, nc)
    nf: int
    q: int
    nc: int
    ro: int
    sep: float

    def rows(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(B, D)`` (pencil rows) of the unknowns ``z`` (a vector)."""
        nb = self.nf * self.ro
        Bo = z[:nb].reshape(self.nf, self.ro)
        Bx = np.tensordot(z[:nb], self.X, axes=1) if nb else np.zeros((self.nf, self.nc))
        Do = z[nb:].reshape(self.q, self.ro)
        return (np.hstack([Bx, Bo]),
                np.hstack([np.zeros((self.q, self.nc)), Do]))


def annihilator_equations(
    A: npt.ArrayLike, C: npt.ArrayLike, M0: npt.ArrayLike, nc: int
) -> AnnihilatorEquations:
    """Reduced equations of the left annihilators realised on ``(A, C)`` (see
    :class:`AnnihilatorEquations`).

    Examples
    --------
    >>> import numpy as np
    >>> M0 = np.block([[np.array([[-1.0]]), np.ones((1, 1))], [np.ones((2, 1)), np.zeros((2, 1))]])
    >>> annihilator_equations(np.zeros((0, 0)), np.zeros((1, 0)), M0, 1).K.shape
    (2, 2)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float)) if np.size(A) else np.zeros((0, 0))
    M0 = np.atleast_2d(np.asarray(M0, dtype=float))
    nf = A.shape[0]
    C = np.asarray(C, dtype=float)
    C = C.reshape(-1, nf) if nf else np.zeros((C.shape[0] if C.ndim == 2 else 1, 0))
    q = C.shape[0]
    Ap, Bp = M0[:nc, :nc], M0[:nc, nc:]
    Cp, Dp = M0[nc:, :nc], M0[nc:, nc:]
    ro, kin = Cp.shape[0], Bp.shape[1]
    solver = SylvesterSolver(A, Ap)
    nb = nf * ro
    # unit B_o = E_ij: right-hand side E_ij Cp (row i = Cp[j])
    Y = np.einsum("ia,jb->ijab", np.eye(nf), Cp).reshape(nb, nf, nc)
    X = solver.solve(Y)
    E = np.einsum("ia,jb->ijab", np.eye(nf), Dp).reshape(nb, nf, kin)  # B_o Dp
    col_b = [(np.einsum("mij,jk->mik", X, Bp) + E).reshape(nb, nf * kin),
             -np.einsum("li,mij->mlj", C, X).reshape(nb, q * nc),
             np.zeros((nb, q * kin))]
    # unit D_o = E_lj: D_o Cp (row l = Cp[j]) and D_o Dp
    col_d = [np.zeros((q * ro, nf * kin)),
             np.einsum("la,jb->ljab", np.eye(q), Cp).reshape(q * ro, q * nc),
             np.einsum("la,jb->ljab", np.eye(q), Dp).reshape(q * ro, q * kin)]
    K = np.hstack([np.vstack([col_b[i], col_d[i]]) for i in range(3)]).T
    return AnnihilatorEquations(K=K, X=X, nf=nf, q=q, nc=nc, ro=ro, sep=solver.sep)


def basis_poles(
    eta: int, A: npt.ArrayLike, scale: float = 1.0, discrete: bool = False
) -> list[complex]:
    """Reference poles of the coordinates of :class:`StateNullspace` (not filter poles).

    A left annihilator of a plant of order ``n`` has a numerator whose output part behaves like
    the plant's own characteristic polynomial: it is small between the plant's modes and large
    far from them, so its value at a plant-scaled point is a sum of much larger terms in any
    basis that does not know the modes (monomials ``(s/wc)^k``: errors ``eps (|s|/wc)^eta``
    relative). The reference denominator is therefore built from the plant's modes: ``eta``
    eigenvalues ``lam`` of ``A`` (evenly spread over the list sorted by modulus, conjugate pairs
    kept together), each moved to ``lam - |lam| / 2`` (continuous time; ``lam / 2`` in discrete
    time), i.e. half its modulus away, so that ``n / d`` is of moderate size everywhere and the
    Sylvester equations of :func:`annihilator_equations` stay well separated (distance at
    least ``|lam| / 2``). Missing poles (more poles than modes) are spread geometrically over
    the plant's frequency range. The space does not depend on this choice (only its basis).

    Examples
    --------
    >>> basis_poles(2, -np.diag([1.0, 4.0]))
    [-1.5, -6.0]
    """
    if eta == 0:
        return []
    A = np.atleast_2d(np.asarray(A, dtype=float)) if np.size(A) else np.zeros((0, 0))
    ev = np.linalg.eigvals(A) if A.size else np.zeros(0, dtype=complex)
    big = float(np.abs(ev).max()) if ev.size else 1.0
    tiny = 1e-8 * max(big, 1e-300)
    # modes: a real eigenvalue or one of each conjugate pair (Im > 0)
    modes = sorted([e for e in ev if e.imag > tiny or (abs(e.imag) <= tiny)],
                   key=lambda e: abs(e))
    modes = [complex(e.real, 0.0) if abs(e.imag) <= tiny else complex(e) for e in modes]

    def moved(e: complex) -> complex:
        if discrete:
            return e / 2
        r = abs(e)
        if r <= tiny:
            return complex(-float(scale), 0.0)
        return e - r / 2

    out: list[complex] = []
    if modes:
        idx = np.unique(np.round(np.linspace(0, len(modes) - 1, len(modes))).astype(int))
        order = list(idx)
        # spread: take every k-th mode first, then fill
        step = max(1, len(modes) // max(eta, 1))
        order = list(range(0, len(modes), step)) + [k for k in range(len(modes))
                                                   if k % step]
        for k in order:
            need = eta - len(out)
            if need <= 0:
                break
            p = moved(modes[k])
            if abs(p.imag) > 0:
                if need >= 2:
                    out += [p, p.conjugate()]
                else:
                    out.append(complex(-abs(p), 0.0) if not discrete else complex(abs(p), 0.0))
            else:
                out.append(p)
    if len(out) < eta:
        mags = np.abs(ev)[np.abs(ev) > tiny]
        lo = float(mags.min()) if mags.size else float(scale)
        hi = float(mags.max()) if mags.size else float(scale)
        extra = eta - len(out)
        if discrete:
            fill = list(np.linspace(-0.8, 0.8, extra)) if extra > 1 else [0.3]
        else:
            fill = list(-np.geomspace(lo / 2, hi * 2, extra)) if extra > 1 else [-float(scale)]
        out += [complex(f, 0.0) for f in fill]
    # distinct poles (repeated plant modes give repeated candidates): scale a duplicate (with
    # its conjugate) by 1.07 until it is 2 % of its modulus from the others and the plant
    res: list[complex] = []
    k = 0
    while k < len(out):
        p = out[k]
        pair = abs(p.imag) > 0 and k + 1 < len(out) and out[k + 1] == p.conjugate()
        for _ in range(200):
            near = [q for q in res if abs(q - p) < 0.02 * max(abs(p), 1e-3)]
            close = ev.size and np.abs(ev - p).min() < 0.02 * max(abs(p), 1e-3)
            if not near and not close:
                break
            p = p * 1.07
        res += [p, p.conjugate()] if pair else [p]
        k += 2 if pair else 1
    return [p.real if p.imag == 0 else p for p in res]


@dataclass
class StateNullspace:
    """The degree-``eta`` left annihilators of a system pencil, in state-space coordinates.

    Solution ``i`` is ``w_i(s) = c (sI - L)^{-1} betas[i] + deltas[i]`` on the fixed
    observable chain ``(L, c) = observable_pair(poles)`` of distinct reference poles
    (:func:`basis_poles`). Its pole-free numerator is ``n_i(s) = w_i(s) d(s)``,
    ``d(s) = prod_k (s - p_k) / scale`` (:meth:`numerators`); :meth:`realize` gives the same
    numerators over any other denominator by output injection. ``coords`` are orthonormal
    rows spanning the space in the scaled unknowns of the reduced equations (``z = coords /
    colscale``), on which constraints are measured (:meth:`constraint_is_active`).

    Examples
    --------
    >>> import numpy as np
    >>> A = np.diag([-1.0, -2.0]); B = np.ones((2, 1)); C = np.eye(2); D = np.zeros((2, 1))
    >>> M0 = np.block([[A, B], [C, D]]); N0 = np.zeros((4, 3)); N0[:2, :2] = np.eye(2)
    >>> state_nullspace(M0, N0, 1).dim
    1
    """

    L: np.ndarray
    c: np.ndarray
    betas: np.ndarray  # (q, eta, r)
    deltas: np.ndarray  # (q, r)
    poles: list[complex]
    scale: float
    eqs: AnnihilatorEquations | None  # None: a single given row (:meth:`single_row`)
    coords: np.ndarray  # (q, nz) orthonormal rows
    colscale: np.ndarray  # (nz,)
    residual: float = 0.0  # largest singular value of the scaled K on the space, relative
    #: ``(M0, N0, degrees, discrete)`` of the pencil, to solve on other chains (``realize``)
    pencil: PencilData | None = None

    @property
    def dim(self) -> int:
        """Number of independent solutions."""
        return self.deltas.shape[0]

    @property
    def eta(self) -> int:
        """Degree bound."""
        return self.L.shape[0]

    def _phi(self, lam: complex) -> np.ndarray:
        eta = self.eta
        if eta == 0:
            return np.zeros(0, dtype=complex)
        return np.linalg.solve((complex(lam) * np.eye(eta) - self.L).T, self.c.ravel()
                               .astype(complex))

    def numerators(self, lam: complex) -> np.ndarray:
        """``n_i(lam)`` for every solution (q x r); pole-free (independent of any
        requested poles)."""
        ph = self._phi(lam)
        w = np.einsum("e,qer->qr", ph, self.betas) + self.deltas
        dd = np.prod([(complex(lam) - p) / self.scale for p in self.poles]) if self.poles \
            else 1.0
        return w * dd

    def realize(self, poles: Poles) -> PoleNullspace:
        """The same numerators over the denominator with roots ``poles``.

        Output injection (a left coprime factor, as Varga's ``glcf``): with ``K`` placing the
        eigenvalues of ``L + K c`` at ``poles`` (slycot ``sb01bd`` on the dual pair), each
        ``w_i`` becomes ``M w_i = (L + K c, beta_i + K delta_i, c, delta_i)``, ``M = d/d_new``
        a scalar (its zeros are the reference poles): no rank decision.
        """
        pl = list(poles) if len(poles) else []
        if len(pl) != self.eta:
            raise ValueError(f"{len(pl)} poles given for degree {self.eta}")
        if self.eta == 0:
            return PoleNullspace(L=self.L, c=self.c, betas=self.betas, deltas=self.deltas,
                                 scale=self.scale, source=self)
        observable_pair(pl)  # validates conjugate pairs
        p0 = complex(pl[0])
        if p0.imag == 0 and all(complex(p) == p0 for p in pl):
            return self._on_multiple_pole(p0.real)
        import control as ct  # local: only this method needs it

        with warnings.catch_warnings():
            # sb01bd's note on the gain size: the rows are polished and checked by the caller
            warnings.filterwarnings("ignore", message=r"(?s).*numerical stability condition")
            Kt = ct.place_varga(self.L.T, self.c.T, np.asarray(pl, dtype=complex))
        K = -np.asarray(Kt).T  # (eta, 1)
        Ln = self.L + K @ self.c
        betas = self.betas + K[None, :, :] * self.deltas[:, None, :]
        cn = self.c.copy()
        return PoleNullspace(L=Ln, c=cn, betas=betas, deltas=self.deltas.copy(),
                             scale=self.scale, source=self)

    def _on_multiple_pole(self, p: float) -> PoleNullspace:
        """The rows over ``(s - p)^eta`` on an exact chain (``observable_pair([p] * eta)`` with
        its links scaled to ``r``, so that its states are of one size).

        A pole of multiplicity ``eta`` cannot be placed by output injection in floating point
        (the computed eigenvalues spread by ``(eps ||K||)^(1/eta)``, and the peak gains of the
        reference internal form failed on such a cloud). On the chain the basis functions are
        ``(s - p)^(-k)``, ``k = 0..eta``; at the ``eta + 1`` points ``p + r e^(i theta_k)`` of a
        circle around the pole (``r = max(|p|, 1e-3 scale)``, ``theta_k`` equispaced, off the
        real axis) they are ``r^(-k) e^(-i k theta)``: a discrete Fourier matrix, so the
        coordinates follow from the values ``n(lam) / (lam - p)^eta`` of the pole-free
        numerators by a perfectly conditioned solve (scaled by ``r^k``).
        """
        eta = self.eta
        r = max(abs(p), 1e-3 * self.scale)
        L, c = observable_pair([p] * eta)
        L = p * np.eye(eta) + r * (L - p * np.eye(eta))  # chain links r (balanced states)
        th = 2 * np.pi * (np.arange(eta + 1) + 0.5) / (eta + 1)
        lams = p + r * np.exp(1j * th)
        Phi = np.array([np.concatenate([np.linalg.solve((z * np.eye(eta) - L).T,
                                                        c.ravel().astype(complex)), [1.0]])
                        for z in lams])  # (eta+1, eta+1): row k = [c (z_k I - L)^-1, 1]
        W = np.stack([self.numerators(z) / ((z - p) / self.scale) ** eta for z in lams])
        # W[k, i, :] = w_i(z_k) over the new denominator (same scale convention as numerators)
        A = np.vstack([Phi.real, Phi.imag])
        q, rr = self.dim, self.deltas.shape[1]
        rhs = W.reshape(eta + 1, q * rr)
        X = np.linalg.lstsq(A, np.vstack([rhs.real, rhs.imag]), rcond=None)[0]
        X = X.reshape(eta + 1, q, rr)
        betas = np.transpose(X[:eta], (1, 0, 2)).copy()
        return PoleNullspace(L=L, c=c, betas=betas, deltas=X[eta].copy(), scale=self.scale,
                             source=self)

    @classmethod
    def single_row(cls, L: npt.ArrayLike, B: npt.ArrayLike, c: npt.ArrayLike, D: npt.ArrayLike,
                   scale: float = 1.0, pencil: PencilData | None = None) -> StateNullspace:
        """A one-dimensional space spanned by the row ``w = c (sI - L)^{-1} B + D`` (e.g. the
        only basis row of the least degree, from the staircase: nothing to solve)."""
        L = np.atleast_2d(np.asarray(L, dtype=float)) if np.size(L) else np.zeros((0, 0))
        c = np.asarray(c, dtype=float).reshape(1, L.shape[0])
        B = np.asarray(B, dtype=float).reshape(L.shape[0], -1)
        D = np.asarray(D, dtype=float).reshape(1, -1)
        nrm = max(float(np.linalg.norm(B) + np.linalg.norm(D)), 1e-300)
        return cls(L=L, c=c, betas=B[None] / nrm, deltas=D / nrm,
                   poles=list(np.linalg.eigvals(L)) if L.size else [], scale=float(scale),
                   eqs=None, coords=np.ones((1, 1)), colscale=np.ones(1), pencil=pencil)

    def stabilized(self, sdeg: float, smarg: float, discrete: bool = False) -> PoleNullspace:
        """The rows with their own poles where stable, the others moved into the margin.

        After Varga's convention for a filter without requested poles (``efdsyn``: the poles of
        the nullspace basis are kept, those outside the stability domain ``Re p <= smarg``,
        ``|p| <= smarg`` discrete, are moved by a left coprime factorisation: output injection,
        slycot ``sb01bd``, which leaves the others in place). Varga moves them all to
        ``sdeg``; here each is reflected into the stability domain (``Re p -> -|Re p|``, at
        least ``|sdeg|`` left of the axis; discrete ``p -> 1/conj(p)``, modulus at most
        ``sdeg``), so the moved poles stay distinct: a pole of multiplicity ``k`` is computed,
        and realised in floating point, only to ``(eps ||K||)^(1/k)`` (random plant of order 20,
        seed 23: six poles moved to ``-0.05`` came out at ``+0.15``). Assigning all ``eta``
        poles to one value is worse still (at ``n = 40``, ``eta = 37``: computed poles at
        ``Re = +2``).
        """
        if self.eta == 0:
            return self.realize([])
        ev = np.linalg.eigvals(self.L)
        bad = np.abs(ev) > smarg if discrete else ev.real > smarg
        if not bad.any():
            return PoleNullspace(L=self.L.copy(), c=self.c.copy(), betas=self.betas.copy(),
                                 deltas=self.deltas.copy(), scale=self.scale, source=self)
        import control as ct  # local: only this method needs it

        targets = []
        for p in ev[bad]:
            if discrete:  # reflected into the unit disc, modulus at most sdeg
                q = 1.0 / np.conj(p) if abs(p) > 1 else p
                q = q * min(1.0, float(sdeg) / max(abs(q), 1e-300))
            else:  # reflected into the left half plane, at least |sdeg| left of the axis
                q = complex(min(-abs(p.real), float(sdeg)), p.imag)
            targets.append(q)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"(?s).*numerical stability condition")
            Kt = ct.place_varga(self.L.T, self.c.T, np.asarray(targets), dtime=discrete,
                                alpha=float(smarg))
        K = -np.asarray(Kt).T
        return PoleNullspace(L=self.L + K @ self.c, c=self.c.copy(),
                             betas=self.betas + K[None, :, :] * self.deltas[:, None, :],
                             deltas=self.deltas.copy(), scale=self.scale, source=self)

    def constraint_rows(self, b: npt.ArrayLike, lam: complex) -> np.ndarray:
        """Rows (real and imaginary parts) on the scaled unknowns expressing
        ``w(lam) b = 0`` (equivalently ``n(lam) b = 0``)."""
        eq = self.eqs
        if eq is None:  # a single given row (:meth:`single_row`): no reduced unknowns
            raise ValueError("a single-row space has no reduced equations to constrain")
        b = np.asarray(b).ravel().astype(complex)
        bx, bo = b[: eq.nc], b[eq.nc:]
        ph = self._phi(lam)
        nb = eq.nf * eq.ro
        rb = (np.einsum("e,j->ej", ph, bo).ravel()
              + (np.einsum("e,mej,j->m", ph, eq.X, bx) if nb and eq.nc else 0.0))
        row = np.concatenate([rb, bo]) / self.colscale
        if not np.any(row.imag):
            return row.real.reshape(1, -1)
        return np.vstack([row.real, row.imag])

    def constraint_is_active(self, b: npt.ArrayLike, lam: complex, tol: TolerancePolicy, ref: float,
                             size: int) -> bool:
        """Whether ``n(lam) b = 0`` lowers the dimension of the space: the largest singular
        value of the unit constraint rows on :attr:`coords`, times ``max(ref, 1)``, against
        ``tol.threshold(ref, size)`` (the rule of :func:`constraint_is_active`)."""
        if self.eqs is None:  # a single row: |w(lam) b| against the size of its terms
            ph = self._phi(lam)
            b = np.asarray(b).ravel()
            val = abs(complex((ph @ self.betas[0] + self.deltas[0]) @ b))
            size_ = (np.linalg.norm(ph) * np.linalg.norm(self.betas[0])
                     + np.linalg.norm(self.deltas[0])) * np.linalg.norm(b)
            return bool(size_ > 0 and val / size_ * max(ref, 1.0)
                        > tol.threshold(ref, size))
        ex = self.constraint_rows(b, lam)
        nrm = np.linalg.norm(ex, axis=1)
        keep = nrm > 0
        if self.dim == 0 or not keep.any():
            return False
        ex = ex[keep] / nrm[keep, None] * max(ref, 1.0)
        return bool(np.linalg.norm(ex @ self.coords.T, 2) > tol.threshold(ref, size))


def nullspace_dimension(degrees: Iterable[int], eta: int) -> int:
    """``sum_i max(0, eta - eta_i + 1)``: the number of independent left annihilators of
    degree ``<= eta`` for left minimal indices ``eta_i`` (predictable-degree property).

    Examples
    --------
    >>> nullspace_dimension([0, 2], 2)
    4
    """
    return int(sum(max(0, eta - int(d) + 1) for d in degrees))


def state_nullspace(M0: npt.ArrayLike, N0: npt.ArrayLike, eta: int,
                    tol: TolerancePolicy | None = None, scale: float = 1.0,
                    degrees: Sequence[int] | None = None, discrete: bool = False,
                    poles: Poles | None = None,
                    pair: tuple[npt.ArrayLike, npt.ArrayLike] | None = None) -> StateNullspace:
    """All left annihilators of degree ``<= eta`` of a system pencil, in state space.

    Parameters
    ----------
    M0, N0 : array_like
        System pencil ``M0 - s N0``, ``N0 = [[I_nc, 0], [0, 0]]``
        (:func:`system_pencil_states`).
    eta : int
        Degree bound.
    tol : TolerancePolicy, optional
        Rank policy (only for the left minimal indices when ``degrees`` is not given).
    scale : float
        Plant frequency scale (reference poles without plant eigenvalues; numerator scale).
    degrees : list of int, optional
        The left minimal indices (:func:`tvcfdi.lti.pencil.glnull`); computed when omitted.
    discrete : bool
        Place the reference poles for a discrete-time plant.
    poles : sequence, optional
        Reference poles (default :func:`basis_poles`), realised on :func:`observable_pair`.
    pair : (L, c), optional
        An observable pair of order ``eta`` to realise the rows on instead (e.g. the minimal
        realisation of one basis row of degree ``eta`` from :func:`tvcfdi.lti.pencil.glnull`,
        whose orthogonal coordinates evaluate accurately); its eigenvalues must not be
        eigenvalues of the plant.

    Returns
    -------
    StateNullspace

    Notes
    -----
    The dimension is not decided here: it is ``sum_i max(0, eta - eta_i + 1)`` from the left
    minimal indices of the staircase (Varga, *Solving Fault Diagnosis Problems*, 2017,
    Sec. 7.4 / the predictable-degree property of a minimal basis). The rows are realised on
    the chain of distinct reference poles (:func:`basis_poles`), the state part eliminated by
    a Sylvester equation (:func:`annihilator_equations`), and the remaining small system
    ``K z = 0`` (columns scaled to unit norm) solved by one SVD: its ``dim`` smallest right
    singular vectors, polished by :func:`refine_toward_null`. ``residual`` reports the largest
    of those singular values relative to ``||K||`` (rounding level when the indices are
    right). Cost ``O(n^3 + eta^2 r_o n^2)`` for a plant of order ``n`` with ``r_o`` output
    rows, against ``O((eta n)^3)`` for the block-Toeplitz SVD of :func:`poly_nullspace`.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.diag([-1.0, -2.0]); B = np.ones((2, 1)); C = np.eye(2); D = np.zeros((2, 1))
    >>> M0 = np.block([[A, B], [C, D]]); N0 = np.zeros((4, 3)); N0[:2, :2] = np.eye(2)
    >>> sp = state_nullspace(M0, N0, 1)
    >>> w = sp.realize([-3.0])
    >>> s = 0.5j
    >>> row = w.deltas[0] + (w.c @ np.linalg.solve(s * np.eye(1) - w.L, w.betas[0])).ravel()
    >>> bool(np.linalg.norm(row @ (M0 - s * N0)) < 1e-12)
    True
    """
    tol = tol or TolerancePolicy()
    M0 = np.atleast_2d(np.asarray(M0, dtype=float))
    N0 = np.atleast_2d(np.asarray(N0, dtype=float))
    nc = system_pencil_states(M0, N0)
    if nc is None:
        raise ValueError("state_nullspace needs a system pencil with N0 = [[I, 0], [0, 0]]")
    if degrees is None:
        from .pencil import glnull  # local: pencil does not import this module

        degrees = glnull(M0[:nc, :nc], M0[:nc, nc:], M0[nc:, :nc], M0[nc:, nc:],
                         tol=tol).degrees
    q = nullspace_dimension(degrees, eta)
    if pair is not None:
        L, c = (np.atleast_2d(np.asarray(x, dtype=float)) for x in pair)
        poles = list(np.linalg.eigvals(L)) if L.size else []
    else:
        if poles is None:
            poles = basis_poles(eta, M0[:nc, :nc], scale, discrete)
        poles = list(poles)  # kept as a list (StateNullspace.poles; `if self.poles`)
        L, c = observable_pair(poles)
    eqs = annihilator_equations(L, c, M0, nc)
    K = eqs.K
    nz = K.shape[1]
    cs = np.linalg.norm(K, axis=0)
    cs[cs == 0] = 1.0
    Ks = K / cs
    if q == 0:
        Z = np.zeros((0, nz))
        resid = 0.0
    elif Ks.shape[0] == 0:
        Z = np.eye(nz)[:q]
        resid = 0.0
    else:
        u, sv, vt = np.linalg.svd(Ks, full_matrices=True)
        sv_full = np.concatenate([sv, np.zeros(nz - sv.size)])
        rank = nz - q
        resid = float(sv_full[rank] / sv_full[0]) if sv_full[0] > 0 and rank < nz else 0.0
        Z = vt[rank:]
        if rank > 0:
            Z = refine_toward_null(Ks, Z.T, u[:, :rank], sv[:rank], vt[:rank]).T
            Z = np.linalg.qr(Z.T)[0].T
    zs = Z / cs
    betas = np.zeros((q, eta, M0.shape[0]))
    deltas = np.zeros((q, M0.shape[0]))
    for i in range(q):
        betas[i], deltas[i] = eqs.rows(zs[i])
    return StateNullspace(L=L, c=c, betas=betas, deltas=deltas, poles=poles, scale=float(scale),
                          eqs=eqs, coords=Z, colscale=cs, residual=resid,
                          pencil=(M0, N0, list(degrees), discrete))
