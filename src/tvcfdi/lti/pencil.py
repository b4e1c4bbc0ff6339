"""Orthogonal pencil reductions: Kronecker-like staircase and proper left nullspaces.

The central routine is :func:`glnull`, which computes a proper, minimal left
rational nullspace basis of ``G(s) = C (sE - A)^{-1} B + D`` from the system
pencil ``S(s) = [[A - sE, B], [C, D]]`` using only orthogonal (SVD based)
column and row compressions:

1. The *transposed* pencil ``S(s)^T = M - s N`` is reduced with Van Dooren's
   staircase (compress the columns of ``N``, then the rows of ``M`` on the
   ``N``-null columns, repeat). This separates the right-Kronecker *and*
   infinite structure of ``S^T`` (leading block) from its finite and left
   structure (trailing block, ``N`` of full column rank there).
2. The leading block is reduced again with the roles of ``M`` and ``N``
   exchanged, which separates the pure right-Kronecker part ``L_r`` (it has no
   finite eigenvalues, hence none at ``s = 0``) from the infinite part.
3. ``L_r = M_r - s N_r`` has full row rank for every ``s`` including infinity,
   so one more column compression of ``N_r`` gives ``[B_r, A_r - s E_r]``
   with ``E_r`` invertible and ``(A_r, E_r, B_r)`` controllable.

The right nullspace of ``L_r`` is ``[I; (sE_r - A_r)^{-1} B_r]``; transposing
back gives the left nullspace of ``S(s)`` as ``W1 + B_r^T (sE_r^T-A_r^T)^{-1} W2``.
The right Kronecker indices of ``S^T`` (= left Kronecker indices of ``S``, the
left minimal indices of ``G`` for a minimal realisation) are read from the
staircase block sizes of step 2. All rank decisions use
:class:`tvcfdi.lti.tolerance.TolerancePolicy` with the norm of the whole pencil
as reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla

from .tolerance import TolerancePolicy

#: ``(M, N, U, V, i0, j0, blocks)`` of :func:`_staircase`.
_Staircase: TypeAlias = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int, list[tuple[int, int]]
]


def _staircase(M: np.ndarray, N: np.ndarray, thr: float) -> _Staircase:
    """Van Dooren staircase: extract the right + infinite structure of ``M - sN``.

    Returns ``(M, N, U, V, i0, j0, blocks)`` with ``U @ M0 @ V = M`` (same for
    ``N``); the leading ``i0 x j0`` block carries the right and infinite
    structure, the trailing block has ``N`` of full column rank.
    ``blocks`` lists ``(tau_j, rho_j)``.

    Rank decision of a row compression (``rho_j``): in exact arithmetic the accumulated
    block ``M[:, :j0 + tau]`` (the pivot blocks taken so far and the new ``tau`` columns;
    ``M[i0:, :j0]`` is zero) has rank ``i0 + rank(M[i0:, j0:j0 + tau])``. Numerically the
    sub-block alone is not rank revealing: the staircase pivots form a block-triangular
    matrix that can be ill conditioned, so a sub-block can show a singular value far above
    ``thr`` (7.6e-12 against ``thr`` = 5.8e-12 in the regression plant of
    ``tests/lti/test_lti_pencil.py``) while the accumulated block it belongs to has
    its smallest singular value at the rounding level (4e-16); counting it gave a
    Kronecker index larger than the state dimension. ``rho_j`` is therefore the number of
    sub-block singular values above ``thr``, capped by ``rank(M[:, :j0 + tau]) - i0``,
    the rank of the whole accumulated block by the same rule (the decision belongs to
    that block). The ``rho_j`` dominant directions of the sub-block are kept.
    """
    M = np.array(M, dtype=float, copy=True)
    N = np.array(N, dtype=float, copy=True)
    r, c = M.shape
    U = np.eye(r)
    V = np.eye(c)
    i0 = j0 = 0
    blocks: list[tuple[int, int]] = []
    while j0 < c:
        Ns = N[i0:, j0:]
        nc = c - j0
        if Ns.shape[0] == 0:
            rank_n = 0
            Vc = np.eye(nc)
        else:
            _, s, vt = np.linalg.svd(Ns, full_matrices=True)
            rank_n = int(np.sum(s > thr))
            Vc = np.vstack([vt[rank_n:], vt[:rank_n]]).T
        tau = nc - rank_n
        if tau == 0:
            break
        M[:, j0:] = M[:, j0:] @ Vc
        N[:, j0:] = N[:, j0:] @ Vc
        V[:, j0:] = V[:, j0:] @ Vc
        N[i0:, j0 : j0 + tau] = 0.0
        M1 = M[i0:, j0 : j0 + tau]
        if M1.shape[0] == 0:
            rho = 0
        else:
            u, s, _ = np.linalg.svd(M1, full_matrices=True)
            rho = int(np.sum(s > thr))
            if rho > 0 and i0 > 0:
                # the decision belongs to the accumulated block (see the docstring)
                acc = sla.svdvals(M[:, : j0 + tau])
                rho = min(rho, max(0, int(np.sum(acc > thr)) - i0))
            M[i0:, :] = u.T @ M[i0:, :]
            N[i0:, :] = u.T @ N[i0:, :]
            U[i0:, :] = u.T @ U[i0:, :]
            M[i0 + rho :, j0 : j0 + tau] = 0.0
        blocks.append((tau, rho))
        i0 += rho
        j0 += tau
    return M, N, U, V, i0, j0, blocks


@dataclass
class RightPart:
    """Proper right nullspace data of a pencil ``M - sN``.

    The right nullspace is ``Z(s) = Vr @ [I_k; (s Er - Ar)^{-1} Br]``.

    Examples
    --------
    >>> import numpy as np
    >>> pencil_right_part(np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]])).Br.shape
    (1, 1)
    """

    Ar: np.ndarray
    Er: np.ndarray
    Br: np.ndarray
    Vr: np.ndarray
    indices: list[int]


def pencil_right_part(
    M: npt.ArrayLike, N: npt.ArrayLike, tol: TolerancePolicy | None = None
) -> RightPart:
    """Proper basis of the right nullspace of the pencil ``M - sN``.

    Parameters
    ----------
    M, N : array_like
        Pencil matrices of equal shape.
    tol : TolerancePolicy, optional
        Rank policy; the reference norm is that of ``[M, N]``.

    Returns
    -------
    RightPart
        ``Ar, Er, Br, Vr`` and the right Kronecker indices.

    Examples
    --------
    >>> import numpy as np
    >>> rp = pencil_right_part(np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]))
    >>> rp.indices
    [1]
    """
    tol = tol or TolerancePolicy()
    M = np.atleast_2d(np.asarray(M, dtype=float))
    N = np.atleast_2d(np.asarray(N, dtype=float))
    r, c = M.shape
    ref = float(np.linalg.norm(np.hstack([M, N]), 2)) if M.size else 0.0
    thr = tol.threshold(ref, max(r, c))
    # pass 1: right + infinite structure
    M1, N1, _, V1, i1, j1, _ = _staircase(M, N, thr)
    L1m = M1[:i1, :j1]
    L1n = N1[:i1, :j1]
    # pass 2: exchange roles -> pure right structure (no finite eigenvalues in L1)
    N2, M2, _, V2, i2, j2, blocks = _staircase(L1n, L1m, thr)
    Mr = M2[:i2, :j2]
    Nr = N2[:i2, :j2]
    Vtot = V1[:, :j1] @ V2[:, :j2]
    k = j2 - i2
    if i2 > 0:
        _, s, vt = np.linalg.svd(Nr, full_matrices=True)
        V3 = np.vstack([vt[i2:], vt[:i2]]).T
    else:
        V3 = np.eye(j2)
    MV = Mr @ V3
    NV = Nr @ V3
    Br = MV[:, :k]
    Ar = MV[:, k:]
    Er = NV[:, k:]
    indices: list[int] = []
    for j, (tau, rho) in enumerate(blocks):
        indices += [j] * (tau - rho)
    if sum(indices) != i2 or len(indices) != k:  # pragma: no cover - defensive
        raise RuntimeError("inconsistent Kronecker structure in staircase reduction")
    return RightPart(Ar=Ar, Er=Er, Br=Br, Vr=Vtot @ V3, indices=sorted(indices))


@dataclass
class LeftNullspace:
    """Proper left nullspace of a system pencil ``[[A - sE, B], [C, D]]``.

    The row vectors ``w(s) = Dl + Cl (s El - Al)^{-1} Bl`` satisfy
    ``w(s) S(s) = 0``; columns ``0:n`` of ``w`` multiply the state rows and
    columns ``n:`` the output rows of the pencil. ``degrees`` are the left
    Kronecker (minimal) indices, one per basis row, in increasing order of the
    staircase; ``n`` is the state dimension of the original pencil.

    Examples
    --------
    >>> import numpy as np
    >>> ln = glnull(np.diag([-1.0, -2.0]), np.ones((2, 1)), np.eye(2), np.zeros((2, 1)))
    >>> ln.nvec, ln.n
    (1, 2)
    """

    Al: np.ndarray
    El: np.ndarray
    Bl: np.ndarray
    Cl: np.ndarray
    Dl: np.ndarray
    degrees: list[int]
    n: int

    @property
    def nvec(self) -> int:
        """Number of basis vectors."""
        return self.Dl.shape[0]

    def standard(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(A, B, C, D)`` with ``E`` absorbed (``El`` is invertible)."""
        if self.Al.shape[0] == 0:
            return self.Al, self.Bl, self.Cl, self.Dl
        A = np.linalg.solve(self.El, self.Al)
        B = np.linalg.solve(self.El, self.Bl)
        return A, B, self.Cl, self.Dl


