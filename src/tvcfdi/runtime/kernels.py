"""Compiled kernels of the runtime layer: the residual generator and the decision logic.

Plain array functions compiled with numba (``@njit(cache=True)``: compiled on first use, then
loaded from numba's on-disk cache), usable from Python or inside another njit loop (the
batched simulator runs them at the bank's rate). They take and write float64 / bool arrays
only, allocate nothing per sample, and compute **bit for bit** what
:meth:`ResidualGenerator.run <tvcfdi.runtime.generator.ResidualGenerator.run>` and
:meth:`DecisionLogic.evaluate <tvcfdi.runtime.decision.DecisionLogic.evaluate>` compute with
numpy (tested): every sum is formed in numpy's pairwise order (:func:`tree_sum`,
:func:`tree_dot`), products are rounded one by one (numba emits no fused multiply-add without
``fastmath``), and the evaluation filters use the same operations in the same order.

Residual generator (``n_x`` states, ``n_z = n_y + n_u`` inputs, ``n_r`` residuals):

* ``M`` is the ``(n_x + n_r, n_x + n_z)`` matrix ``[[Ad, Bd], [Cd, Dd]]`` (C order), so
  ``[x_{k+1}; r_k] = M [x_k; z_k]``; ``P`` the ``(n_x, n_z)`` steady-state map
  (``x_0 = P z_0``, ``(I - Ad) P = Bd``), both from ``ResidualGenerator`` (:mod:`.compiled`);
* :func:`generator_init` sets ``x = P z0``; :func:`generator_step` forms ``r`` and advances
  ``x`` in place, with a scratch ``work`` of ``generator_work_size(M)`` floats
  (:func:`generator_step_narrow`: the same for banks of at most ``NARROW`` columns);
  :func:`generator_run` filters ``Z (n_b, n_t, n_z)`` into ``R (n_b, n_t, n_r)``.

Decision logic (``n_r`` residuals):

* ``cfg``, float64, from :func:`decision_config`: ``cfg[C_FILTER]`` (``FILTER_NONE``,
  ``FILTER_RMS``, ``FILTER_LOWPASS``), ``cfg[C_WINDOW]`` (RMS window, samples; 1 otherwise),
  ``cfg[C_ALPHA]``, ``cfg[C_PERSISTENCE]``, ``cfg[C_LATCH]`` (0/1), then the thresholds from
  ``cfg[C_THRESHOLDS]`` on (``n_r = cfg.size - C_THRESHOLDS``);
* ``state``, float64, ``decision_state_size(cfg)`` entries: ``state[0]`` the sample counter
  ``k``, then ``e`` (``n_r``: the last evaluation signal), the persistence counters
  (``n_r``), the latches (``n_r``, 0/1) and the RMS ring buffer (``n_r x window``, a row per
  residual, slot ``k % window``); :func:`decision_init` zeroes it;
* :func:`decision_step` processes one sample ``r (n_r,)`` and writes ``e (n_r,)``,
  ``exceed (n_r,)`` and ``alarms (n_r,)`` (bool); ``decision_step_none``,
  ``decision_step_lowpass``, ``decision_step_rms`` and ``decision_step_rms_wide`` are its
  variants (:func:`decision_variant` says which a ``cfg`` takes); :func:`decision_run` does
  whole records, :func:`monitor_run` the generator and the decision logic together, sample by
  sample;
* :func:`isolate_index` applies the isolation rules of :meth:`DecisionLogic.isolate
  <tvcfdi.runtime.decision.DecisionLogic.isolate>` to an alarm vector: the isolated fault's
  column, ``ISOLATE_UNISOLABLE`` (-1) or ``ISOLATE_NONE`` (-2, no alarm).

Speed. Every step function is inlined into the loop that calls it. A loop that chooses per
sample (``generator_step``, ``decision_step``: a branch per sample, and in it the out-of-line
code of sums above 128 terms) runs 2-4x slower than one that chooses once per run and calls
only ``generator_step_narrow`` and the ``decision_step_*`` of its variant in its time loop, as
:func:`monitor_run` does (the case-1 bank on a 2-core VM: about 170 ns against 50 ns a
sample). Sums above 128 terms (banks wider than ``NARROW`` columns, RMS windows above
``NARROW`` samples) go out of line.

Every counter is stored as a float64 (exact below 2**53 samples: 14 000 years at 20 kHz). The
kernels check no argument (numpy's error model: no exception paths): :mod:`tvcfdi.runtime.
compiled` and the generator and decision classes check before calling them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "C_ALPHA", "C_FILTER", "C_LATCH", "C_PERSISTENCE", "C_THRESHOLDS", "C_WINDOW",
    "FILTER_CODES", "FILTER_LOWPASS", "FILTER_NONE", "FILTER_RMS", "ISOLATE_NONE",
    "ISOLATE_UNISOLABLE", "decision_config", "decision_init", "decision_run",
    "decision_state_size", "decision_step", "generator_init", "generator_run",
    "generator_step", "generator_step_narrow", "generator_work_size", "isolate_exact",
    "isolate_index", "monitor_run", "tree_dot", "tree_sum", "decision_step_none",
    "decision_step_lowpass", "decision_step_rms", "decision_step_rms_wide", "decision_variant",
    "VARIANT_NONE", "VARIANT_LOWPASS", "VARIANT_RMS", "VARIANT_RMS_WIDE", "NARROW",
    "monitor_rows", "PAIRWISE_UNROLL", "PAIRWISE_BLOCK",
]

#: Evaluation filter codes (``cfg[C_FILTER]``).
FILTER_NONE = 0
FILTER_RMS = 1
FILTER_LOWPASS = 2
FILTER_CODES = {"none": FILTER_NONE, "rms": FILTER_RMS, "lowpass": FILTER_LOWPASS}

#: Layout of the decision configuration vector.
C_FILTER = 0
C_WINDOW = 1
C_ALPHA = 2
C_PERSISTENCE = 3
C_LATCH = 4
C_THRESHOLDS = 5

#: :func:`isolate_index` results other than a fault column.
ISOLATE_UNISOLABLE = -1
ISOLATE_NONE = -2

#: numpy's pairwise summation (``pairwise_sum`` in numpy's loops_utils.h.src): a plain sum below
#: ``PAIRWISE_UNROLL`` terms, that many interleaved accumulators up to ``PAIRWISE_BLOCK`` terms,
#: halving (to a multiple of ``PAIRWISE_UNROLL``) above. The simulator's batched bank and the
#: C generator's sum trees follow the same constants.
PAIRWISE_UNROLL = 8
PAIRWISE_BLOCK = 128
_UNROLL = PAIRWISE_UNROLL
_BLOCK = PAIRWISE_BLOCK
#: The widest bank (``n_x + n_z``) of :func:`generator_step_narrow`, the longest RMS window of
#: :func:`decision_step_rms`: numpy's one-block pairwise sum.
NARROW = _BLOCK
_STACK = 64  # halving depth: 2**64 terms

_KERNEL = {"cache": True, "error_model": "numpy"}
_INLINE = {"cache": True, "error_model": "numpy", "inline": "always"}


# --------------------------------------------------------------------------- sums


@njit(**_INLINE)
def _dot_block(a, b, lo, n):
    """Sum of ``a[j] * b[j]``, ``j = lo .. lo+n-1`` (n <= 128), in numpy's order."""
    if n < _UNROLL:
        res = 0.0
        for j in range(lo, lo + n):
            res += a[j] * b[j]
    else:
        r0 = a[lo] * b[lo]
        r1 = a[lo + 1] * b[lo + 1]
        r2 = a[lo + 2] * b[lo + 2]
        r3 = a[lo + 3] * b[lo + 3]
        r4 = a[lo + 4] * b[lo + 4]
        r5 = a[lo + 5] * b[lo + 5]
        r6 = a[lo + 6] * b[lo + 6]
        r7 = a[lo + 7] * b[lo + 7]
        j = lo + _UNROLL
        stop = lo + n - n % _UNROLL
        while j < stop:
            r0 += a[j] * b[j]
            r1 += a[j + 1] * b[j + 1]
            r2 += a[j + 2] * b[j + 2]
            r3 += a[j + 3] * b[j + 3]
            r4 += a[j + 4] * b[j + 4]
            r5 += a[j + 5] * b[j + 5]
            r6 += a[j + 6] * b[j + 6]
            r7 += a[j + 7] * b[j + 7]
            j += _UNROLL
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while j < lo + n:
            res += a[j] * b[j]
            j += 1
    # a use of every array after both paths: without it numba releases them on
    # each path and pays two atomic reference-count calls per array and call
    _ = a.size
    _ = b.size
    return res


