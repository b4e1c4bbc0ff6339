"""FDI analysis: structure matrices, achievable specifications and detectability tests.

Definitions (paper Eqs. 24-28, Varga 2017):

* weak structure matrix ``S[i, j] = R_ij(s) != 0`` (:func:`fditspec`);
* strong structure matrix at ``w``: ``S[i, j] = R_ij != 0`` and
  ``|R_ij(jw)| >= fd_gain_tol * ||R_ij||_inf``, for a least-order internal form
  from the synthesis evaluated with a fixed reference denominator, so that the
  decision does not depend on the requested poles (:func:`fdisspec`);
* a fault signature is *achievable* if some stable proper filter decoupling
  ``u`` and ``d`` has exactly that row as its structure (:func:`fdigenspec`).
"""

from __future__ import annotations

import itertools

import control as ct
import numpy as np

from tvcfdi.lti.nullspace import pole_nullspace
from tvcfdi.lti.ss import eval_ss, freq_point, hinfnorm, minreal
from tvcfdi.lti.tolerance import TolerancePolicy

from .model import FDIModel
from .synthesis import (
    FDIFilterIF,
    _basis_degrees,
    _detect_flags,
    _pencils,
    _pole_list,
    _prepare,
    _select,
    strong_gains,
)


def _fault_ss(R) -> ct.StateSpace:
    if isinstance(R, FDIFilterIF):
        s = R.sys
        idx = list(R.faults)
        return ct.ss(s.A, np.asarray(s.B)[:, idx], s.C, np.asarray(s.D)[:, idx], s.dt)
    if isinstance(R, ct.StateSpace):
        return R
    if isinstance(R, ct.TransferFunction):
        return ct.ss(R)
    raise TypeError("R must be an FDIFilterIF or a control.StateSpace of the fault channels")


def _entry(s: ct.StateSpace, i: int, j: int):
    A = np.asarray(s.A, dtype=float)
    return A, np.asarray(s.B, dtype=float)[:, j], np.asarray(s.C, dtype=float)[i], float(
        np.asarray(s.D, dtype=float)[i, j]
    )


def _entry_norms(s: ct.StateSpace) -> np.ndarray:
    p, m = s.noutputs, s.ninputs
    G = np.zeros((p, m))
    for i in range(p):
        for j in range(m):
            A, b, c, d = _entry(s, i, j)
            n = A.shape[0]
            if n == 0:
                G[i, j] = abs(d)
                continue
            Am, Bm, Cm, Dm = minreal(A, b.reshape(n, 1), c.reshape(1, n), [[d]])
            if Am.shape[0] == 0:
                G[i, j] = abs(float(Dm[0, 0]))
            else:
                G[i, j] = hinfnorm(ct.ss(Am, Bm, Cm, Dm, s.dt))
    return G


def fditspec(R, fd_tol: float = 1e-4) -> np.ndarray:
    """Weak structure matrix of an internal form (``True`` where ``R_ij != 0``).

    For an internal form produced by the synthesis (it carries reference
    gains), entry ``(i, j)`` is nonzero when, at one of the stored test points
    ``lam_k``, ``|R_ij(lam_k)| > fd_tol * ||Q_i(lam_k)|| ||G_fj(lam_k)||`` in
    the equilibrated plant coordinates. Since ``R_ij = Q_i G_fj`` the ratio
    lies in ``[0, 1]``; it is invariant to fault, input and output scaling
    and to state transformations. Otherwise (a plain system) entry ``(i, j)``
    is nonzero when ``||R_ij||_inf`` exceeds ``fd_tol`` times the largest peak
    gain of row ``i`` (faults, and noise/aux for an :class:`FDIFilterIF`), or
    ``fd_tol`` if that is below machine precision.

    Parameters
    ----------
    R : FDIFilterIF or control.StateSpace
        Internal form (only its fault inputs are reported) or the fault channels.
    fd_tol : float
        Structural-zero threshold of the tolerance policy.

    Returns
    -------
    ndarray of bool, shape (residuals, faults)

    Examples
    --------
    >>> import control as ct
    >>> fditspec(ct.ss([[-1.0]], [[1.0, 0.0]], [[1.0]], [[0.0, 0.0]])).astype(int).tolist()
    [[1, 0]]
    """
    s = _fault_ss(R)
    if isinstance(R, FDIFilterIF) and R.ref_gain is not None:
        ratio = np.zeros((s.noutputs, s.ninputs))
        for k, lam in enumerate(R.ref_points):
            val = np.abs(eval_ss(s.A, s.B, s.C, s.D, lam))
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.where(R.ref_gain[k] > 0, val / R.ref_gain[k], 0.0)
            ratio = np.maximum(ratio, r)
        return ratio > fd_tol
    G = _entry_norms(s)
    if isinstance(R, FDIFilterIF):
        ref = _entry_norms(R.sys).max(axis=1) if R.sys.ninputs else np.zeros(s.noutputs)
    else:
        ref = G.max(axis=1) if G.size else np.zeros(s.noutputs)
    ref = np.where(ref > 1e3 * np.finfo(float).eps, ref, 1.0)
    return G > fd_tol * ref[:, None]


