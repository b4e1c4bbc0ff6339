"""FDI analysis: achievable specifications and detectability tests.

A fault signature is *achievable* if some stable proper filter decoupling ``u`` and ``d`` has
exactly that row as its structure (:func:`fdigenspec`, :func:`fdichkspec`); the detectability
and isolability tests (paper Eqs. 24-28, Varga 2017) are built on the same rank decisions.
The structure matrices and condition numbers of a given internal form (:func:`fditspec`,
:func:`fdisspec`, :func:`fdiscond`) are in :mod:`tvcfdi.fdi.performance`. This module shares
the decoupling pencil (:mod:`tvcfdi.fdi.pencils`) and the detection tests
(:mod:`tvcfdi.fdi.selection`) with :mod:`tvcfdi.fdi.synthesis`, and imports neither it nor
anything that imports it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt

from tvcfdi.lti.ss import freq_point
from tvcfdi.lti.threads import single_blas_thread
from tvcfdi.lti.tolerance import TolerancePolicy

from .model import FDIModel
from .options import DEFAULTS, FDIOptions
from .pencils import (
    DecouplingPencil,
    PreparedModel,
    basis_degrees,
    decoupling_pencil,
    plant_points,
    pole_list,
    prepare,
)

# the structure matrices moved to .performance; still importable from here (older imports)
from .performance import Frequencies, fdiscond, fdisspec, fditspec  # noqa: F401
from .selection import detect_flags, select_combination


def _space_info(pr: PreparedModel, dec_f: Sequence[int], eta_poles: object,
                tol: TolerancePolicy, fd_freq: Frequencies | None
                ) -> tuple[list[int], DecouplingPencil | None]:
    """Nullspace degrees and the decoupling pencil (None if the nullspace is empty)."""
    dec = pr.idd + [pr.ifa[j] for j in dec_f]
    P = decoupling_pencil(pr, dec, True, tol)
    degs = basis_degrees(P, tol)
    if not degs:
        return degs, None
    return degs, P


def _detectable_faults(pr: PreparedModel, P: DecouplingPencil, eta: int, tol: TolerancePolicy,
                       fd_freq: Frequencies | None, fd_tol: float, fd_gain_tol: float,
                       poles: npt.ArrayLike | None = None, sdeg: float | None = None,
                       joint: Sequence[int] | None = None) -> bool | np.ndarray:
    """Per fault: detectable by some filter of degree ``eta`` (weak, or strong at ``fd_freq``).

    Weak and strong *existence* are rank decisions (:func:`detect_flags`); for
    strong detection a combination must moreover reach
    ``|Rref_fj(lam)| >= fd_gain_tol ||Rref_fj||_inf`` on the reference
    denominator, exactly as in ``efdsyn``; neither test depends on the values
    of ``poles``/``sdeg`` (only their number, the degree ``eta``, matters). With
    ``joint`` (a list of faults) the result is a single bool: one filter
    detects all of them.
    """
    pl = pole_list(eta, poles, sdeg, pr.dt)
    lams = [freq_point(w, pr.dt) for w in ([] if fd_freq is None else np.atleast_1d(fd_freq))]
    faults = list(range(len(pr.ifa))) if joint is None else list(joint)
    sol = P.solutions(pl)
    # with frequencies only the strong flags are needed (strong implies weak, detect_flags)
    weak, strong = detect_flags(P, pl, faults, lams, tol, base_dim=sol.dim,
                                weak_test=not lams, space=sol)
    det = weak & strong.all(axis=1)
    # the selection of the synthesis decides (one decision for both): a combination of the
    # space passing the relative-response and gain tests and the weak-structure test that
    # efdsyn/efdisyn apply to the filter they return (selection.select_combination)
    if joint is not None:
        if not det.all():
            return False
        return select_combination(sol, P, faults, lams, 1, fd_gain_tol, first=True,
                                  weak_structure=True) is not None
    if lams:
        for j in np.nonzero(det)[0]:
            det[j] = select_combination(sol, P, [int(j)], lams, 1, fd_gain_tol, first=True,
                                        weak_structure=True) is not None
    return det


class _NullspaceDims:
    """``dim N(Z)`` of the rational left nullspace of ``[[Gu, Gd, Gf_Z], [I, 0, 0]]``, memoised.

    By the rank rule on the system matrix: a rational row ``[X, N]`` annihilates
    ``S(s) = [[A - sI, B_ud, B_Z], [C, D_ud, D_Z], [0, [I 0], 0]]`` iff ``X = N C_e (sI - A)^-1``
    and ``N G_e = 0``, so ``dim N(Z) = (n + p + mu) - nrank S`` (whatever the controllability).
    The normal rank is the largest SVD rank of ``S(lam)`` (input columns of unit norm, as in
    :func:`~tvcfdi.fdi.pencils.decoupling_pencil`) over the fixed plant-scaled test points
    (:func:`~tvcfdi.fdi.pencils.plant_points`): a rank can only drop at a point, so the
    maximum over several points is the normal rank unless every point is an invariant zero.
    One SVD of an ``(n + p + mu) x (n + mu + md + |Z|)`` matrix per point: ``O(n^3)``.
    """

    def __init__(self, pr: PreparedModel, tol: TolerancePolicy) -> None:
        self.pr, self.tol = pr, tol
        self.memo: dict[frozenset[int], int] = {}
        n, p, mu = pr.n, pr.p, len(pr.iu)
        cols = pr.iu + pr.idd + pr.ifa
        B = np.vstack([pr.B[:, cols], pr.D[:, cols],
                       np.hstack([np.eye(mu), np.zeros((mu, len(cols) - mu))])])
        nrm = np.linalg.norm(B, axis=0)
        nrm[nrm == 0] = 1.0
        B = B / nrm
        self.rows = n + p + mu
        self.first = n + mu + len(pr.idd)  # state, u and d columns are always present
        X = np.vstack([pr.A, pr.C, np.zeros((mu, n))])
        self.mats = []
        for lam in plant_points(pr.A, pr.dt):
            Sx = X.astype(complex)
            Sx[:n, :n] -= lam * np.eye(n)
            self.mats.append(np.hstack([Sx, B]))

    def __call__(self, Z: Iterable[int]) -> int:
        Z = frozenset(Z)
        d = self.memo.get(Z)
        if d is None:
            sel = list(range(self.first)) + [self.first + j for j in sorted(Z)]
            rk = 0
            for M in self.mats:
                Ms = M[:, sel]
                if Ms.size == 0:
                    continue
                sv = np.linalg.svd(Ms, compute_uv=False)
                rk = max(rk, int(np.sum(sv > self.tol.threshold(sv[0], max(Ms.shape)))))
            d = self.memo[Z] = self.rows - rk
        return d


def _closed_sets(dims: _NullspaceDims, mf: int) -> list[frozenset[int]]:
    """The closed decoupling sets with a nonzero nullspace (see :func:`fdigenspec`)."""
    infeasible: list[frozenset[int]] = []

    def closure(Z: frozenset[int]) -> frozenset[int] | None:
        if any(bad <= Z for bad in infeasible):
            return None
        d = dims(Z)
        if d == 0:
            infeasible.append(Z)
            return None
        return Z | {j for j in range(mf) if j not in Z and dims(Z | {j}) == d}

    start = closure(frozenset())
    if start is None:
        return []
    closed, todo = {start}, [start]
    while todo:
        C = todo.pop()
        for j in range(mf):
            if j in C:
                continue
            D = closure(C | {j})
            if D is not None and D not in closed:
                closed.add(D)
                todo.append(D)
    return sorted(closed, key=lambda C: sorted(C))


def _strong_row_ok(pr: PreparedModel, dec: Sequence[int], det_idx: Sequence[int],
                   tol: TolerancePolicy, fd_freq: Frequencies | None, fd_tol: float,
                   fd_gain_tol: float, poles: npt.ArrayLike | None, sdeg: float | None) -> bool:
    """Whether one filter decoupling ``dec`` detects every fault of ``det_idx`` strongly at
    every frequency of ``fd_freq``: the test of :func:`fdichkspec` for that row (the least
    nullspace degree at which it passes)."""
    degs, pen = _space_info(pr, dec, None, tol, fd_freq)
    if not degs or pen is None:
        return False
    return any(_detectable_faults(pr, pen, eta, tol, fd_freq, fd_tol, fd_gain_tol, poles, sdeg,
                                  joint=det_idx) for eta in sorted(set(degs)))


@single_blas_thread
def fdigenspec(sysf: FDIModel, *, fd_freq: Frequencies | None = DEFAULTS.fd_freq,
               fd_tol: float = DEFAULTS.fd_tol, fd_gain_tol: float = DEFAULTS.fd_gain_tol,
               atol: float = DEFAULTS.atol, rtol: float | None = DEFAULTS.rtol,
               poles: npt.ArrayLike | None = None, sdeg: float | None = None) -> np.ndarray:
    """All achievable fault signatures (weak, or strong at ``fd_freq``).

    A row ``s`` is achievable when some filter decoupling ``u``, ``d`` and the faults
    ``Z = {j : s_j = 0}`` detects every fault with ``s_j = 1``: weakly (``R_fj != 0``), or,
    with ``fd_freq``, strongly at every frequency of ``fd_freq`` by one filter (the row is
    feasible for :func:`fdichkspec` with the same options, i.e. ``efdisyn`` with that row
    succeeds); the strong rows are a subset of the weak ones. The zero row is not listed.

    The rows are built up without enumerating the ``2^mf`` subsets ``Z``. Let ``N(Z)`` be
    the rational left nullspace of ``[[Gu, Gd, Gf_Z], [I, 0, 0]]``:

    * *monotone*: ``Z <= Z'`` implies ``N(Z') <= N(Z)`` (more columns to annihilate), so
      if ``N(Z) = 0`` (nothing can decouple ``Z``) every superset of ``Z`` is infeasible
      too, and that branch is pruned;
    * *closure*: ``N(Z)`` detects fault ``j`` outside ``Z`` iff ``N(Z) Gf_j != 0`` iff
      ``dim N(Z + {j}) < dim N(Z)`` (a subspace of equal dimension is the same space).
      So ``cl(Z) = Z + {j : dim N(Z + {j}) = dim N(Z)}`` is the set of faults every
      filter of ``N(Z)`` decouples, ``N(cl Z) = N(Z)``, and the weak signature of ``Z`` is
      the complement of ``cl(Z)``; ``cl`` is extensive, monotone and idempotent, and the
      weak signatures are exactly the complements of the closed sets ``C = cl(C)`` with
      ``N(C) != 0`` (``C`` not all faults);
    * *reachability*: every closed ``C'`` is reached from ``cl({})`` by steps
      ``C -> cl(C + {j})``: for closed ``C < C'`` and ``j`` in ``C' - C``,
      ``C < cl(C + {j}) <= cl(C') = C'``, so induction on ``|C' - C|`` ends at ``C'``.

    The search visits each closed set once and tries each fault outside it: at most
    ``(rows + 1) mf`` nullspace dimensions, each an ``O(n^3)`` rank decision
    (:class:`_NullspaceDims`), instead of one polynomial nullspace per subset. Strong
    detection is not monotone in that way (it depends on the gain threshold), so with
    ``fd_freq`` each weak row is then checked as :func:`fdichkspec` checks it.

    Returns
    -------
    ndarray of int, shape (k, faults)
        Rows of 0/1, sorted in decreasing binary order.

    Examples
    --------
    >>> import control as ct
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0], [1.0]], [[0.0, 0.0]] * 3)
    >>> fdigenspec(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2])).tolist()
    [[1, 1, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1]]
    """
    tol = FDIOptions(atol=atol, rtol=rtol, fd_tol=fd_tol).tolerance()
    pr = prepare(sysf)
    mf = len(pr.ifa)
    sigs = set()
    for C in _closed_sets(_NullspaceDims(pr, tol), mf):
        if len(C) == mf:
            continue
        det_idx = [j for j in range(mf) if j not in C]
        if fd_freq is not None and not _strong_row_ok(pr, sorted(C), det_idx, tol, fd_freq,
                                                       fd_tol, fd_gain_tol, poles, sdeg):
            continue
        sigs.add(tuple(0 if j in C else 1 for j in range(mf)))
    rows = sorted(sigs, reverse=True)
    return np.array(rows, dtype=int).reshape(len(rows), mf)


@single_blas_thread
def fdichkspec(sysf: FDIModel, SFDI: npt.ArrayLike, *, minimal: bool = True,
               fd_freq: Frequencies | None = DEFAULTS.fd_freq, fd_tol: float = DEFAULTS.fd_tol,
               fd_gain_tol: float = DEFAULTS.fd_gain_tol, atol: float = DEFAULTS.atol,
               rtol: float | None = DEFAULTS.rtol, poles: npt.ArrayLike | None = None,
               sdeg: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check the feasibility of each row of a structure matrix.

    Returns
    -------
    rdims : ndarray of int
        Nullspace dimension usable for row ``i`` (0 if infeasible).
    orders : ndarray of int
        Order of the full minimal-basis filter (sum of left minimal indices),
        -1 if infeasible.
    leastorders : ndarray of int
        Least order of a scalar filter for the row (-1 if infeasible or
        ``minimal=False``).

    Examples
    --------
    >>> import control as ct
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0], [1.0]], [[0.0, 0.0]] * 3)
    >>> m = fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2])
    >>> [x.tolist() for x in fdichkspec(m, [[0, 1, 1], [0, 0, 1]])]
    [[1, 0], [0, -1], [0, -1]]
    """
    tol = FDIOptions(atol=atol, rtol=rtol, fd_tol=fd_tol).tolerance()
    pr = prepare(sysf)
    S = np.atleast_2d(np.asarray(SFDI)).astype(int)
    mf = len(pr.ifa)
    if S.shape[1] != mf:
        raise ValueError(f"SFDI must have {mf} columns, got {S.shape[1]}")
    rd = np.zeros(S.shape[0], dtype=int)
    orders = -np.ones(S.shape[0], dtype=int)
    least = -np.ones(S.shape[0], dtype=int)
    for i, row in enumerate(S):
        dec = [j for j in range(mf) if row[j] == 0]
        det_idx = [j for j in range(mf) if row[j] != 0]
        degs, pen = _space_info(pr, dec, None, tol, fd_freq)
        if not degs or pen is None or not det_idx:
            continue
        lo = -1
        for eta in sorted(set(degs)):
            if _detectable_faults(pr, pen, eta, tol, fd_freq, fd_tol, fd_gain_tol, poles, sdeg,
                                  joint=det_idx):
                lo = eta
                break
        if lo < 0:
            continue
        rd[i] = len(degs)
        orders[i] = int(sum(degs))
        if minimal:
            least[i] = lo
    return rd, orders, least