@njit(**_INLINE)
def _dot_row(A, i, b, lo, n):
    """:func:`_dot_block` of row ``i`` of ``A``: ``A[i, j] * b[j]`` (no row view: a view
    costs two atomic reference-count calls, more than a short dot product)."""
    if n < _UNROLL:
        res = 0.0
        for j in range(lo, lo + n):
            res += A[i, j] * b[j]
    else:
        r0 = A[i, lo] * b[lo]
        r1 = A[i, lo + 1] * b[lo + 1]
        r2 = A[i, lo + 2] * b[lo + 2]
        r3 = A[i, lo + 3] * b[lo + 3]
        r4 = A[i, lo + 4] * b[lo + 4]
        r5 = A[i, lo + 5] * b[lo + 5]
        r6 = A[i, lo + 6] * b[lo + 6]
        r7 = A[i, lo + 7] * b[lo + 7]
        j = lo + _UNROLL
        stop = lo + n - n % _UNROLL
        while j < stop:
            r0 += A[i, j] * b[j]
            r1 += A[i, j + 1] * b[j + 1]
            r2 += A[i, j + 2] * b[j + 2]
            r3 += A[i, j + 3] * b[j + 3]
            r4 += A[i, j + 4] * b[j + 4]
            r5 += A[i, j + 5] * b[j + 5]
            r6 += A[i, j + 6] * b[j + 6]
            r7 += A[i, j + 7] * b[j + 7]
            j += _UNROLL
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while j < lo + n:
            res += A[i, j] * b[j]
            j += 1
    # a use of every array after both paths: without it numba releases them on
    # each path and pays two atomic reference-count calls per array and call
    _ = A.size
    _ = b.size
    return res


