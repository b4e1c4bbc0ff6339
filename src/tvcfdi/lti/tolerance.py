"""The single tolerance policy used for every rank decision in :mod:`tvcfdi`.

Three numbers govern all decisions:

``atol``
    Absolute threshold. A singular value ``sigma`` counts as nonzero only if
    ``sigma > atol``. Default ``0.0``.
``rtol``
    Relative threshold. A singular value counts as nonzero only if
    ``sigma > rtol * ref`` where ``ref`` is the norm of the *whole* matrix or
    pencil the decision belongs to (not of the sub-block currently being
    compressed). Default ``None`` means ``default_rtol(size)`` =
    ``size * 1e3 * eps`` with ``size`` the largest dimension of that problem.
``fd_tol``
    Structural threshold for fault detection (weak structure): an entry ``R_ij``
    of an internal form is treated as identically zero when its size is at most
    ``fd_tol`` relative to a finite reference: for a synthesis result,
    ``|R_ij(lam)| <= fd_tol ||Q_i(lam)|| ||G_fj(lam)||`` at fixed test points; for
    a plain system, ``max_k |R_ij(lam_k)| <= fd_tol max_l max_k |R_il(lam_k)|``
    at complex test points on its frequency scale, away from its poles
    (:func:`tvcfdi.fdi.fditspec`). Default ``1e-4``.

A rank is therefore ``#{sigma_i > max(atol, rtol * ref)}``. The same rule decides
whether a point ``lam`` is a pole of a channel (``rank(lam I - A) < n`` on its
minimal realisation, :func:`tvcfdi.lti.ss.pole_at`) and which states of a channel
are controllable and observable (:func:`tvcfdi.lti.ss.minimal_part`).

Examples
--------
>>> import numpy as np
>>> pol = TolerancePolicy()
>>> pol.rank(np.diag([1.0, 1e-20]))
1
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tvcfdi.transfer import EPS as EPS
from tvcfdi.transfer import STRUCTURE_TOL


def default_rtol(size: int) -> float:
    """Default relative tolerance for a problem whose largest dimension is ``size``.

    Parameters
    ----------
    size : int
        Largest dimension of the matrix or pencil.

    Returns
    -------
    float
        ``max(size, 1) * 1e3 * eps``.

    Examples
    --------
    >>> default_rtol(10) < 1e-11
    True
    """
    return max(int(size), 1) * 1e3 * EPS


@dataclass(frozen=True)
class TolerancePolicy:
    """Container for ``atol``/``rtol``/``fd_tol`` with the rank rule.

    Parameters
    ----------
    atol : float
        Absolute tolerance (default 0).
    rtol : float or None
        Relative tolerance; ``None`` selects :func:`default_rtol`.
    fd_tol : float
        Weak-detection (structural zero) threshold.

    Examples
    --------
    >>> TolerancePolicy(atol=1e-3).threshold(ref=1.0, size=3)
    0.001
    """

    atol: float = 0.0
    rtol: float | None = None
    fd_tol: float = STRUCTURE_TOL

    def threshold(self, ref: float, size: int) -> float:
        """Singular values at or below this value are treated as zero.

        Examples
        --------
        >>> TolerancePolicy(rtol=0.5).threshold(ref=4.0, size=2)
        2.0
        """
        rtol = default_rtol(size) if self.rtol is None else float(self.rtol)
        return max(float(self.atol), rtol * float(ref))

    def rank(self, mat: np.ndarray, ref: float | None = None) -> int:
        """Numerical rank of ``mat`` under the policy.

        Parameters
        ----------
        mat : ndarray
            Matrix to test.
        ref : float, optional
            Reference norm; defaults to the 2-norm of ``mat``.

        Examples
        --------
        >>> TolerancePolicy().rank(np.ones((3, 3)))
        1
        """
        mat = np.atleast_2d(np.asarray(mat, dtype=complex if np.iscomplexobj(mat) else float))
        if mat.size == 0:
            return 0
        sv = np.linalg.svd(mat, compute_uv=False)
        if ref is None:
            ref = sv[0] if sv.size else 0.0
        return int(np.sum(sv > self.threshold(ref, max(mat.shape))))


def policy(atol: float = TolerancePolicy.atol, rtol: float | None = TolerancePolicy.rtol,
           fd_tol: float = TolerancePolicy.fd_tol) -> TolerancePolicy:
    """Build a :class:`TolerancePolicy` (convenience wrapper).

    Examples
    --------
    >>> policy(atol=1e-9).atol
    1e-09
    """
    return TolerancePolicy(atol=float(atol), rtol=rtol, fd_tol=float(fd_tol))