def glnull(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    C: npt.ArrayLike,
    D: npt.ArrayLike,
    E: npt.ArrayLike | None = None,
    tol: TolerancePolicy | None = None,
) -> LeftNullspace:
    """Proper minimal left nullspace basis of ``G(s) = C (sE-A)^{-1} B + D``.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices (``n x n``, ``n x m``, ``p x n``, ``p x m``).
    E : array_like, optional
        Descriptor matrix (identity when omitted).
    tol : TolerancePolicy, optional
        Rank decision policy.

    Returns
    -------
    LeftNullspace
        Realisation of ``[X(s), N(s)]`` with ``N(s) G(s) = 0``; the output
        part ``N`` is ``Dl[:, n:] + Cl (s El - Al)^{-1} Bl[:, n:]``.

    Examples
    --------
    >>> import numpy as np
    >>> # G = [1/(s+1); 1/(s+2)]: one basis vector of degree 1
    >>> ln = glnull(np.diag([-1.0, -2.0]), np.ones((2, 1)), np.eye(2), np.zeros((2, 1)))
    >>> ln.degrees
    [1]
    """
    A = np.atleast_2d(np.asarray(A, dtype=float)) if np.size(A) else np.zeros((0, 0))
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1) if n else np.asarray(B, dtype=float)
    D = np.atleast_2d(np.asarray(D, dtype=float))
    p, m = D.shape
    B = B.reshape(n, m)
    C = np.asarray(C, dtype=float).reshape(p, n)
    E = np.eye(n) if E is None else np.asarray(E, dtype=float).reshape(n, n)
    # transposed system pencil: M - s N
    M = np.block([[A.T, C.T], [B.T, D.T]])
    N = np.block([[E.T, np.zeros((n, p))], [np.zeros((m, n)), np.zeros((m, p))]])
    rp = pencil_right_part(M, N, tol)
    k = len(rp.indices)
    W = rp.Vr.T  # (k + nr) x (n + p)
    return LeftNullspace(
        Al=rp.Ar.T,
        El=rp.Er.T,
        Bl=W[k:, :],
        Cl=rp.Br.T,
        Dl=W[:k, :],
        degrees=list(rp.indices),
        n=n,
    )