@njit(**_INLINE)
def _sum_block(a, lo, n):
    """Sum of ``a[j]``, ``j = lo .. lo+n-1`` (n <= 128), in numpy's order."""
    if n < _UNROLL:
        res = 0.0
        for j in range(lo, lo + n):
            res += a[j]
    else:
        r0 = a[lo]
        r1 = a[lo + 1]
        r2 = a[lo + 2]
        r3 = a[lo + 3]
        r4 = a[lo + 4]
        r5 = a[lo + 5]
        r6 = a[lo + 6]
        r7 = a[lo + 7]
        j = lo + _UNROLL
        stop = lo + n - n % _UNROLL
        while j < stop:
            r0 += a[j]
            r1 += a[j + 1]
            r2 += a[j + 2]
            r3 += a[j + 3]
            r4 += a[j + 4]
            r5 += a[j + 5]
            r6 += a[j + 6]
            r7 += a[j + 7]
            j += _UNROLL
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while j < lo + n:
            res += a[j]
            j += 1
    # a use of every array after both paths: without it numba releases them on
    # each path and pays two atomic reference-count calls per array and call
    _ = a.size
    return res


@njit(**_KERNEL)
def _halving(a, b, lo, n, products):
    """numpy's halving above 128 terms: ``a[j] * b[j]`` (``products``) or ``a[j]``.

    Left half first, then ``left + right``, with an explicit stack (numba caches no
    recursion).
    """
    lo_s = np.empty(_STACK, np.int64)
    n_s = np.empty(_STACK, np.int64)
    phase = np.empty(_STACK, np.int64)
    vals = np.empty(_STACK + 1)
    nv = 0
    lo_s[0] = lo
    n_s[0] = n
    phase[0] = 0
    top = 1
    while top > 0:
        f = top - 1
        m = n_s[f]
        if m <= _BLOCK:
            vals[nv] = _dot_block(a, b, lo_s[f], m) if products else _sum_block(a, lo_s[f], m)
            nv += 1
            top -= 1
            continue
        half = m // 2
        half -= half % _UNROLL
        if phase[f] == 0:  # the left half first
            phase[f] = 1
            lo_s[top] = lo_s[f]
            n_s[top] = half
            phase[top] = 0
            top += 1
        elif phase[f] == 1:  # then the right half
            phase[f] = 2
            lo_s[top] = lo_s[f] + half
            n_s[top] = m - half
            phase[top] = 0
            top += 1
        else:  # both done: left + right
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
    return vals[0]


