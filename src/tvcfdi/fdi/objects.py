"""The objects of an FDI design: filters, internal forms and synthesis diagnostics.

:class:`FDIFilter` (``r = Q [y; u]``), :class:`FDIFilterIF` (``r = R [f; w; aux]``) and
:class:`SynthesisInfo`, as Varga's ``FDObjects``. Made by :mod:`tvcfdi.fdi.synthesis`, judged
by :mod:`tvcfdi.fdi.performance`; also importable from :mod:`tvcfdi.fdi` and
:mod:`tvcfdi.fdi.synthesis`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypeAlias

import control as ct
import numpy as np

if TYPE_CHECKING:
    from .model import FDIModel

#: A realisation ``(A, B, C, D)``.
Realization: TypeAlias = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass
class FDIFilter:
    """Residual generator ``r = Q(s) [y; u]``.

    Attributes
    ----------
    sys : control.StateSpace
        Filter with inputs ``[y; u]`` (plant output names, then control names).
    outputs_y, inputs_u : list of str
        Names of the measured outputs and control inputs used.

    Examples
    --------
    >>> import control as ct
    >>> FDIFilter(ct.ss([], [], [], [[1.0, -1.0]])).order
    0
    """

    sys: ct.StateSpace
    outputs_y: list[str] = field(default_factory=list)
    inputs_u: list[str] = field(default_factory=list)

    @property
    def order(self) -> int:
        """Number of states of the (minimal) filter."""
        return int(self.sys.nstates)


@dataclass
class FDIFilterIF:
    """Internal form ``r = R(s) [f; w; aux]`` of a residual generator.

    ``faults``, ``noise`` and ``aux`` index the inputs of ``sys``.

    Examples
    --------
    >>> import control as ct
    >>> R = FDIFilterIF(ct.ss([], [], [], [[1.0, 0.5]], inputs=["f1", "w"]), faults=[0],
    ...                 noise=[1])
    >>> R.fault_names
    ['f1']
    """

    sys: ct.StateSpace
    faults: list[int] = field(default_factory=list)
    noise: list[int] = field(default_factory=list)
    aux: list[int] = field(default_factory=list)
    #: optional reference for the weak structure test (set by the synthesis):
    #: test points ``lam_k`` and gains ``ref_gain[k, i, j] = ||Q_i(lam_k)|| ||G_fj(lam_k)||``
    #: measured in the equilibrated plant coordinates (see ``fditspec``).
    ref_points: np.ndarray | None = None
    ref_gain: np.ndarray | None = None
    #: optional reference for the strong structure test (set by the synthesis):
    #: ``ref_w = (A, B, C, D)`` the filter rows on the decoupling-pencil coordinates
    #: re-realised with the *reference denominator* (all roots at the default stability
    #: degree, see ``fdisspec``; the actual rows for ``minimal=False``) and
    #: ``ref_g = (A_uc, H, b_c, b_uc)``, ``g(lam) = b_c + H (lam I - A_uc)^{-1} b_uc``
    #: over the fault inputs; the reference internal form is ``Rref_ij = w_i g_j``.
    ref_w: Realization | None = None
    ref_g: Realization | None = None

    @property
    def fault_names(self) -> list[str]:
        """Names of the fault inputs of the internal form."""
        return [self.sys.input_labels[i] for i in self.faults]


@dataclass
class SynthesisInfo:
    """Diagnostics of one synthesised filter.

    Attributes
    ----------
    degs : list of int
        Left minimal indices of the nullspace basis used (``G_e`` with the
        decoupled faults appended to the disturbances).
    tcond : float
        Condition number of the non-orthogonal transformations employed (the
        combination matrix ``h``; balancing is by exact powers of two and is
        not counted).
    S : ndarray of bool
        Structure matrix of the result (strong at ``fd_freq`` if given).
    hdesign : ndarray
        Combination matrix applied to the solution space of the selected degree.
    order : int
        Order of the returned (minimal) filter.
    poles : ndarray
        Filter poles.

    Examples
    --------
    >>> import numpy as np
    >>> SynthesisInfo([0], 1.0, np.ones((1, 1), bool), np.ones((1, 1)), 0, np.zeros(0)).order
    0
    """

    degs: list[int]
    tcond: float
    S: np.ndarray
    hdesign: np.ndarray
    order: int
    poles: np.ndarray


def fdifeval(Q: FDIFilter | ct.StateSpace | list[FDIFilter | ct.StateSpace]
             | tuple[FDIFilter | ct.StateSpace, ...], sysf: FDIModel, *, minimal: bool = False,
             atol: float = 0.0) -> FDIFilterIF | list[FDIFilterIF]:
    """Internal form of a filter on a synthesis model: ``R = Q [[G], [I_u, 0]]`` (``fdIFeval``).

    ``Q`` acts on ``[y; u]`` (an :class:`FDIFilter`, a ``control.StateSpace`` with
    ``p + mu`` inputs, or a list of either: a bank, giving a list); ``sysf`` is the
    :class:`~tvcfdi.fdi.model.FDIModel` with ``y = G [u; d; f; w; aux]``. The result has
    every input of ``sysf`` (named as there) with the model's ``faults``, ``noise`` and
    ``aux`` indices, so the control and disturbance columns of ``R`` show what the filter
    fails to decouple (zero for an exact design). With ``minimal`` the product is reduced
    to a minimal realisation (``tb01pd``, rank tolerance ``atol``; 0 selects its default).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from tvcfdi.fdi import fdimodset
    >>> m = fdimodset(ct.ss(-1.0, 1.0, [[1.0], [1.0]], 0.0), controls=[0], faults_sen=[0, 1])
    >>> Q = ct.ss([], [], [], [[1.0, -1.0, 0.0]])  # r = y1 - y2: u decoupled
    >>> R = fdifeval(Q, m)
    >>> R.faults, np.round(R.sys.D, 12).tolist()
    ([1, 2], [[0.0, 1.0, -1.0]])
    """
    if isinstance(Q, list | tuple):
        return [_internal_form(q, sysf, minimal, atol) for q in Q]
    return _internal_form(Q, sysf, minimal, atol)


def _internal_form(Q: FDIFilter | ct.StateSpace, sysf: FDIModel, minimal: bool,
                   atol: float) -> FDIFilterIF:
    from tvcfdi.lti.ss import minreal

    qs = Q.sys if isinstance(Q, FDIFilter) else Q
    G = sysf.sys
    p, m, mu = G.noutputs, G.ninputs, len(sysf.controls)
    if qs.ninputs != p + mu:
        raise ValueError(f"the filter has {qs.ninputs} inputs; [y; u] of the model has "
                         f"{p + mu}")
    sel = np.zeros((mu, m))
    sel[np.arange(mu), list(sysf.controls)] = 1.0
    A, B = np.asarray(G.A, dtype=float), np.asarray(G.B, dtype=float)
    Ge = ct.ss(A, B, np.vstack([np.asarray(G.C, dtype=float), np.zeros((mu, A.shape[0]))]),
               np.vstack([np.asarray(G.D, dtype=float), sel]), G.dt)
    R = ct.series(Ge, ct.ss(qs.A, qs.B, qs.C, qs.D, qs.dt))
    if minimal and R.nstates:
        R = ct.ss(*minreal(R.A, R.B, R.C, R.D, tol=atol), R.dt)
    R = ct.ss(R.A, R.B, R.C, R.D, R.dt, inputs=list(G.input_labels),
              outputs=list(qs.output_labels))
    return FDIFilterIF(sys=R, faults=list(sysf.faults), noise=list(sysf.noise),
                       aux=list(sysf.aux))
