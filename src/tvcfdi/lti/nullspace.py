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

    @property
    def dim(self) -> int:
        """Number of independent solutions (over the constants)."""
        return self.deltas.shape[0]


def fault_constraints(L: np.ndarray, c: np.ndarray, b: np.ndarray, lam=None) -> np.ndarray:
    """Linear constraints on ``x = [vec_r(beta), delta]`` expressing ``w(s) b = 0``.

    With ``lam=None`` the rows express ``w(s) b == 0`` identically (``beta b = 0``
    and ``delta b = 0``); otherwise they express ``w(lam) b = 0`` at the point
    ``lam`` (real and imaginary parts).

    Examples
    --------
    >>> L, c = observable_pair([-1.0])
    >>> fault_constraints(L, c, np.array([1.0, 0.0])).shape
    (2, 4)
    """
    eta = L.shape[0]
    b = np.asarray(b).ravel()
    r = b.size
    if lam is None:
        b = b.real.astype(float)
        rows = np.zeros((eta + 1, eta * r + r))
        for e in range(eta):
            rows[e, e * r : (e + 1) * r] = b
        rows[eta, eta * r :] = b
        return rows
    phi = (c @ np.linalg.inv(lam * np.eye(eta) - L)).ravel() if eta else np.zeros(0)
    row = np.concatenate([np.kron(phi, b), b.astype(complex)])
    if not np.any(row.imag):
        return row.real.reshape(1, -1)
    return np.vstack([row.real, row.imag])


def pole_nullspace(M0, N0, poles, tol: TolerancePolicy | None = None,
                   extra: np.ndarray | None = None) -> PoleNullspace:
    """All proper left annihilators of ``M0 - s N0`` with denominator ``prod(s - poles)``.

    Parameters
    ----------
    M0, N0 : ndarray
        Pencil matrices (rows = equations the row vector multiplies).
    poles : sequence
        The ``eta`` prescribed poles (``eta = 0`` gives constant vectors).
    tol : TolerancePolicy, optional
        Rank policy; reference is the norm of the assembled linear system.
    extra : ndarray, optional
        Additional homogeneous constraint rows on ``x = [vec_r(beta), delta]``
        (e.g. from :func:`fault_constraints`); each is scaled to the norm of
        the pencil equations so that one rank decision covers all rows.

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
    M0 = np.atleast_2d(np.asarray(M0, dtype=float))
    N0 = np.atleast_2d(np.asarray(N0, dtype=float))
    r, k = M0.shape  # vector length r
    L, c = observable_pair(poles)
    eta = L.shape[0]
    nb = eta * r
    # unknown x = [vec_r(beta) (eta*r), delta (r)]; row-major vectorisation:
    # vec_r(X M) = (I kron M^T) vec_r(X); vec_r(L X N) = (L kron N^T) vec_r(X)
    blocks = []
    if eta:
        blocks.append(
            np.hstack([np.kron(np.eye(eta), M0.T) - np.kron(L, N0.T), np.zeros((eta * k, r))])
        )
        blocks.append(np.hstack([-np.kron(c, N0.T), M0.T]))
    else:
        blocks.append(M0.T)
    blocks.append(np.hstack([np.zeros((k, nb)), N0.T]))
    K = np.vstack(blocks) if blocks else np.zeros((0, nb + r))
    ref = max(np.linalg.norm(np.hstack([M0, N0]), 2), np.linalg.norm(L, 2) if eta else 0.0)
    if extra is not None and len(extra):
        ex = np.atleast_2d(np.asarray(extra, dtype=float))
        nrm = np.linalg.norm(ex, axis=1)
        keep = nrm > 0
        ex = ex[keep] / nrm[keep, None] * max(ref, 1.0)
        K = np.vstack([K, ex])
    if K.shape[0] == 0:
        vt, rank = np.eye(K.shape[1]), 0
    else:
        _, s, vt = np.linalg.svd(K, full_matrices=True)
        rank = int(np.sum(s > tol.threshold(ref, max(K.shape))))
    X = vt[rank:]  # q x (nb + r)
    q = X.shape[0]
    betas = X[:, :nb].reshape(q, eta, r)
    deltas = X[:, nb:]
    return PoleNullspace(L=L, c=c, betas=betas, deltas=deltas)
