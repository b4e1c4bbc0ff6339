"""Discrete-time residual evaluation and decision logic.

This module turns a continuous-time residual generator ``Q(s)`` (a stable,
proper LTI filter with inputs ``z = [y; u]`` and outputs ``r``) into a
discrete-time filter running at the actuator-control-computer (ACC) rate, and
turns residual time series into alarms and an isolation decision.

It is generic: it takes python-control ``StateSpace`` objects or plain
``(A, B, C, D)`` matrices and knows nothing about the TVC plant.

Discretisation
--------------
The default method is **Tustin** (bilinear, ``method="tustin"``):

* it maps the open left half plane onto the open unit disc, so a stable
  ``Q(s)`` gives a stable ``Q_d(z)``, and it preserves the DC gain exactly
  (which is what bias-fault residuals and the steady-state initialisation rely
  on);
* its frequency response is the continuous one at a warped frequency,
  ``Q_d(e^{jwT}) = Q(j (2/T) tan(wT/2))``: the frequency error is second order,
  ``(wT)^2/12`` relative (3.3 % at 0.1 fs), with no phase lag.  ZOH instead adds
  a phase lag of about ``wT/2`` (0.31 rad at 0.1 fs) on the strictly proper part
  of the filter;
* the residual generator is fed with *sampled measurements* ``y``, which are not
  piecewise constant between samples, so the ZOH exactness assumption does not
  hold for them.

``method="zoh"`` is available: it is exact when the inputs really are piecewise
constant (e.g. the commanded voltage held by the ACC, or a step test), and it
also preserves stability and DC gain.

Whatever the method, the sample rate must be at least twice the fastest
continuous pole expressed in Hz (``fs >= 2 |p| / (2 pi)``), otherwise a
``ValueError`` is raised.  Relative frequency-response agreement within 1 % up
to 0.1 fs holds for filters whose response is flat near 0.1 fs (poles well
below it, or dominated by the feed-through); a roll-off of -20 dB/decade at
0.1 fs gives about 3.3 % with Tustin (the warping bound above).

Shape conventions
-----------------
``n_t`` samples, ``n_y`` measured outputs, ``n_u`` control inputs, ``n_r``
residuals, ``n_x`` filter states, ``n_batch`` independent runs:

* one run: ``Y`` is ``(n_t, n_y)``, ``U`` is ``(n_t, n_u)``, ``R`` is
  ``(n_t, n_r)``;
* a batch: ``Y`` is ``(n_batch, n_t, n_y)``, ``U`` is ``(n_batch, n_t, n_u)``,
  ``R`` is ``(n_batch, n_t, n_r)``;
* streaming: ``y`` is ``(n_y,)``, ``u`` is ``(n_u,)``, ``r`` is ``(n_r,)``.

Time is always the second-to-last axis and signals the last one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import cont2discrete

__all__ = [
    "DEFAULT_METHOD",
    "DecisionLogic",
    "EvaluationResult",
    "IsolationResult",
    "ResidualGenerator",
    "discretize",
    "thresholds_from_data",
    "thresholds_from_range",
]

#: Default discretisation method (see the module docstring for the rationale).
DEFAULT_METHOD: Literal["tustin"] = "tustin"

_METHODS = {"tustin": "bilinear", "bilinear": "bilinear", "zoh": "zoh"}
_FILTERS = ("none", "rms", "lowpass")
_MARGINAL_TOL = 1e-10
_SINGULAR_COND = 1e12

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


# --------------------------------------------------------------------------- helpers


def _invalid(name: str, value: Any, rule: str) -> ValueError:
    return ValueError(f"{name} = {value!r} is invalid: {rule}")


def _fmt(x: ArrayLike) -> str:
    return np.array2string(np.asarray(x), precision=6, threshold=20)


def _finite_array(name: str, value: ArrayLike, ndim: tuple[int, ...] | None = None) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise _invalid(name, value, "must be a real numeric array") from exc
    if ndim is not None and arr.ndim not in ndim:
        raise ValueError(
            f"{name} has shape {arr.shape} (ndim {arr.ndim}), which is invalid: "
            f"ndim must be one of {ndim}"
        )
    if not np.all(np.isfinite(arr)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(
            f"{name}{list(idx)} = {float(arr[idx])!r} is invalid: all entries must be finite"
        )
    return arr


def _positive_vector(name: str, value: ArrayLike) -> FloatArray:
    arr = _finite_array(name, value, ndim=(0, 1))
    arr = np.atleast_1d(arr).astype(float)
    if arr.size == 0:
        raise _invalid(name, value, "must contain at least one entry")
    bad = np.flatnonzero(arr <= 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{name}[{i}] = {float(arr[i])!r} is invalid: entries must be positive")
    return arr


def _affine(M: FloatArray, v: FloatArray) -> FloatArray:
    """Return ``v @ M.T`` for ``v`` of shape ``(b, n)``, batch-size independent.

    The products are formed element-wise and reduced along the contiguous last
    axis, so each output element is computed with the same operations in the
    same order whatever the batch size: streaming and batched evaluation agree
    bit for bit.
    """
    return (v[:, None, :] * M[None, :, :]).sum(axis=-1)


def _split_system(
    obj: Any, name: str
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, Any]:
    """Return ``(A, B, C, D, dt)``; ``dt`` is 0 (continuous), >0, True or None (static)."""
    if isinstance(obj, ct.StateSpace):
        A, B, C, D = (np.asarray(m, dtype=float) for m in (obj.A, obj.B, obj.C, obj.D))
        dt = obj.dt
        if (dt is None or dt is True) and A.shape[0] > 0:
            # python-control's "unspecified" timebase: with states, continuous and discrete
            # readings give different filters, so guessing would be a silent wrong result
            raise _invalid(f"{name}.dt", dt, "a filter with states needs a definite timebase: "
                           "dt = 0 (continuous) or its sample time (discrete)")
    elif isinstance(obj, ct.TransferFunction):
        return _split_system(ct.ss(obj), name)
    elif isinstance(obj, (tuple, list)) and len(obj) == 4:
        try:
            A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in obj)
        except (TypeError, ValueError) as exc:
            raise _invalid(name, obj, "matrices (A, B, C, D) must be real arrays") from exc
        n = A.shape[0] if A.size else 0
        if A.size == 0:
            A = np.zeros((0, 0))
            B = np.zeros((0, D.shape[1]))
            C = np.zeros((D.shape[0], 0))
        if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n or C.shape[0] != D.shape[0] \
                or B.shape[1] != D.shape[1]:
            raise ValueError(
                f"{name} has inconsistent matrix shapes A {A.shape}, B {B.shape}, "
                f"C {C.shape}, D {D.shape}: rule A (n, n), B (n, m), C (p, n), D (p, m)"
            )
        dt = 0
    else:
        raise _invalid(
            name,
            obj,
            "must be a control.StateSpace, a control.TransferFunction or a tuple (A, B, C, D)",
        )
    for label, m in zip("ABCD", (A, B, C, D), strict=True):
        if not np.all(np.isfinite(m)):
            raise ValueError(f"{name}.{label} = {_fmt(m)} is invalid: entries must be finite")
    if A.shape[0] == 0:
        dt = None
    return A, B, C, D, dt


def _timebase(dt: Any) -> str:
    if dt is None:
        return "static"
    if dt is True:
        return "unspecified"
    return "continuous" if dt == 0 else "discrete"


def _check_stability(poles: NDArray[np.complex128], discrete: bool, name: str,
                     allow_marginal: bool) -> None:
    if poles.size == 0:
        return
    if discrete:
        mag = np.abs(poles)
        i = int(np.argmax(mag))
        limit = 1.0 + _MARGINAL_TOL if allow_marginal else 1.0
        ok = mag[i] <= limit if allow_marginal else mag[i] < limit
        if not ok:
            raise ValueError(
                f"{name} is unstable: pole z = {poles[i]:.6g} has |z| = {mag[i]:.6g}; rule: "
                + ("|z| <= 1 (allow_marginal=True)" if allow_marginal else "|z| < 1")
            )
    else:
        re = poles.real
        i = int(np.argmax(re))
        if allow_marginal:
            ok = re[i] <= _MARGINAL_TOL * max(1.0, abs(poles[i]))
        else:
            ok = re[i] < 0.0
        if not ok:
            raise ValueError(
                f"{name} is unstable: pole s = {poles[i]:.6g} has Re(s) = {re[i]:.6g}; rule: "
                + ("Re(s) <= 0 (allow_marginal=True)" if allow_marginal else "Re(s) < 0")
            )


def _check_sample_rate(poles: NDArray[np.complex128], dt: float, name: str) -> None:
    if poles.size == 0:
        return
    w = float(np.max(np.abs(poles)))
    f = w / (2.0 * math.pi)
    fs = 1.0 / dt
    if fs < 2.0 * f:
        raise ValueError(
            f"sample rate {fs:g} Hz is below twice the fastest filter pole "
            f"({w:g} rad/s = {f:g} Hz) of {name}; rule: fs >= 2*|p|/(2*pi)"
        )


def _check_dt(dt: Any) -> float:
    if isinstance(dt, bool) or dt is None:
        raise _invalid("dt", dt, "sample time must be a positive finite number of seconds")
    try:
        val = float(dt)
    except (TypeError, ValueError) as exc:
        raise _invalid("dt", dt, "sample time must be a positive finite number of seconds") from exc
    if not math.isfinite(val) or val <= 0:
        raise _invalid("dt", dt, "sample time must be > 0 and finite (seconds)")
    return val


def _method(method: str) -> str:
    if not isinstance(method, str) or method.lower() not in _METHODS:
        raise _invalid("method", method, f"must be one of {sorted(_METHODS)}")
    return _METHODS[method.lower()]


def discretize(
    sys: Any,
    dt: float,
    method: str = DEFAULT_METHOD,
    *,
    allow_marginal: bool = False,
) -> ct.StateSpace:
    """Discretise one continuous-time filter at sample time ``dt``.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or tuple (A, B, C, D)
        Continuous-time filter (a plain tuple is read as continuous time).  A
        static gain (no states) is returned unchanged as a discrete system.
    dt : float
        Sample time in seconds, > 0.
    method : {"tustin", "zoh"}, optional
        Discretisation method, ``"tustin"`` (alias ``"bilinear"``) by default; see
        the module docstring for the rationale.
    allow_marginal : bool, optional
        Accept poles on the imaginary axis (marginally stable filters).

    Returns
    -------
    control.StateSpace
        Discrete-time system with ``dt`` set.

    Raises
    ------
    ValueError
        If ``dt <= 0``, the filter is unstable or already discrete, or the sample
        rate is below twice the fastest pole (in Hz).

    Examples
    --------
    >>> import control as ct
    >>> sysd = discretize(ct.tf([1.0], [1.0, 10.0]), 1e-3, method="zoh")
    >>> bool(abs(sysd.A[0, 0] - np.exp(-10.0 * 1e-3)) < 1e-15)   # exact pole map z = e^{pT}
    True
    """
    dt = _check_dt(dt)
    meth = _method(method)
    A, B, C, D, sdt = _split_system(sys, "sys")
    if sdt is None:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)),
                     D, dt)
    if _timebase(sdt) != "continuous":
        raise _invalid("sys.dt", sdt, "discretize() expects a continuous-time system (dt = 0)")
    poles = np.linalg.eigvals(A)
    _check_stability(poles, False, "sys", allow_marginal)
    _check_sample_rate(poles, dt, "sys")
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method=meth)
    return ct.ss(Ad, Bd, Cd, Dd, dt)


# --------------------------------------------------------------------------- generator


class ResidualGenerator:
    """Discrete-time residual generator (a filter or a bank of filters).

    Each filter has inputs ``z = [y; u]`` (the ``n_y`` measured outputs first,
    then the ``n_u`` control inputs).  A bank is stacked block-diagonally in the
    states and by rows in the residuals: residual rows of ``filters[0]`` first.

    Parameters
    ----------
    filters : StateSpace, TransferFunction, tuple (A, B, C, D), or a sequence of them
        The filter, or a bank.  Continuous-time filters (``dt = 0``; plain tuples
        count as continuous) are discretised at ``dt`` with ``method``;
        discrete-time filters are used as they are and must have sample time
        ``dt`` (or an unspecified one, ``dt=True``); static gains need no
        discretisation.  A sequence is a bank when its items are systems or
        tuples; a 4-item sequence of arrays is read as one ``(A, B, C, D)``.
    dt : float, optional
        Sample time in seconds (> 0).  Required unless every filter is discrete
        with a numeric ``dt``.
    n_y : int
        Number of measured outputs at the head of ``z``; ``n_u`` is the rest.
    method : {"tustin", "zoh"}, optional
        Discretisation method (default ``"tustin"``).
    x0 : array_like, optional
        Explicit initial state ``(n_x,)``.  By default the state starts from the
        steady state of the first sample ``z0``: ``(I - Ad) x0 = Bd z0``, so a
        constant input gives a constant residual from sample 0 (no start-up
        transient alarm).
    residual_names : sequence of str, optional
        One name per residual; default ``"r1"``, ``"r2"``, ...
    allow_marginal : bool, optional
        Accept marginally stable filters (poles on the stability boundary).  With
        a pole at ``z = 1`` the steady state is not unique: the minimum-norm
        least-squares solution is used when it solves ``(I - Ad) x0 = Bd z0``
        exactly (e.g. ``z0 = 0``), and a ``ValueError`` asks for ``x0=``
        otherwise.

    Raises
    ------
    ValueError
        For a non-positive sample time, an unstable filter, a sample rate below
        twice the fastest pole, inconsistent input counts or bad ``x0``.

    Examples
    --------
    >>> import control as ct
    >>> gen = ResidualGenerator(ct.tf([1.0, 0.0], [1.0, 10.0]), dt=1e-3, n_y=1)
    >>> gen.n_r, gen.n_y, gen.n_u, gen.method
    (1, 1, 0, 'tustin')
    >>> r = gen.run(np.ones((5, 1)))     # constant input: steady state from sample 0
    >>> bool(np.allclose(r, 0.0, atol=1e-12))
    True
    >>> gen.step([2.0]).shape
    (1,)
    """

    def __init__(
        self,
        filters: Any,
        dt: float | None = None,
        *,
        n_y: int,
        method: str = DEFAULT_METHOD,
        x0: ArrayLike | None = None,
        residual_names: Sequence[str] | None = None,
        allow_marginal: bool = False,
    ) -> None:
        meth = _method(method)
        self._method_name = "tustin" if meth == "bilinear" else "zoh"
        items = self._as_bank(filters)
        parts = [_split_system(f, f"filters[{i}]") for i, f in enumerate(items)]

        # sample time
        kinds = [_timebase(p[4]) for p in parts]
        numeric_dts = [float(p[4]) for p, k in zip(parts, kinds, strict=True) if k == "discrete"]
        if dt is None:
            if "continuous" in kinds or not numeric_dts:
                raise _invalid("dt", dt, "a sample time is required unless every filter is "
                               "discrete with a numeric dt")
            dt = numeric_dts[0]
        dt = _check_dt(dt)
        for i, (p, k) in enumerate(zip(parts, kinds, strict=True)):
            if k == "discrete" and not math.isclose(float(p[4]), dt, rel_tol=1e-12):
                raise ValueError(
                    f"filters[{i}].dt = {p[4]!r} is invalid: discrete filters must have the "
                    f"sample time dt = {dt!r}"
                )

        # inputs
        n_in = {p[1].shape[1] for p in parts}
        if len(n_in) != 1:
            counts = [p[1].shape[1] for p in parts]
            raise ValueError(
                f"filters input counts {counts} are invalid: every filter of a bank takes the "
                f"same z = [y; u]"
            )
        n_z = n_in.pop()
        if isinstance(n_y, bool) or not isinstance(n_y, (int, np.integer)) \
                or not 0 <= int(n_y) <= n_z:
            raise _invalid("n_y", n_y, f"must be an integer in [0, {n_z}] (filter inputs)")
        self._n_y = int(n_y)
        self._n_u = n_z - self._n_y

        # discretise and check each filter
        blocks = []
        for i, ((A, B, C, D, _), kind) in enumerate(zip(parts, kinds, strict=True)):
            name = f"filters[{i}]"
            if kind == "static":
                blocks.append((A, B, C, D))
                continue
            poles = np.linalg.eigvals(A)
            if kind == "continuous":
                _check_stability(poles, False, name, allow_marginal)
                _check_sample_rate(poles, dt, name)
                Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method=meth)
                blocks.append((Ad, Bd, Cd, Dd))
            else:
                _check_stability(poles, True, name, allow_marginal)
                blocks.append((A, B, C, D))
        self._dt = dt
        self._Ad, self._Bd, self._Cd, self._Dd = self._stack(blocks, n_z)
        n_x, n_r = self._Ad.shape[0], self._Cd.shape[0]
        # rounding may put a very slow stable pole on |z| = 1 (handled as singular below),
        # but never outside the unit circle
        _check_stability(np.linalg.eigvals(self._Ad), True, "discretised filter bank", True)
        self._M = np.block([[self._Ad, self._Bd], [self._Cd, self._Dd]]) if n_x else \
            np.hstack([np.zeros((n_r, 0)), self._Dd])
        self._n_x = n_x
        self._n_r = n_r
        rows, start = [], 0
        for b in blocks:
            rows.append(slice(start, start + b[2].shape[0]))
            start += b[2].shape[0]
        self._rows = tuple(rows)

        if residual_names is None:
            self._names = tuple(f"r{i + 1}" for i in range(n_r))
        else:
            names = tuple(str(s) for s in residual_names)
            if len(names) != n_r or len(set(names)) != n_r:
                raise _invalid("residual_names", residual_names,
                               f"must be {n_r} unique names (one per residual)")
            self._names = names

        # steady-state map x0 = P z0
        I_A = np.eye(n_x) - self._Ad
        self._singular = bool(n_x) and np.linalg.cond(I_A) > _SINGULAR_COND
        if n_x == 0:
            self._P = np.zeros((0, n_z))
        elif self._singular:
            self._P = np.linalg.pinv(I_A, rcond=1e-10) @ self._Bd
        else:
            self._P = np.linalg.solve(I_A, self._Bd)
        self._x0 = None if x0 is None else self._check_x0(x0)
        self._x: FloatArray | None = None

    # ---------------------------------------------------------------- construction
    @staticmethod
    def _as_bank(filters: Any) -> list[Any]:
        if isinstance(filters, (ct.StateSpace, ct.TransferFunction)):
            return [filters]
        if isinstance(filters, (list, tuple)):
            if len(filters) == 0:
                raise _invalid("filters", filters, "must contain at least one filter")
            if all(isinstance(f, (ct.StateSpace, ct.TransferFunction, tuple)) for f in filters):
                return list(filters)
            if len(filters) == 4:
                return [tuple(filters)]
        raise _invalid(
            "filters", filters,
            "must be a StateSpace/TransferFunction, a tuple (A, B, C, D) or a sequence of them",
        )

    @staticmethod
    def _stack(blocks: list[tuple[FloatArray, ...]], n_z: int) -> tuple[FloatArray, ...]:
        n_x = sum(b[0].shape[0] for b in blocks)
        n_r = sum(b[2].shape[0] for b in blocks)
        Ad = np.zeros((n_x, n_x))
        Bd = np.zeros((n_x, n_z))
        Cd = np.zeros((n_r, n_x))
        Dd = np.zeros((n_r, n_z))
        i = j = 0
        for A, B, C, D in blocks:
            nx, nr = A.shape[0], C.shape[0]
            Ad[i:i + nx, i:i + nx] = A
            Bd[i:i + nx, :] = B
            Cd[j:j + nr, i:i + nx] = C
            Dd[j:j + nr, :] = D
            i += nx
            j += nr
        return Ad, Bd, Cd, Dd

    def _check_x0(self, x0: ArrayLike) -> FloatArray:
        arr = _finite_array("x0", x0, ndim=(1,))
        if arr.shape != (self._n_x,):
            raise ValueError(f"x0 has shape {arr.shape}, which is invalid: expected "
                             f"({self._n_x},) (one entry per filter state)")
        return arr.copy()

    # ---------------------------------------------------------------- properties
    @property
    def dt(self) -> float:
        """Sample time in seconds."""
        return self._dt

    @property
    def fs(self) -> float:
        """Sample rate in Hz."""
        return 1.0 / self._dt

    @property
    def method(self) -> str:
        """Discretisation method used for continuous filters (``"tustin"`` or ``"zoh"``)."""
        return self._method_name

    @property
    def n_y(self) -> int:
        """Number of measured outputs (head of ``z``)."""
        return self._n_y

    @property
    def n_u(self) -> int:
        """Number of control inputs (tail of ``z``)."""
        return self._n_u

    @property
    def n_r(self) -> int:
        """Number of residuals."""
        return self._n_r

    @property
    def n_x(self) -> int:
        """Number of filter states."""
        return self._n_x

    @property
    def residual_names(self) -> tuple[str, ...]:
        """Residual names."""
        return self._names

    @property
    def rows(self) -> tuple[slice, ...]:
        """Residual rows contributed by each filter of the bank."""
        return self._rows

    @property
    def matrices(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Copies of the discrete matrices ``(Ad, Bd, Cd, Dd)``."""
        return self._Ad.copy(), self._Bd.copy(), self._Cd.copy(), self._Dd.copy()

    @property
    def sys(self) -> ct.StateSpace:
        """The discrete bank as a ``control.StateSpace`` with ``dt`` set."""
        return ct.ss(self._Ad, self._Bd, self._Cd, self._Dd, self._dt)

    @property
    def state(self) -> FloatArray | None:
        """Current streaming state, or ``None`` before the first :meth:`step`."""
        return None if self._x is None else self._x.copy()

    def dc_gain(self) -> FloatArray:
        """Static gain ``(n_r, n_y + n_u)`` of the discrete bank from ``z`` to ``r``.

        Both methods preserve the continuous DC gain.  Column ``j < n_y`` is the
        residuals' static gain to an additive bias on sensor ``j``.

        Examples
        --------
        >>> import control as ct
        >>> gen = ResidualGenerator(ct.tf([2.0], [1.0, 4.0]), dt=0.01, n_y=1)
        >>> gen.dc_gain().round(12).tolist()
        [[0.5]]
        """
        return self._Cd @ self._P + self._Dd

    # ---------------------------------------------------------------- state handling
    def steady_state(self, y0: ArrayLike, u0: ArrayLike | None = None) -> FloatArray:
        """Return ``x0`` solving ``(I - Ad) x0 = Bd [y0; u0]``.

        Parameters
        ----------
        y0 : array_like, shape (n_y,) or (n_batch, n_y)
        u0 : array_like, shape (n_u,) or (n_batch, n_u), optional
            May be omitted when ``n_u == 0``.

        Returns
        -------
        ndarray, shape (n_x,) or (n_batch, n_x)

        Raises
        ------
        ValueError
            If ``(I - Ad)`` is singular (a pole at ``z = 1``) and no state solves
            the equation for this sample.

        Examples
        --------
        >>> import control as ct
        >>> gen = ResidualGenerator(ct.ss(-2.0, 1.0, 1.0, 0.0), dt=0.01, n_y=1)
        >>> gen.steady_state([4.0]).round(12).tolist()
        [2.0]
        """
        y = _finite_array("y0", y0, ndim=(1, 2))
        single = y.ndim == 1
        Y = y[None, :] if single else y
        U = self._inputs_u("u0", u0, Y.shape[0], single)
        if Y.shape[-1] != self._n_y:
            raise ValueError(f"y0 has shape {y.shape}, which is invalid: last axis must be "
                             f"n_y = {self._n_y}")
        x0 = self._steady(np.concatenate([Y, U], axis=-1))
        return x0[0] if single else x0

    def _inputs_u(self, name: str, u: ArrayLike | None, n_b: int, single: bool) -> FloatArray:
        if u is None:
            if self._n_u:
                raise _invalid(name, u, f"required: the filters have n_u = {self._n_u} inputs")
            return np.zeros((n_b, 0))
        arr = _finite_array(name, u, ndim=(1,) if single else (2,))
        U = arr[None, :] if single else arr
        if U.shape != (n_b, self._n_u):
            raise ValueError(f"{name} has shape {arr.shape}, which is invalid: expected "
                             f"{(self._n_u,) if single else (n_b, self._n_u)}")
        return U

    def _steady(self, Z: FloatArray) -> FloatArray:
        x0 = _affine(self._P, Z)
        if self._singular:
            lhs = x0 - _affine(self._Ad, x0)
            rhs = _affine(self._Bd, Z)
            err = np.linalg.norm(lhs - rhs, axis=-1)
            tol = 1e-9 * (np.linalg.norm(self._Bd, 2) * np.linalg.norm(Z, axis=-1))
            if np.any(err > tol):
                raise ValueError(
                    "cannot start from the steady state of the first sample: (I - Ad) is "
                    "singular (a filter pole at z = 1) and the first sample excites the "
                    f"integrating mode (equation residual {float(err.max()):.3g}); "
                    "pass x0= explicitly"
                )
        return x0

    def reset(self, x0: ArrayLike | None = None) -> None:
        """Forget the streaming state.

        Parameters
        ----------
        x0 : array_like, shape (n_x,), optional
            Explicit state for the next :meth:`step`.  By default the constructor
            policy applies again (its ``x0`` or the steady state of the next sample).

        Examples
        --------
        >>> import control as ct
        >>> gen = ResidualGenerator(ct.tf([1.0], [1.0, 1.0]), dt=0.1, n_y=1)
        >>> _ = gen.step([1.0]); gen.reset(); gen.state is None
        True
        """
        self._x = None if x0 is None else self._check_x0(x0)

    # ---------------------------------------------------------------- evaluation
    def step(self, y: ArrayLike, u: ArrayLike | None = None) -> FloatArray:
        """Process one sample and return the residual vector ``r_k``.

        ``r_k = Cd x_k + Dd z_k`` and ``x_{k+1} = Ad x_k + Bd z_k`` with
        ``z_k = [y_k; u_k]``.  On the first call after construction or
        :meth:`reset` the state is initialised (explicit ``x0`` or steady state).

        Parameters
        ----------
        y : array_like, shape (n_y,)
        u : array_like, shape (n_u,), optional (omit when ``n_u == 0``)

        Returns
        -------
        ndarray, shape (n_r,)

        Examples
        --------
        >>> import control as ct
        >>> gen = ResidualGenerator(ct.tf([1.0], [1.0, 1.0]), dt=0.1, n_y=1)
        >>> [round(float(gen.step([1.0])[0]), 12) for _ in range(3)]
        [1.0, 1.0, 1.0]
        """
        yv = _finite_array("y", y, ndim=(0, 1))
        yv = np.atleast_1d(yv)
        if yv.shape != (self._n_y,):
            raise ValueError(f"y has shape {yv.shape}, which is invalid: expected ({self._n_y},)")
        if u is not None:
            u = np.atleast_1d(np.asarray(u, dtype=float))
        U = self._inputs_u("u", u, 1, True)
        z = np.concatenate([yv[None, :], U], axis=-1)
        if self._x is None:
            self._x = self._x0.copy() if self._x0 is not None else self._steady(z)[0]
        x_next, r = self._advance(self._x[None, :], z)
        self._x = x_next[0]
        return r[0]

    def _advance(self, x: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        out = _affine(self._M, np.concatenate([x, z], axis=-1))
        return out[:, : self._n_x], out[:, self._n_x:]

    def run(
        self,
        Y: ArrayLike,
        U: ArrayLike | None = None,
        *,
        x0: ArrayLike | None = None,
    ) -> FloatArray:
        """Filter whole records, one run or a batch, without touching the streaming state.

        Parameters
        ----------
        Y : array_like, shape (n_t, n_y) or (n_batch, n_t, n_y)
        U : array_like, shape (n_t, n_u) or (n_batch, n_t, n_u), optional
            Omit when ``n_u == 0``.
        x0 : array_like, shape (n_x,) or (n_batch, n_x), optional
            Initial state(s).  Default: the constructor's ``x0`` if given, else the
            steady state of each run's first sample.

        Returns
        -------
        ndarray, shape (n_t, n_r) or (n_batch, n_t, n_r)
            Bit-for-bit equal to repeated :meth:`step` calls.

        Examples
        --------
        >>> import control as ct
        >>> gen = ResidualGenerator(ct.tf([1.0, 0.0], [1.0, 10.0]), dt=1e-3, n_y=1)
        >>> gen.run(np.zeros((4, 3, 1))).shape
        (4, 3, 1)
        """
        Yarr = _finite_array("Y", Y, ndim=(2, 3))
        single = Yarr.ndim == 2
        Yb = Yarr[None] if single else Yarr
        n_b, n_t, n_yy = Yb.shape
        if n_yy != self._n_y:
            raise ValueError(f"Y has shape {Yarr.shape}, which is invalid: last axis must be "
                             f"n_y = {self._n_y}")
        if n_t == 0:
            raise ValueError(f"Y has shape {Yarr.shape}, which is invalid: needs >= 1 sample")
        if U is None:
            if self._n_u:
                raise _invalid("U", U, f"required: the filters have n_u = {self._n_u} inputs")
            Ub = np.zeros((n_b, n_t, 0))
        else:
            Uarr = _finite_array("U", U, ndim=(Yarr.ndim,))
            Ub = Uarr[None] if single else Uarr
            if Ub.shape != (n_b, n_t, self._n_u):
                expected = (n_t, self._n_u) if single else (n_b, n_t, self._n_u)
                raise ValueError(f"U has shape {Uarr.shape}, which is invalid: expected "
                                 f"{expected} to match Y {Yarr.shape}")
        Z = np.concatenate([Yb, Ub], axis=-1)
        if x0 is not None:
            xa = _finite_array("x0", x0, ndim=(1, 2))
            if xa.shape not in ((self._n_x,), (n_b, self._n_x)):
                raise ValueError(f"x0 has shape {xa.shape}, which is invalid: expected "
                                 f"({self._n_x},) or ({n_b}, {self._n_x})")
            x = np.broadcast_to(xa, (n_b, self._n_x)).copy()
        elif self._x0 is not None:
            x = np.broadcast_to(self._x0, (n_b, self._n_x)).copy()
        else:
            x = self._steady(Z[:, 0, :])
        R = np.empty((n_b, n_t, self._n_r))
        for k in range(n_t):
            x, R[:, k, :] = self._advance(x, Z[:, k, :])
        return R[0] if single else R


# --------------------------------------------------------------------------- decisions


@dataclass(frozen=True, eq=False)
class IsolationResult:
    """Outcome of matching an alarm signature against the structure matrix.

    Attributes
    ----------
    status : {"ok", "fault", "unisolable"}
        ``"ok"``: no alarm.  ``"fault"``: exactly one candidate fault.
        ``"unisolable"``: alarms, but zero or several candidates.
    fault : str or None
        The isolated fault when ``status == "fault"``.
    candidates : tuple of str
        Faults consistent with the alarms (see :meth:`DecisionLogic.isolate`).
    alarms : ndarray of bool, shape (n_r,)
        The alarm signature (read-only).
    alarmed : tuple of str
        Names of the residuals in alarm.
    exact : bool
        Whether the candidates' structure columns equal the signature exactly
        (``False`` when they only cover it, or without a structure matrix).

    Examples
    --------
    >>> res = IsolationResult("fault", "y_a", ("y_a",), np.array([False, True]), ("r2",), True)
    >>> res.message
    'fault in sensor y_a'
    """

    status: Literal["ok", "fault", "unisolable"]
    fault: str | None
    candidates: tuple[str, ...]
    alarms: BoolArray
    alarmed: tuple[str, ...] = ()
    exact: bool = False

    @property
    def message(self) -> str:
        """Human-readable decision."""
        if self.status == "ok":
            return "no fault detected"
        if self.status == "fault":
            msg = f"fault in sensor {self.fault}"
            if not self.exact:
                msg += f" (partial signature: alarms on {', '.join(self.alarmed)} only)"
            return msg
        where = ", ".join(self.alarmed)
        if self.candidates:
            return (f"fault detected on {where} but unisolable: candidates "
                    f"{', '.join(self.candidates)}")
        return (f"fault detected on {where} but unisolable: no single fault of the structure "
                "matrix is consistent with the alarm signature")


@dataclass(frozen=True, eq=False)
class EvaluationResult:
    """Time series produced by :meth:`DecisionLogic.evaluate`.

    Shapes follow the residual input: ``(n_t, n_r)`` or ``(n_batch, n_t, n_r)``.

    Attributes
    ----------
    evaluated : ndarray of float
        The evaluation signal compared with the thresholds (``|r|``, moving RMS
        or low-passed ``|r|``).
    exceed : ndarray of bool
        ``evaluated > thresholds`` sample by sample.
    alarms : ndarray of bool
        Alarm state after persistence (and latching, if enabled).
    first_alarm : ndarray of int, shape (n_r,) or (n_batch, n_r)
        Index of the first alarm sample per residual, -1 if none.
    isolation : IsolationResult or list of IsolationResult
        Decision on the alarm vector at the last sample (one per run for a batch).

    Examples
    --------
    >>> logic = DecisionLogic([1.0])
    >>> out = logic.evaluate(np.array([[0.0], [2.0]]))
    >>> out.first_alarm.tolist(), out.detection_index
    ([1], 1)
    """

    evaluated: FloatArray
    exceed: BoolArray
    alarms: BoolArray
    first_alarm: NDArray[np.int64]
    isolation: IsolationResult | list[IsolationResult]

    @property
    def detection_index(self) -> int | NDArray[np.int64]:
        """First sample with any alarm (-1 if none); an array for a batch."""
        fa = np.where(self.first_alarm < 0, np.iinfo(np.int64).max, self.first_alarm)
        det = fa.min(axis=-1)
        det = np.where(det == np.iinfo(np.int64).max, -1, det)
        return int(det) if det.ndim == 0 else det


class DecisionLogic:
    """Thresholds, evaluation filter, persistence, latching and isolation.

    Per sample ``k`` and residual ``i``:

    1. evaluation signal ``e_k``: ``|r_k|`` (``filter="none"``); the RMS over the
       last ``window`` samples (``"rms"``; fewer at the start, averaging over the
       samples seen so far); or ``e_k = e_{k-1} + alpha (|r_k| - e_{k-1})``
       (``"lowpass"``, started at ``e_0 = |r_0|``; ``alpha = 1 - exp(-T/tau)`` for
       a time constant ``tau``);
    2. exceedance ``e_k > threshold_i`` (strictly above);
    3. persistence: an alarm is raised once the exceedance has held for
       ``persistence`` consecutive samples (so ``persistence - 1`` do not alarm);
    4. latching (default): once raised, an alarm stays until :meth:`reset`.
       With ``latch=False`` the alarm drops as soon as the exceedance stops.

    Isolation matches the alarm vector with the structure matrix (see
    :meth:`isolate`).

    Parameters
    ----------
    thresholds : array_like, shape (n_r,)
        Positive finite thresholds, one per residual.
    structure : array_like of bool, shape (n_r, n_f), optional
        Structure matrix: ``S[i, j]`` true when residual ``i`` reacts to fault ``j``.
        Without it, alarms are reported as ``"unisolable"`` with no candidates.
    fault_names : sequence of str, optional
        One per structure column; default ``"f1"``, ``"f2"``, ...
    residual_names : sequence of str, optional
        One per residual; default ``"r1"``, ``"r2"``, ...
    persistence : int, optional
        Consecutive samples above threshold needed for an alarm (>= 1, default 1).
    filter : {"none", "rms", "lowpass"}, optional
        Evaluation filter (default ``"none"``).
    window : int, optional
        Moving-RMS window in samples (>= 1), required with ``filter="rms"``.
    alpha : float, optional
        Low-pass coefficient in (0, 1], required with ``filter="lowpass"``.
    latch : bool, optional
        Latching alarms (default ``True``).

    Examples
    --------
    >>> logic = DecisionLogic([0.1, 0.1, 0.1], structure=np.eye(3, dtype=bool),
    ...                       fault_names=["theta_m", "y_a", "i_q"], persistence=2)
    >>> logic.update([0.0, 0.5, 0.0]).status      # first sample above: not yet
    'ok'
    >>> logic.update([0.0, 0.5, 0.0]).message
    'fault in sensor y_a'
    >>> logic.update([0.0, 0.0, 0.0]).message     # latched
    'fault in sensor y_a'
    """

    def __init__(
        self,
        thresholds: ArrayLike,
        *,
        structure: ArrayLike | None = None,
        fault_names: Sequence[str] | None = None,
        residual_names: Sequence[str] | None = None,
        persistence: int = 1,
        filter: Literal["none", "rms", "lowpass"] = "none",
        window: int | None = None,
        alpha: float | None = None,
        latch: bool = True,
    ) -> None:
        self._thr = _positive_vector("thresholds", thresholds)
        n_r = self._thr.size
        self._n_r = n_r
        if isinstance(persistence, bool) or not isinstance(persistence, (int, np.integer)) \
                or persistence < 1:
            raise _invalid("persistence", persistence, "must be an integer >= 1 (samples)")
        self._persistence = int(persistence)
        if filter not in _FILTERS:
            raise _invalid("filter", filter, f"must be one of {_FILTERS}")
        self._filter = filter
        if filter == "rms":
            if isinstance(window, bool) or not isinstance(window, (int, np.integer)) \
                    or window < 1:
                raise _invalid("window", window,
                               "must be an integer >= 1 (samples) with filter='rms'")
            self._window = int(window)
        elif window is not None:
            raise _invalid("window", window, "is only used with filter='rms'")
        else:
            self._window = 0
        if filter == "lowpass":
            if alpha is None or isinstance(alpha, bool) or not isinstance(
                    alpha, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(alpha) or not 0.0 < alpha <= 1.0:
                raise _invalid("alpha", alpha, "must be a number in (0, 1] with filter='lowpass'")
            self._alpha = float(alpha)
        elif alpha is not None:
            raise _invalid("alpha", alpha, "is only used with filter='lowpass'")
        else:
            self._alpha = 1.0
        self._latch = bool(latch)

        if residual_names is None:
            self._rnames = tuple(f"r{i + 1}" for i in range(n_r))
        else:
            rn = tuple(str(s) for s in residual_names)
            if len(rn) != n_r or len(set(rn)) != n_r:
                raise _invalid("residual_names", residual_names,
                               f"must be {n_r} unique names (one per threshold)")
            self._rnames = rn

        if structure is None:
            if fault_names is not None:
                raise _invalid("fault_names", fault_names, "needs a structure matrix")
            self._S: BoolArray | None = None
            self._fnames: tuple[str, ...] = ()
        else:
            S = np.asarray(structure)
            if S.ndim != 2 or S.shape[0] != n_r or S.shape[1] < 1:
                raise ValueError(f"structure has shape {S.shape}, which is invalid: expected "
                                 f"({n_r}, n_f) with n_f >= 1 (rows = residuals)")
            if S.dtype != bool:
                Sf = _finite_array("structure", S, ndim=(2,))
                if not np.all((Sf == 0) | (Sf == 1)):
                    raise _invalid("structure", S.tolist(), "entries must be boolean or 0/1")
                S = Sf.astype(bool)
            self._S = S.copy()
            self._S.setflags(write=False)
            n_f = S.shape[1]
            if fault_names is None:
                self._fnames = tuple(f"f{j + 1}" for j in range(n_f))
            else:
                fn = tuple(str(s) for s in fault_names)
                if len(fn) != n_f or len(set(fn)) != n_f:
                    raise _invalid("fault_names", fault_names,
                                   f"must be {n_f} unique names (one per structure column)")
                self._fnames = fn
        self._state: dict[str, Any] | None = None
        self._last_e: FloatArray | None = None

    # ---------------------------------------------------------------- properties
    @property
    def thresholds(self) -> FloatArray:
        """Copy of the thresholds."""
        return self._thr.copy()

    @property
    def n_r(self) -> int:
        """Number of residuals."""
        return self._n_r

    @property
    def structure(self) -> BoolArray | None:
        """The structure matrix (read-only), or ``None``."""
        return self._S

    @property
    def fault_names(self) -> tuple[str, ...]:
        """Fault names (structure columns)."""
        return self._fnames

    @property
    def residual_names(self) -> tuple[str, ...]:
        """Residual names."""
        return self._rnames

    @property
    def evaluated(self) -> FloatArray | None:
        """Last streaming evaluation signal ``e_k`` (``None`` before the first update)."""
        return None if self._last_e is None else self._last_e.copy()

    @property
    def alarms(self) -> BoolArray:
        """Current streaming alarm vector (all false before the first update)."""
        if self._state is None:
            return np.zeros(self._n_r, dtype=bool)
        return self._state["alarm"][0].copy()

    # ---------------------------------------------------------------- kernel
    def _init_state(self, n_b: int) -> dict[str, Any]:
        return {
            "k": 0,
            "buf": np.zeros((n_b, self._n_r, max(self._window, 1))),
            "e": np.zeros((n_b, self._n_r)),
            "count": np.zeros((n_b, self._n_r), dtype=np.int64),
            "latched": np.zeros((n_b, self._n_r), dtype=bool),
            "alarm": np.zeros((n_b, self._n_r), dtype=bool),
        }

    def _kernel(self, st: dict[str, Any], r: FloatArray) -> tuple[FloatArray, BoolArray]:
        """Advance the state by one sample of ``r`` (``(n_b, n_r)``), batch independent."""
        k = st["k"]
        a = np.abs(r)
        if self._filter == "none":
            e = a
        elif self._filter == "rms":
            st["buf"][:, :, k % self._window] = r * r
            e = np.sqrt(st["buf"].sum(axis=-1) / min(k + 1, self._window))
        else:
            e = a if k == 0 else st["e"] + self._alpha * (a - st["e"])
        st["e"] = e
        exceed = e > self._thr
        st["count"] = np.where(exceed, st["count"] + 1, 0)
        raw = st["count"] >= self._persistence
        st["latched"] = st["latched"] | raw
        st["alarm"] = st["latched"] if self._latch else raw
        st["k"] = k + 1
        return e, exceed

    # ---------------------------------------------------------------- API
    def reset(self) -> None:
        """Clear the streaming state: alarms, counters and evaluation filter.

        Examples
        --------
        >>> logic = DecisionLogic([1.0])
        >>> _ = logic.update([5.0]); logic.reset(); logic.alarms.tolist()
        [False]
        """
        self._state = None
        self._last_e = None

    def update(self, r: ArrayLike) -> IsolationResult:
        """Process one residual sample and return the current decision.

        Parameters
        ----------
        r : array_like, shape (n_r,)

        Returns
        -------
        IsolationResult
            Decision on the current alarm vector.

        Examples
        --------
        >>> logic = DecisionLogic([1.0, 1.0])
        >>> logic.update([0.5, 0.5]).status, logic.update([0.5, 3.0]).alarms.tolist()
        ('ok', [False, True])
        """
        rv = np.atleast_1d(_finite_array("r", r, ndim=(0, 1)))
        if rv.shape != (self._n_r,):
            raise ValueError(f"r has shape {rv.shape}, which is invalid: expected ({self._n_r},)")
        if self._state is None:
            self._state = self._init_state(1)
        e, _ = self._kernel(self._state, rv[None, :])
        self._last_e = e[0].copy()
        return self.isolate(self._state["alarm"][0])

    def evaluate(self, R: ArrayLike) -> EvaluationResult:
        """Evaluate whole residual records from a fresh state (streaming state untouched).

        Parameters
        ----------
        R : array_like, shape (n_t, n_r) or (n_batch, n_t, n_r)

        Returns
        -------
        EvaluationResult
            Bit-for-bit equal to repeated :meth:`update` calls from a reset state.

        Examples
        --------
        >>> logic = DecisionLogic([1.0], persistence=2)
        >>> logic.evaluate(np.array([[2.0], [0.0], [2.0], [2.0], [0.0]])).alarms[:, 0].tolist()
        [False, False, False, True, True]
        """
        Rarr = _finite_array("R", R, ndim=(2, 3))
        single = Rarr.ndim == 2
        Rb = Rarr[None] if single else Rarr
        n_b, n_t, n_rr = Rb.shape
        if n_rr != self._n_r:
            raise ValueError(f"R has shape {Rarr.shape}, which is invalid: last axis must be "
                             f"n_r = {self._n_r}")
        if n_t == 0:
            raise ValueError(f"R has shape {Rarr.shape}, which is invalid: needs >= 1 sample")
        st = self._init_state(n_b)
        E = np.empty(Rb.shape)
        X = np.empty(Rb.shape, dtype=bool)
        A = np.empty(Rb.shape, dtype=bool)
        for k in range(n_t):
            E[:, k], X[:, k] = self._kernel(st, Rb[:, k, :])
            A[:, k] = st["alarm"]
        any_alarm = A.any(axis=1)
        first = np.where(any_alarm, A.argmax(axis=1), -1).astype(np.int64)
        iso = [self.isolate(A[b, -1]) for b in range(n_b)]
        if single:
            return EvaluationResult(E[0], X[0], A[0], first[0], iso[0])
        return EvaluationResult(E, X, A, first, iso)

    def isolate(self, alarms: ArrayLike) -> IsolationResult:
        """Match a boolean alarm signature against the structure matrix.

        Rules, for a signature ``a`` (``n_r`` booleans) and structure ``S``:

        * no alarm: ``"ok"``;
        * candidates are the faults whose column equals ``a``; if none does, the
          faults whose column *covers* ``a`` (``S[i, j]`` true wherever ``a[i]``
          is: the residuals not yet in alarm may still fire), with
          ``exact=False``;
        * exactly one candidate: ``"fault"``; otherwise ``"unisolable"`` with the
          candidate set (possibly empty, e.g. a multiple fault under ``S = I``).

        Parameters
        ----------
        alarms : array_like of bool, shape (n_r,)

        Returns
        -------
        IsolationResult

        Examples
        --------
        >>> S = np.array([[1, 1, 0], [1, 1, 1]], dtype=bool)
        >>> logic = DecisionLogic([1.0, 1.0], structure=S, fault_names=["a", "b", "c"])
        >>> res = logic.isolate([True, True])
        >>> res.status, res.candidates
        ('unisolable', ('a', 'b'))
        """
        a = np.asarray(alarms)
        if a.shape != (self._n_r,):
            raise ValueError(f"alarms has shape {a.shape}, which is invalid: expected "
                             f"({self._n_r},)")
        if a.dtype != bool:
            af = _finite_array("alarms", a, ndim=(1,))
            if not np.all((af == 0) | (af == 1)):
                raise _invalid("alarms", a.tolist(), "entries must be boolean or 0/1")
            a = af.astype(bool)
        a = a.copy()
        a.setflags(write=False)
        alarmed = tuple(n for n, on in zip(self._rnames, a, strict=True) if on)
        if not a.any():
            return IsolationResult("ok", None, (), a, (), True)
        if self._S is None:
            return IsolationResult("unisolable", None, (), a, alarmed, False)
        S = self._S
        equal = np.all(S == a[:, None], axis=0)
        exact = bool(equal.any())
        mask = equal if exact else np.all(S | ~a[:, None], axis=0)
        cands = tuple(self._fnames[j] for j in np.flatnonzero(mask))
        if len(cands) == 1:
            return IsolationResult("fault", cands[0], cands, a, alarmed, exact)
        return IsolationResult("unisolable", None, cands, a, alarmed, exact)


# --------------------------------------------------------------------------- thresholds


def thresholds_from_range(
    ranges: ArrayLike,
    fraction: float = 0.05,
    *,
    gains: ArrayLike | None = None,
) -> FloatArray:
    """Thresholds as a fraction of each monitored signal's normal operating range.

    ``threshold_i = fraction * range_i * |gain_i|``.  The paper uses 3-10 % of the
    normal range of motor speed, stroke and motor current.

    Parameters
    ----------
    ranges : array_like, shape (n_r,)
        Normal operating range (max - min) of the signal monitored by residual
        ``i``, positive and finite.
    fraction : float, optional
        In (0, 1]; default 0.05.
    gains : array_like, shape (n_r,), optional
        Static gain of residual ``i`` to its fault (e.g. a column entry of
        :meth:`ResidualGenerator.dc_gain`), finite and non-zero, so the threshold
        is expressed in residual units.  Default 1.

    Returns
    -------
    ndarray, shape (n_r,)

    Examples
    --------
    >>> thresholds_from_range([200.0, 0.02, 10.0], fraction=0.05).tolist()
    [10.0, 0.001, 0.5]
    >>> thresholds_from_range([10.0], fraction=0.1, gains=[-0.5]).tolist()
    [0.5]
    """
    rng = _positive_vector("ranges", ranges)
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float, np.floating,
                                                                 np.integer)) \
            or not math.isfinite(fraction) or not 0.0 < fraction <= 1.0:
        raise _invalid("fraction", fraction, "must be in (0, 1]")
    thr = float(fraction) * rng
    if gains is not None:
        g = np.atleast_1d(_finite_array("gains", gains, ndim=(0, 1)))
        if g.shape != rng.shape:
            raise ValueError(f"gains has shape {g.shape}, which is invalid: expected "
                             f"{rng.shape} (one per range)")
        zero = np.flatnonzero(g == 0)
        if zero.size:
            i = int(zero[0])
            raise ValueError(f"gains[{i}] = {float(g[i])!r} is invalid: gains must be non-zero "
                             "(a residual blind to its fault cannot be thresholded)")
        thr = thr * np.abs(g)
    return thr


