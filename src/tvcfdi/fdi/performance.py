"""FDI performance: structure matrices and fault sensitivity conditions of an internal form.

One definition of each measure, judged on the transfer function it is given (Varga 2017;
``FDIperformance`` in FaultDetectionTools.jl):

* weak structure matrix ``S[i, j] = R_ij(s) != 0`` (:func:`fditspec`), judged on the
  transfer function at fixed complex test points away from its poles, relative to a
  finite per-row scale;
* strong structure matrix at ``w``: ``S[i, j] = R_ij != 0``, ``jw`` is not a pole of
  ``R_ij`` and ``|R_ij(jw)| >= fd_gain_tol * peak(R_ij)``, with ``peak`` the
  H-infinity norm, taken just off the axis for a channel with poles on it
  (:func:`tvcfdi.lti.ss.peak_gain`); for a least-order internal form from the
  synthesis the gain test is made over a fixed reference denominator, so that the
  decision does not depend on the requested poles (:func:`fdisspec`,
  :func:`strong_gains`);
* fault sensitivity condition numbers (:func:`fdiscond`).

Used by :mod:`tvcfdi.fdi.synthesis` to verify its results; imports neither it nor
:mod:`tvcfdi.fdi.analysis`.
"""

from __future__ import annotations

from typing import TypeAlias, TypeVar

import control as ct
import numpy as np
import numpy.typing as npt

from tvcfdi.lti.ss import (
    boundary_poles,
    channel_gains,
    eval_ss,
    freq_point,
    hinfnorm,
    minimal_part,
)
from tvcfdi.lti.threads import single_blas_thread
from tvcfdi.transfer import entry_sizes, structure_rows

from .objects import FDIFilterIF
from .options import DEFAULTS
from .pencils import series

#: What the structure and condition functions accept: an internal form, or the fault channels
#: as a plain (proper) system.
FaultChannels: TypeAlias = "FDIFilterIF | ct.StateSpace | ct.TransferFunction"
#: One frequency or several (rad/s; rad/sample in discrete time).
Frequencies: TypeAlias = "float | npt.ArrayLike"
Realization: TypeAlias = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
_F = TypeVar("_F")


def _fault_ss(R: FaultChannels) -> ct.StateSpace:
    if isinstance(R, FDIFilterIF):
        s = R.sys
        idx = list(R.faults)
        return ct.ss(s.A, np.asarray(s.B)[:, idx], s.C, np.asarray(s.D)[:, idx], s.dt)
    if isinstance(R, ct.StateSpace):
        return R
    if isinstance(R, ct.TransferFunction):
        try:
            return ct.ss(R)
        except ValueError as exc:
            raise ValueError(f"only proper transfer functions are supported: {exc}") from None
    raise TypeError("R must be an FDIFilterIF or a control.StateSpace of the fault channels")


def _entry(s: ct.StateSpace, i: int, j: int) -> Realization:
    A = np.asarray(s.A, dtype=float)
    n = A.shape[0]
    return (A, np.asarray(s.B, dtype=float)[:, j].reshape(n, 1),
            np.asarray(s.C, dtype=float)[i].reshape(1, n),
            np.asarray(s.D, dtype=float)[i, j].reshape(1, 1))


def _column(s: ct.StateSpace, j: int) -> Realization:
    A = np.asarray(s.A, dtype=float)
    return (A, np.asarray(s.B, dtype=float)[:, [j]], np.asarray(s.C, dtype=float),
            np.asarray(s.D, dtype=float)[:, [j]])


def _matrices(s: ct.StateSpace) -> Realization:
    A, B, C, D = (np.asarray(x, dtype=float) for x in (s.A, s.B, s.C, s.D))
    return A, B, C, D


def _lam(w: float, dt: float | bool | None) -> complex:
    w = float(w)
    if np.isinf(w):
        if not (dt is None or dt == 0 or dt is False):
            raise ValueError("an infinite frequency has no meaning in discrete time")
        return complex(np.inf)
    return freq_point(w, dt)