@njit(**_KERNEL)
def tree_dot(a, b, n):
    """``(a[:n] * b[:n]).sum()`` as numpy's ``.sum(axis=-1)`` forms it."""
    if n <= _BLOCK:
        return 0.0 + _dot_block(a, b, 0, n)
    return 0.0 + _halving(a, b, 0, n, True)


@njit(**_KERNEL)
def tree_sum(a, n):
    """``a[:n].sum()`` as numpy's ``.sum(axis=-1)`` forms it: its pairwise tree added to the
    reduction's identity ``+0.0`` (which only turns a ``-0.0`` result into ``+0.0``)."""
    if n <= _BLOCK:
        return 0.0 + _sum_block(a, 0, n)
    return 0.0 + _halving(a, a, 0, n, False)


# --------------------------------------------------------------------------- generator


def generator_work_size(M: np.ndarray) -> int:
    """Length of the scratch vector :func:`generator_step` needs (``n_x + n_z``)."""
    return int(M.shape[1])


@njit(**_INLINE)
def generator_init(P, z0, x):
    """The steady state of the first sample: ``x = P z0`` (``x`` has ``P.shape[0]`` entries)."""
    for i in range(P.shape[0]):
        x[i] = tree_dot(P[i], z0, P.shape[1])


@njit(**_INLINE)
def generator_step_narrow(M, n_x, x, z, r, work):
    """:func:`generator_step` for a bank of at most 128 columns (``n_x + n_z``): inlined, no
    call, no allocation (the step of a fast loop)."""
    n_v = M.shape[1]
    for j in range(n_x):
        work[j] = x[j]
    for j in range(n_v - n_x):
        work[n_x + j] = z[j]
    for i in range(n_x):
        x[i] = 0.0 + _dot_row(M, i, work, 0, n_v)
    for i in range(M.shape[0] - n_x):
        r[i] = 0.0 + _dot_row(M, n_x + i, work, 0, n_v)


@njit(**_KERNEL)
def _step_wide(M, n_x, x, z, r, work):
    """:func:`generator_step` for ``n_x + n_z > 128`` (numpy's halving)."""
    n_v = M.shape[1]
    for j in range(n_x):
        work[j] = x[j]
    for j in range(n_v - n_x):
        work[n_x + j] = z[j]
    for i in range(n_x):
        x[i] = 0.0 + _halving(M[i], work, 0, n_v, True)
    for i in range(M.shape[0] - n_x):
        r[i] = 0.0 + _halving(M[n_x + i], work, 0, n_v, True)


@njit(**_INLINE)
def generator_step(M, n_x, x, z, r, work):
    """One sample: ``r = Cd x + Dd z`` and ``x <- Ad x + Bd z`` (in place).

    ``work`` holds at least ``n_x + n_z`` floats; its content is overwritten. Inlined into
    the caller; banks of more than 128 columns go through an out-of-line call.
    """
    if M.shape[1] <= _BLOCK:
        generator_step_narrow(M, n_x, x, z, r, work)
    else:
        _step_wide(M, n_x, x, z, r, work)


@njit(**_KERNEL)
def generator_run(M, n_x, X0, Z, R):
    """Filter ``Z (n_b, n_t, n_z)`` into ``R (n_b, n_t, n_r)`` from the states ``X0 (n_b, n_x)``."""
    n_b, n_t, n_z = Z.shape
    x = np.empty(n_x)
    work = np.empty(n_x + n_z)
    narrow = M.shape[1] <= _BLOCK
    for b in range(n_b):
        for j in range(n_x):
            x[j] = X0[b, j]
        if narrow:  # the choice out of the time loop: no call inside it
            for k in range(n_t):
                generator_step_narrow(M, n_x, x, Z[b, k], R[b, k], work)
        else:
            for k in range(n_t):
                _step_wide(M, n_x, x, Z[b, k], R[b, k], work)


# --------------------------------------------------------------------------- decision


