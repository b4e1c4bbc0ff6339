"""Detection tests on a solution space and the selection of combinations (internal API).

Shared by :mod:`tvcfdi.fdi.analysis` and :mod:`tvcfdi.fdi.synthesis` (they never import each
other): the rank-based detectability flags of a nullspace of given degree
(:func:`detect_flags`), the data of a solution space at the test and detection points
(:func:`solution_values`), the deterministic candidate combinations (:func:`candidates`) and
their selection (:func:`select_combination`, :func:`select_full_basis`,
:func:`sequential_rows`), with the gain measures the failure messages report
(:func:`best_gain`, :func:`best_strong_ratio`, :func:`peak_fn`, :func:`safe_peak`).

These names are public so that the sibling modules can share them, but they are not part of
the stable API of :mod:`tvcfdi.fdi`: their signatures may change without notice.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla

from tvcfdi.lti.nullspace import (
    PolyNullspace,
    StateNullspace,
    constraint_is_active,
    nullspace_dimension,
    poly_constraint,
)
from tvcfdi.lti.ss import eval_ss, peak_gain
from tvcfdi.lti.tolerance import TolerancePolicy

from .pencils import (
    DecouplingPencil,
    TimeStep,
    check_poles,
    pole_list,
    reference_pole,
    series,
)

#: a realised solution space of one degree (``PoleNullspace``, ``StateNullspace`` stabilised,
#: or a reference realisation): ``dim``, ``L``, ``c``, ``betas``, ``deltas`` and, for the
#: pole-free ones, ``numerators``/``source``; the routes share no base class
Solutions: TypeAlias = Any
#: peak gain of row ``k``, fault ``j`` of a combination (:func:`peak_fn`)
PeakFn: TypeAlias = Callable[[int, int], float]
#: one filter row ``(L, c, beta, delta)``
Row: TypeAlias = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: acceptance of a combination ``h``: for every requested fault ``j`` its response must be
#: at least this fraction of the solution space's own (``||h V_j|| >= 1e-3 ||V_j||`` over the
#: plant test points), so that a numerically cancelled response never counts as detection
MIN_RELATIVE_RESPONSE = 1e-3
#: smallest singular value of the unit rows taken from one solution space by
#: :func:`sequential_rows` (nearly parallel rows would give a degenerate vector filter)
MIN_ROW_SEPARATION = 0.1
#: factors of the greedy sum of the weak-structure fallback directions (``_weak_structure``):
#: six decades, both signs (not thresholds: the candidates are still judged by the tests)
_GREEDY_FACTORS = tuple(sg * 10.0**e for e in range(-3, 4) for sg in (1.0, -1.0))


def _phi(L: np.ndarray, c: np.ndarray, lam: complex) -> np.ndarray:
    eta = L.shape[0]
    if eta == 0:
        return np.ones(1, dtype=complex)
    return np.concatenate([(c @ np.linalg.inv(lam * np.eye(eta) - L)).ravel(), [1.0]])


def safe_peak(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
              dt: TimeStep) -> float:
    """Finite peak gain of a SISO channel (:func:`tvcfdi.lti.ss.peak_gain`; ``inf`` only
    if that computation fails).

    Examples
    --------
    >>> import numpy as np
    >>> safe_peak(-np.eye(1), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)), None)  # 1/(s+1)
    1.0
    """
    n = A.shape[0]
    if n == 0:
        return float(np.abs(D).max()) if D.size else 0.0
    try:
        return peak_gain(A, B, C, D, dt)
    except (ArithmeticError, ValueError, np.linalg.LinAlgError):
        return float("inf")


def _row_peak(Aw: np.ndarray, Bw: np.ndarray, cw: npt.ArrayLike, dw: npt.ArrayLike,
              P: DecouplingPencil, j: int) -> float:
    """Peak gain of ``R_fj = w g_j`` for one filter row ``w = (Aw, Bw, cw, dw)``."""
    return safe_peak(*series(Aw, Bw, cw, dw, P.A_uc, P.H, P.Fc[:, j], P.Fuc[:, j]), P.pr.dt)


def _ref_poles(eta: int, P: DecouplingPencil) -> list[float]:
    """Reference denominator of the strong-detection gain test: all ``eta`` roots at the
    plant's own frequency scale (:func:`tvcfdi.fdi.pencils.reference_pole`), whatever
    ``poles`` or ``sdeg`` is, so that the verdict depends on the numerator and on the plant
    alone (a fixed root such as the default ``sdeg`` -0.05 would make every frequency above
    0.05 rad/s look attenuated by ``(0.05 / w)^eta``)."""
    return [reference_pole(P.pr)] * eta


def _w_eval(L: np.ndarray, c: np.ndarray, betas: np.ndarray, deltas: np.ndarray,
            lam: complex) -> np.ndarray:
    """``w_i(lam)`` for every solution ``i`` (q x r)."""
    ph = _phi(L, c, lam)
    return np.einsum("e,qer->qr", ph[:-1], betas) + deltas if L.shape[0] else deltas.astype(
        complex)


def pole_free(sol: Solutions) -> Solutions | None:
    """The pole-free space a realised solution set comes from (``None`` if it has none).

    Examples
    --------
    >>> pole_free(object()) is None
    True
    """
    src = getattr(sol, "source", None)
    if src is not None:
        return src
    if isinstance(sol, StateNullspace | PolyNullspace):
        return sol
    if getattr(sol, "coefs", None) is not None:
        return PolyNullspace(sol.coefs, sol.scale)
    return None


def _n_eval(sol: Solutions, lam: complex) -> np.ndarray:
    """Pole-free numerators ``n_i(lam)`` of the solutions (``w_i = n_i / d``), q x r."""
    if getattr(sol, "source", None) is not None or getattr(sol, "coefs", None) is not None:
        return sol.numerators(lam)
    return _w_eval(sol.L, sol.c, sol.betas, sol.deltas, lam)


def solution_values(sol: Solutions, P: DecouplingPencil, lams: Sequence[complex]
                    ) -> tuple[np.ndarray, np.ndarray, Solutions]:
    """Data of the solution space for the detection tests.

    Returns ``(V, Sv, ref)``: ``V[i, j, k] = n_i(lam_k) g_j(lam_k)`` at the plant
    test points (pole-free numerators, ``w_i = n_i / d``; non-degeneracy test),
    ``Sv[i, j, m] = wref_i(lam_m) g_j(lam_m)`` at the detection points and ``ref``
    the solution space realised over the reference denominator
    (:func:`_ref_poles`), ``wref_i = n_i / dref``: the strong-gain test is made on
    ``Rref = wref g``, so it does not depend on the requested poles.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> V, Sv, ref = solution_values(sol, P, [0j])
    >>> V.shape, Sv.shape  # 2 solutions, 3 faults, 5 test points / 1 detection point
    ((2, 3, 5), (2, 3, 1))
    """
    V = np.zeros((sol.dim, P.Fc.shape[1], len(P.pts)), dtype=complex)
    for k, lam in enumerate(P.pts):
        V[:, :, k] = _n_eval(sol, lam) @ P.g_at(lam)
    src = pole_free(sol)
    ref = src.realize(_ref_poles(sol.L.shape[0], P)) if src is not None else sol
    Sv = np.zeros((sol.dim, P.Fc.shape[1], len(lams)), dtype=complex)
    for m, lam in enumerate(lams):
        Sv[:, :, m] = _w_eval(ref.L, ref.c, ref.betas, ref.deltas, lam) @ P.g_at(lam)
    return V, Sv, ref


def _combo_ok(h: np.ndarray, V: np.ndarray, Sv: np.ndarray, peak_fn: PeakFn,
              det_f: Sequence[int], fd_gain_tol: float) -> float | None:
    """Score of combination ``h`` (rdim x q) or None if it fails.

    ``V``, ``Sv`` from :func:`solution_values`. Non-degeneracy: ``||h V_j|| >= m
    ||V_j||`` with ``m`` = :data:`MIN_RELATIVE_RESPONSE`; strong detection:
    ``|Rref_fj(lam)| >= fd_gain_tol * ||Rref_fj||_inf`` for some row at every detection
    frequency (``peak_fn(k, j)`` is the peak gain of row ``k`` of ``Rref``, fault ``j``).
    """
    score = np.inf
    nlam = Sv.shape[2]
    for j in det_f:
        Vj = V[:, j, :]
        vj = h @ Vj  # rdim x points
        ref = float(np.linalg.norm(Vj))
        nj = float(np.linalg.norm(vj))
        if ref == 0 or nj < MIN_RELATIVE_RESPONSE * ref:
            return None
        score = min(score, nj / ref)
        if nlam:
            best = best_gain(h, Sv, peak_fn, j)
            if best < fd_gain_tol:
                return None
            score = min(score, best)
    return score


def best_gain(h: np.ndarray, Sv: np.ndarray, peak_fn: PeakFn, j: int) -> float:
    """Largest over the rows of ``h`` of ``min_lam |Rref_fj(lam)| / ||Rref_fj||_inf``.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> V, Sv, ref = solution_values(sol, P, [0j])
    >>> h = select_combination(sol, P, [0, 1], [0j], 1, 1e-2)
    >>> round(best_gain(h, Sv, peak_fn(ref, h, P), 0), 6)  # a static residual: ratio 1
    1.0
    """
    best = 0.0
    for k in range(h.shape[0]):
        vals = np.abs(h[k] @ Sv[:, j, :])
        peak = peak_fn(k, j)
        if not np.isfinite(peak) or peak <= 0 or not np.all(np.isfinite(vals)):
            # no finite scale (the peak computation failed) or an infinite gain: an
            # unbounded response is not strong detection
            continue
        best = max(best, float(vals.min() / peak))
    return best


def peak_fn(ref: Solutions, h: np.ndarray, P: DecouplingPencil) -> PeakFn:
    """Peak gains of the rows of ``h`` applied to the (reference) solution space ``ref``.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> V, Sv, ref = solution_values(sol, P, [0j])
    >>> h = np.array([[1.0, 0.0]])
    >>> peak_fn(ref, h, P)(0, 0) > 0
    True
    """
    beta = np.einsum("kq,qer->ker", h, ref.betas)
    delta = h @ ref.deltas

    def peak(k: int, j: int) -> float:
        return _row_peak(ref.L, beta[k], ref.c.ravel(), delta[k], P, j)

    return peak


def _combined(sol: Solutions, h: np.ndarray) -> Callable[[complex], np.ndarray]:
    """``lam -> h n(lam)``: the numerators of the combination ``h`` of a solution space."""
    return lambda lam: h @ _n_eval(sol, lam)


def _combined_ss(Aq: np.ndarray, Bq: np.ndarray, Cq: np.ndarray, Dq: np.ndarray,
                 h: np.ndarray) -> Callable[[complex], np.ndarray]:
    """``lam -> h W(lam)`` for the rows ``W = (Aq, Bq, Cq, Dq)`` of a realised basis."""
    return lambda lam: h @ eval_ss(Aq, Bq, Cq, Dq, lam)


def _rows_value(row_eval: Callable[[Row, complex], np.ndarray], rows: Sequence[Row],
                lam: complex) -> np.ndarray:
    """The values of several filter rows at ``lam``, stacked."""
    return np.array([row_eval(r, lam) for r in rows])


def _rational_rank(rows_at: Callable[[complex], np.ndarray], P: DecouplingPencil) -> int:
    """Rank of a rational matrix: its largest rank at three generic points, on the plant's
    frequency scale (``P.scale``; in discrete time the scale is 1)."""
    return max(np.linalg.matrix_rank(rows_at(P.scale * lam))
               for lam in (0.37 + 1.0j, -0.11 + 2.9j, 1.7 + 0.3j))


def _realify(W: np.ndarray) -> np.ndarray:
    """``[Re W, Im W]``: a real ``h`` has ``||h W|| = ||h [Re W, Im W]||``."""
    W = np.asarray(W).reshape(W.shape[0], -1)
    return np.hstack([W.real, W.imag])


def _unit_sign(h: np.ndarray) -> np.ndarray:
    """Unit-norm row(s) with the sign fixed (largest entry of each row positive)."""
    h = np.atleast_2d(h).astype(float)
    for k in range(h.shape[0]):
        nk = np.linalg.norm(h[k])
        if nk > 0:
            h[k] /= nk
            if h[k, np.argmax(np.abs(h[k]))] < 0:
                h[k] = -h[k]
    return h


def candidates(blocks: Sequence[np.ndarray], q: int, rdim: int) -> list[np.ndarray]:
    """Deterministic combinations ``h`` (rdim x q) of a solution space, best first.

    ``blocks[a]`` (q x m_a) are the responses of the solutions to the ``a``-th
    requested fault (at the test and detection points). The target is the max-min
    problem ``max_h min_a ||h W_a|| / ||W_a||`` (``||h|| = 1``), approached by
    reweighted principal directions: ``h`` = dominant eigenvector(s) of
    ``sum_a w_a W_a W_a^T / ||W_a||^2`` with ``w_a`` multiplied by ``1 / score_a``
    after each step (so a fault the current ``h`` sees weakly gets more weight).
    Then each fault's own dominant direction, a greedy signed sum of those
    directions, and the solution basis itself. No random numbers: the same
    problem always gives the same filter. Candidates are ordered by their
    max-min score.

    Examples
    --------
    >>> import numpy as np
    >>> candidates([np.eye(2)[:, [0]], np.eye(2)[:, [1]]], 2, 1)[0].round(6).tolist()
    [[0.707107, 0.707107]]
    """
    if q < rdim or rdim == 0:
        return []
    Ws = [_realify(W) for W in blocks]
    Ws = [W / np.linalg.norm(W) for W in Ws if np.linalg.norm(W) > 0]

    grams = np.stack([W @ W.T for W in Ws]) if Ws else np.zeros((0, q, q))

    def score(h: np.ndarray) -> float:  # min_a ||h W_a|| (rows averaged), from the Gram matrices
        if not Ws:
            return 0.0
        v = np.einsum("ki,aij,kj->a", h, grams, h) / h.shape[0]
        return float(np.sqrt(max(v.min(), 0.0)))

    cands: list[np.ndarray] = []
    if q == rdim:
        cands.append(np.eye(q))
    if Ws:
        wts = np.ones(len(Ws))
        its, stale, top = [], 0, -1.0
        for _ in range(40):  # stops after 4 steps without improvement
            _, ev = np.linalg.eigh(np.tensordot(wts, grams, axes=1))
            h = _unit_sign(ev[:, ::-1][:, :rdim].T)
            sc = np.sqrt(np.maximum(np.einsum("ki,aij,kj->a", h, grams, h), 0.0))
            its.append((sc.min(), h))
            stale = 0 if sc.min() > top * (1 + 1e-6) else stale + 1
            top = max(top, sc.min())
            if stale >= 4:
                break
            wts = wts / np.maximum(sc, 1e-8)
            wts /= wts.max()
        its.sort(key=lambda t: -t[0])
        cands += [h for _, h in its[:3]]
        if rdim == 1:
            dirs = [_unit_sign(np.linalg.svd(W, full_matrices=False)[0][:, 0])[0] for W in Ws]
            cands += [d.reshape(1, -1) for d in dirs]
            acc = dirs[0].copy()
            for d in dirs[1:]:
                opts = [acc + f * d for f in (1.0, -1.0, 0.5, -0.5, 2.0, -2.0)]
                opts = [o for o in opts if np.linalg.norm(o) > 0]
                if opts:
                    acc = max(opts, key=lambda o: score(_unit_sign(o)))
            cands.append(_unit_sign(acc))
    if rdim == 1:
        cands += [np.eye(q)[[i]] for i in range(q)]
    else:
        cands += [np.roll(np.eye(q), -k, axis=0)[:rdim] for k in range(q - rdim + 1)]
    out: list[np.ndarray] = []
    scores = [score(h) for h in cands]
    for k in sorted(range(len(cands)), key=lambda k: -scores[k]):
        h = cands[k]
        if not any(h.shape == o.shape and np.abs(h - o).max() <= 1e-12 for o in out):
            out.append(h)
    return out


def fault_blocks(V: np.ndarray, Sv: np.ndarray, det_f: Sequence[int]) -> list[np.ndarray]:
    """Per requested fault, its responses at the test points and at the detection points.

    Both parts are normalised separately (each is one criterion of
    :func:`_combo_ok`; the detection-point values over the reference denominator
    can be orders of magnitude larger and must not hide the other).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> V, Sv, _ = solution_values(sol, P, [0j])
    >>> [b.shape for b in fault_blocks(V, Sv, [0, 2])]
    [(2, 6), (2, 6)]
    """
    out = []
    for j in det_f:
        parts = [X[:, j, :] for X in (V, Sv) if X.shape[2]]
        parts = [X / np.linalg.norm(X) for X in parts if np.linalg.norm(X) > 0]
        out.append(np.hstack(parts) if parts else V[:, j, :])
    return out


def best_strong_ratio(sol: Solutions, P: DecouplingPencil, j: int, lam: complex) -> float:
    """Best gain ratio of fault ``j`` at ``lam`` over the trial combinations (for messages).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> round(best_strong_ratio(sol, P, 0, 0j), 6)
    1.0
    """
    V, Sv, ref = solution_values(sol, P, [lam])
    return max(best_gain(h, Sv, peak_fn(ref, h, P), j)
               for h in candidates(fault_blocks(V, Sv, [j]), sol.dim, 1))


def select_combination(sol: Solutions, P: DecouplingPencil, det_f: Sequence[int],
                       lams: Sequence[complex], rdim: int, fd_gain_tol: float,
                       first: bool = False, weak_structure: bool = False) -> np.ndarray | None:
    """Choose ``h`` (rdim x q) on the solution space; None if no trial passes.

    Feasibility has been established by :func:`detect_flags`; here a
    combination is accepted when it is not degenerate relative to the
    solution space itself and, at each frequency, ``|R_fj(lam)| >=
    fd_gain_tol ||Rref_fj||_inf`` (see :func:`solution_values`, :func:`_combo_ok`). With
    ``weak_structure`` (the synthesis) a candidate must also pass the weak-structure test of the
    returned filter (:func:`_weak_structure`), so that the first candidate that the final check
    would reject is not the one built; the analysis functions leave it off (their verdicts are
    those of the rank tests and the gain threshold, as the reference's).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> select_combination(sol, P, [0, 1], [0j], 1, 1e-2).shape  # one row on 2 solutions
    (1, 2)
    """
    q = sol.dim
    if q < rdim:
        return None
    V, Sv, ref = solution_values(sol, P, lams)
    weak_ratio = _weak_structure(sol, P, V) if weak_structure else None
    best, best_score = None, -1.0
    for h in candidates(fault_blocks(V, Sv, det_f), q, rdim):
        score = _combo_ok(h, V, Sv, peak_fn(ref, h, P), det_f, fd_gain_tol)
        if score is None or (weak_ratio is not None and not weak_ratio(h, det_f)):
            continue
        if rdim > 1 and _rational_rank(_combined(sol, h), P) < rdim:
            continue
        if score > best_score:
            best, best_score = h, score
            if first:
                break
    if best is None and weak_ratio is not None and rdim == 1:
        # no max-min direction of the fault responses passes the weak-structure test: try the
        # directions that maximise the weak-structure ratios themselves (weak_ratio.directions)
        for h in weak_candidates(weak_ratio, det_f):
            score = _combo_ok(h, V, Sv, peak_fn(ref, h, P), det_f, fd_gain_tol)
            if score is not None and weak_ratio(h, det_f) and score > best_score:
                best, best_score = h, score
                if first:
                    break
    return best


def weak_candidates(weak_ratio: _WeakTest, det_f: Sequence[int]) -> list[np.ndarray]:
    """The fallback candidates of :func:`select_combination` (``weak_structure=True``) when no
    max-min direction of :func:`candidates` passes the weak-structure test: the directions
    that maximise the weak-structure ratios themselves (``_weak_structure(...).directions``).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])
    >>> V, _, _ = solution_values(sol, P, [])
    >>> all(h.shape == (1, 2) for h in weak_candidates(_weak_structure(sol, P, V), [0, 1]))
    True
    """
    return weak_ratio.directions(det_f)


def check_combination(sol: Solutions, P: DecouplingPencil, det_f: Sequence[int],
                      lams: Sequence[complex], h: np.ndarray, fd_gain_tol: float
                      ) -> tuple[int, str] | None:
    """Why a given combination ``h`` (rdim x q) of a solution space fails the tests of
    :func:`select_combination` (``None`` if it passes): ``(j, reason)`` with ``j`` the first
    requested fault it does not detect (``-1``: its rows are rationally dependent).

    The same tests as for a candidate of the synthesis: relative response
    (:data:`MIN_RELATIVE_RESPONSE`), the gain threshold at ``lams`` on the reference
    denominator, the weak structure of the returned filter (:func:`_weak_structure`) and, for
    several rows, their rational independence.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0, two solutions
    >>> check_combination(sol, P, [0, 1], [], np.ones((1, 2)), 1e-2) is None
    True
    """
    V, Sv, ref = solution_values(sol, P, lams)
    pk = peak_fn(ref, h, P)
    weak_ratio = _weak_structure(sol, P, V)
    for j in det_f:
        Vj = V[:, j, :]
        nj = float(np.linalg.norm(h @ Vj)) / max(float(np.linalg.norm(Vj)), 1e-300)
        if nj < MIN_RELATIVE_RESPONSE:
            return j, (f"relative response {nj:.3g} < {MIN_RELATIVE_RESPONSE:g} of the "
                       "solution space's")
        if lams:
            g = best_gain(h, Sv, pk, j)
            if g < fd_gain_tol:
                return j, f"strong-detection gain ratio {g:.3g} < fd_gain_tol = {fd_gain_tol:g}"
        if not weak_ratio(h, [j]):
            return j, "seen below fd_tol of the filter's gain at every test point"
    if h.shape[0] > 1 and _rational_rank(_combined(sol, h), P) < h.shape[0]:
        return -1, "its rows are rationally dependent"
    return None


def check_full_basis(Aq: np.ndarray, Bq: np.ndarray, Cq: np.ndarray, Dq: np.ndarray,
                     P: DecouplingPencil, det_f: Sequence[int], lams: Sequence[complex],
                     h: np.ndarray, fd_gain_tol: float) -> tuple[int, str] | None:
    """As :func:`check_combination`, for a combination ``h`` of the rows of the full
    (stabilised) basis ``(Aq, Bq, Cq, Dq)`` (the tests of :func:`select_full_basis`).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> Dq = P.solutions([]).deltas  # the static basis rows, no states
    >>> check_full_basis(np.zeros((0, 0)), np.zeros((0, Dq.shape[1])), np.zeros((2, 0)), Dq,
    ...                  P, [0, 1], [], np.ones((1, 2)), 1e-2) is None
    True
    """
    npt = len(P.pts)
    pts = list(P.pts) + list(lams)
    V = np.zeros((Cq.shape[0], P.Fc.shape[1], len(pts)), dtype=complex)
    for k, lam in enumerate(pts):
        V[:, :, k] = eval_ss(Aq, Bq, Cq, Dq, lam) @ P.g_at(lam)

    def peak(k: int, jj: int) -> float:
        return _row_peak(Aq, Bq, h[k] @ Cq, h[k] @ Dq, P, jj)

    for j in det_f:
        if _combo_ok(h, V[:, :, :npt], V[:, :, npt:], peak, [j], fd_gain_tol) is None:
            return j, "relative response or strong-detection gain ratio below its threshold"
    if h.shape[0] > 1 and _rational_rank(_combined_ss(Aq, Bq, Cq, Dq, h), P) < h.shape[0]:
        return -1, "its rows are rationally dependent"
    return None


class _WeakTest:
    """The weak-structure test of :func:`_weak_structure` (``test(h, det_f)``) and its
    fallback directions (``test.directions(det_f)``)."""

    def __init__(self, ok: Callable[[np.ndarray, Sequence[int]], bool],
                 directions: Callable[[Sequence[int]], list[np.ndarray]]) -> None:
        self._ok, self.directions = ok, directions

    def __call__(self, h: np.ndarray, det_f: Sequence[int]) -> bool:
        return self._ok(h, det_f)


def _weak_structure(sol: Solutions, P: DecouplingPencil, V: np.ndarray) -> _WeakTest:
    """The weak-structure test of the returned filter (:func:`tvcfdi.fdi.fditspec` on a
    synthesis result), on a combination ``h`` before any filter is built.

    Entry ``(i, j)`` of the structure is nonzero when at one of the plant test points
    ``|R_ij(lam)| > fd_tol ||Q_i(lam)|| ||G_fj(lam)||`` (equilibrated coordinates, a ratio that
    neither the denominator of the row nor the scale of the fault column changes), so it is
    evaluated on the pole-free numerators: ``|h n(lam) g_j(lam)| / (||h n(lam) Tq||
    ||G_fj(lam)||)`` with the unit fault columns of the pencil. A combination whose response to a
    requested fault is a fraction of the solution space's own (:data:`MIN_RELATIVE_RESPONSE`)
    can still be below ``fd_tol`` of the filter's gain when the whole space sees that fault only
    at that level (CS1_1, row ``[1 0 0 1 1 1 1 1]`` strong at DC: the final check rejected the
    filter built from the first candidate); such a combination is not taken.
    """
    fd_tol = P.tol.fd_tol if P.tol is not None else TolerancePolicy().fd_tol
    NQ = np.stack([_n_eval(sol, lam) @ P.Tq for lam in P.pts], axis=2)  # q x nq x pts
    GF = np.stack([P.fault_gains_at(lam) for lam in P.pts], axis=1)  # mf x pts

    def ok(h: np.ndarray, det_f: Sequence[int]) -> bool:
        qn = np.linalg.norm(np.einsum("rq,qak->rak", h, NQ), axis=1)  # rows x pts
        for j in det_f:
            rj = np.abs(np.einsum("rq,qk->rk", h, V[:, j, :]))
            ref = qn * GF[j][None, :]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(ref > 0, rj / ref, 0.0)
            if not (ratio > fd_tol).any():
                return False
        return True

    def directions(det_f: Sequence[int]) -> list[np.ndarray]:
        """Unit rows ``h`` (1 x q) maximising the weak-structure ratios: at each test point
        ``k``, ``rho_j(h)^2 = h A_jk h / h B_k h`` with ``A_jk = Re(v v^H) / ||G_fj||^2``
        (``v = V[:, j, k]``) and ``B_k = Re(N N^H)`` (``N`` the numerators times ``Tq``: the
        filter's gain), a real symmetric-definite pencil; ``h`` the dominant generalised
        eigenvector of ``sum_j a_j A_jk`` with ``a_j`` multiplied by ``1 / rho_j`` after each
        step (the max-min reweighting of :func:`candidates`, on the ratio the check uses),
        then each fault's own maximiser. Deterministic, real."""
        out: list[np.ndarray] = []
        q = NQ.shape[0]
        for k in range(NQ.shape[2]):
            N = NQ[:, :, k]
            B = np.real(N @ N.conj().T)
            nb = np.linalg.norm(B, 2)
            if not nb > 0:
                continue
            B = B / nb + np.finfo(float).eps * q * np.eye(q)  # keep it definite
            As = []
            for j in det_f:
                v = V[:, j, k]
                if not GF[j, k] > 0:
                    continue
                As.append(np.real(np.outer(v, v.conj())) / (GF[j, k] ** 2 * nb))
            if not As:
                continue
            wts = np.ones(len(As))
            for _ in range(12):
                try:
                    _, ev = sla.eigh(np.tensordot(wts, np.stack(As), axes=1), B)
                except (np.linalg.LinAlgError, ValueError):
                    break
                h = _unit_sign(ev[:, -1])
                out.append(h)
                rho = np.sqrt(np.maximum([float(h[0] @ A @ h[0]) for A in As], 0.0)
                              / max(float(h[0] @ B @ h[0]), 1e-300))
                wts = wts / np.maximum(rho, 1e-300)
                wts /= wts.max()
            for A in As:
                try:
                    out.append(_unit_sign(sla.eigh(A, B)[1][:, -1]))
                except (np.linalg.LinAlgError, ValueError):
                    pass
        # the faults may be seen by different solutions of very different gains (CS1_1 row
        # [1 1 1 1 0 0 0 1]: four faults by one, the fifth by another with 30 times the
        # filter gain), where no dominant eigenvector mixes them: a greedy sum of the faults'
        # own maximisers, each added with the factor (over six decades, both signs) that
        # maximises the smallest acceptance margin so far
        own = []
        cand = [h for h in out if h.shape[1] == q]
        if cand:
            for j in det_f:
                sc = [margin(h, [j]) for h in cand]
                own.append(cand[int(np.argmax(sc))])
        if own:
            acc = own[0]
            seen = [det_f[0]]
            for j, d in zip(det_f[1:], own[1:], strict=True):
                seen.append(j)
                opts = [acc + f * d for f in _GREEDY_FACTORS]
                opts = [_unit_sign(o) for o in opts if np.linalg.norm(o) > 0]
                pool = opts + [acc]
                acc = pool[int(np.argmax([margin(h, seen) for h in pool]))]
            out.append(acc)
        return out

    def margin(h: np.ndarray, det_f: Sequence[int]) -> float:
        """Smallest acceptance margin of ``h`` over ``det_f``: weak-structure ratio over
        ``fd_tol`` (best test point) and relative response over :data:`MIN_RELATIVE_RESPONSE`."""
        qn = np.linalg.norm(np.einsum("rq,qak->rak", h, NQ), axis=1)
        m = float("inf")
        for j in det_f:
            rj = np.abs(np.einsum("rq,qk->rk", h, V[:, j, :]))
            ref = qn * GF[j][None, :]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(ref > 0, rj / ref, 0.0)
            vn = float(np.linalg.norm(V[:, j, :]))
            rel = float(np.linalg.norm(rj)) / vn if vn > 0 else 0.0
            m = min(m, float(ratio.max()) / fd_tol, rel / MIN_RELATIVE_RESPONSE)
        return m

    return _WeakTest(ok, directions)


def select_full_basis(Aq: np.ndarray, Bq: np.ndarray, Cq: np.ndarray, Dq: np.ndarray,
                      P: DecouplingPencil, det_f: Sequence[int], lams: Sequence[complex],
                      rdim: int, fd_gain_tol: float) -> np.ndarray | None:
    """Combination ``h`` of the full (stabilised) basis rows.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> Dq = sol.deltas  # the static basis rows, no states
    >>> h = select_full_basis(np.zeros((0, 0)), np.zeros((0, Dq.shape[1])), np.zeros((2, 0)), Dq,
    ...                       P, [0, 1], [0j], 1, 1e-2)
    >>> h.shape
    (1, 2)
    """
    nv = Cq.shape[0]
    pts = list(P.pts) + list(lams)
    V = np.zeros((nv, P.Fc.shape[1], len(pts)), dtype=complex)
    for k, lam in enumerate(pts):
        V[:, :, k] = eval_ss(Aq, Bq, Cq, Dq, lam) @ P.g_at(lam)
    npt = len(P.pts)
    for h in candidates(fault_blocks(V[:, :, :npt], V[:, :, npt:], det_f), nv, rdim):
        def peak(k: int, j: int, h: np.ndarray = h) -> float:
            return _row_peak(Aq, Bq, h[k] @ Cq, h[k] @ Dq, P, j)

        # the stabilised full basis has no pole-free form: the gain test is made on it
        if _combo_ok(h, V[:, :, :len(P.pts)], V[:, :, len(P.pts):], peak, det_f,
                     fd_gain_tol) is None:
            continue
        if _rational_rank(_combined_ss(Aq, Bq, Cq, Dq, h), P) < rdim:
            continue
        return h
    return None


def sequential_rows(P: DecouplingPencil, degs: Sequence[int], rdim: int,
                    poles: npt.ArrayLike | None, sdeg: float | None, smarg: float | None,
                    det_f: Sequence[int], lams: Sequence[complex], tol: TolerancePolicy,
                    fd_gain_tol: float) -> tuple[Any, ...] | None:
    """``rdim`` rationally independent rows of the least degrees (a simple basis).

    Row ``k`` is taken from the solution space of the ``k``-th smallest left
    minimal index, with its own poles (the first ``eta_k`` of the pole list), so
    the vector filter has order ``sum_k eta_k``. Returns
    ``(A, B, C, D, h)`` on the pencil-row coordinates, or None.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> A, B, C, D, h, ref = sequential_rows(P, [0, 0], 2, None, None, None, [0, 1, 2], [],
    ...                                      TolerancePolicy(), 1e-2)
    >>> A.shape, D.shape  # two static rows
    ((0, 0), (2, 5))
    """
    dt = P.pr.dt
    sd = sorted(degs)[:rdim]
    sols, flags, Vs = {}, {}, {}
    for e in sorted(set(sd)):
        pl = pole_list(e, poles, sdeg, dt)
        check_poles(pl, smarg, dt)
        sol = P.solutions(pl)
        sols[e] = sol
        flags[e] = detect_flags(P, pl, det_f, lams, tol, base_dim=sol.dim, space=sol)
        Vs[e] = solution_values(sol, P, lams)

    def row_eval(row: Row, lam: complex) -> np.ndarray:
        L, c, beta, delta = row
        if L.shape[0] == 0:
            return delta.astype(complex)
        return (c @ np.linalg.solve(lam * np.eye(L.shape[0]) - L, beta)).ravel() + delta

    def sees(e: int, h: np.ndarray, j: int) -> bool:
        a = det_f.index(j)
        weak, strong = flags[e]
        if not (weak[a] and strong[a].all()):
            return False
        V, Sv, ref = Vs[e]
        hh = h.reshape(1, -1)
        return _combo_ok(hh, V, Sv, peak_fn(ref, hh, P), [j], fd_gain_tol) is not None

    # deterministic greedy: row k takes, among the candidates of its space that keep the
    # rows rationally independent, the first that detects a fault no earlier row detects
    rows: list[Row] = []
    hs: list[np.ndarray] = []
    seen: set[int] = set()
    for e in sd:
        sol = sols[e]
        V, Sv, _ = Vs[e]
        pick = None
        prev = np.array([h for e2, h in zip(sd[:len(hs)], hs, strict=True) if e2 == e])
        prev = prev.reshape(-1, sol.dim)
        blocks = fault_blocks(V, Sv, det_f)
        base = [hh[0] for hh in candidates(blocks, sol.dim, 1)]
        if prev.size:
            # rows already taken from this space: also try the part of each candidate
            # orthogonal to them, alone and plus each taken row (so that a fault seen
            # along one direction only can be seen by every row)
            on = np.linalg.qr(prev.T)[0].T  # orthonormal rows spanning prev
            perp = [b - on.T @ (on @ b) for b in base]
            perp = [x / np.linalg.norm(x) for x in perp if np.linalg.norm(x) > 1e-8]
            mixed = [x + p for x in perp for p in prev]
            base = base + perp + [x / np.linalg.norm(x) for x in mixed
                                  if np.linalg.norm(x) > 1e-8]
        for h in base:
            # well separated from the rows taken from the same space (nearly parallel
            # rows would give a numerically degenerate filter)
            if (prev.size and np.linalg.svd(np.vstack([prev, h]), compute_uv=False)[-1]
                    < MIN_ROW_SEPARATION):
                continue
            if max(float(np.linalg.norm(h @ W)) / max(float(np.linalg.norm(W)), 1e-300)
                   for W in blocks) < MIN_RELATIVE_RESPONSE:
                continue  # a row blind to every requested fault is of no use
            row = (sol.L, sol.c, np.tensordot(h, sol.betas, axes=1), h @ sol.deltas)
            cand = rows + [row]
            if _rational_rank(partial(_rows_value, row_eval, cand), P) < len(cand):
                continue
            new = {j for j in det_f if j not in seen and sees(e, h, j)}
            if pick is None or (new and not pick[2]):
                pick = (row, h, new)
            if new or len(seen) == len(det_f):
                break
        if pick is None:
            return None
        rows.append(pick[0])
        hs.append(pick[1])
        seen |= pick[2]
    if seen != set(det_f):
        return None
    hd = np.empty(rdim, dtype=object)
    for k, h in enumerate(hs):
        hd[k] = h
    rows_ref = []
    for e, h in zip(sd, hs, strict=True):
        ref = Vs[e][2]
        rows_ref.append((ref.L, ref.c, np.tensordot(h, ref.betas, axes=1), h @ ref.deltas))
    return (*_stack_rows(rows, rdim, P.M0.shape[0]), hd,
            _stack_rows(rows_ref, rdim, P.M0.shape[0]))


def _stack_rows(rows: Sequence[Row], rdim: int, r_: int) -> Row:
    """Block-diagonal realisation ``(A, B, C, D)`` of rows ``(L, c, beta, delta)``."""
    nst = sum(r[0].shape[0] for r in rows)
    A = sla.block_diag(*[r[0] for r in rows]) if nst else np.zeros((0, 0))
    C = np.zeros((rdim, nst))
    B = np.zeros((nst, r_))
    D = np.zeros((rdim, r_))
    pos = 0
    for k, (L, c, beta, delta) in enumerate(rows):
        e = L.shape[0]
        C[k, pos : pos + e] = c
        B[pos : pos + e] = beta
        D[k] = delta
        pos += e
    return A, B, C, D


def detect_flags(P: DecouplingPencil, pl: Sequence[complex], faults: Sequence[int],
                 lams: Sequence[complex], tol: TolerancePolicy, base_dim: int | None = None,
                 weak_test: bool = True, space: Solutions | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Rank-based detectability of each fault by the degree-``len(pl)`` solution space.

    ``weak[a]``: decoupling fault ``faults[a]`` as well lowers the solution-space
    dimension (i.e. some solution has ``R_fj != 0``); ``strong[a, k]``: adding
    the linear constraint ``n(lam_k) g_j(lam_k) = 0`` lowers it. The tests are
    made on the pole-free polynomial solutions ``n`` (``w = n / d``) of degree
    ``len(pl)``, so only the number of poles matters, not their values. All
    decisions are SVD ranks under the tolerance policy; the strong ones measure the
    constraint on the solution space ``space`` (the degree-``len(pl)`` polynomial
    solutions; computed here unless given) with
    :func:`tvcfdi.lti.nullspace.constraint_is_active`, one small product per fault and
    frequency instead of a new nullspace of the stacked equations.

    With ``weak_test=False`` the weak test is skipped (``weak`` is all True) and only the
    strong flags are computed: a caller that needs strong detection alone loses nothing,
    since ``strong[a, k]`` implies ``weak[a]`` (a solution with ``n(lam) g_j(lam) != 0``
    has ``R_fj != 0``).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> sol = P.solutions([])  # degree 0
    >>> weak, strong = detect_flags(P, [], [0, 1, 2], [0j], TolerancePolicy(), base_dim=sol.dim)
    >>> weak.tolist(), strong.tolist()
    ([True, True, True], [[True], [True], [True]])
    """
    eta = len(pl)
    space = pole_free(space) if space is not None else None
    if space is None and (base_dim is None or lams):
        space = P.space(eta)
    if base_dim is not None:
        base = base_dim
    elif space is not None:
        base = space.dim
    else:  # not reached: the space is computed above when base_dim is None
        raise ValueError("detect_flags needs base_dim or a solution space")
    weak = np.zeros(len(faults), dtype=bool)
    strong = np.zeros((len(faults), len(lams)), dtype=bool)
    if base == 0:
        return weak, strong
    # rank rule of the strong test: reference ||[M0, scale N0]||, the size of the problem
    # as it was posed on the polynomial coefficients (eta + 2 pencils high)
    ref = float(np.linalg.norm(np.hstack([P.M0, P.N0 * P.scale]), 2)) if P.M0.size else 0.0
    r, k = P.M0.shape
    for a, j in enumerate(faults):
        if weak_test:
            # the dimension of a degree-eta space follows from the left minimal indices
            weak[a] = nullspace_dimension(P.with_fault(j).degrees(), eta) < base
        else:
            weak[a] = True
        if not weak[a]:
            continue
        for kk, lam in enumerate(lams):
            if P.fault_pole_at(j, lam):
                continue  # infinite gain at lam: not strong detection (see fault_pole_at)
            b = P.g_at(lam)[:, j]
            if isinstance(space, StateNullspace):
                nex = 1 if np.isrealobj(b) and complex(lam).imag == 0 else 2
                size = max((eta + 2) * k + nex, (eta + 1) * r)
                strong[a, kk] = space.constraint_is_active(b, lam, tol, ref, size)
            else:
                assert space is not None  # computed above whenever there are frequencies
                ex = poly_constraint(b, lam, eta, P.scale)
                strong[a, kk] = constraint_is_active(space, P.M0, P.N0, ex, tol)
    return weak, strong
