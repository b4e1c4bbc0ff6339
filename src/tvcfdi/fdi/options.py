"""The detection options shared by the analysis, performance and synthesis functions.

One definition of ``atol``, ``rtol``, ``fd_tol``, ``fd_gain_tol`` and ``fd_freq`` and of
their defaults (:data:`DEFAULTS`). The rank tolerances ``atol``/``rtol`` and the weak-detection
threshold ``fd_tol`` take their defaults from :class:`tvcfdi.lti.tolerance.TolerancePolicy`
(the single rank-decision rule); ``fd_gain_tol`` and ``fd_freq`` are the FDI layer's own.

``atol``, ``rtol``
    Rank tolerances (:mod:`tvcfdi.lti.tolerance`).
``fd_tol``
    Weak detection: an entry of an internal form below ``fd_tol`` relative to its reference is
    structurally zero (:func:`tvcfdi.fdi.fditspec`).
``fd_gain_tol``
    Strong detection: ``|R_ij(jw)| >= fd_gain_tol * peak(R_ij)`` (:func:`tvcfdi.fdi.fdisspec`).
``fd_freq``
    Frequencies (rad/s, or rad/sample) where strong detection is required; ``None``: weak
    detection only.

The public functions keep these as explicit keyword arguments whose defaults are read from
:data:`DEFAULTS`; :class:`FDIOptions` is how the implementation passes them on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from tvcfdi.lti.tolerance import TolerancePolicy


@dataclass(frozen=True)
class FDIOptions:
    """Tolerances and detection frequencies of one FDI call.

    Examples
    --------
    >>> opts = FDIOptions(fd_freq=[0.0, 1.0])
    >>> opts.fd_tol, opts.fd_gain_tol, opts.freqs
    (0.0001, 0.01, [0.0, 1.0])
    >>> opts.tolerance() == TolerancePolicy()
    True
    """

    atol: float = TolerancePolicy.atol
    rtol: float | None = TolerancePolicy.rtol
    fd_tol: float = TolerancePolicy.fd_tol
    fd_gain_tol: float = 1e-2
    fd_freq: float | Sequence[float] | np.ndarray | None = None

    def tolerance(self) -> TolerancePolicy:
        """The rank-decision rule of these options.

        Examples
        --------
        >>> FDIOptions(atol=1e-6).tolerance().atol
        1e-06
        """
        return TolerancePolicy(atol=self.atol, rtol=self.rtol, fd_tol=self.fd_tol)

    @property
    def freqs(self) -> list[float]:
        """``fd_freq`` as a list of floats (empty for ``None``).

        Examples
        --------
        >>> FDIOptions(fd_freq=2.0).freqs, FDIOptions().freqs
        ([2.0], [])
        """
        if self.fd_freq is None:
            return []
        return [float(w) for w in np.atleast_1d(self.fd_freq)]

    def as_dict(self) -> dict[str, Any]:
        """The options as keyword arguments.

        Examples
        --------
        >>> sorted(FDIOptions().as_dict())
        ['atol', 'fd_freq', 'fd_gain_tol', 'fd_tol', 'rtol']
        """
        return asdict(self)


#: the default options (the one place their values are defined)
DEFAULTS = FDIOptions()