def decision_config(thresholds: np.ndarray, filter: str | int = "none",  # noqa: A002
                    window: int | None = None, alpha: float | None = None,
                    persistence: int = 1, latch: bool = True) -> np.ndarray:
    """The configuration vector of the decision kernels (layout in the module docstring).

    The arguments are those of :class:`~tvcfdi.runtime.decision.DecisionLogic`, already
    checked (``DecisionLogic`` checks them; so does :mod:`tvcfdi.runtime.compiled`).

    Examples
    --------
    >>> decision_config(np.array([0.5, 2.0]), "rms", window=4, persistence=3).tolist()
    [1.0, 4.0, 1.0, 3.0, 1.0, 0.5, 2.0]
    """
    code = FILTER_CODES[filter] if isinstance(filter, str) else int(filter)
    thr = np.asarray(thresholds, dtype=float).ravel()
    head = [float(code), float(window if code == FILTER_RMS else 1),
            float(alpha if code == FILTER_LOWPASS else 1.0), float(persistence),
            1.0 if latch else 0.0]
    return np.concatenate([np.array(head), thr])


@njit(**_KERNEL)
def decision_state_size(cfg):
    """Length of the decision state vector for ``cfg``."""
    n_r = cfg.shape[0] - C_THRESHOLDS
    return 1 + 3 * n_r + n_r * int(cfg[C_WINDOW])


@njit(**_INLINE)
def decision_init(cfg, state):
    """Reset the decision state (sample counter, evaluation filter, counters, latches)."""
    for i in range(state.shape[0]):
        state[i] = 0.0


@njit(**_INLINE)
def _evaluate_none(cfg, state, r, e, n_r):
    for i in range(n_r):
        e[i] = abs(r[i])


@njit(**_INLINE)
def _evaluate_lowpass(cfg, state, r, e, n_r):
    first = state[0] == 0.0
    alpha = cfg[C_ALPHA]
    for i in range(n_r):
        a = abs(r[i])
        e[i] = a if first else state[1 + i] + alpha * (a - state[1 + i])


@njit(**_INLINE)
def _evaluate_rms(cfg, state, r, e, n_r):
    """The moving RMS for windows up to 128 samples (inlined, no call)."""
    k = int(state[0])
    w = int(cfg[C_WINDOW])
    slot = k % w
    seen = k + 1 if k + 1 < w else w
    for i in range(n_r):
        row = 1 + 3 * n_r + i * w
        state[row + slot] = r[i] * r[i]
        e[i] = math.sqrt((0.0 + _sum_block(state, row, w)) / seen)


@njit(**_KERNEL)
def _evaluate_rms_wide(cfg, state, r, e, n_r):
    """The moving RMS for windows above 128 samples (numpy's halving)."""
    k = int(state[0])
    w = int(cfg[C_WINDOW])
    slot = k % w
    seen = k + 1 if k + 1 < w else w
    for i in range(n_r):
        row = 1 + 3 * n_r + i * w
        state[row + slot] = r[i] * r[i]
        e[i] = math.sqrt((0.0 + _halving(state, state, row, w, False)) / seen)


@njit(**_INLINE)
def _persist(cfg, state, e, exceed, alarms, n_r):
    """Threshold, persistence and latch on the evaluation signal ``e``; advance ``k``."""
    o_c = 1 + n_r
    o_l = 1 + 2 * n_r
    persistence = cfg[C_PERSISTENCE]
    latch = cfg[C_LATCH] != 0.0
    for i in range(n_r):
        ei = e[i]
        state[1 + i] = ei
        above = ei > cfg[C_THRESHOLDS + i]
        exceed[i] = above
        count = state[o_c + i] + 1.0 if above else 0.0
        state[o_c + i] = count
        raw = count >= persistence
        if raw:
            state[o_l + i] = 1.0
        alarms[i] = (state[o_l + i] != 0.0) if latch else raw
    state[0] += 1.0


@njit(**_INLINE)
def decision_step_none(cfg, state, r, e, exceed, alarms):
    """:func:`decision_step` for ``filter="none"`` (inlined, no call)."""
    n_r = cfg.shape[0] - C_THRESHOLDS
    _evaluate_none(cfg, state, r, e, n_r)
    _persist(cfg, state, e, exceed, alarms, n_r)


@njit(**_INLINE)
def decision_step_lowpass(cfg, state, r, e, exceed, alarms):
    """:func:`decision_step` for ``filter="lowpass"`` (inlined, no call)."""
    n_r = cfg.shape[0] - C_THRESHOLDS
    _evaluate_lowpass(cfg, state, r, e, n_r)
    _persist(cfg, state, e, exceed, alarms, n_r)


