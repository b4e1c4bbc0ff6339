"""Compiled kernels of the simulator's measurement chain: random numbers, sensors and faults.

numba ``@njit(cache=True)`` functions on float64 arrays, called from the closed-loop kernel
(and, for the tests, from Python). The Python that builds their arrays lives in
:mod:`tvcfdi.sim.sensors` and :mod:`tvcfdi.sim.faults`.

Random numbers come from SplitMix64 streams seeded from ``(seed, run)`` alone, so a run's
noise is the same whatever the batch it is simulated in: one stream per run for the sensors'
noise, and one per run and fault (:func:`fault_stream`) for the draws of the ``noise`` and
``dropout`` faults, so that a fault changes its own signal and nothing else.

A sensor is an analogue first-order lag (its bandwidth) in front of an ADC that samples it at
the sensor's rate, adds the noise and the offset, and quantises. The lag runs at every
current-loop tick on the true signal (:func:`lag_rows`), whatever the sensor's sample rate:
a lag updated only at a slow sensor's samples would see the true signal once per sample and
lose most of its delay (the LVDT's 318 us at 500 Hz sampled at 1 kHz came out as 45 us).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tvcfdi.plant.kernels import cos_turns, log_positive

# column layout of a sensor row: see tvcfdi.sim.sensors.pack_sensors
S_RESOLUTION, S_NOISE, S_ALPHA, S_OFFSET, S_LAG = 0, 1, 2, 3, 4
SENSOR_COLUMNS = 5
# column layout of a fault row: see tvcfdi.sim.faults.pack_faults
F_SENSOR, F_KIND, F_SIZE, F_ONSET = 0, 1, 2, 3
BIAS, DRIFT, GAIN, STUCK, NOISE, DROPOUT = 0, 1, 2, 3, 4, 5

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True)
def _mix(z: np.uint64) -> np.uint64:
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def rng_seed(seed: int, run: int, state: np.ndarray) -> None:
    """Seed ``state`` (uint64, size 1) from the campaign seed and the run index."""
    state[0] = _mix(_mix(np.uint64(seed) + _GOLDEN) ^ (np.uint64(run) * _MIX2 + _GOLDEN))


@njit(cache=True)
def fault_stream(seed: int, run: int, fault: int) -> np.uint64:
    """The state of the random stream of fault ``fault`` of run ``run``: apart from the run's
    sensor-noise stream (:func:`rng_seed`) and from its other faults' streams."""
    state = np.zeros(1, dtype=np.uint64)
    rng_seed(seed, run, state)
    return _mix(state[0] ^ (np.uint64(fault + 1) * _MIX1 + _GOLDEN))