@single_blas_thread
def fditspec(R: FaultChannels, fd_tol: float = DEFAULTS.fd_tol, *, block: bool = False
             ) -> np.ndarray:
    """Weak structure matrix of an internal form (``True`` where ``R_ij != 0``).

    For an internal form produced by the synthesis (it carries reference
    gains), entry ``(i, j)`` is nonzero when, at one of the stored test points
    ``lam_k``, ``|R_ij(lam_k)| > fd_tol * ||Q_i(lam_k)|| ||G_fj(lam_k)||`` in
    the equilibrated plant coordinates. Since ``R_ij = Q_i G_fj`` the ratio
    lies in ``[0, 1]``; it is invariant to fault, input and output scaling
    and to state transformations. Otherwise (a plain system, or an internal form
    without reference gains) the transfer function itself is judged: with
    ``g_ij = max_k |R_ij(lam_k)|`` at five complex points on its frequency scale,
    off the imaginary axis and away from its poles
    (:func:`tvcfdi.transfer.sample_points`), entry ``(i, j)`` is nonzero when
    ``g_ij > fd_tol * max_l g_il`` (the row's largest entry; for an
    :class:`FDIFilterIF` the noise and aux columns count too), or
    ``g_ij > fd_tol`` if that row maximum is below ``1e3 eps``. Poles on the
    imaginary axis do not matter (the H-infinity norm would be infinite there).

    Parameters
    ----------
    R : FDIFilterIF or control.StateSpace
        Internal form (only its fault inputs are reported) or the fault channels.
    fd_tol : float
        Structural-zero threshold of the tolerance policy.
    block : bool
        ``True``: one row, ``S[0, j]`` = column ``j`` of ``R`` is nonzero (the OR
        of the entries), as Varga's ``block=true``.

    Returns
    -------
    ndarray of bool, shape (residuals, faults), or (1, faults) with ``block``

    Examples
    --------
    >>> import control as ct
    >>> fditspec(ct.ss([[-1.0]], [[1.0, 0.0]], [[1.0]], [[0.0, 0.0]])).astype(int).tolist()
    [[1, 0]]
    >>> fditspec(ct.tf([[[1], [1]]], [[[1, 0], [1, 1]]])).astype(int).tolist()  # [1/s, 1/(s+1)]
    [[1, 1]]
    """
    s = _fault_ss(R)
    if isinstance(R, FDIFilterIF) and R.ref_gain is not None and R.ref_points is not None:
        ratio = np.zeros((s.noutputs, s.ninputs))
        for k, lam in enumerate(R.ref_points):
            val = np.abs(eval_ss(s.A, s.B, s.C, s.D, lam))
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.where(R.ref_gain[k] > 0, val / R.ref_gain[k], 0.0)
            ratio = np.maximum(ratio, r)
        W = ratio > fd_tol
    else:
        # the one rule for a plain transfer function (tvcfdi.transfer, shared with the
        # filter-file check); an internal form's rows are referred to all its inputs
        ref = None
        if isinstance(R, FDIFilterIF):
            full = entry_sizes(*_matrices(R.sys), R.sys.dt)
            ref = full.max(axis=1) if full.size else np.zeros(s.noutputs)
        W = structure_rows(*_matrices(s), s.dt, fd_tol, ref=ref)
    return np.asarray(W.any(axis=0, keepdims=True) if block else W)