@njit(**_INLINE)
def decision_step_rms(cfg, state, r, e, exceed, alarms):
    """:func:`decision_step` for ``filter="rms"`` with ``window <= 128`` (inlined, no call)."""
    n_r = cfg.shape[0] - C_THRESHOLDS
    _evaluate_rms(cfg, state, r, e, n_r)
    _persist(cfg, state, e, exceed, alarms, n_r)


@njit(**_INLINE)
def decision_step_rms_wide(cfg, state, r, e, exceed, alarms):
    """:func:`decision_step` for ``filter="rms"`` with ``window > 128`` (the sum out of line)."""
    n_r = cfg.shape[0] - C_THRESHOLDS
    _evaluate_rms_wide(cfg, state, r, e, n_r)
    _persist(cfg, state, e, exceed, alarms, n_r)


#: :func:`decision_variant` codes: which ``decision_step_*`` a configuration takes.
VARIANT_NONE, VARIANT_LOWPASS, VARIANT_RMS, VARIANT_RMS_WIDE = 0, 1, 2, 3


@njit(**_INLINE)
def decision_variant(cfg):
    """``VARIANT_NONE``, ``VARIANT_LOWPASS``, ``VARIANT_RMS`` or ``VARIANT_RMS_WIDE``."""
    code = int(cfg[C_FILTER])
    if code == FILTER_RMS:
        return VARIANT_RMS if int(cfg[C_WINDOW]) <= _BLOCK else VARIANT_RMS_WIDE
    return VARIANT_LOWPASS if code == FILTER_LOWPASS else VARIANT_NONE


@njit(**_INLINE)
def decision_step(cfg, state, r, e, exceed, alarms):
    """Process one residual sample ``r``; write ``e``, ``exceed`` and ``alarms`` (``n_r`` each).

    Per residual ``i``: ``e`` is ``|r|``, the RMS over the last ``window`` samples (fewer at
    the start) or ``e + alpha (|r| - e)`` (from ``|r_0|``); ``exceed`` is ``e > threshold``
    (strict); the counter of consecutive exceedances raises the alarm at ``persistence``; a
    raised alarm stays with ``latch``. Inlined into the caller, which pays a choice of filter
    per sample: a fast loop chooses once (:func:`decision_variant`) and calls the
    ``decision_step_*`` of that variant, as :func:`monitor_run` does.
    """
    v = decision_variant(cfg)
    if v == VARIANT_RMS:
        decision_step_rms(cfg, state, r, e, exceed, alarms)
    elif v == VARIANT_LOWPASS:
        decision_step_lowpass(cfg, state, r, e, exceed, alarms)
    elif v == VARIANT_NONE:
        decision_step_none(cfg, state, r, e, exceed, alarms)
    else:
        decision_step_rms_wide(cfg, state, r, e, exceed, alarms)


@njit(**_KERNEL)
def _decide(cfg, state, R, E, X, A, b, n_t, v):
    """Run ``b`` of :func:`decision_run`: one time loop per variant, no call inside."""
    if v == VARIANT_NONE:
        for k in range(n_t):
            decision_step_none(cfg, state, R[b, k], E[b, k], X[b, k], A[b, k])
    elif v == VARIANT_LOWPASS:
        for k in range(n_t):
            decision_step_lowpass(cfg, state, R[b, k], E[b, k], X[b, k], A[b, k])
    elif v == VARIANT_RMS:
        for k in range(n_t):
            decision_step_rms(cfg, state, R[b, k], E[b, k], X[b, k], A[b, k])
    else:
        for k in range(n_t):
            decision_step_rms_wide(cfg, state, R[b, k], E[b, k], X[b, k], A[b, k])


@njit(**_KERNEL)
def decision_run(cfg, R, E, X, A):
    """Evaluate ``R (n_b, n_t, n_r)`` from a fresh state per run into ``E``, ``X``, ``A``.

    The operations of :func:`decision_step`, with the filter chosen once per run.
    """
    n_b, n_t, _ = R.shape
    state = np.empty(decision_state_size(cfg))
    v = decision_variant(cfg)
    for b in range(n_b):
        decision_init(cfg, state)
        _decide(cfg, state, R, E, X, A, b, n_t, v)