@njit(cache=True, inline="always")
def next_uniform(state: np.uint64) -> tuple[np.uint64, float]:
    """``(new state, uniform)``: :func:`rng_uniform` on a state held in a scalar (the
    simulator's loop keeps one per run in a uint64 array)."""
    state = state + _GOLDEN
    return state, float(_mix(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def next_normal(state: np.uint64) -> tuple[np.uint64, float]:
    """``(new state, standard normal)``: :func:`rng_normal` on a scalar state.

    Box-Muller, ``sqrt(-2 log(1 - u1)) cos(2 pi u2)``, with the logarithm and the cosine of
    :mod:`tvcfdi.plant.kernels` (plain arithmetic, within 1 ulp of libm's; the cosine's
    argument reduced exactly from the 53 random bits of ``u2``): no libm call, so that the
    loop over the runs in :func:`sense_rows` vectorises, with the same bits as here."""
    state, u1 = next_uniform(state)
    state = state + _GOLDEN
    bits = _mix(state) >> np.uint64(11)
    return state, math.sqrt(-2.0 * log_positive(1.0 - u1)) * cos_turns(bits)


@njit(cache=True)
def rng_uniform(state: np.ndarray) -> float:
    """The next uniform in [0, 1) (53 random bits) of the SplitMix64 stream."""
    state[0], u = next_uniform(state[0])
    return u


@njit(cache=True)
def rng_normal(state: np.ndarray) -> float:
    """A standard normal (Box-Muller on two uniforms; the sine partner is not kept, so the
    stream consumption is fixed: two uniforms per normal)."""
    state[0], z = next_normal(state[0])
    return z


@njit(cache=True, inline="always")
def lag_scalar(filtered: float, previous: float, true_value: float, alpha: float,
               lag: float) -> float:
    """One current-loop tick of a sensor's first-order lag: the new filter state.

    ``y_k = alpha y_(k-1) + (lag - alpha) u_(k-1) + (1 - lag) u_k``, the exact solution of
    ``tau y' = u - y`` over a tick ``h`` for an input linear between the ticks (first-order
    hold), with ``alpha = exp(-h / tau)`` and ``lag = tau (1 - alpha) / h``
    (:func:`tvcfdi.sim.sensors.pack_sensors`). A ramp comes out exactly ``tau`` late; the DC
    gain is 1; ``alpha = lag = 0`` passes ``u_k`` through unchanged.
    """
    return alpha * filtered + (lag - alpha) * previous + (1.0 - lag) * true_value


@njit(cache=True, inline="always")
def sample_scalar(filtered: float, resolution: float, noise: float, offset: float,
                  state: np.uint64) -> tuple[float, np.uint64]:
    """The ADC's sample of a lag's output: offset, noise, then quantisation (round to the
    nearest step): ``(value, new random state)``; the noise draws only where ``noise > 0``."""
    value = filtered + offset
    if noise > 0.0:
        state, z = next_normal(state)
        value += noise * z
    if resolution > 0.0:
        value = resolution * math.floor(value / resolution + 0.5)
    return value, state


@njit(cache=True, error_model="numpy")
def lag_rows(truth: np.ndarray, previous: np.ndarray, filtered: np.ndarray,
             figures: np.ndarray) -> None:
    """:func:`lag_scalar` of every sensor and run for one tick: ``truth``, ``previous`` (the
    last tick's truth, replaced by ``truth``) and ``filtered`` ``(6, n)``, ``figures (5, 6,
    n)``. One contiguous loop over the runs per sensor, so that it vectorises."""
    for s in range(truth.shape[0]):
        for b in range(truth.shape[1]):
            filtered[s, b] = lag_scalar(filtered[s, b], previous[s, b], truth[s, b],
                                        figures[S_ALPHA, s, b], figures[S_LAG, s, b])
            previous[s, b] = truth[s, b]


@njit(cache=True, error_model="numpy")
def sense_rows(s: int, filtered: np.ndarray, figures: np.ndarray, states: np.ndarray,
               out: np.ndarray) -> None:
    """:func:`sample_scalar` of sensor ``s`` for every run ``b`` of a batch: ``filtered (6,
    n)`` (the lags' outputs, :func:`lag_rows`), ``figures (5, 6, n)`` (the sensor rows'
    columns first), the runs' random states ``states (n,)`` (uint64, advanced where the
    sensor is noisy) and the samples into ``out (n,)``. The same bits as
    :func:`sample_scalar` run by run; written without branches (both sides computed, one
    selected) and with every array contiguous over the runs, so that the loop vectorises."""
    for b in range(out.size):
        value = filtered[s, b] + figures[S_OFFSET, s, b]
        noise = figures[S_NOISE, s, b]
        state = states[b]
        drawn, z = next_normal(state)
        noisy = noise > 0.0
        value = value + noise * z if noisy else value
        states[b] = drawn if noisy else state
        resolution = figures[S_RESOLUTION, s, b]
        rounded = resolution * math.floor(value / resolution + 0.5)
        out[b] = rounded if resolution > 0.0 else value


@njit(cache=True)
def sense(true_value: float, row: np.ndarray, lag: np.ndarray, rng: np.ndarray) -> float:
    """One tick of a sensor sampled every tick: its lag (:func:`lag_scalar`), then the sample
    (:func:`sample_scalar`).

    ``lag`` holds the lag's state and the previous tick's true value (``(2,)``; start both at
    the true value for a sensor at rest), ``rng`` the sensor stream's state (``(1,)``).
    """
    lag[0] = lag_scalar(lag[0], lag[1], true_value, row[S_ALPHA], row[S_LAG])
    lag[1] = true_value
    value, rng[0] = sample_scalar(lag[0], row[S_RESOLUTION], row[S_NOISE], row[S_OFFSET],
                                  rng[0])
    return value


@njit(cache=True, inline="always")
def faults_scalar(sensor: int, value: float, tick: int, dt: float, faults: np.ndarray,
                  run: int, n_faults: int, memory: np.ndarray, streams: np.ndarray) -> float:
    """:func:`apply_faults` for run ``run`` of ``faults (b, n_max, 4)``, ``memory (b, n_max)``
    and the faults' random states ``streams (b, n_max)`` (uint64, :func:`fault_stream`)."""
    for j in range(n_faults):
        if int(faults[run, j, F_SENSOR]) != sensor:
            continue
        onset = int(faults[run, j, F_ONSET])
        if tick < onset:
            continue
        kind = int(faults[run, j, F_KIND])
        size = faults[run, j, F_SIZE]
        if kind == BIAS:
            value = value + size
        elif kind == DRIFT:
            value = value + size * (tick - onset) * dt
        elif kind == GAIN:
            value = value * (1.0 + size)
        elif kind == STUCK:
            if math.isnan(memory[run, j]):
                memory[run, j] = value
            value = memory[run, j]
        elif kind == NOISE:
            streams[run, j], z = next_normal(streams[run, j])
            value = value + size * z
        elif kind == DROPOUT:
            streams[run, j], u = next_uniform(streams[run, j])
            if u < size:
                value = 0.0
    return value


@njit(cache=True)
def apply_faults(sensor: int, value: float, tick: int, dt: float, faults: np.ndarray,
                 n_faults: int, memory: np.ndarray, streams: np.ndarray) -> float:
    """The measured ``value`` of ``sensor`` at ``tick`` after the faults that act on it.

    ``memory[j]`` keeps fault ``j``'s stuck value (NaN until its onset), ``streams[j]`` its
    random state (uint64, :func:`fault_stream`: an int64 array would compile a version whose
    shifts extend the sign, and its draws would not be SplitMix64's).
    """
    table = faults.reshape((1, faults.shape[0], faults.shape[1]))
    return faults_scalar(sensor, value, tick, dt, table, 0, n_faults,
                         memory.reshape((1, memory.size)),
                         streams.reshape((1, streams.size)))