@single_blas_thread
def detectable_faults(sysf: FDIModel, *, fd_freq: Frequencies | None = DEFAULTS.fd_freq,
                      fd_tol: float = DEFAULTS.fd_tol, fd_gain_tol: float = DEFAULTS.fd_gain_tol,
                      atol: float = DEFAULTS.atol, rtol: float | None = DEFAULTS.rtol,
                      poles: npt.ArrayLike | None = None,
                      sdeg: float | None = None) -> np.ndarray:
    """Per-fault detectability: can *some* filter decoupling ``u`` and ``d`` see fault ``j``?

    Weakly (``fd_freq=None``, Eq. 24) or strongly at every frequency of
    ``fd_freq`` (Eqs. 25-26). Unlike the rows of :func:`fdigenspec`, this says
    nothing about the other faults (a filter that sees ``f_j`` strongly may see
    another fault only weakly).

    Returns
    -------
    ndarray of bool, one entry per fault

    Examples
    --------
    >>> import control as ct
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0]] * 2)
    >>> m = fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1])
    >>> detectable_faults(m, fd_freq=0.0).tolist()
    [True, True]
    """
    tol = FDIOptions(atol=atol, rtol=rtol, fd_tol=fd_tol).tolerance()
    pr = prepare(sysf)
    degs, pen = _space_info(pr, [], None, tol, fd_freq)
    if not degs or pen is None:
        return np.zeros(len(pr.ifa), dtype=bool)
    return np.asarray(_detectable_faults(pr, pen, max(degs), tol, fd_freq, fd_tol, fd_gain_tol,
                                         poles, sdeg), dtype=bool)


