"""Exact fault detection (and isolation) synthesis with the nullspace method.

Implements ``efdsyn`` (one filter, complete detection) and ``efdisyn`` (a bank
of filters, one per row of a structure matrix) following Varga's nullspace
method (see ``docs/fdi.md``):

1. the filter ``Q = [Q_y, Q_u]`` must be a left annihilator of
   ``G_e = [[Gu, Gd, Gf_dec], [I, 0, 0]]`` (``Gf_dec`` the faults to decouple);
2. a least-order combination of nullspace vectors that is sensitive to the
   faults to detect is selected (degrees tried in increasing order of the left
   minimal indices);
3. the poles of the filter are assigned (``poles``/``sdeg``), which for the
   least-order vector is done exactly with a pole-constrained nullspace
   equation (equivalent to a minimum dynamic cover followed by a left coprime
   factorisation), and with an output-injection left coprime factorisation
   for the full basis (``minimal=False``).

Every returned filter is verified: decoupling of ``u``, ``d`` and the
decoupled faults is checked at several frequencies and the structure matrix is
recomputed; a violation raises :class:`FDINumericalError`. A request that the
plant cannot meet raises :class:`FDIInfeasibleError` (both are
:class:`FDISynthesisError`, see :mod:`tvcfdi.fdi.errors`).

The decoupling pencil and the test points are in :mod:`tvcfdi.fdi.pencils`, the detection
tests and the selection of combinations in :mod:`tvcfdi.fdi.selection`, the structure matrices
used for the verification in :mod:`tvcfdi.fdi.performance` (shared with
:mod:`tvcfdi.fdi.analysis`, which this module never imports).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any, NoReturn

import control as ct
import numpy as np
import numpy.typing as npt

from tvcfdi.lti.nullspace import (
    StateNullspace,
    annihilator_equations,
    nullspace_dimension,
    observable_pair,
    refine_toward_null,
    system_pencil_states,
)
from tvcfdi.lti.pencil import glnull, pencil_rank
from tvcfdi.lti.ss import eval_ss, freq_point, glcf, minimal_part, minreal
from tvcfdi.lti.threads import single_blas_thread
from tvcfdi.lti.tolerance import TolerancePolicy, default_rtol

from .errors import FDIInfeasibleError, FDINumericalError, FDISynthesisError
from .model import FDIModel
from .objects import FDIFilter, FDIFilterIF, Realization, SynthesisInfo
from .options import DEFAULTS, FDIOptions
from .pencils import (
    DecouplingPencil,
    PreparedModel,
    TimeStep,
    basis_degrees,
    check_poles,
    decoupling_pencil,
    default_sdeg,
    is_discrete,
    plant_points,
    pole_list,
    prepare,
)
from .performance import Frequencies, fdisspec, fditspec, strong_gains
from .selection import (
    MIN_RELATIVE_RESPONSE,
    best_gain,
    best_strong_ratio,
    candidates,
    check_combination,
    check_full_basis,
    detect_flags,
    fault_blocks,
    peak_fn,
    safe_peak,
    select_combination,
    select_full_basis,
    sequential_rows,
    solution_values,
)

__all__ = [
    "SYNTHESIS_OPTIONS",
    "FDIFilter",
    "FDIFilterIF",
    "SynthesisInfo",
    "efdisyn",
    "efdsyn",
    "strong_gains",
]

#: acceptance of a filter: the relative decoupling residual
#: ``||Q(lam) G_e(lam)|| / (||Q(lam)|| ||G_e(lam)||)`` at three plant-scaled test points must not
#: exceed this (else :class:`FDINumericalError`, "internal check failed")
DECOUPLING_TOL = 1e-7
#: the least-squares polish of the filter rows (:func:`_polish`) is applied only when its
#: correction is at most this fraction of the rows (a larger one would not be a polish)
POLISH_MAX_CORRECTION = 1e-6
#: up to this many unknowns ``(n_f + q) r`` the polish solves the dense Kronecker form of the
#: conditions (as validated on the TVC models); above it the reduced Sylvester form, ``O(n^3)``
DENSE_POLISH_MAX = 400


def _freqs(fd_freq: Frequencies | None) -> list[float]:
    if fd_freq is None:
        return []
    return [float(w) for w in np.atleast_1d(fd_freq)]


def _design(
    pr: PreparedModel,
    dec_f: list[int],
    det_f: list[int],
    *,
    sdeg: float | None,
    smarg: float | None,
    poles: npt.ArrayLike | None,
    rdim: int | None,
    nullspace: bool,
    minimal: bool,
    fd_freq: Frequencies | None,
    fd_tol: float,
    fd_gain_tol: float,
    tol: TolerancePolicy,
    simple: bool = False,
    hdesign: np.ndarray | None = None,
) -> tuple[Realization, Realization, list[int], Any, float,
           tuple[Realization, Realization]]:
    dec = pr.idd + [pr.ifa[j] for j in dec_f]
    P = decoupling_pencil(pr, dec, nullspace, tol)
    M0, N0, Tq = P.M0, P.N0, P.Tq
    n = P.nc
    degs = basis_degrees(P, tol)
    fnames = [pr.names_in[pr.ifa[j]] for j in range(len(pr.ifa))]
    if not degs:
        dn = ", ".join(fnames[j] for j in dec_f)
        raise FDIInfeasibleError(
            "no residual generator exists: the left nullspace of [Gu Gd"
            + (f" Gf({dn})" if dn else "")
            + "; I 0] is empty (rank [Gd"
            + (f" Gf({dn})" if dn else "")
            + "] equals the number of outputs)",
            faults=[fnames[j] for j in det_f],
        )
    freqs = _freqs(fd_freq)
    lams = [freq_point(w, pr.dt) for w in freqs]
    if minimal:
        rdim_ = 1 if rdim is None else int(rdim)
        if rdim_ > len(degs):
            raise FDIInfeasibleError(
                f"rdim={rdim_} exceeds the nullspace dimension {len(degs)}"
            )
        cand = sorted(set(degs))
        cand = [e for e in cand if sum(d <= e for d in degs) >= rdim_]
        result = None
        seq = None
        weak_only = None  # a degree whose solutions pass all but the weak structure test
        if hdesign is not None:
            eta = _hdesign_degree(hdesign, degs)
            sol, pl = _realized_space(P, eta, poles, sdeg, smarg, pr.dt)
            _hdesign_verdict(check_combination(sol, P, det_f, lams, hdesign, fd_gain_tol),
                             f"of the degree-{eta} solution space", fnames)
            result = (eta, sol, hdesign)
            cand = []
        elif rdim_ > 1:
            seq = sequential_rows(P, degs, rdim_, poles, sdeg, smarg, det_f, lams, tol, fd_gain_tol)
            if seq is not None:
                cand = []  # done
        for eta in cand:
            sol, pl = _realized_space(P, eta, poles, sdeg, smarg, pr.dt)
            weak, strong = detect_flags(P, pl, det_f, lams, tol, base_dim=sol.dim, space=sol)
            if not (weak.all() and strong.all()):
                continue
            res = select_combination(sol, P, det_f, lams, rdim_, fd_gain_tol,
                                     weak_structure=True)
            if res is not None:
                result = (eta, sol, res)
                break
            if weak_only is None and select_combination(sol, P, det_f, lams, rdim_,
                                                         fd_gain_tol, first=True) is not None:
                weak_only = eta
        if result is None and seq is None and weak_only is not None:
            raise FDINumericalError(
                f"the solutions of degree {weak_only} detect every fault of "
                f"{[fnames[j] for j in det_f]} by the rank tests and the gain threshold (as "
                "fdichkspec/fdigenspec say), but every combination tried sees some of them below "
                f"fd_tol = {fd_tol:g} of the filter's gain at all test points, so the returned "
                "filter would fail its weak structure check; pass a smaller fd_tol",
                faults=[fnames[j] for j in det_f])
        if seq is not None:
            AQ, Bw, CQ, Dw, h, wref = seq
            tcond = 1.0
        else:
            if result is None:
                _explain_infeasible(P, det_f, freqs, lams, fnames, tol, degs, poles, sdeg,
                                    fd_gain_tol)
            eta, sol, h = result
            L, c = sol.L, sol.c
            W = np.einsum("kq,qer->ker", h, sol.betas)  # rdim x eta x r
            Dw = h @ sol.deltas  # rdim x r
            AQ = np.kron(np.eye(rdim_), L)
            CQ = np.kron(np.eye(rdim_), c)
            Bw = W.reshape(rdim_ * eta, W.shape[2])
            tcond = float(np.linalg.cond(h)) if h.size else 1.0
            ref = solution_values(sol, P, [])[2]
            Wr = np.einsum("kq,qer->ker", h, ref.betas)
            wref = (np.kron(np.eye(rdim_), ref.L), Wr.reshape(rdim_ * eta, Wr.shape[2]),
                    np.kron(np.eye(rdim_), ref.c), h @ ref.deltas)
    elif simple:
        nv = len(degs)
        rdim_ = nv if rdim is None else int(rdim)
        if rdim_ > nv:
            raise FDIInfeasibleError(f"rdim={rdim_} exceeds the nullspace dimension {nv}")
        seq = sequential_rows(P, degs, rdim_, poles, sdeg, smarg, det_f, lams, tol, fd_gain_tol)
        if seq is None:
            _explain_infeasible(P, det_f, freqs, lams, fnames, tol, degs, poles, sdeg,
                                fd_gain_tol)
        AQ, Bw, CQ, Dw, h, wref = seq
        tcond = 1.0
    else:
        ln = glnull(M0[:n, :n], M0[:n, n:], M0[n:, :n], M0[n:, n:], tol=tol)
        Aq, Bq, Cq, Dq = ln.standard()
        if Aq.shape[0]:
            # Varga's convention: `poles` assigns all basis poles; otherwise the poles
            # not inside the margin `smarg` (default: sdeg) are moved to `sdeg`
            sd = default_sdeg(pr.dt) if sdeg is None else float(sdeg)
            if poles is not None:
                pl = pole_list(Aq.shape[0], poles, sdeg, pr.dt)
                check_poles(pl, smarg, pr.dt)
                (Aq, Bq, Cq, Dq), _, _ = glcf(Aq, Bq, Cq, Dq, poles=pl, dt=pr.dt)
            else:
                check_poles([sd], None, pr.dt)
                sm = sd if smarg is None else float(smarg)
                (Aq, Bq, Cq, Dq), _, _ = glcf(Aq, Bq, Cq, Dq, smarg=sm, sdeg=sd, dt=pr.dt)
        nv = ln.nvec
        rdim_ = nv if rdim is None else int(rdim)
        if rdim_ > nv:
            raise FDIInfeasibleError(f"rdim={rdim_} exceeds the nullspace dimension {nv}")
        if hdesign is not None:
            if hdesign.shape[1] != nv:
                raise ValueError(
                    f"hdesign has {hdesign.shape[1]} columns; with minimal=False its columns "
                    f"refer to the {nv} rows of the full proper nullspace basis")
            h = hdesign
            _hdesign_verdict(check_full_basis(Aq, Bq, Cq, Dq, P, det_f, lams, h, fd_gain_tol),
                             "of the full nullspace basis", fnames)
        else:
            h = select_full_basis(Aq, Bq, Cq, Dq, P, det_f, lams, rdim_, fd_gain_tol)
        if h is None:
            _explain_infeasible(P, det_f, freqs, lams, fnames, tol, degs, poles, sdeg,
                                fd_gain_tol)
        AQ, Bw, CQ, Dw = Aq, Bq, h @ Cq, h @ Dq
        tcond = float(np.linalg.cond(h))
        wref = (AQ, Bw, CQ.copy(), Dw)  # no pole-free form: the filter itself
    Bw, Dw = _polish(AQ, Bw, CQ, Dw, M0, N0)
    # assemble Q and R (internal form over [f w aux]): R_x = w g_x (series with the
    # part of the plant not controllable from [u, dec])
    cols_in = pr.ifa + pr.iw + pr.iaux
    b_c, b_uc = P.cols(pr.B[:, cols_in], pr.D[:, cols_in])
    nw, nuc = AQ.shape[0], P.A_uc.shape[0]
    AR = np.block([[AQ, Bw @ P.H], [np.zeros((nuc, nw)), P.A_uc]])
    BR = np.vstack([Bw @ b_c, b_uc])
    CR = np.hstack([CQ, Dw @ P.H])
    DR = Dw @ b_c
    # undo the equilibration: y_s = y / row_scale, inputs_s = col_scale * inputs
    sq = np.concatenate([1.0 / pr.row_scale, pr.col_scale[pr.iu]])
    BQ, DQ = (Bw @ Tq) * sq, (Dw @ Tq) * sq
    sr = pr.col_scale[cols_in]
    BR, DR = BR * sr, DR * sr
    eta_q = AQ.shape[0] // max(CQ.shape[0], 1) if minimal or simple else AQ.shape[0]
    # the poles of R are the filter's (stable by construction) and the modes of A_uc it
    # sees: only an unstable mode of A_uc needs the factor (the eigenvalues of the joint
    # realisation are not a safe test: a multiple filter pole, e.g. all at sdeg, is computed
    # with an error of order eps^(1/multiplicity) and can show on the wrong side)
    stab = None
    if nuc and _outside(P.A_uc, pr.dt, _margin(P.A_uc, float(np.linalg.norm(AR, 2)),
                                                 tol)).size:
        stab = _stabilize_rows(
            AR, np.hstack([np.vstack([BQ, np.zeros((nuc, BQ.shape[1]))]), BR]), CR,
            np.hstack([DQ, DR]), BQ.shape[1], tol, pr.dt,
            _stabilizing_pole(eta_q, poles, sdeg, pr.dt))
    if stab is not None:
        # Varga's stable internal form: [Q R] <- M [Q R] (M stable, its zeros at the poles
        # of R on or right of the boundary); Q gets those states, R none of its unstable ones
        (AQ, BQ, CQ, DQ), (AR, BR, CR, DR), Mrows = stab
        wref = _fold_factor(wref, Mrows)
    # normalisation: largest fault-channel peak gain of each row = 1, and the sign fixed
    # (docs/fdi.md, Conventions: the largest detected-fault gain at the first detection
    # frequency, else at DC, else at the first plant test point where it is real enough, > 0)
    sign_pts = [freq_point(freqs[0] if freqs else 0.0, pr.dt)] + list(P.pts)
    for k in range(CQ.shape[0]):
        g = 0.0
        for j in det_f:
            g = max(g, safe_peak(AR, BR[:, [j]], CR[[k]], DR[[k]][:, [j]], pr.dt))
        sc = 1.0 / g if g > 0 and np.isfinite(g) else 1.0
        sc *= _residual_sign(AR, BR[:, det_f], CR[[k]] * sc, DR[[k]][:, det_f] * sc, sign_pts,
                            fd_tol)
        CQ[k] *= sc
        DQ[k] *= sc
        CR[k] *= sc
        DR[k] *= sc
    Aq_m, Bq_m, Cq_m, Dq_m = minreal(AQ, BQ, CQ, DQ)
    Ar_m, Br_m, Cr_m, Dr_m = minreal(AR, BR, CR, DR)
    # strong-structure reference (scale-free ratios, so no normalisation needed):
    # Rref_f = wref g on the pencil coordinates
    mf = len(pr.ifa)
    ref = (wref, (P.A_uc, P.H, b_c[:, :mf] * sr[:mf], b_uc[:, :mf] * sr[:mf]))
    return (Aq_m, Bq_m, Cq_m, Dq_m), (Ar_m, Br_m, Cr_m, Dr_m), degs, h, tcond, ref


def _realized_space(P: DecouplingPencil, eta: int, poles: npt.ArrayLike | None,
                    sdeg: float | None, smarg: float | None, dt: TimeStep
                    ) -> tuple[Any, list[complex]]:
    """The degree-``eta`` solution space realised with the filter poles, and those poles.

    Without requested poles a state-space (high-degree) space keeps the stable poles of its
    coordinates (a staircase row's own, or the reference chain's) and the others are moved into
    the margin (after Varga's convention; :meth:`StateNullspace.stabilized`); otherwise the
    poles of :func:`pole_list` are assigned. The numerators, hence the meaning of a
    combination ``h`` of the solutions, do not depend on the poles.
    """
    sp = P.space(eta)
    if poles is None and isinstance(sp, StateNullspace):
        sd = default_sdeg(dt) if sdeg is None else float(sdeg)
        check_poles([sd], smarg, dt)
        sol = sp.stabilized(sd, sd if smarg is None else float(smarg), is_discrete(dt))
        return sol, list(np.linalg.eigvals(sol.L))
    pl = pole_list(eta, poles, sdeg, dt)
    check_poles(pl, smarg, dt)
    return P.solutions(pl), pl


def _hdesign_degree(H: np.ndarray, degs: list[int]) -> int:
    """The degree whose solution space ``hdesign`` combines: the one of dimension
    ``H.shape[1]`` (the dimension grows strictly with the degree over the left minimal indices,
    so it is unique); a ``ValueError`` lists the admissible column counts otherwise."""
    dims = {nullspace_dimension(degs, e): e for e in sorted(set(degs))}
    q = H.shape[1]
    if q not in dims:
        raise ValueError(
            f"hdesign has {q} columns; its columns refer to the solution space of one degree "
            "eta (the nullspace rows of McMillan degree <= eta, as info.hdesign), whose "
            "dimension for this plant and structure row is one of "
            + ", ".join(f"{d} (eta = {e})" for d, e in sorted(dims.items())))
    if H.shape[0] > q:
        raise ValueError(f"hdesign has {H.shape[0]} rows, more than the dimension {q} of "
                         f"the degree-{dims[q]} solution space")
    return dims[q]


def _hdesign_verdict(bad: tuple[int, str] | None, space: str, fnames: list[str]) -> None:
    """Raise for a design matrix that fails the detection tests (``bad`` from
    :func:`~tvcfdi.fdi.selection.check_combination`): :class:`FDIInfeasibleError` naming the
    fault it does not detect, :class:`FDISynthesisError` for rationally dependent rows."""
    if bad is None:
        return
    j, why = bad
    if j < 0:
        raise FDISynthesisError(f"the rows of hdesign {space} give no rdim-row filter: {why}")
    raise FDIInfeasibleError(f"the combination hdesign {space} does not detect fault "
                             f"'{fnames[j]}' ({why})", faults=[fnames[j]])


def _as_hdesign(h: npt.ArrayLike | None, rdim: int | None) -> np.ndarray | None:
    """Validate one design matrix: a real 2-D array (a 1-D one is one row) of full row rank,
    with ``rdim`` rows if ``rdim`` is given; ``None`` passes."""
    if h is None:
        return None
    H = np.asarray(h, dtype=float)
    if H.ndim == 1:
        H = H.reshape(1, -1)
    if H.ndim != 2 or H.size == 0:
        raise ValueError(f"hdesign must be a nonempty 2-D array, got shape {H.shape}")
    if not np.all(np.isfinite(H)):
        raise ValueError("hdesign must be finite")
    if rdim is not None and H.shape[0] != rdim:
        raise ValueError(f"hdesign has {H.shape[0]} rows; rdim = {rdim} requires {rdim}")
    if np.linalg.matrix_rank(H) < H.shape[0]:
        raise ValueError(f"hdesign must have full row rank ({H.shape[0]}), its rank is "
                         f"{np.linalg.matrix_rank(H)}")
    return H


def _as_rdim(rdim: object) -> int | None:
    """Validate ``rdim``: ``None`` or a positive integer."""
    if rdim is None:
        return None
    if isinstance(rdim, bool) or not isinstance(rdim, int | np.integer) or rdim < 1:
        raise ValueError(f"rdim must be a positive integer, got {rdim!r}")
    return int(rdim)


def _per_row(value: object, nb: int, name: str) -> list[int | None]:
    """``rdim`` of :func:`efdisyn`: ``None``, one positive integer for every row, or a
    sequence of one per row (``None`` entries allowed); ``ValueError`` otherwise."""
    if value is None or isinstance(value, int | np.integer) and not isinstance(value, bool):
        return [_as_rdim(value)] * nb
    vals = list(np.ravel(np.asarray(value, dtype=object)))
    if len(vals) != nb:
        raise ValueError(f"{name} has {len(vals)} entries; SFDI has {nb} rows (one each)")
    return [_as_rdim(v) for v in vals]


def _per_row_hdesign(hdesign: object, nb: int) -> list[Any]:
    """``hdesign`` of :func:`efdisyn`: ``None``, one 2-D ``ndarray`` for every row, or a
    list/tuple of one entry per row (each ``None`` or array_like; validated by row)."""
    if hdesign is None:
        return [None] * nb
    if isinstance(hdesign, np.ndarray):
        if hdesign.ndim != 2:
            raise ValueError("hdesign must be a 2-D ndarray (the same design for every row) or "
                             f"a list with one entry per row of SFDI, got shape {hdesign.shape}")
        return [hdesign] * nb
    if not isinstance(hdesign, list | tuple):
        raise ValueError("hdesign must be a 2-D ndarray or a list/tuple with one entry per row "
                         f"of SFDI, got {type(hdesign).__name__}")
    if len(hdesign) != nb:
        raise ValueError(f"hdesign has {len(hdesign)} entries; SFDI has {nb} rows (one each)")
    return list(hdesign)


def _residual_sign(A: np.ndarray, B: np.ndarray, c: np.ndarray, d: np.ndarray,
                  points: list[complex], fd_tol: float) -> float:
    """The sign (``+1.0`` or ``-1.0``) that fixes the sign convention of one residual row.

    ``(A, B, c, d)`` is the row of the internal form over its detected fault columns, already
    scaled to unit largest peak gain. At the first of ``points`` where the entry of largest
    modulus, ``v``, has ``|Re v| > fd_tol`` (the row seeing its faults there, and not in
    quadrature), the sign is that of ``Re v``, so that this entry becomes positive; a point
    that is a pole of the row is skipped. ``+1.0`` when no point decides. The points are the
    first detection frequency (``s = j w``, ``z = e^{j w}``; DC without ``fd_freq``), where
    ``v`` is real, then the plant test points (complex, off the axis).

    Examples
    --------
    >>> import numpy as np
    >>> A, B = -np.eye(1), np.array([[1.0, -3.0]])  # [1, -3] / (s + 1)
    >>> _residual_sign(A, B, np.ones((1, 1)), np.zeros((1, 2)), [0j], 1e-4)
    -1.0
    """
    for lam in points:
        try:
            v = eval_ss(A, B, c, d, lam).ravel()
        except np.linalg.LinAlgError:
            continue
        if not v.size or not np.all(np.isfinite(v)):
            continue
        x = float(v[int(np.argmax(np.abs(v)))].real)
        if abs(x) > fd_tol:
            return 1.0 if x > 0 else -1.0
    return 1.0


def _stabilizing_pole(eta: int, poles: npt.ArrayLike | None, sdeg: float | None,
                      dt: TimeStep) -> float:
    """Pole given to the modes moved by :func:`_stabilize_rows`: the next one of the pole list
    after the filter's own ``eta`` (``sdeg``, else the last real requested pole, else the
    default stability degree), real part only."""
    return float(np.real(pole_list(eta + 1, poles, sdeg, dt)[-1]))


def _margin(A: np.ndarray, ref: float, tol: TolerancePolicy) -> float:
    """Distance from the boundary below which a pole counts as on it (the rank rule's
    threshold relative to ``ref``, the norm of the whole joint realisation)."""
    return tol.threshold(max(ref, float(np.linalg.norm(A, 2)) if A.size else 0.0),
                         max(A.shape[0], 1))


def _outside(A: np.ndarray, dt: TimeStep, thr: float) -> np.ndarray:
    """Eigenvalues of ``A`` strictly outside the stability boundary (by more than ``thr``)."""
    ev = np.linalg.eigvals(A) if A.shape[0] else np.zeros(0, dtype=complex)
    if is_discrete(dt):
        return ev[np.abs(ev) > 1.0 + thr]
    return ev[ev.real > thr]


def _stabilize_rows(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, nq: int,
                    tol: TolerancePolicy, dt: TimeStep, target: float
                    ) -> tuple[Realization, Realization, list[Realization | None]] | None:
    """Left coprime factor of every row of the joint realisation ``[Q R] = (A, B, C, D)``.

    ``B``/``D`` columns: the ``nq`` inputs of ``Q`` then those of ``R``. For each row whose
    minimal realisation (orthogonal, :func:`tvcfdi.lti.ss.minimal_part`) has poles strictly
    outside the stability boundary (by more than the rank rule's threshold), ``[Q_k R_k] =
    m_k^{-1} [N_Qk N_Rk]`` by output injection (:func:`tvcfdi.lti.ss.glcf`, those poles moved
    to ``target``), and the row is replaced by ``[N_Qk N_Rk] = m_k [Q_k R_k]``: ``m_k`` is a
    stable scalar with zeros at the moved poles, so decoupling, the weak structure and the
    strong structure at every real frequency are kept, and ``R`` has no unstable pole.
    Poles *on* the boundary are left alone (see docs/fdi.md, Limitations). Returns ``None``
    when no row needs it, else ``(Q, R, factors)`` with ``factors[k]`` the realisation of
    ``m_k`` (``None`` for a row left alone).
    """
    ref = float(np.linalg.norm(A, 2)) if A.size else 0.0
    rows: list[Realization] = []
    factors: list[Realization | None] = []
    changed = False
    for k in range(C.shape[0]):
        Am, Bm, Cm, Dm = minimal_part(A, B, C[[k]], D[[k]], tol)
        thr = _margin(Am, ref, tol)
        if Am.shape[0] and _outside(Am, dt, thr).size:
            smarg = 1.0 + thr if is_discrete(dt) else thr
            with warnings.catch_warnings():
                # sb01bd's note on the size of the injection gain: the result is checked
                # below and by the decoupling/structure checks of every returned filter
                warnings.filterwarnings("ignore", message=r"(?s).*numerical stability condition")
                (An, Bn, Cn, Dn), Mf, _ = glcf(Am, Bm, Cm, Dm, dt=dt, sdeg=target,
                                               smarg=smarg)
            if _outside(An, dt, thr).size:
                raise FDINumericalError("the stabilisation of the internal form failed "
                                        "(unstable poles remain)")
            rows.append((An, Bn, Cn, Dn))
            factors.append(Mf)
            changed = True
        else:
            rows.append((Am, Bm, Cm, Dm))  # its minimal part: no mode it cannot see
            factors.append(None)
    if not changed:
        return None
    At, Bt, Ct, Dt = _stack_single_rows(rows, B.shape[1])
    Q = minreal(At, Bt[:, :nq], Ct, Dt[:, :nq])
    R = (At, Bt[:, nq:], Ct, Dt[:, nq:])
    return Q, R, factors


def _fold_factor(wref: Realization, factors: Sequence[Realization | None]) -> Realization:
    """The reference rows ``wref`` (pencil coordinates) premultiplied by the row factors."""
    Aw, Bw, Cw, Dw = wref
    nw = Aw.shape[0]
    blocks = []
    for k, Mf in enumerate(factors):
        if Mf is None:
            blocks.append((Aw, Bw, Cw[[k]], Dw[[k]]))
            continue
        AM, BM, CM, DM = Mf
        nm = AM.shape[0]
        A = np.block([[Aw, np.zeros((nw, nm))], [BM @ Cw[[k]], AM]])
        B = np.vstack([Bw, BM @ Dw[[k]]])
        C = np.hstack([DM @ Cw[[k]], CM])
        blocks.append((A, B, C, DM @ Dw[[k]]))
    return _stack_single_rows(blocks, Bw.shape[1])


def _stack_single_rows(rows: Sequence[Realization], n_in: int) -> Realization:
    """One realisation of single-output rows ``(A_k, B_k, C_k, D_k)`` side by side: ``A``
    block diagonal, ``B`` and ``D`` stacked, row ``k`` of ``C`` reading block ``k``."""
    nx = [r[0].shape[0] for r in rows]
    A = np.zeros((sum(nx), sum(nx)))
    B = np.vstack([r[1] for r in rows]) if sum(nx) else np.zeros((0, n_in))
    C = np.zeros((len(rows), sum(nx)))
    pos = 0
    for k, r in enumerate(rows):
        A[pos:pos + nx[k], pos:pos + nx[k]] = r[0]
        C[k, pos:pos + nx[k]] = r[2]
        pos += nx[k]
    return A, B, C, np.vstack([r[3] for r in rows])


def _polish(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, M0: np.ndarray,
            N0: np.ndarray, steps: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares projection of the rows ``w = C (sI - A)^{-1} B + D`` onto ``w S = 0``.

    For fixed ``(A, C)`` the conditions ``w(s)(M0 - s N0) = 0`` are linear in
    ``(B, D)`` (sufficient, and necessary when ``(A, C)`` is observable):
    ``B M0 - A B N0 = 0``, ``D M0 - C B N0 = 0``, ``D N0 = 0``. They are solved in the reduced
    form of :func:`tvcfdi.lti.nullspace.annihilator_equations`: the state part ``B_x`` is the
    solution of a Sylvester equation in the output part ``B_o`` (so those equations hold to
    rounding), and the smallest correction of ``(B_o, D_o)`` satisfying the small system
    ``K z = 0`` is applied (unknowns in units of their block norms, residual in extended
    precision, :func:`tvcfdi.lti.nullspace.refine_toward_null`). ``O(n^3)`` in the plant order
    (the dense Kronecker form solved before was ``O((n_f r)^3)``). A correction larger than
    ``POLISH_MAX_CORRECTION`` relative (per block) would not be a polish (e.g. ``(A, C)`` not
    observable, or a filter pole on a plant mode, where the Sylvester equation is singular):
    then the rows are returned unchanged. Above ``DENSE_POLISH_MAX`` unknowns rows whose
    equations already hold to the rounding level (``default_rtol`` of the problem size times
    the size of their terms) are returned as they are (the reduced form costs
    ``O(n_f^2 r_o n (n_f + n))``; at ``n = 80`` it was two thirds of ``efdisyn`` and changed
    nothing).
    """
    if (A.shape[0] + D.shape[0]) * B.shape[1] <= DENSE_POLISH_MAX:
        return _polish_dense(A, B, C, D, M0, N0, steps)
    nc = system_pencil_states(M0, N0)
    if nc is None or not (np.any(B) or np.any(D)):
        return B, D
    # the reduced form costs O(n_f^2 r_o n (n_f + n)) (one Sylvester solve per unknown of B_o);
    # rows already at the rounding level of the data (the staircase rows of the state-space
    # route are) have nothing to polish
    res = np.sqrt(np.linalg.norm(B @ M0 - A @ B @ N0) ** 2
                  + np.linalg.norm(D @ M0 - C @ B @ N0) ** 2 + np.linalg.norm(D @ N0) ** 2)
    size = max(M0.shape) + A.shape[0]
    scale_ = (np.linalg.norm(np.vstack([B, D])) * np.linalg.norm(np.hstack([M0, N0]), 2)
              * (1.0 + np.linalg.norm(A, 2) + np.linalg.norm(C, 2)))
    if res <= default_rtol(size) * scale_:
        return B, D
    try:
        eq = annihilator_equations(A, C, M0, nc)
    except (np.linalg.LinAlgError, ValueError):
        return B, D
    T = eq.K
    if T.size == 0 or not np.all(np.isfinite(T)):
        return B, D
    Bo, Do = B[:, nc:], D[:, nc:]
    x0 = np.concatenate([Bo.ravel(), Do.ravel()])
    # unknowns in units of their block norms (B and D differ by (|p|/wc)^eta for fast
    # poles; an unweighted correction would move the small block relatively far)
    nb, nd = np.linalg.norm(Bo), np.linalg.norm(Do)
    w = np.concatenate([np.full(Bo.size, nb if nb > 0 else 1.0),
                        np.full(Do.size, nd if nd > 0 else 1.0)])
    T = T * w
    u, sv, vt = np.linalg.svd(T, full_matrices=False)
    if sv.size == 0 or sv[0] == 0:
        return B, D
    keep = sv > sv[0] * max(T.shape) * np.finfo(float).eps
    u, sv, vt = u[:, keep], sv[keep], vt[keep]
    x = refine_toward_null(T, x0 / w, u, sv, vt, steps) * w
    Bn, Dn = eq.rows(x)
    for new, old in ((Bn, B), (Dn, D)):
        if np.linalg.norm(new - old) > POLISH_MAX_CORRECTION * max(float(np.linalg.norm(old)),
                                                                   1e-300):
            return B, D
    return Bn, Dn


def _polish_dense(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, M0: np.ndarray,
                  N0: np.ndarray, steps: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares projection of the rows ``w = C (sI - A)^{-1} B + D`` onto ``w S = 0``.

    For fixed ``(A, C)`` the conditions ``w(s)(M0 - s N0) = 0`` are linear in
    ``(B, D)`` (sufficient, and necessary when ``(A, C)`` is observable):
    ``B M0 - A B N0 = 0``, ``D M0 - C B N0 = 0``, ``D N0 = 0``. The smallest correction
    of ``(B, D)`` satisfying them is applied (residual in extended precision, as in
    :func:`tvcfdi.lti.nullspace._refine_null`). A correction larger than ``1e-6``
    relative would not be a polish (e.g. ``(A, C)`` not observable): then the rows are
    returned unchanged. The refinement itself is
    :func:`tvcfdi.lti.nullspace.refine_toward_null`, the one used for the null vectors.
    """
    n, r = B.shape
    q, k = D.shape[0], M0.shape[1]
    blocks = [np.hstack([np.kron(np.eye(q), M0.T), np.zeros((q * k, 0))]),
              np.kron(np.eye(q), N0.T)]
    if n:
        top = np.hstack([np.kron(np.eye(n), M0.T) - np.kron(A, N0.T), np.zeros((n * k, q * r))])
        mid = np.hstack([-np.kron(C, N0.T), blocks[0]])
        bot = np.hstack([np.zeros((q * k, n * r)), blocks[1]])
        T = np.vstack([top, mid, bot])
    else:
        T = np.vstack(blocks)
    x0 = np.concatenate([B.ravel(), D.ravel()])
    if T.size == 0 or not np.any(x0):
        return B, D
    # unknowns in units of their block norms (B and D differ by (|p|/wc)^eta for fast
    # poles; an unweighted correction would move the small block relatively far)
    nb, nd = np.linalg.norm(B), np.linalg.norm(D)
    w = np.concatenate([np.full(n * r, nb if nb > 0 else 1.0),
                        np.full(q * r, nd if nd > 0 else 1.0)])
    T = T * w
    x0 = x0 / w
    u, sv, vt = np.linalg.svd(T, full_matrices=False)
    keep = sv > sv[0] * max(T.shape) * np.finfo(float).eps
    u, sv, vt = u[:, keep], sv[keep], vt[keep]
    x = refine_toward_null(T, x0, u, sv, vt, steps)
    if np.linalg.norm(x - x0) > POLISH_MAX_CORRECTION * np.linalg.norm(x0):
        return B, D
    x = x * w
    return x[: n * r].reshape(n, r), x[n * r:].reshape(q, r)


def _explain_infeasible(P: DecouplingPencil, det_f: Sequence[int], freqs: Sequence[float],
                        lams: Sequence[complex], fnames: Sequence[str], tol: TolerancePolicy,
                        degs: Sequence[int], poles: npt.ArrayLike | None, sdeg: float | None,
                        fd_gain_tol: float) -> NoReturn:
    """Raise the typed failure that names the failing fault/frequency.

    :class:`FDIInfeasibleError` when the plant decides it (rank conditions, a pole of
    the fault's channel at a test frequency, the gain threshold), and
    :class:`FDINumericalError` when the plant's own ranks say the request is
    feasible but the computation could not confirm it.
    """
    pr = P.pr
    eta = max(degs)
    pl = pole_list(eta, poles, sdeg, pr.dt)
    weak, strong = detect_flags(P, pl, det_f, lams, tol)
    A, C = pr.A, pr.C
    Bd, Dd = pr.B[:, P.dec], pr.D[:, P.dec]
    for a, j in enumerate(det_f):
        fj = pr.ifa[j]
        Bfj = np.hstack([Bd, pr.B[:, [fj]]])
        Dfj = np.hstack([Dd, pr.D[:, [fj]]])
        if not weak[a]:
            raise FDIInfeasibleError(
                f"fault '{fnames[j]}' is not detectable: rank[Gd Gf_j] = rank Gd "
                "(Gd including the faults to decouple)", faults=[fnames[j]]
            )
        for k, (w, lam) in enumerate(zip(freqs, lams, strict=True)):
            if not strong[a, k]:
                if P.fault_pole_at(j, lam):
                    raise FDIInfeasibleError(
                        f"fault '{fnames[j]}' is not strongly detectable at frequency {w:g}: "
                        f"its channel has a pole there (a plant mode that the fault excites "
                        "and u and the decoupled inputs do not), so its gain at that "
                        "frequency is infinite, which is not strong detection (as in "
                        "Varga's fdisspec); the filters searched keep that pole",
                        faults=[fnames[j]], frequency=w,
                    )
                r1 = pencil_rank(A, Bfj, C, Dfj, lam, tol=tol) - pr.n
                r0 = pencil_rank(A, Bd, C, Dd, lam, tol=tol) - pr.n
                if r1 <= r0:
                    raise FDIInfeasibleError(
                        f"fault '{fnames[j]}' is not strongly detectable at frequency {w:g}: "
                        f"rank[Gd Gf_j]({w:g}) = rank Gd({w:g}) = {r0} (pencil ranks, Gd "
                        "including the faults to decouple)", faults=[fnames[j]], frequency=w,
                    )
                raise FDINumericalError(
                    f"fault '{fnames[j]}': the pencil ranks at frequency {w:g} "
                    f"(rank[Gd Gf_j] = {r1} > rank Gd = {r0}) say it is strongly detectable, "
                    f"but the rank test on the nullspace solutions of degree <= {eta} "
                    "rejects it under the current rank tolerance (numerically borderline "
                    "plant; pass atol/rtol explicitly)", faults=[fnames[j]], frequency=w,
                )
    # rank tests pass: the gain criterion fails for some fault/frequency
    sol = P.solutions(pl)
    for j in det_f:
        for w, lam in zip(freqs, lams, strict=True):
            if select_combination(sol, P, [j], [lam], 1, fd_gain_tol, first=True) is None:
                got = best_strong_ratio(sol, P, j, lam)
                raise FDIInfeasibleError(
                    f"fault '{fnames[j]}' is strongly detectable at frequency {w:g} (rank "
                    f"test passes), but no filter of degree <= {eta} reaches the gain "
                    f"threshold fd_gain_tol={fd_gain_tol:g}: the best gain ratio "
                    f"|R_fj({w:g})| / ||R_fj||_inf found is {got:.3g} (measured over the "
                    "reference denominator, independent of the requested poles); pass "
                    "fd_gain_tol below it to accept such a filter",
                    faults=[fnames[j]], frequency=w,
                )
    # every fault alone passes: report the best joint combination and its weakest fault
    V, Sv, ref = solution_values(sol, P, lams)
    best = None
    for h in candidates(fault_blocks(V, Sv, det_f), sol.dim, 1):
        per = []
        for j in det_f:
            nj = float(np.linalg.norm(h @ V[:, j, :])) / max(float(np.linalg.norm(V[:, j, :])),
                                                             1e-300)
            gj = best_gain(h, Sv, peak_fn(ref, h, P), j) if lams else np.inf
            per.append((min(nj / MIN_RELATIVE_RESPONSE, gj / fd_gain_tol), j, nj, gj))
        worst = min(per)
        if best is None or worst[0] > best[0]:
            best = worst
    what = (f"best combination: fault '{fnames[best[1]]}' has relative response "
            f"{best[2]:.3g} (needs >= 1e-3)"  # MIN_RELATIVE_RESPONSE
            + (f" and gain ratio {best[3]:.3g} (needs >= {fd_gain_tol:g})" if lams else "")
            if best is not None else "the solution space is empty")
    # each fault passes alone, so a generic combination detects all of them weakly: a
    # failure limited by the relative response is numerical; one limited by the gain
    # ratio is the gain threshold (a property of the plant and fd_gain_tol)
    gain_limited = (best is not None and bool(lams)
                    and best[3] / fd_gain_tol < best[2] / MIN_RELATIVE_RESPONSE)
    cls = FDIInfeasibleError if gain_limited else FDINumericalError
    raise cls(
        f"each fault of {[fnames[j] for j in det_f]} is detectable alone by a filter of "
        f"degree <= {eta}, but no combination tried detects them jointly ({what}; the "
        "candidates are deterministic: reweighted max-min directions of the fault "
        "responses and the solution basis); try rdim > 1 or fewer faults per row",
        faults=[fnames[j] for j in det_f],
        frequency=freqs[0] if gain_limited and len(freqs) == 1 else None,
    )


def _check_decoupling(model: FDIModel, Qm: Realization, dec_cols: list[int],
                      tol_rel: float = DECOUPLING_TOL) -> float:
    """Verify ``Q(lam) [G_x; I_u or 0](lam) = 0`` for x in [u, d, f_dec] at test points."""
    A, B, C, D = model.matrices()
    AQ, BQ, CQ, DQ = Qm
    mu = len(model.controls)
    cols = list(model.controls) + dec_cols
    if not cols:
        return 0.0
    worst = 0.0
    for lam in plant_points(A, model.sys.dt, ks=(-1, 0, 1)):
        G = eval_ss(A, B[:, cols], C, D[:, cols], lam)
        Ge = np.vstack([G, np.hstack([np.eye(mu), np.zeros((mu, len(dec_cols)))])])
        Q = eval_ss(AQ, BQ, CQ, DQ, lam)
        err = float(np.linalg.norm(Q @ Ge)) / max(
            float(np.linalg.norm(Q) * np.linalg.norm(Ge)), 1e-300)
        worst = max(worst, err)
    if worst > tol_rel:
        raise FDINumericalError(
            f"internal check failed: decoupling residual {worst:.2e} exceeds {tol_rel:.0e}"
        )
    return worst


def _reference_gains(model: FDIModel, pr: PreparedModel, Qm: Realization
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``||Q_s,i(lam)|| * ||diag(1/row_scale) G_fj(lam)||`` at the test points."""
    A, B, C, D = model.matrices()
    pts = plant_points(A, model.sys.dt)
    sq = np.concatenate([pr.row_scale, 1.0 / pr.col_scale[pr.iu]])
    out = np.zeros((pts.size, Qm[2].shape[0], len(model.faults)))
    for k, lam in enumerate(pts):
        Gf = eval_ss(A, B[:, model.faults], C, D[:, model.faults], lam) / pr.row_scale[:, None]
        qn = np.linalg.norm(eval_ss(Qm[0], Qm[1], Qm[2], Qm[3], lam) * sq, axis=1)
        out[k] = qn[:, None] * np.linalg.norm(Gf, axis=0)[None, :]
    return pts, out


def _make_objects(model: FDIModel, Qm: Realization, Rm: Realization, k: int
                  ) -> tuple[FDIFilter, FDIFilterIF]:
    pr_out = list(model.sys.output_labels)
    un = [model.sys.input_labels[i] for i in model.controls]
    dt = model.sys.dt
    nr = Qm[2].shape[0]
    rn = [f"r{k}" if nr == 1 else f"r{k}_{i + 1}" for i in range(nr)]
    Qs = ct.ss(*Qm, dt, inputs=pr_out + un, outputs=rn)
    cols = model.faults + model.noise + model.aux
    inn = [model.sys.input_labels[i] for i in cols]
    Rs = ct.ss(*Rm, dt, inputs=inn, outputs=rn)
    mf, mw = len(model.faults), len(model.noise)
    R = FDIFilterIF(
        sys=Rs,
        faults=list(range(mf)),
        noise=list(range(mf, mf + mw)),
        aux=list(range(mf + mw, len(cols))),
    )
    return FDIFilter(sys=Qs, outputs_y=pr_out, inputs_u=un), R


def _run(model: FDIModel, dec_f: list[int], det_f: list[int], k: int, opts: dict[str, Any]
         ) -> tuple[FDIFilter, FDIFilterIF, SynthesisInfo]:
    if opts["poles"] is not None:
        observable_pair(list(np.atleast_1d(opts["poles"])))  # validates conjugate pairs

    rdim = _as_rdim(opts["rdim"])
    H = _as_hdesign(opts["hdesign"], rdim)
    if H is not None:
        if opts["simple"]:
            raise ValueError("hdesign is not supported with simple=True (a simple basis has "
                             "one solution space per row)")
        rdim = H.shape[0]
    tol = FDIOptions(atol=opts["atol"], rtol=opts["rtol"], fd_tol=opts["fd_tol"]).tolerance()
    pr = prepare(model)
    try:
        Qm, Rm, degs, h, tcond, sref = _design(
            pr, dec_f, det_f, sdeg=opts["sdeg"], smarg=opts["smarg"], poles=opts["poles"],
            rdim=rdim, nullspace=opts["nullspace"], minimal=opts["minimal"],
            simple=opts["simple"], fd_freq=opts["fd_freq"], fd_tol=opts["fd_tol"],
            fd_gain_tol=opts["fd_gain_tol"], tol=tol, hdesign=H,
        )
    except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:
        # a reduction that broke down (e.g. an inconsistent staircase, a singular
        # solve, a slycot arithmetic failure) on a request the model itself allows
        raise FDINumericalError(
            f"the numerical synthesis failed ({type(exc).__name__}: {exc}); pass atol/rtol "
            "explicitly (a rank decision may be borderline for this plant)",
            faults=[pr.names_in[pr.ifa[j]] for j in det_f],
        ) from exc
    _check_decoupling(model, Qm, [model.faults[j] for j in dec_f])
    Q, R = _make_objects(model, Qm, Rm, k)
    R.ref_points, R.ref_gain = _reference_gains(model, pr, Qm)
    R.ref_w, R.ref_g = sref
    if opts["fd_freq"] is None:
        S = fditspec(R, fd_tol=opts["fd_tol"])
    else:
        S = np.ones((R.sys.noutputs, len(R.faults)), dtype=bool)
        for w in _freqs(opts["fd_freq"]):
            S &= fdisspec(R, fd_freq=w, fd_tol=opts["fd_tol"], fd_gain_tol=opts["fd_gain_tol"])
    Sw = fditspec(R, fd_tol=opts["fd_tol"])
    names = R.fault_names
    for j in range(len(names)):
        if j in det_f and not S[:, j].any():
            raise FDINumericalError(
                f"internal check failed: fault '{names[j]}' not detected by the computed filter",
                faults=[names[j]],
            )
        if j in dec_f and Sw[:, j].any():
            raise FDINumericalError(
                f"internal check failed: fault '{names[j]}' not decoupled by the computed filter",
                faults=[names[j]],
            )
    poles_ = np.linalg.eigvals(Qm[0]) if Qm[0].size else np.zeros(0)
    info = SynthesisInfo(degs=degs, tcond=tcond, S=S, hdesign=h, order=int(Qm[0].shape[0]),
                         poles=poles_)
    return Q, R, info


#: the synthesis options shared by :func:`efdsyn` and :func:`efdisyn`, with defaults
#: (the detection options ``atol``, ``rtol``, ``fd_tol``, ``fd_gain_tol``, ``fd_freq`` from
#: :data:`tvcfdi.fdi.options.DEFAULTS`)
SYNTHESIS_OPTIONS = dict(sdeg=None, smarg=None, poles=None, rdim=None, hdesign=None,
                         nullspace=True, simple=False, minimal=True, **DEFAULTS.as_dict())


def _opts(options: dict[str, Any], unknown: dict[str, Any]) -> dict[str, Any]:
    """The options of one call (its keyword arguments); an unknown name raises ``TypeError``."""
    bad = sorted(unknown)
    if bad:
        raise TypeError(f"unexpected synthesis option(s) {bad}; valid: "
                        f"{sorted(SYNTHESIS_OPTIONS)}")
    return {**SYNTHESIS_OPTIONS, **options}


@single_blas_thread
def efdsyn(sysf: FDIModel, *, sdeg: float | None = None, smarg: float | None = None,
           poles: npt.ArrayLike | None = None, rdim: int | None = None,
           hdesign: npt.ArrayLike | None = None, nullspace: bool = True, simple: bool = False,
           minimal: bool = True, fd_freq: Frequencies | None = DEFAULTS.fd_freq,
           fd_tol: float = DEFAULTS.fd_tol, fd_gain_tol: float = DEFAULTS.fd_gain_tol,
           atol: float = DEFAULTS.atol, rtol: float | None = DEFAULTS.rtol,
           **unknown: Any) -> tuple[FDIFilter, FDIFilterIF, SynthesisInfo]:
    """Exact fault detection filter (complete detection of all faults).

    Parameters
    ----------
    sysf : FDIModel
        Synthesis model (see :func:`fdimodset`).

    Keyword-only options (all optional, defaults as :data:`SYNTHESIS_OPTIONS`; an unknown
    name raises ``TypeError``):

    sdeg : float, optional
        Stability degree: filter poles not given in ``poles`` are placed at
        ``sdeg`` (default ``-0.05``, discrete ``0.95``).
    smarg : float, optional
        Stability margin; requested poles must satisfy ``Re(p) <= smarg``
        (discrete ``|p| <= smarg``; a pole on the margin is accepted, as in
        Varga's tools). With ``minimal=False`` only basis poles outside this
        margin are moved.
    poles : sequence, optional
        Desired filter poles (complex ones with their conjugates). If fewer
        than the filter order, the rest go to ``sdeg`` (or the last real pole).
    rdim : int, optional
        Number of residual outputs (a positive integer; default 1 if ``minimal`` else the
        nullspace dimension, or the rows of ``hdesign``).
    hdesign : array_like, optional
        Design matrix ``H`` (``rdim x q``, full row rank; a 1-D array is one row): the
        residual is ``H`` times the solutions instead of a combination chosen by the
        synthesis. With ``minimal=True`` its ``q`` columns refer to the solution space of one
        degree ``eta`` (the nullspace rows of McMillan degree at most ``eta``, dimension
        ``sum_i max(0, eta - eta_i + 1)`` over the left minimal indices ``eta_i``: ``q``
        picks ``eta``), in the basis that ``info.hdesign`` of a synthesis with the same plant,
        row and options refers to (so passing ``info.hdesign`` back gives the same filter;
        the basis does not depend on the poles). With ``minimal=False`` the columns refer to
        the rows of the full proper basis. A wrong shape or rank raises ``ValueError``, a
        combination that misses a requested fault :class:`FDIInfeasibleError`; not with
        ``simple=True``.
    nullspace : bool
        ``True``: nullspace of ``[[Gu, Gd], [I, 0]]`` from its system pencil;
        ``False``: nullspace of ``Gd`` applied to the observer-based start
        ``[I, -Gu]``. Both give the same filter class.
    simple : bool
        With ``minimal=False``: return a *simple* basis, ``rdim`` (default all)
        rationally independent rows of the smallest left minimal indices, each
        with its own realisation, so the order is the sum of their degrees.
        (With ``minimal=True`` and ``rdim > 1`` the same construction is used.)
    minimal : bool
        Least-order synthesis (default); ``False`` returns combinations of the
        full proper basis, stabilised by a left coprime factorisation.
    fd_freq : float or sequence, optional
        Frequencies (rad/s, or rad/sample) where strong detection is required.
    fd_tol, fd_gain_tol : float
        Weak-detection threshold and relative strong-detection gain threshold.
    atol, rtol : float
        Rank tolerances (see :mod:`tvcfdi.lti.tolerance`).

    Returns
    -------
    Q : FDIFilter
        Filter with inputs ``[y; u]``.
    R : FDIFilterIF
        Internal form with inputs ``[f w aux]``.
    info : SynthesisInfo
        ``degs``, ``tcond``, ``S``, ``hdesign``, ``order``, ``poles``.

    Raises
    ------
    FDIInfeasibleError
        If the plant cannot meet the request (``faults``, ``frequency`` name the
        failing fault and frequency).
    FDINumericalError
        If the rank tests allow the request but the computation or a verification
        of the result fails.
    FDISynthesisError
        (the base class of both) for an invalid request: unstable or out-of-margin
        ``poles``, a model without faults.

    Examples
    --------
    >>> import control as ct
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss(ct.tf([[[1, 1]], [[1, 2]]], [[[1, -2]], [[1, -3]]]))
    >>> m = fdimodset(G, controls=[0], faults=[0], faults_sen=[1])
    >>> Q, R, info = efdsyn(m, sdeg=-3)
    >>> info.order, info.S.astype(int).tolist()
    (1, [[1, 1]])
    """
    opts = _opts({k: v for k, v in locals().items() if k in SYNTHESIS_OPTIONS}, unknown)
    mf = len(sysf.faults)
    if mf == 0:
        raise FDISynthesisError("the model has no fault inputs")
    return _run(sysf, [], list(range(mf)), 1, opts)


@single_blas_thread
def efdisyn(sysf: FDIModel, SFDI: npt.ArrayLike | None = None, *, sdeg: float | None = None,
            smarg: float | None = None, poles: npt.ArrayLike | None = None,
            rdim: int | Sequence[int | None] | None = None, hdesign: Any = None,
            nullspace: bool = True, simple: bool = False, minimal: bool = True,
            fd_freq: Frequencies | None = DEFAULTS.fd_freq, fd_tol: float = DEFAULTS.fd_tol,
            fd_gain_tol: float = DEFAULTS.fd_gain_tol, atol: float = DEFAULTS.atol,
            rtol: float | None = DEFAULTS.rtol, **unknown: Any
            ) -> tuple[list[FDIFilter], list[FDIFilterIF], list[SynthesisInfo]]:
    """Bank of exact fault detection and isolation filters, one per row of ``SFDI``.

    Row ``i`` of ``SFDI`` (0/1, one column per fault) requests a filter
    sensitive to the faults marked 1 and decoupled from the faults marked 0; the default
    ``None`` is the reference's, one row detecting every fault (the filter of :func:`efdsyn`).
    Keyword options as in :func:`efdsyn` (:data:`SYNTHESIS_OPTIONS`), except:

    rdim : int or sequence, optional
        One positive integer for every row, or one entry per row (``None``: the default).
    hdesign : ndarray or list, optional
        A 2-D ``ndarray`` used for every row, or a list/tuple with one design matrix (or
        ``None``) per row; each as ``hdesign`` of :func:`efdsyn` for that row's solution space.
        An invalid ``rdim``/``hdesign`` entry raises ``ValueError`` naming the row.

    Returns
    -------
    Qs, Rs, infos : list
        One :class:`FDIFilter`, :class:`FDIFilterIF` and
        :class:`SynthesisInfo` per row.

    Raises
    ------
    FDIInfeasibleError, FDINumericalError, FDISynthesisError
        As :func:`efdsyn`, for the first row that fails, with ``row`` (its index)
        and ``spec`` (the row) set and the message prefixed ``SFDI row i [...]``.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> Qs, Rs, infos = efdisyn(fdimodset(G, controls=[0], disturbances=[1],
    ...                                   faults_sen=[0, 1, 2]), 1 - np.eye(3))
    >>> [i.order for i in infos]
    [0, 0, 0]
    """
    opts = _opts({k: v for k, v in locals().items() if k in SYNTHESIS_OPTIONS}, unknown)
    mf = len(sysf.faults)
    if mf == 0:
        raise FDISynthesisError("the model has no fault inputs")
    # the reference's default: one row detecting every fault (trues(1, mf))
    S = np.ones((1, mf), dtype=int) if SFDI is None else np.atleast_2d(np.asarray(SFDI)).astype(
        int)
    if S.ndim != 2 or S.shape[1] != mf:
        raise ValueError(f"SFDI must have {mf} columns (one per fault), got shape {S.shape}")
    rdims = _per_row(rdim, S.shape[0], "rdim")
    hds = _per_row_hdesign(hdesign, S.shape[0])
    Qs, Rs, infos = [], [], []
    for i, row in enumerate(S):
        det = [j for j in range(mf) if row[j] != 0]
        dec = [j for j in range(mf) if row[j] == 0]
        if not det:
            raise FDISynthesisError(f"row {i} of SFDI requests no fault to detect")
        try:
            Q, R, info = _run(sysf, dec, det, i + 1, {**opts, "rdim": rdims[i],
                                                      "hdesign": hds[i]})
        except FDISynthesisError as exc:
            raise exc.for_row(i, row.tolist()) from exc
        except ValueError as exc:  # an invalid rdim/hdesign entry: say which row
            raise ValueError(f"SFDI row {i} {row.tolist()}: {exc}") from exc
        Qs.append(Q)
        Rs.append(R)
        infos.append(info)
    return Qs, Rs, infos