@single_blas_thread
def fdisspec(R: FaultChannels, fd_freq: Frequencies = 0.0, fd_tol: float = DEFAULTS.fd_tol,
             fd_gain_tol: float = DEFAULTS.fd_gain_tol, *, block: bool = False,
             freq: Frequencies | None = None) -> np.ndarray:
    """Strong structure matrix at one frequency (or the AND over several).

    ``S[i, j]`` is ``True`` when ``R_ij`` is structurally nonzero
    (:func:`fditspec`), ``jw`` (``e^{jw}``) is not a pole of ``R_ij`` (an infinite
    gain is not strong detection: Varga's ``fdisspec`` refuses such a frequency)
    and its gain there is not negligible:

    * for an internal form from a least-order synthesis (it carries
      ``ref_w``/``ref_g``): ``R_ij = n_ij / d`` with ``d`` the denominator of
      the requested poles; the test is made on the *reference* internal form
      ``Rref_ij = n_ij / dref`` with the same numerator and all poles at the
      plant's slowest mode (:func:`tvcfdi.fdi.pencils.reference_pole`):
      ``|Rref_ij(jw)| >= fd_gain_tol * peak(Rref_ij)``
      (:func:`strong_gains`), so the decision does not depend on the requested
      poles or ``sdeg`` and is judged on the plant's own time scale (not on a fixed
      reference root). For ``minimal=False`` the
      reference is the filter itself;
    * otherwise (a plain system): ``|R_ij(jw)| >= fd_gain_tol * peak(R_ij)``.

    ``peak`` is :func:`tvcfdi.lti.ss.peak_gain` of the minimal realisation of the
    channel: its H-infinity (L-infinity) norm, or, when it has poles on the
    imaginary axis (unit circle), the peak on ``Re s = 0.1 wc`` (``|z| = e^0.1``)
    just outside, which is finite. ``fd_freq = inf`` (continuous time) tests ``R(inf)``.
    ``fd_freq`` is spelt as in :func:`tvcfdi.fdi.efdisyn` and every other function;
    ``freq=`` is its deprecated former name. With ``block=True`` the columns are judged
    (``||R_:j(jw)||`` against the
    column's peak), one row.

    Examples
    --------
    >>> import control as ct
    >>> R = ct.ss(ct.tf([[[1, 0], [1]]], [[[1, 1], [1, 1]]]))
    >>> fdisspec(R, 0.0).astype(int).tolist()
    [[0, 1]]
    >>> fdisspec(ct.tf([[[1]], [[1]]], [[[1, 0]], [[1, 0, 4]]]), [1.0]).astype(int).tolist()
    [[1], [1]]
    """
    fd_freq = _renamed_freq("fdisspec", fd_freq, freq)
    s = _fault_ss(R)
    W = fditspec(R, fd_tol, block=block)
    out = W.copy()
    use_ref = isinstance(R, FDIFilterIF) and R.ref_w is not None and R.ref_g is not None
    for w in np.atleast_1d(fd_freq):
        lam = _lam(w, s.dt)
        if use_ref:
            val, peak = strong_gains(R, lam, block=block)
            out &= np.isfinite(val) & (val >= fd_gain_tol * peak)
            continue
        for i, j in zip(*np.nonzero(W), strict=True):
            chan = _column(s, j) if block else _entry(s, i, j)
            val_ij, peak_ij, _ = channel_gains(*chan, [lam], s.dt)
            if not (np.isfinite(val_ij[0]) and val_ij[0] >= fd_gain_tol * peak_ij):
                out[i, j] = False
    return out