@single_blas_thread
def is_fault_detectable(sysf: FDIModel, *, fd_tol: float = DEFAULTS.fd_tol,
                        atol: float = DEFAULTS.atol, rtol: float | None = DEFAULTS.rtol) -> bool:
    """Complete fault detectability (Eq. 24): ``rank[Gd Gf_j] > rank Gd`` for every fault.

    Decided by that rank test (``mf + 1`` normal ranks of the system matrix, see
    :class:`_NullspaceDims`), not by generating the signatures.

    Examples
    --------
    >>> import control as ct
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss([[-1.0]], [[1.0]], [[1.0], [1.0]], [[0.0], [0.0]])
    >>> is_fault_detectable(fdimodset(G, controls=[0], faults_sen=[0, 1]))
    True
    """
    if not len(sysf.faults):
        return False
    pr = prepare(sysf)
    dims = _NullspaceDims(pr, FDIOptions(atol=atol, rtol=rtol, fd_tol=fd_tol).tolerance())
    base = dims(())
    return bool(base > 0 and all(dims((j,)) < base for j in range(len(pr.ifa))))


@single_blas_thread
def is_strongly_detectable(sysf: FDIModel, freqs: Frequencies = 0.0, *,
                           fd_tol: float = DEFAULTS.fd_tol,
                           fd_gain_tol: float = DEFAULTS.fd_gain_tol, atol: float = DEFAULTS.atol,
                           rtol: float | None = DEFAULTS.rtol, poles: npt.ArrayLike | None = None,
                           sdeg: float | None = None) -> bool:
    """Strong complete detectability on the frequency set ``freqs`` (Eqs. 25-26).

    True when every fault can be detected by some filter with a nonzero gain
    at every frequency of the set.

    Examples
    --------
    >>> import control as ct
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss([[-1.0]], [[1.0]], [[1.0], [1.0]], [[0.0], [0.0]])
    >>> is_strongly_detectable(fdimodset(G, controls=[0], faults_sen=[0, 1]), [0.0])
    True
    """
    tol = FDIOptions(atol=atol, rtol=rtol, fd_tol=fd_tol).tolerance()
    pr = prepare(sysf)
    degs, pen = _space_info(pr, [], None, tol, freqs)
    if not degs or pen is None:
        return False
    det = _detectable_faults(pr, pen, max(degs), tol, freqs, fd_tol, fd_gain_tol, poles, sdeg)
    return bool(np.all(det))