def fdisspec(R, freq=0.0, fd_tol: float = 1e-4, fd_gain_tol: float = 1e-2) -> np.ndarray:
    """Strong structure matrix at one frequency (or the AND over several).

    ``S[i, j]`` is ``True`` when ``R_ij`` is structurally nonzero and its
    gain at ``jw`` (``e^{jw}``) is not negligible:

    * for an internal form from a least-order synthesis (it carries
      ``ref_w``/``ref_g``): ``R_ij = n_ij / d`` with ``d`` the denominator of
      the requested poles; the test is made on the *reference* internal form
      ``Rref_ij = n_ij / dref`` with the same numerator and all poles at the
      default stability degree (−0.05, or 0.95 discrete):
      ``|Rref_ij(jw)| >= fd_gain_tol * ||Rref_ij||_inf``
      (:func:`~tvcfdi.fdi.synthesis.strong_gains`). This is Varga's convention
      (his tools judge strong detectability on the nullspace basis stabilised
      with the default ``sdeg``, whatever ``poles`` is), so the decision does
      not depend on the requested poles or ``sdeg``. For ``minimal=False`` the
      reference is the filter itself;
    * otherwise (a plain system): ``|R_ij(jw)| >= fd_gain_tol * ||R_ij||_inf``.

    ``inf`` gain at a pole on the axis counts as detected.

    Examples
    --------
    >>> import control as ct
    >>> R = ct.ss(ct.tf([[[1, 0], [1]]], [[[1, 1], [1, 1]]]))
    >>> fdisspec(R, 0.0).astype(int).tolist()
    [[0, 1]]
    """
    s = _fault_ss(R)
    W = fditspec(R, fd_tol)
    out = W.copy()
    use_ref = isinstance(R, FDIFilterIF) and R.ref_w is not None and R.ref_g is not None
    for w in np.atleast_1d(freq):
        lam = freq_point(float(w), s.dt)
        if use_ref:
            val, peak = strong_gains(R, lam)
            with np.errstate(divide="ignore", invalid="ignore"):
                ok = np.where(np.isfinite(peak) & np.isfinite(val),
                              val >= fd_gain_tol * peak, val > 0)
            out &= ok
            continue
        for i, j in zip(*np.nonzero(W), strict=True):
            A, b, c, d = _entry(s, i, j)
            n = A.shape[0]
            try:
                val = abs(complex(eval_ss(A, b.reshape(n, 1), c.reshape(1, n), [[d]], lam)[0, 0]))
            except np.linalg.LinAlgError:
                continue
            if not np.isfinite(val):
                continue
            sij = ct.ss(A, b.reshape(n, 1), c.reshape(1, n), [[d]], s.dt)
            peak = hinfnorm(sij) if n else abs(d)
            if val < fd_gain_tol * peak:
                out[i, j] = False
    return out


def _space_info(pr, dec_f, eta_poles, tol, fd_freq):
    """Nullspace degrees and the decoupling pencil (None if the nullspace is empty)."""
    dec = pr.idd + [pr.ifa[j] for j in dec_f]
    P = _pencils(pr, dec, True, tol)
    degs = _basis_degrees(P, tol)
    if not degs:
        return degs, None
    return degs, P


