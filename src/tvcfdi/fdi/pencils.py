"""The decoupling pencil and the plant-scaled test points (internal API of :mod:`tvcfdi.fdi`).

Shared by :mod:`tvcfdi.fdi.analysis` and :mod:`tvcfdi.fdi.synthesis` (they never import each
other): the preparation of a synthesis model (:func:`prepare`: equilibration by powers of
two), the decoupling pencil ``M0 - s N0`` of ``[[Gu, Gd, Gf_dec], [I, 0, 0]]`` on the states
controllable from ``[u, dec]`` (:class:`DecouplingPencil`, :func:`decoupling_pencil`), its left
minimal indices (:func:`basis_degrees`), the plant frequency scale and the fixed complex test
points on it (:func:`freq_scale`, :func:`plant_points`), and the filter pole lists
(:func:`pole_list`, :func:`default_sdeg`).

These names are public so that the sibling modules can share them, but they are not part of
the stable API of :mod:`tvcfdi.fdi`: their signatures may change without notice.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from tvcfdi.lti.nullspace import (
    PoleNullspace,
    PolyNullspace,
    StateNullspace,
    nullspace_dimension,
    poly_nullspace,
    state_nullspace,
)
from tvcfdi.lti.pencil import LeftNullspace, glnull
from tvcfdi.lti.ss import (
    Realization,
    TimeStep,
    balance,
    controllable_basis,
    minimal_part,
    pole_at,
)
from tvcfdi.lti.tolerance import TolerancePolicy

from .errors import FDISynthesisError
from .model import FDIModel

#: ``lam I - A_uc`` with a condition number above this is treated as singular: ``lam`` is a
#: pole of the part of the plant excited only by faults/noise, and ``g(lam)`` is evaluated next
#: to it (only its direction matters, see :func:`_g_eval`)
POLE_COND_LIMIT = 1e12
#: solution spaces of degree up to this are computed by the polynomial route (block-Toeplitz
#: SVD in monomials of ``s / wc``, validated on the TVC models, degrees <= 3); higher degrees,
#: where its cost grows like ``(eta n)^3`` and its accuracy like ``eps (|s|/wc)^eta`` (CS1_1 at
#: degree 6 failed with it), by the state-space route (staircase basis row or reduced Sylvester
#: equations), see docs/fdi.md
POLY_MAX_DEGREE = 3


def is_discrete(dt: TimeStep) -> bool:
    """Whether ``dt`` denotes a discrete-time system.

    Examples
    --------
    >>> is_discrete(None), is_discrete(0.1)
    (False, True)
    """
    return not (dt is None or dt == 0 or dt is False)


def default_sdeg(dt: TimeStep) -> float:
    """Default stability degree of the filter poles: -0.05, or 0.95 in discrete time.

    Examples
    --------
    >>> default_sdeg(0), default_sdeg(0.1)
    (-0.05, 0.95)
    """
    return 0.95 if is_discrete(dt) else -0.05


def pole_list(eta: int, poles: npt.ArrayLike | None, sdeg: float | None,
              dt: TimeStep) -> list[complex]:
    """The ``eta`` filter poles: ``poles`` first (conjugate pairs kept), the rest at ``sdeg``.

    Examples
    --------
    >>> pole_list(2, None, None, 0)
    [-0.05, -0.05]
    >>> pole_list(3, [-1, -2], None, 0)  # the rest at the last real pole
    [(-1+0j), (-2+0j), -2.0]
    """
    if eta == 0:
        return []
    fill = default_sdeg(dt) if sdeg is None else float(sdeg)
    if poles is None:
        return [fill] * eta
    pl = [complex(p) for p in np.atleast_1d(poles)]
    out = pl[:eta]
    if out and abs(out[-1].imag) > 0 and len(out) == eta:
        # keep conjugate pairs intact: count unmatched complex values
        unmatched = [p for p in out if p.imag != 0 and np.conj(p) not in out]
        if unmatched:
            out = out[:-1]
    if len(out) < eta:
        if sdeg is None:
            reals = [p.real for p in pl if p.imag == 0]
            fill = reals[-1] if reals else pl[0].real
        out = out + [fill] * (eta - len(out))
    return out


@dataclass
class PreparedModel:
    """A synthesis model in equilibrated coordinates (see :func:`prepare`).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> pr.n, pr.p, pr.iu, pr.idd, pr.ifa
    (1, 3, [0], [1], [2, 3, 4])
    """
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    n: int
    p: int
    iu: list[int]
    idd: list[int]
    ifa: list[int]
    iw: list[int]
    iaux: list[int]
    dt: TimeStep
    names_in: list[str]
    names_out: list[str]
    col_scale: np.ndarray
    row_scale: np.ndarray


def prepare(model: FDIModel) -> PreparedModel:
    """Equilibrate a synthesis model (powers of two, undone on ``Q`` and ``R``).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> pr.A.shape, pr.B.shape, pr.col_scale.shape
    ((1, 1), (1, 5), (5,))
    """
    if not isinstance(model, FDIModel):
        raise TypeError("expected an FDIModel (use fdimodset)")
    A, B, C, D = model.matrices()
    n = A.shape[0]
    # input column and output row equilibration (exact: undone on Q and R), then
    # diagonal state balancing (tb01id, powers of the radix)
    # alternating (Sinkhorn-like) sweeps with power-of-two factors, so that the
    # equilibrated data do not depend on how the user scaled inputs/outputs/states
    cn = np.ones(B.shape[1])
    rn = np.ones(C.shape[0])

    def _pow2(x: np.ndarray) -> np.ndarray:
        x = np.where(x > 0, x, 1.0)
        return 2.0 ** np.round(np.log2(x))

    # the plant part [A, B_ud; C, D_ud] is balanced; fault/noise/aux columns are only
    # normalised (a fault column must not set the scale of an output)
    ud = list(model.controls) + list(model.disturbances)
    for _ in range(6):
        c = _pow2(np.linalg.norm(np.vstack([B, D]), axis=0)) if B.shape[1] else np.ones(0)
        B, D, cn = B / c, D / c, cn * c
        r = _pow2(np.linalg.norm(np.hstack([C, D[:, ud]]), axis=1))
        C, D, rn = C / r[:, None], D / r[:, None], rn * r
        if n > 0:
            # state scaling from the plant part, applied to every input column; without
            # u and d every column is "the plant" (balancing on C alone can scale a
            # state excited only by faults by many decades, and the structure tests on
            # the unit-normalised fault columns then see it as unobservable)
            A, _, C, sc = balance(A, B[:, ud] if ud else B, C)
            B = B / sc[:, None]
    return PreparedModel(
        A=A, B=B, C=C, D=D, n=n, p=C.shape[0], col_scale=cn, row_scale=rn,
        iu=list(model.controls), idd=list(model.disturbances), ifa=list(model.faults),
        iw=list(model.noise), iaux=list(model.aux), dt=model.sys.dt,
        names_in=list(model.sys.input_labels), names_out=list(model.sys.output_labels),
    )


def _unit_cols(X: np.ndarray) -> np.ndarray:
    nrm = np.linalg.norm(X, axis=0)
    nrm[nrm == 0] = 1.0
    return X / nrm


@dataclass
class DecouplingPencil:
    """Decoupling pencil ``M0 - s N0`` on the states controllable from ``[u, dec]``.

    Rows of a pencil vector ``w`` are ``[x_c; y; u]`` (``nullspace=True``) or
    ``[x_c; y]``; ``Q = w Tq``. The states not controllable from ``[u, dec]``
    (``x_uc``, dynamics ``A_uc``) cannot matter for the filter, but they carry
    the effect of other inputs: an input column ``x`` acts on ``w`` through
    ``g_x(s) = b_c + H (sI - A_uc)^{-1} b_uc`` (``R_x = w g_x``).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> P.M0.shape, P.nc, P.A_uc.shape
    ((5, 3), 1, (0, 0))
    """

    pr: PreparedModel
    dec: list[int]
    nullspace: bool
    M0: np.ndarray
    N0: np.ndarray
    Tq: np.ndarray
    nc: int
    Vc: np.ndarray
    Vuc: np.ndarray
    A_uc: np.ndarray
    H: np.ndarray
    Fc: np.ndarray  # unit fault columns, controllable part (rows of w)
    Fuc: np.ndarray  # ... and uncontrollable part
    pts: np.ndarray  # fixed complex test points (plant scale)
    tol: TolerancePolicy | None = None
    scale: float = 1.0  # plant frequency scale (pole-free nullspace coordinates)
    #: memo of :meth:`degrees` and :meth:`space` (the pencil is immutable once built)
    memo: dict[str | tuple[str, int], Any] = field(default_factory=dict, repr=False,
                                                   compare=False)

    def degrees(self) -> list[int]:
        """Left minimal indices of the pencil (:func:`tvcfdi.lti.pencil.glnull`, memoised)."""
        return self._basis().degrees

    def space(self, eta: int) -> PolyNullspace | StateNullspace:
        """The degree-``eta`` solution space, pole-free, memoised: up to
        :data:`POLY_MAX_DEGREE` the polynomial route (:func:`tvcfdi.lti.nullspace.poly_nullspace`),
        above it the state-space route (:meth:`_space`, dimension from :meth:`degrees`)."""
        key = ("space", int(eta))
        if key not in self.memo:
            if eta <= POLY_MAX_DEGREE:
                self.memo[key] = poly_nullspace(self.M0, self.N0, int(eta), self.tol,
                                                scale=self.scale)
            else:
                self.memo[key] = self._space(int(eta))
        space: PolyNullspace | StateNullspace = self.memo[key]
        return space

    def _basis(self) -> LeftNullspace:
        if "basis" not in self.memo:
            n, M0 = self.nc, self.M0
            self.memo["basis"] = glnull(M0[:n, :n], M0[:n, n:], M0[n:, :n], M0[n:, n:],
                                        tol=self.tol)
            self.memo["degs"] = self.memo["basis"].degrees
        basis: LeftNullspace = self.memo["basis"]
        return basis

    def _space(self, eta: int) -> StateNullspace:
        """The space on the coordinates of a staircase basis row of degree ``eta`` when there
        is one (orthogonal coordinates, Varga's basis; accurate for high degrees), else on the
        chain of reference poles (:func:`tvcfdi.lti.nullspace.basis_poles`)."""
        degs, disc = self.degrees(), is_discrete(self.pr.dt)
        ln = self._basis()
        rows = [i for i, d in enumerate(ln.degrees) if d == eta]
        if eta > 0 and rows:
            A, B, C, D = ln.standard()
            Am, Bm, Cm, Dm = minimal_part(A, B, C[[rows[0]]], D[[rows[0]]], self.tol)
            if Am.shape[0] == eta and nullspace_dimension(ln.degrees, eta) == 1:
                # the only solution: the staircase row itself (Varga's basis, orthogonal)
                return StateNullspace.single_row(
                    Am, Bm, Cm, Dm, scale=self.scale,
                    pencil=(self.M0, self.N0, list(ln.degrees), is_discrete(self.pr.dt)))
            ev = np.linalg.eigvals(Am) if Am.size else np.zeros(0)
            evp = np.linalg.eigvals(self.M0[:self.nc, :self.nc]) if self.nc else np.zeros(0)
            sep = float(np.abs(ev[:, None] - evp[None, :]).min()) if ev.size and evp.size \
                else np.inf
            big = max(float(np.abs(evp).max()) if evp.size else 1.0, self.scale)
            if Am.shape[0] == eta and sep > 1e-8 * big:
                return state_nullspace(self.M0, self.N0, eta, self.tol, pair=(Am, Cm),
                                       scale=self.scale, degrees=degs, discrete=disc)
        return state_nullspace(self.M0, self.N0, eta, self.tol, scale=self.scale, degrees=degs,
                               discrete=disc)

    def solutions(self, pl: Sequence[complex]) -> PoleNullspace:
        """The solutions of degree ``len(pl)`` realised with the poles ``pl``."""
        return self.space(len(pl)).realize(list(pl))

    def cols(self, Bx: np.ndarray, Dx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(b_c, b_uc)`` of plant input columns ``[Bx; Dx]``."""
        b_c = self.Vc.T @ Bx
        rows = [b_c, Dx]
        if self.nullspace:
            rows.append(np.zeros((len(self.pr.iu), Bx.shape[1])))
        return np.vstack(rows), self.Vuc.T @ Bx

    def g_at(self, lam: complex) -> np.ndarray:
        """``g_j(lam)`` for all (unit) fault columns, as a (rows of w) x mf matrix."""
        return _g_eval(self.A_uc, self.H, self.Fc, self.Fuc, lam)

    def fault_gains_at(self, lam: complex) -> np.ndarray:
        """``||G_fj(lam)||`` of the equilibrated plant for every fault, with the unit fault
        columns of :attr:`Fc` (the reference of the weak structure test)."""
        pr = self.pr
        Bf, Df = pr.B[:, pr.ifa], pr.D[:, pr.ifa]
        nrm = np.linalg.norm(np.vstack([Bf, Df]), axis=0)
        nrm[nrm == 0] = 1.0
        if pr.n:
            G = pr.C @ np.linalg.solve(lam * np.eye(pr.n) - pr.A, Bf.astype(complex)) + Df
        else:
            G = Df.astype(complex)
        return np.linalg.norm(G / nrm, axis=0)

    def with_fault(self, j: int) -> DecouplingPencil:
        """Pencil that also decouples fault ``j`` (for the weak-detection dimension test)."""
        return decoupling_pencil(self.pr, self.dec + [self.pr.ifa[j]], self.nullspace, self.tol)

    def fault_pole_at(self, j: int, lam: complex) -> bool:
        """Whether ``g_j`` (the channel of fault ``j`` onto ``w``) has a pole at ``lam``.

        Such a pole is a plant mode excited by ``f_j`` but not controllable from
        ``[u, dec]``; every filter of this pencil keeps it in ``R_fj`` (the selection
        does not search for cancelling combinations), so ``f_j`` is not strongly
        detected at ``lam`` (an infinite gain is not strong detection, as in Varga's
        ``fdisspec``). Decided by the rank rule on a minimal realisation of ``g_j``.
        """
        if self.A_uc.shape[0] == 0:
            return False
        Am, _, _, _ = minimal_part(self.A_uc, self.Fuc[:, [j]], self.H, self.Fc[:, [j]],
                                   self.tol)
        return pole_at(Am, lam, self.tol, ref=float(np.linalg.norm(self.pr.A, 2)))


def _g_eval(A_uc: np.ndarray, H: np.ndarray, b_c: np.ndarray, b_uc: np.ndarray,
            lam: complex) -> np.ndarray:
    """``g(lam) = b_c + H (lam I - A_uc)^{-1} b_uc`` (input columns acting on ``w``)."""
    nuc = A_uc.shape[0]
    if nuc == 0:
        return np.asarray(b_c).astype(complex)
    M = lam * np.eye(nuc) - A_uc
    if np.linalg.cond(M) > POLE_COND_LIMIT:
        # lam is a pole of the part excited only by faults/noise: the fault gain is
        # unbounded there; evaluate next to it (only its direction matters)
        lam = lam + 1e-6 * max(1.0, abs(lam)) * (1 + 1j)
        M = lam * np.eye(nuc) - A_uc
    return b_c + H @ np.linalg.solve(M, b_uc)


def series(Aw: np.ndarray, Bw: np.ndarray, cw: npt.ArrayLike, dw: npt.ArrayLike,
           A_uc: np.ndarray, H: np.ndarray, bc: np.ndarray, buc: np.ndarray) -> Realization:
    """``w g`` for row(s) ``w = (Aw, Bw, cw, dw)`` and one column ``g = (bc, buc)``.

    ``cw``, ``dw`` one row (1-D, a SISO result) or several (2-D, a column result).

    Examples
    --------
    >>> import numpy as np
    >>> e = np.zeros((0, 0))  # w = 1 (static), g = 1/(s+1)
    >>> series(e, np.zeros((0, 1)), np.zeros(0), np.ones(1), -np.eye(1), np.ones((1, 1)),
    ...        np.zeros(1), np.ones(1))[0].tolist()
    [[-1.0]]
    """
    nw, nuc = Aw.shape[0], A_uc.shape[0]
    dw = np.atleast_2d(dw)
    cw = np.asarray(cw, dtype=float).reshape(dw.shape[0], nw)
    A = np.block([[Aw, Bw @ H], [np.zeros((nuc, nw)), A_uc]])
    B = np.concatenate([Bw @ bc, buc]).reshape(-1, 1)
    C = np.hstack([cw, dw @ H])
    return A, B, C, (dw @ bc).reshape(-1, 1)


def decoupling_pencil(pr: PreparedModel, dec: list[int], nullspace: bool,
                      tol: TolerancePolicy | None) -> DecouplingPencil:
    """Build the decoupling pencil for the inputs ``[u, dec]`` (see :class:`DecouplingPencil`).

    ``tol`` ``None`` selects the default :class:`~tvcfdi.lti.tolerance.TolerancePolicy`.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> P.M0.shape, P.N0.shape, P.Tq.shape
    ((5, 3), (5, 3), (5, 4))
    """
    tol = tol or TolerancePolicy()
    n, p = pr.n, pr.p
    mu = len(pr.iu)
    U = pr.iu + list(dec)
    BU = pr.B[:, U]
    if n:
        ref = float(np.linalg.norm(np.hstack([pr.A, BU]), 2) if BU.size
                    else np.linalg.norm(pr.A, 2))
        Vc = controllable_basis(pr.A, BU, tol.threshold(max(ref, 1e-300), n + len(U)))
        Vc = Vc.reshape(n, -1)
        if Vc.shape[1] == n:
            # everything controllable: keep the (equilibrated) state coordinates exactly,
            # a rotation would only add rounding to the pencil
            Vc = np.eye(n)
        full = np.linalg.svd(Vc, full_matrices=True)[0] if Vc.shape[1] else np.eye(n)
        Vuc = full[:, Vc.shape[1]:]
    else:
        Vc = np.zeros((0, 0))
        Vuc = np.zeros((0, 0))
    nc = Vc.shape[1]
    Ac = Vc.T @ pr.A @ Vc
    Cc = pr.C @ Vc
    Bdec = Vc.T @ pr.B[:, dec]
    Ddec = pr.D[:, dec]
    Bu, Du = Vc.T @ pr.B[:, pr.iu], pr.D[:, pr.iu]
    if nullspace:
        # system pencil of G_e = [[Gu, Gdec], [I, 0]] (rows: x_c, y, u)
        cols = _unit_cols(np.vstack([np.hstack([Bu, Bdec]), np.hstack([Du, Ddec]),
                                     np.hstack([np.eye(mu), np.zeros((mu, len(dec)))])]))
        M0 = np.block([[Ac, cols[:nc]], [Cc, cols[nc : nc + p]],
                       [np.zeros((mu, nc)), cols[nc + p :]]])
        Tq = np.vstack([np.zeros((nc, p + mu)), np.eye(p + mu)])
        H = np.vstack([Vc.T @ pr.A @ Vuc, pr.C @ Vuc, np.zeros((mu, Vuc.shape[1]))])
    else:
        # pencil of Gd only; Q_u = -(X Bu + Q_y Du)  (observer-based start [I, -Gu])
        cols = _unit_cols(np.vstack([Bdec, Ddec]))
        M0 = np.block([[Ac, cols[:nc]], [Cc, cols[nc:]]])
        Tq = np.block([[np.zeros((nc, p)), -Bu], [np.eye(p), -Du]])
        H = np.vstack([Vc.T @ pr.A @ Vuc, pr.C @ Vuc])
    N0 = np.zeros_like(M0)
    N0[:nc, :nc] = np.eye(nc)
    Bf, Df = pr.B[:, pr.ifa], pr.D[:, pr.ifa]
    nrm = np.linalg.norm(np.vstack([Bf, Df]), axis=0)
    nrm[nrm == 0] = 1.0
    rows = [Vc.T @ Bf / nrm, Df / nrm]
    if nullspace:
        rows.append(np.zeros((mu, len(pr.ifa))))
    P = DecouplingPencil(pr=pr, dec=list(dec), nullspace=nullspace, M0=M0, N0=N0, Tq=Tq, nc=nc,
                         Vc=Vc, Vuc=Vuc, A_uc=Vuc.T @ pr.A @ Vuc, H=H, Fc=np.vstack(rows),
                         Fuc=Vuc.T @ Bf / nrm, pts=plant_points(pr.A, pr.dt), tol=tol,
                         scale=plant_scale(pr))
    return P


def freq_scale(A: np.ndarray, dt: TimeStep) -> float:
    """Frequency scale of a plant (geometric mean of |eig A|; 1 in discrete time).

    Examples
    --------
    >>> import numpy as np
    >>> round(freq_scale(np.diag([-1.0, -100.0]), None), 6)
    10.0
    """
    if is_discrete(dt):
        return 1.0
    ev = np.abs(np.linalg.eigvals(A)) if A.shape[0] else np.array([1.0])
    ev = ev[ev > 0]
    return float(np.exp(np.mean(np.log(ev)))) if ev.size else 1.0


def plant_points(A: np.ndarray, dt: TimeStep, ks: Iterable[int] = range(-2, 3)) -> np.ndarray:
    """Fixed complex test points on the plant's frequency scale (one per ``k``).

    Examples
    --------
    >>> import numpy as np
    >>> plant_points(np.diag([-1.0, -100.0]), None, ks=(0,)).round(6).tolist()
    [(3.7+10j)]
    """
    if is_discrete(dt):
        return np.array([0.5 * np.exp(1j * (0.3 + k * 0.7)) for k in ks])
    wc = freq_scale(A, dt)
    return np.array([(0.37 + 1.0j) * wc * 10.0**k for k in ks])


def reference_pole(pr: PreparedModel) -> float:
    """Root of the reference denominator of the strong-detection gain test (all its roots).

    The plant's slowest mode: continuous time ``-w_min``, ``w_min`` the smallest ``|eig A|``
    that is not zero by the tolerance rule (``|p| > rtol ||A||``, default ``rtol``); discrete
    time ``exp(-w_min)`` with ``w_min`` the smallest ``|log z|`` over the eigenvalues away from
    ``0`` and ``1`` (the rate per sample), clipped to ``pi``. Without such a mode: ``-1``
    (``exp(-1)``). Scaling time (``A``, ``B`` and the test frequencies by ``a``) scales this
    root by ``a``, so the verdicts are invariant; the fixed default ``sdeg`` (-0.05) used
    before was not, and made every frequency above it look attenuated by
    ``(0.05 / w)^eta`` (Yuan's plant at 1 rad/s, issue 10).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> G = ct.ss(np.diag([-1.0, -100.0]), np.ones((2, 1)), np.eye(2), 0.0)
    >>> round(reference_pole(prepare(fdimodset(G, faults_sen=[0, 1]))), 6)
    -1.0
    """
    ev = np.linalg.eigvals(pr.A) if pr.n else np.zeros(0, dtype=complex)
    zero = TolerancePolicy().threshold(float(np.linalg.norm(pr.A, 2)) if pr.n else 0.0,
                                       max(pr.n, 1))
    if not is_discrete(pr.dt):
        mags = np.abs(ev)[np.abs(ev) > zero]
        return -float(mags.min()) if mags.size else -1.0
    ev = ev[(np.abs(ev) > zero) & (np.abs(ev - 1.0) > zero)]
    if ev.size == 0:
        return float(np.exp(-1.0))
    wd = float(np.abs(np.log(ev.astype(complex))).min())
    return float(np.exp(-min(wd, np.pi)))


def plant_scale(pr: PreparedModel) -> float:
    """Frequency scale of the (equilibrated) plant, see :func:`freq_scale`.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> plant_scale(pr)
    1.0
    """
    return freq_scale(pr.A, pr.dt)


def basis_degrees(P: DecouplingPencil, tol: TolerancePolicy | None) -> list[int]:
    """Left minimal indices of the decoupling pencil via the staircase (glnull).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> from tvcfdi.lti.tolerance import TolerancePolicy
    >>> G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)  # inputs u, d; 3 equal sensors
    >>> pr = prepare(fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2]))
    >>> P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    >>> basis_degrees(P, TolerancePolicy())  # two static residuals
    [0, 0]
    """
    if tol is P.tol or tol == P.tol:
        return list(P.degrees())
    n = P.nc
    M0 = P.M0
    return glnull(M0[:n, :n], M0[:n, n:], M0[n:, :n], M0[n:, n:], tol=tol).degrees


def check_poles(pl: Iterable[complex], smarg: float | None, dt: TimeStep) -> None:
    """Refuse unstable poles and poles outside the margin ``smarg`` (inclusive, as Varga).

    Examples
    --------
    >>> check_poles([-1.0], -0.5, None)
    """
    for p in pl:
        unstable = abs(p) >= 1.0 if is_discrete(dt) else p.real >= 0.0
        if unstable:
            raise FDISynthesisError(f"requested filter pole {p} is not stable")
    if smarg is None:
        return
    for p in pl:
        # inclusive, as Varga's stability domain: Re p <= smarg (|p| <= smarg) is accepted
        bad = abs(p) > smarg if is_discrete(dt) else p.real > smarg
        if bad:
            raise FDISynthesisError(
                f"requested filter pole {p} violates the stability margin {smarg}"
            )