def left_kronecker_indices(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    C: npt.ArrayLike,
    D: npt.ArrayLike,
    E: npt.ArrayLike | None = None,
    tol: TolerancePolicy | None = None,
) -> list[int]:
    """Left Kronecker indices of the system pencil (own staircase).

    Examples
    --------
    >>> import numpy as np
    >>> left_kronecker_indices(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((2, 0)),
    ...                        np.array([[1.0], [1.0]]))
    [0]
    """
    return glnull(A, B, C, D, E, tol).degrees


def pencil_rank(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    C: npt.ArrayLike,
    D: npt.ArrayLike,
    lam: complex,
    E: npt.ArrayLike | None = None,
    tol: TolerancePolicy | None = None,
) -> int:
    """Local rank of the system pencil ``[[A - lam E, B], [C, D]]`` at ``lam``.

    ``lam = inf`` is allowed and tests the rank of ``[[E, 0], [0, 0]]`` part
    combined as ``[[-E, 0],[0, 0]]`` (i.e. the leading coefficient).

    Examples
    --------
    >>> import numpy as np
    >>> pencil_rank(np.array([[0.0]]), np.array([[1.0]]), np.array([[1.0]]),
    ...             np.array([[0.0]]), 0.0)
    2
    """
    tol = tol or TolerancePolicy()
    A = np.atleast_2d(np.asarray(A, dtype=float)) if np.size(A) else np.zeros((0, 0))
    n = A.shape[0]
    D = np.atleast_2d(np.asarray(D, dtype=float))
    p, m = D.shape
    B = np.asarray(B, dtype=float).reshape(n, m)
    C = np.asarray(C, dtype=float).reshape(p, n)
    E = np.eye(n) if E is None else np.asarray(E, dtype=float).reshape(n, n)
    S0 = np.block([[A, B], [C, D]])
    S1 = np.block([[E, np.zeros((n, m))], [np.zeros((p, n)), np.zeros((p, m))]])
    ref = float(np.linalg.norm(np.hstack([S0, S1]), 2)) if S0.size else 0.0
    if np.isinf(lam):
        mat = S1
    else:
        mat = S0 - lam * S1
    if mat.size == 0:
        return 0
    sv = sla.svdvals(mat)
    return int(np.sum(sv > tol.threshold(ref, max(mat.shape))))


def normal_rank(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    C: npt.ArrayLike,
    D: npt.ArrayLike,
    E: npt.ArrayLike | None = None,
    tol: TolerancePolicy | None = None,
) -> int:
    """Normal rank of ``G(s)`` from the staircase: ``p - number of left indices``.

    Examples
    --------
    >>> import numpy as np
    >>> normal_rank(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.ones((2, 2)))
    1
    """
    D = np.atleast_2d(np.asarray(D, dtype=float))
    return D.shape[0] - glnull(A, B, C, D, E, tol).nvec