def thresholds_from_data(
    R_fault_free: ArrayLike,
    margin: float = 1.2,
    *,
    floor: float = 0.0,
) -> FloatArray:
    """Thresholds from fault-free residual records: ``margin * max |r|``.

    The maximum is over time and over runs, per residual; used by Monte Carlo
    campaigns.

    Parameters
    ----------
    R_fault_free : array_like, shape (n_t, n_r) or (n_batch, n_t, n_r)
        Finite fault-free residuals.
    margin : float, optional
        Multiplicative margin >= 1 (default 1.2).
    floor : float, optional
        Lower bound (>= 0) applied after the margin, for residuals that are
        (numerically) zero without faults.

    Returns
    -------
    ndarray, shape (n_r,)

    Raises
    ------
    ValueError
        For bad shapes, non-finite data, ``margin < 1``, ``floor < 0``, or a
        resulting threshold that is not positive.

    Examples
    --------
    >>> R = np.array([[[0.1, -0.4]], [[-0.3, 0.2]]])      # 2 runs, 1 sample, 2 residuals
    >>> thresholds_from_data(R, margin=1.5).round(12).tolist()
    [0.45, 0.6]
    """
    R = _finite_array("R_fault_free", R_fault_free, ndim=(2, 3))
    if R.shape[-2] == 0 or R.shape[-1] == 0 or (R.ndim == 3 and R.shape[0] == 0):
        raise ValueError(f"R_fault_free has shape {R.shape}, which is invalid: needs >= 1 run, "
                         "sample and residual")
    if isinstance(margin, bool) or not isinstance(margin, (int, float, np.floating, np.integer)) \
            or not math.isfinite(margin) or margin < 1.0:
        raise _invalid("margin", margin, "must be a finite number >= 1")
    if isinstance(floor, bool) or not isinstance(floor, (int, float, np.floating, np.integer)) \
            or not math.isfinite(floor) or floor < 0.0:
        raise _invalid("floor", floor, "must be a finite number >= 0")
    peak = np.abs(R).reshape(-1, R.shape[-1]).max(axis=0)
    thr = np.maximum(float(margin) * peak, float(floor))
    bad = np.flatnonzero(thr <= 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"thresholds[{i}] = {float(thr[i])!r} is invalid: residual {i} is identically zero "
            "in the fault-free data; thresholds must be positive (set floor=)"
        )
    return thr