@njit(**_KERNEL)
def _monitor(M, n_x, x, work, Z, cfg, state, R, E, X, A, b, n_t, v):
    """Run ``b`` of :func:`monitor_run` for a bank of at most 128 columns."""
    if v == VARIANT_NONE:
        for k in range(n_t):
            generator_step_narrow(M, n_x, x, Z[b, k], R[b, k], work)
            decision_step_none(cfg, state, R[b, k], E[b, k], X[b, k], A[b, k])
    elif v == VARIANT_LOWPASS:
        for k in range(n_t):
            generator_step_narrow(M, n_x, x, Z[b, k], R[b, k], work)
            decision_step_lowpass(cfg, state, R[b, k], E[b, k], X[b, k], A[b, k])
    elif v == VARIANT_RMS:
        for k in range(n_t):
            generator_step_narrow(M, n_x, x, Z[b, k], R[b, k], work)
            decision_step_rms(cfg, state, R[b, k], E[b, k], X[b, k], A[b, k])
    else:
        for k in range(n_t):
            generator_step_narrow(M, n_x, x, Z[b, k], R[b, k], work)
            decision_step_rms_wide(cfg, state, R[b, k], E[b, k], X[b, k], A[b, k])


@njit(**_KERNEL)
def monitor_run(M, n_x, X0, Z, cfg, R, E, X, A):
    """Generator and decision logic sample by sample, as on the ACC: ``R`` and ``E, X, A``.

    The same bits as :func:`generator_run` followed by :func:`decision_run` (which it is, for a
    bank of more than 128 columns). The pattern for a simulator's loop: choose the variants
    once per run, then call only inlined step functions in the time loop.
    """
    if M.shape[1] > _BLOCK:
        generator_run(M, n_x, X0, Z, R)
        decision_run(cfg, R, E, X, A)
        return
    n_b, n_t, n_z = Z.shape
    x = np.empty(n_x)
    work = np.empty(n_x + n_z)
    state = np.empty(decision_state_size(cfg))
    v = decision_variant(cfg)
    for b in range(n_b):
        for j in range(n_x):
            x[j] = X0[b, j]
        decision_init(cfg, state)
        _monitor(M, n_x, x, work, Z, cfg, state, R, E, X, A, b, n_t, v)


@njit(**_INLINE)
def isolate_index(S, alarms, candidates):
    """The isolated fault of an alarm vector, with the rules of ``DecisionLogic.isolate``.

    ``S`` is the ``(n_r, n_f)`` boolean structure matrix (``n_f = 0``: none); ``candidates``
    (``n_f`` bools) receives the candidate set: the faults whose column equals ``alarms``, or
    if none does, those whose column covers it. Returns the fault's column when there is
    exactly one candidate, ``ISOLATE_UNISOLABLE`` (-1) for zero or several (or alarms without
    a structure matrix), ``ISOLATE_NONE`` (-2) when no residual is in alarm.
    """
    n_r, n_f = S.shape
    for j in range(n_f):
        candidates[j] = False
    alarmed = False
    for i in range(n_r):
        if alarms[i]:
            alarmed = True
    verdict = ISOLATE_NONE
    if alarmed:
        exact = False
        for j in range(n_f):
            equal = True
            for i in range(n_r):
                if S[i, j] != alarms[i]:
                    equal = False
            candidates[j] = equal
            exact = exact or equal
        if not exact:
            for j in range(n_f):
                covers = True
                for i in range(n_r):
                    if alarms[i] and not S[i, j]:
                        covers = False
                candidates[j] = covers
        found = ISOLATE_UNISOLABLE
        count = 0
        for j in range(n_f):
            if candidates[j]:
                count += 1
                found = j
        verdict = found if count == 1 else ISOLATE_UNISOLABLE
    # every array used after both paths (one release, no reference counting per call)
    _ = S.size
    _ = alarms.size
    _ = candidates.size
    return verdict


@njit(**_INLINE)
def isolate_exact(S, alarms):
    """Whether some column of ``S`` equals ``alarms`` (``IsolationResult.exact``)."""
    n_r, n_f = S.shape
    for j in range(n_f):
        equal = True
        for i in range(n_r):
            if S[i, j] != alarms[i]:
                equal = False
        if equal:
            return True
    return False


