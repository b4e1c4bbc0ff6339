"""Compiled kernels of the simulator's measurement chain: random numbers, sensors and faults.

numba ``@njit(cache=True)`` functions on float64 arrays, called from the closed-loop kernel
(and, for the tests, from Python). The Python that builds their arrays lives in
:mod:`tvcfdi.sim.sensors` and :mod:`tvcfdi.sim.faults`.

Random numbers come from one SplitMix64 stream per run, seeded from ``(seed, run)`` alone, so
a run's noise is the same whatever the batch it is simulated in.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tvcfdi.plant.kernels import cos_turns, log_positive

# column layout of a sensor row: see tvcfdi.sim.sensors.pack_sensors
S_RESOLUTION, S_NOISE, S_ALPHA, S_OFFSET = 0, 1, 2, 3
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
def sense_scalar(true_value: float, resolution: float, noise: float, alpha: float,
                 offset: float, filtered: float, state: np.uint64
                 ) -> tuple[float, float, np.uint64]:
    """:func:`sense` on scalars: ``(value, new filter state, new random state)``."""
    filtered = alpha * filtered + (1.0 - alpha) * true_value
    value = filtered + offset
    if noise > 0.0:
        state, z = next_normal(state)
        value += noise * z
    if resolution > 0.0:
        value = resolution * math.floor(value / resolution + 0.5)
    return value, filtered, state


@njit(cache=True, error_model="numpy")
def sense_rows(s: int, truth: np.ndarray, filtered: np.ndarray, figures: np.ndarray,
               states: np.ndarray, out: np.ndarray) -> None:
    """:func:`sense_scalar` of sensor ``s`` for every run ``b`` of a batch: ``truth`` and
    ``filtered`` ``(6, n)`` (``filtered[s]`` advances), ``figures (4, 6, n)`` (the sensor
    rows' columns first), the runs' random states ``states (n,)`` (uint64, advanced where the
    sensor is noisy) and the samples into ``out (n,)``. The same bits as :func:`sense_scalar`
    run by run; written without branches (both sides computed, one selected) and with every
    array contiguous over the runs, so that the loop vectorises."""
    for b in range(out.size):
        alpha = figures[S_ALPHA, s, b]
        f = alpha * filtered[s, b] + (1.0 - alpha) * truth[s, b]
        filtered[s, b] = f
        value = f + figures[S_OFFSET, s, b]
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
def sense(true_value: float, row: np.ndarray, filtered: np.ndarray, k: int,
          rng: np.ndarray) -> float:
    """One sample of a sensor: first-order bandwidth, noise, offset, then quantisation.

    ``filtered[k]`` holds the sensor's low-pass state (``alpha = exp(-2 pi f_b T_s)`` for
    its bandwidth ``f_b`` and sample time ``T_s``; ``alpha = 0`` passes the signal through).
    """
    value, filtered[k], rng[0] = sense_scalar(true_value, row[S_RESOLUTION], row[S_NOISE],
                                              row[S_ALPHA], row[S_OFFSET], filtered[k],
                                              rng[0])
    return value


@njit(cache=True, inline="always")
def faults_scalar(sensor: int, value: float, tick: int, dt: float, faults: np.ndarray,
                  run: int, n_faults: int, memory: np.ndarray, state: np.uint64
                  ) -> tuple[float, np.uint64]:
    """:func:`apply_faults` for run ``run`` of ``faults (b, n_max, 4)`` and ``memory (b,
    n_max)``, the random state a scalar: ``(value, new random state)``."""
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
            state, z = next_normal(state)
            value = value + size * z
        elif kind == DROPOUT:
            state, u = next_uniform(state)
            if u < size:
                value = 0.0
    return value, state


@njit(cache=True)
def apply_faults(sensor: int, value: float, tick: int, dt: float, faults: np.ndarray,
                 n_faults: int, memory: np.ndarray, rng: np.ndarray) -> float:
    """The measured ``value`` of ``sensor`` at ``tick`` after the faults that act on it.

    ``memory[j]`` keeps fault ``j``'s stuck value (NaN until its onset).
    """
    table = faults.reshape((1, faults.shape[0], faults.shape[1]))
    value, rng[0] = faults_scalar(sensor, value, tick, dt, table, 0, n_faults,
                                  memory.reshape((1, memory.size)), rng[0])
    return value