def _detectable_faults(pr, P, eta, tol, fd_freq, fd_tol, fd_gain_tol, poles=None, sdeg=None,
                       joint=None):
    """Per fault: detectable by some filter of degree ``eta`` (weak, or strong at ``fd_freq``).

    Weak and strong *existence* are rank decisions (:func:`_detect_flags`); for
    strong detection a combination must moreover reach
    ``|Rref_fj(lam)| >= fd_gain_tol ||Rref_fj||_inf`` on the reference
    denominator, exactly as in ``efdsyn``; neither test depends on the values
    of ``poles``/``sdeg`` (only their number, the degree ``eta``, matters). With
    ``joint`` (a list of faults) the result is a single bool: one filter
    detects all of them.
    """
    pl = _pole_list(eta, poles, sdeg, pr.dt)
    lams = [freq_point(w, pr.dt) for w in ([] if fd_freq is None else np.atleast_1d(fd_freq))]
    faults = list(range(len(pr.ifa))) if joint is None else list(joint)
    sol = pole_nullspace(P.M0, P.N0, pl, tol, scale=P.scale)
    weak, strong = _detect_flags(P, pl, faults, lams, tol, base_dim=sol.dim)
    det = weak & strong.all(axis=1)
    if joint is not None:
        if not det.all():
            return False
        return not lams or _select(sol, P, faults, lams, 1, fd_gain_tol, first=True) is not None
    if lams:
        for j in np.nonzero(det)[0]:
            det[j] = _select(sol, P, [j], lams, 1, fd_gain_tol, first=True) is not None
    return det