# --------------------------------------------------------------------------- batches of runs


@njit(**_INLINE)
def _row_in(b, Z, XF, DSTATE, z, x, state):
    """Run ``b``'s input sample, filter state and decision state into the 1-D scratch."""
    for j in range(z.shape[0]):
        z[j] = Z[b, j]
    for j in range(x.shape[0]):
        x[j] = XF[b, j]
    for j in range(state.shape[0]):
        state[j] = DSTATE[b, j]


@njit(**_INLINE)
def _row_out(b, XF, DSTATE, R, ALARMS, x, state, r, alarms):
    """The scratch back into run ``b``'s rows (states, residuals, alarms)."""
    for j in range(x.shape[0]):
        XF[b, j] = x[j]
    for j in range(state.shape[0]):
        DSTATE[b, j] = state[j]
    for j in range(r.shape[0]):
        R[b, j] = r[j]
        ALARMS[b, j] = alarms[j]


@njit(**_KERNEL)
def monitor_rows(M, n_x, cfg, S, Z, XF, DSTATE, R, ALARMS, ISO, x, z, r, work, state, e,
                 exceed, alarms, candidates):
    """One sample of the bank and its decision logic for every run of a batch (a row each).

    ``Z (n_b, n_z)`` the runs' input samples; their filter states ``XF (n_b, n_x)`` and
    decision states ``DSTATE (n_b, decision_state_size(cfg))`` advance in place; the
    residuals, alarms and isolation verdicts go to ``R``, ``ALARMS (n_b, n_r)`` and ``ISO
    (n_b,)``. ``x, z, r, work, state, e, exceed, alarms, candidates`` are one run's 1-D
    scratch. The same bits as :func:`generator_step` and :func:`decision_step` run by run.

    The closed-loop simulator calls it once per bank sample. The variant is chosen once per
    call, outside the loop over the runs: chosen per run inside it, every inlined step would
    take and release its array arguments on its own branch, two atomic reference-count calls
    per array and run (about 100 ns a sample for this bank, more than the bank's arithmetic).
    """
    n_b = Z.shape[0]
    v = decision_variant(cfg)
    if M.shape[1] > _BLOCK:  # wide banks: the general steps
        for b in range(n_b):
            _row_in(b, Z, XF, DSTATE, z, x, state)
            generator_step(M, n_x, x, z, r, work)
            decision_step(cfg, state, r, e, exceed, alarms)
            ISO[b] = isolate_index(S, alarms, candidates)
            _row_out(b, XF, DSTATE, R, ALARMS, x, state, r, alarms)
    elif v == VARIANT_NONE:
        for b in range(n_b):
            _row_in(b, Z, XF, DSTATE, z, x, state)
            generator_step_narrow(M, n_x, x, z, r, work)
            decision_step_none(cfg, state, r, e, exceed, alarms)
            ISO[b] = isolate_index(S, alarms, candidates)
            _row_out(b, XF, DSTATE, R, ALARMS, x, state, r, alarms)
    elif v == VARIANT_LOWPASS:
        for b in range(n_b):
            _row_in(b, Z, XF, DSTATE, z, x, state)
            generator_step_narrow(M, n_x, x, z, r, work)
            decision_step_lowpass(cfg, state, r, e, exceed, alarms)
            ISO[b] = isolate_index(S, alarms, candidates)
            _row_out(b, XF, DSTATE, R, ALARMS, x, state, r, alarms)
    elif v == VARIANT_RMS:
        for b in range(n_b):
            _row_in(b, Z, XF, DSTATE, z, x, state)
            generator_step_narrow(M, n_x, x, z, r, work)
            decision_step_rms(cfg, state, r, e, exceed, alarms)
            ISO[b] = isolate_index(S, alarms, candidates)
            _row_out(b, XF, DSTATE, R, ALARMS, x, state, r, alarms)
    else:
        for b in range(n_b):
            _row_in(b, Z, XF, DSTATE, z, x, state)
            generator_step_narrow(M, n_x, x, z, r, work)
            decision_step_rms_wide(cfg, state, r, e, exceed, alarms)
            ISO[b] = isolate_index(S, alarms, candidates)
            _row_out(b, XF, DSTATE, R, ALARMS, x, state, r, alarms)
