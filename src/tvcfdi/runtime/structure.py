"""Which sensor each residual responds to: the structure rule of filter files, and peak gains.

The filter-file check of a structure matrix (:func:`structure_of`) judges a filter's transfer
function by the same rule as the FDI design layer's :func:`tvcfdi.fdi.fditspec` on a plain
system, :func:`tvcfdi.transfer.structure_rows` (five complex test points on the filter's own
frequency scale, an entry against its row's largest), with the threshold
:data:`STRUCTURE_ZERO` instead of ``fd_tol``: a file's inputs carry physical units, so one
valid row can weigh its inputs 1e4 apart (TVC case 2: ``omega_m`` in rad/s at 7.9e-5 of
``y_a`` in m), which the design layer judges in equilibrated coordinates and a plain transfer
function cannot. ``fditspec(sys, fd_tol=STRUCTURE_ZERO)`` gives what the check gives (tested).
:func:`peak_gains` serves the static-gain test of range thresholds (a DC gain against the peak
over the frequency band), a different question, with the same threshold.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tvcfdi.runtime.arguments import BoolArray, FloatArray
from tvcfdi.runtime.discretization import Matrices
from tvcfdi.transfer import structure_rows

__all__ = ["STRUCTURE_ZERO", "peak_gains", "structure_of"]

#: A filter entry (or a static gain) below this fraction of its row's largest (of the residual's
#: peak gain to that sensor) is round-off: the synthesis refines its null vectors to about 1e-16
#: (docs/fdi.md), while valid entries of one row differ by the ratio of their units.
STRUCTURE_ZERO = 1e-9


def peak_gains(continuous: Matrices, columns: Sequence[int], sample_time: float) -> FloatArray:
    """Each residual row's largest gain from each input of ``columns``, over a frequency grid.

    The grid runs from DC to the Nyquist frequency ``pi / sample_time``, starting two decades
    below the filter's slowest pole (16 log-spaced points and DC).

    Examples
    --------
    >>> A, B = np.array([[-1.0]]), np.array([[1.0, 0.0]])
    >>> peak_gains((A, B, np.array([[2.0]]), np.zeros((1, 2))), [0, 1], 0.01).tolist()
    [[2.0, 0.0]]
    """
    A, B, C, D = continuous
    n = A.shape[0]
    cols = list(columns)
    nyquist = math.pi / sample_time
    poles = np.abs(np.linalg.eigvals(A)) if n else np.zeros(0)
    slowest = float(poles[poles > 0].min()) if np.any(poles > 0) else 1.0
    grid = np.concatenate([[0.0], np.logspace(math.log10(min(slowest, nyquist) / 100.0),
                                              math.log10(nyquist), 16)])
    gains = np.zeros((D.shape[0], len(cols)))
    for w in grid:
        H = D[:, cols].astype(complex)
        if n:
            H = H + C @ np.linalg.solve(1j * w * np.eye(n) - A, B[:, cols])
        gains = np.maximum(gains, np.abs(H))
    return gains


def structure_of(continuous: Matrices, columns: Sequence[int]) -> BoolArray:
    """Which of the input ``columns`` each residual row responds to (its structure rows).

    The weak structure of the filter's continuous transfer function restricted to ``columns``
    (:func:`tvcfdi.transfer.structure_rows`, the rule of :func:`tvcfdi.fdi.fditspec`, at the
    threshold :data:`STRUCTURE_ZERO`).

    Examples
    --------
    >>> A, B = np.array([[-1.0]]), np.array([[1.0, 0.0]])
    >>> structure_of((A, B, np.array([[1.0]]), np.zeros((1, 2))), [0, 1]).tolist()
    [[True, False]]
    """
    A, B, C, D = continuous
    cols = list(columns)
    return structure_rows(A, B[:, cols], C, D[:, cols], fd_tol=STRUCTURE_ZERO)