def fdigenspec(sysf: FDIModel, *, fd_freq=None, fd_tol=1e-4, fd_gain_tol=1e-2, atol=0.0,
               rtol=None, poles=None, sdeg=None) -> np.ndarray:
    """All achievable fault signatures (weak, or strong at ``fd_freq``).

    For every subset ``Z`` of faults the nullspace of ``[[Gu, Gd, Gf_Z], [I, 0, 0]]``
    is computed; the faults outside ``Z`` that some vector of that nullspace
    detects form the achievable (weak) signature; its zeros are faults decoupled
    exactly. With ``fd_freq`` a weak signature is kept only if one filter of that
    nullspace detects all its faults strongly at every frequency, i.e. if
    ``efdisyn`` with that row and ``fd_freq`` succeeds; so the strong signatures
    are a subset of the weak ones. Duplicates and the zero row are removed.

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
    tol = TolerancePolicy(atol=atol, rtol=rtol, fd_tol=fd_tol)
    pr = _prepare(sysf)
    mf = len(pr.ifa)
    sigs = set()
    for r in range(mf):
        for Z in itertools.combinations(range(mf), r):
            degs, pen = _space_info(pr, list(Z), None, tol, fd_freq)
            if not degs:
                continue
            det = _detectable_faults(pr, pen, max(degs), tol, None, fd_tol, fd_gain_tol,
                                     poles, sdeg)
            det[list(Z)] = False
            if not det.any():
                continue
            sig = tuple(int(x) for x in det)
            if sig in sigs:
                continue
            if fd_freq is not None and not _detectable_faults(
                    pr, pen, max(degs), tol, fd_freq, fd_tol, fd_gain_tol, poles, sdeg,
                    joint=[j for j in range(mf) if det[j]]):
                continue
            sigs.add(sig)
    rows = sorted(sigs, reverse=True)
    return np.array(rows, dtype=int).reshape(len(rows), mf)


def fdichkspec(sysf: FDIModel, SFDI, *, minimal=True, fd_freq=None, fd_tol=1e-4,
               fd_gain_tol=1e-2, atol=0.0, rtol=None, poles=None, sdeg=None):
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
    tol = TolerancePolicy(atol=atol, rtol=rtol, fd_tol=fd_tol)
    pr = _prepare(sysf)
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
        if not degs or not det_idx:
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


def fdiscond(R, SFDI=None, freq=None):
    """Fault sensitivity condition numbers of each residual.

    For row ``i`` and the faults ``j`` with ``SFDI[i, j] = 1`` (default: the
    weak structure of ``R``) the gains ``g_ij`` are ``||R_ij||_inf`` or, if
    ``freq`` is given, ``min_w |R_ij(jw)|``. Returns ``(scond, beta, gamma)``
    with ``beta_i = min_j g_ij``, ``gamma_i = max_j g_ij`` and
    ``scond_i = beta_i / gamma_i`` (1 is ideal).

    Examples
    --------
    >>> import control as ct
    >>> R = ct.ss([[-1.0]], [[1.0, 2.0]], [[1.0]], [[0.0, 0.0]])
    >>> [round(float(x[0]), 6) for x in fdiscond(R)]
    [0.5, 1.0, 2.0]
    """
    s = _fault_ss(R)
    S = fditspec(s) if SFDI is None else np.atleast_2d(np.asarray(SFDI)).astype(bool)
    p = s.noutputs
    scond, beta, gamma = np.zeros(p), np.zeros(p), np.zeros(p)
    for i in range(p):
        g = []
        for j in np.nonzero(S[i])[0]:
            A, b, c, d = _entry(s, i, j)
            n = A.shape[0]
            sij = ct.ss(A, b.reshape(n, 1), c.reshape(1, n), [[d]], s.dt)
            if freq is None:
                g.append(hinfnorm(sij) if n else abs(d))
            else:
                vals = [abs(complex(eval_ss(A, b.reshape(n, 1), c.reshape(1, n), [[d]],
                                            freq_point(w, s.dt))[0, 0]))
                        for w in np.atleast_1d(freq)]
                g.append(min(vals))
        if g:
            beta[i], gamma[i] = min(g), max(g)
            scond[i] = beta[i] / gamma[i] if gamma[i] > 0 else 0.0
    return scond, beta, gamma


def detectable_faults(sysf: FDIModel, *, fd_freq=None, fd_tol=1e-4, fd_gain_tol=1e-2,
                      atol=0.0, rtol=None, poles=None, sdeg=None) -> np.ndarray:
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
    tol = TolerancePolicy(atol=atol, rtol=rtol, fd_tol=fd_tol)
    pr = _prepare(sysf)
    degs, pen = _space_info(pr, [], None, tol, fd_freq)
    if not degs:
        return np.zeros(len(pr.ifa), dtype=bool)
    return np.asarray(_detectable_faults(pr, pen, max(degs), tol, fd_freq, fd_tol, fd_gain_tol,
                                         poles, sdeg), dtype=bool)


def is_fault_detectable(sysf: FDIModel, *, fd_tol=1e-4, atol=0.0, rtol=None) -> bool:
    """Complete fault detectability (Eq. 24): ``rank[Gd Gf_j] > rank Gd`` for every fault.

    Examples
    --------
    >>> import control as ct
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss([[-1.0]], [[1.0]], [[1.0], [1.0]], [[0.0], [0.0]])
    >>> is_fault_detectable(fdimodset(G, controls=[0], faults_sen=[0, 1]))
    True
    """
    return bool(fdigenspec(sysf, fd_tol=fd_tol, atol=atol, rtol=rtol).any(axis=0).all()) if len(
        sysf.faults) else False


def is_strongly_detectable(sysf: FDIModel, freqs=0.0, *, fd_tol=1e-4, fd_gain_tol=1e-2,
                           atol=0.0, rtol=None, poles=None, sdeg=None) -> bool:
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
    tol = TolerancePolicy(atol=atol, rtol=rtol, fd_tol=fd_tol)
    pr = _prepare(sysf)
    degs, pen = _space_info(pr, [], None, tol, freqs)
    if not degs:
        return False
    det = _detectable_faults(pr, pen, max(degs), tol, freqs, fd_tol, fd_gain_tol, poles, sdeg)
    return bool(det.all())


def is_weakly_isolable(sysf: FDIModel, SFDI=None, **kw) -> bool:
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
    rd, _, _ = fdichkspec(sysf, S, fd_freq=None, **kw)
    return bool((rd > 0).all())


def is_strongly_isolable(sysf: FDIModel, SFDI=None, freqs=0.0, **kw) -> bool:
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
    rd, _, _ = fdichkspec(sysf, S, fd_freq=freqs, **kw)
    return bool((rd > 0).all())