@single_blas_thread
def is_weakly_isolable(sysf: FDIModel, SFDI: npt.ArrayLike | None = None, *,
                       minimal: bool = True, fd_tol: float = DEFAULTS.fd_tol,
                       fd_gain_tol: float = DEFAULTS.fd_gain_tol, atol: float = DEFAULTS.atol,
                       rtol: float | None = DEFAULTS.rtol, poles: npt.ArrayLike | None = None,
                       sdeg: float | None = None) -> bool:
    """Weak isolability: every row of ``SFDI`` (default identity, Eq. 28) is achievable.

    Examples
    --------
    >>> import control as ct
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0]] * 2)
    >>> is_weakly_isolable(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1]))
    False
    """
    mf = len(sysf.faults)
    S = np.eye(mf, dtype=int) if SFDI is None else SFDI
    rd, _, _ = fdichkspec(sysf, S, minimal=minimal, fd_freq=None, fd_tol=fd_tol,
                          fd_gain_tol=fd_gain_tol, atol=atol, rtol=rtol, poles=poles, sdeg=sdeg)
    return bool((rd > 0).all())


@single_blas_thread
def is_strongly_isolable(sysf: FDIModel, SFDI: npt.ArrayLike | None = None,
                         freqs: Frequencies = 0.0, *, minimal: bool = True,
                         fd_tol: float = DEFAULTS.fd_tol, fd_gain_tol: float = DEFAULTS.fd_gain_tol,
                         atol: float = DEFAULTS.atol, rtol: float | None = DEFAULTS.rtol,
                         poles: npt.ArrayLike | None = None, sdeg: float | None = None) -> bool:
    """Strong isolability: every row of ``SFDI`` (default identity) is achievable
    with strong detection at every frequency of ``freqs``.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> m = fdimodset(ct.ss(-2.0, 1.0, np.ones((3, 1)), 0.0), controls=[0], faults_sen=[0, 1, 2])
    >>> is_strongly_isolable(m)  # three sensors of one signal, u known
    True
    """
    mf = len(sysf.faults)
    S = np.eye(mf, dtype=int) if SFDI is None else SFDI
    rd, _, _ = fdichkspec(sysf, S, minimal=minimal, fd_freq=freqs, fd_tol=fd_tol,
                          fd_gain_tol=fd_gain_tol, atol=atol, rtol=rtol, poles=poles, sdeg=sdeg)
    return bool((rd > 0).all())