def strong_gains(R: FDIFilterIF, lam: complex, *, block: bool = False
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``(|Rref_ij(lam)|, peak(Rref_ij))`` of the reference internal form of ``R``.

    With ``block=True`` the columns: ``(||Rref_:j(lam)||, peak(Rref_:j))``, one row.

    ``Rref = w g`` with the rows ``w`` of ``R.ref_w`` (for a least-order filter:
    the same numerators as ``R`` over the reference denominator, so this does
    not depend on the requested poles). Where ``lam`` is a pole of ``Rref_ij``
    (a plant mode on the axis that only faults excite) the value is ``inf``; the
    peak is finite (:func:`tvcfdi.lti.ss.peak_gain`: taken just off the axis for
    channels with poles on it).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> R = FDIFilterIF(ct.ss([], [], [], [[1.0]], inputs=["f"]), faults=[0])
    >>> R.ref_w = (-np.eye(1), np.array([[1.0, 0.0]]), np.ones((1, 1)), np.zeros((1, 2)))
    >>> R.ref_g = (np.zeros((0, 0)), np.zeros((2, 0)), np.array([[1.0], [0.0]]), np.zeros((0, 1)))
    >>> [x.round(6).tolist() for x in strong_gains(R, 1.0j)]
    [[[0.707107]], [[1.0]]]
    """
    if R.ref_w is None or R.ref_g is None:
        raise ValueError("strong_gains needs an internal form from the synthesis (it carries "
                         "the reference rows ref_w and ref_g)")
    Aw, Bw, Cw, Dw = R.ref_w
    A_uc, H, bc, buc = R.ref_g
    mf = bc.shape[1]
    rows: list[slice | list[int]] = ([slice(None)] if block
                                     else [[i] for i in range(Cw.shape[0])])
    val, peak = np.zeros((len(rows), mf)), np.zeros((len(rows), mf))
    for i, r in enumerate(rows):
        for j in range(mf):
            A, B, C, D = series(Aw, Bw, Cw[r], Dw[r], A_uc, H, bc[:, j], buc[:, j])
            v, peak[i, j], _ = channel_gains(A, B, C, D, [lam], R.sys.dt)
            val[i, j] = v[0]
    return val, peak


def _renamed_freq(function: str, fd_freq: _F, freq: _F | None) -> _F:
    if freq is None:
        return fd_freq
    import warnings

    warnings.warn(f"{function}(freq=...) is deprecated and will be removed in tvcfdi 0.3; "
                  "use fd_freq=..., the spelling of every FDI function", DeprecationWarning,
                  stacklevel=4)  # the caller of the public (wrapped) function
    return freq


@single_blas_thread
def fdiscond(R: FaultChannels, SFDI: npt.ArrayLike | None = None,
             fd_freq: Frequencies | None = None, *, freq: Frequencies | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fault sensitivity condition numbers of each residual.

    For row ``i`` and the faults ``j`` with ``SFDI[i, j] = 1`` (default: the
    weak structure of ``R``, :func:`fditspec`) the gains are ``||R_ij||_inf``
    or, if ``fd_freq`` is given, ``|R_ij(jw)|`` for every ``w`` of ``fd_freq``
    (``freq=`` is its deprecated former name).
    Returns ``(scond, beta, gamma)`` with ``beta_i`` the smallest and ``gamma_i``
    the largest of those gains (over the faults and the frequencies, as Varga's
    ``fdscond``) and ``scond_i = beta_i / gamma_i`` (1 is ideal).

    Raises
    ------
    ValueError
        If a gain is infinite: a channel with a pole on the imaginary axis (unit
        circle) without ``fd_freq``, or a pole at a frequency of ``fd_freq``. The
        condition number needs a stable internal form (Varga's ``fdscond`` refuses
        unstable ones); pass frequencies away from the poles.

    Examples
    --------
    >>> import control as ct
    >>> R = ct.ss([[-1.0]], [[1.0, 2.0]], [[1.0]], [[0.0, 0.0]])
    >>> [round(float(x[0]), 6) for x in fdiscond(R)]
    [0.5, 1.0, 2.0]
    >>> [round(float(x[0]), 6) for x in fdiscond(R, fd_freq=[0.0, 1.0])]  # 1/(s+1), 2/(s+1)
    [0.353553, 0.707107, 2.0]
    """
    freq = _renamed_freq("fdiscond", fd_freq, freq)
    s = _fault_ss(R)
    S = fditspec(R) if SFDI is None else np.atleast_2d(np.asarray(SFDI)).astype(bool)
    p = s.noutputs
    scond, beta, gamma = np.zeros(p), np.zeros(p), np.zeros(p)
    lams = None if freq is None else [_lam(w, s.dt) for w in np.atleast_1d(np.asarray(freq))]
    for i in range(p):
        g = []
        for j in np.nonzero(S[i])[0]:
            A, b, c, d = _entry(s, i, int(j))
            if lams is None:
                Am, Bm, Cm, Dm = minimal_part(A, b, c, d)
                if Am.shape[0] and boundary_poles(Am, s.dt, ref=float(np.linalg.norm(A, 2))).size:
                    raise ValueError(
                        f"fdiscond: R[{i}, {j}] has a pole on the stability boundary, so its "
                        "H-infinity norm is infinite; the condition number needs a stable "
                        "internal form (or pass fd_freq away from the poles)")
                g.append(hinfnorm(ct.ss(Am, Bm, Cm, Dm, s.dt)) if Am.shape[0]
                         else abs(float(Dm[0, 0])))
            else:
                vals, _, poles = channel_gains(A, b, c, d, lams, s.dt)
                if poles.any():
                    w = np.atleast_1d(np.asarray(freq))[int(np.argmax(poles))]
                    raise ValueError(
                        f"fdiscond: R[{i}, {j}] has a pole at frequency {float(w):g}, so its "
                        "gain there is infinite; the condition number needs a stable internal "
                        "form (or frequencies away from the poles)")
                g.extend(float(v) for v in vals)
        if g:
            beta[i], gamma[i] = min(g), max(g)
            scond[i] = beta[i] / gamma[i] if gamma[i] > 0 else 0.0
    return scond, beta, gamma
