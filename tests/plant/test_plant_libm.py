"""The kernels' own sin, cos, log, exp (and the sensors' batched sampling built on them): within
1 ulp of libm, and the same bits in a vectorised loop as in scalar code, whatever the lane."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tvcfdi.plant import kernels as K
from tvcfdi.sim import kernels as S


@njit(cache=True)
def _apply(x, y, m, out):
    for i in range(x.size):
        out[0, i] = K.sin_reduced(x[i])
        out[1, i] = K.cos_reduced(x[i])
        out[2, i] = K.log_positive(y[i])
        out[3, i] = K.cos_turns(m[i])
        out[4, i] = K.exp_stribeck(-K.STRIBECK_CUTOFF * (1.0 - y[i]))


def _ulps(value, ref):
    return np.abs(value - ref) / np.spacing(np.abs(ref))


def test_sin_cos_log_within_one_ulp_of_libm():
    rng = np.random.default_rng(5)
    n = 200_000
    x = (rng.random(n) - 0.5) * np.repeat([2.0, 60.0, 2.0e5], [n // 3, n // 3, n - 2 * (n // 3)])
    x[:4] = [0.0, -0.0, math.pi / 4, 1.0e5]
    y = 1.0 - rng.integers(0, 2**53, n, dtype=np.uint64) * 2.0**-53   # 1 - u, as Box-Muller
    y[:3] = [1.0, 2.0**-53, 0.5]
    m = rng.integers(0, 2**53, n, dtype=np.uint64)
    m[:6] = [0, 1, 2**50, 2**51, 3 * 2**51, 2**53 - 1]
    out = np.empty((5, n))
    _apply(x, y, m, out)
    e_arg = -K.STRIBECK_CUTOFF * (1.0 - y)   # the Stribeck term's range [-40, 0]
    assert out[4, 0] == 1.0 and _ulps(out[4], np.exp(e_arg)).max() <= 1.0
    assert _ulps(out[0], np.sin(x)).max() <= 1.0
    assert _ulps(out[1], np.cos(x)).max() <= 1.0
    assert out[2, 0] == 0.0 and _ulps(out[2, 1:], np.log(y[1:])).max() <= 1.0
    # cos(2 pi u): the argument reduction is exact (libm's is not: 2 pi u rounds first)
    assert np.abs(out[3] - np.cos(2.0 * np.pi * (m * 2.0**-53))).max() <= 1e-15
    assert out[3, 0] == 1.0 and out[3, 3] == 0.0 and out[3, 4] == 0.0   # 0, 1/4, 3/4 turn
    assert abs(out[3, 2] - math.sqrt(0.5)) <= 1.2e-16                       # 1/8 turn
    # beyond the reduction's range the kernels call libm
    assert K.sin_reduced(3.0e5) == math.sin(3.0e5) and K.cos_reduced(-4.0e7) == math.cos(-4.0e7)


def test_normals_use_the_stream_as_before():
    # two uniforms per normal; the deviate is Box-Muller's to round-off
    state = np.zeros(1, dtype=np.uint64)
    S.rng_seed(3, 1, state)
    ref = state.copy()
    for _ in range(1000):
        z = S.rng_normal(state)
        u1 = S.rng_uniform(ref)
        u2 = S.rng_uniform(ref)
        box = math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)
        assert abs(z - box) <= 4e-15 * max(1.0, abs(box))
    assert state[0] == ref[0]


def test_batched_sensor_samples_equal_the_scalar_model_in_every_lane():
    # 37 runs: the vectorised body and the scalar remainder both; mixed figures per run
    n = 37
    rng = np.random.default_rng(2)
    truth = rng.normal(size=(6, n))
    before = rng.normal(size=(6, n))
    filtered = rng.normal(size=(6, n))
    figures = np.zeros((S.SENSOR_COLUMNS, 6, n))
    figures[S.S_RESOLUTION] = np.where(rng.random((6, n)) < 0.7, 1e-3, 0.0)
    figures[S.S_NOISE] = np.where(rng.random((6, n)) < 0.7, 0.01, 0.0)
    figures[S.S_ALPHA] = rng.random((6, n)) * 0.9
    figures[S.S_LAG] = figures[S.S_ALPHA] + rng.random((6, n)) * (1 - figures[S.S_ALPHA])
    figures[S.S_OFFSET] = rng.normal(size=(6, n)) * 1e-3
    states = rng.integers(0, 2**63, n, dtype=np.uint64)
    # the lags, every sensor of every run in one call
    f_ref = filtered.copy()
    for s in range(6):
        for b in range(n):
            f_ref[s, b] = S.lag_scalar(f_ref[s, b], before[s, b], truth[s, b],
                                       figures[S.S_ALPHA, s, b], figures[S.S_LAG, s, b])
    S.lag_rows(truth, before, filtered, figures)
    np.testing.assert_array_equal(filtered, f_ref)
    np.testing.assert_array_equal(before, truth)
    # the samples, sensor by sensor
    out = np.zeros(n)
    s_ref, o_ref = states.copy(), np.zeros(n)
    for sensor in range(6):
        S.sense_rows(sensor, filtered, figures, states, out)
        for b in range(n):
            o_ref[b], s_ref[b] = S.sample_scalar(
                filtered[sensor, b], figures[S.S_RESOLUTION, sensor, b],
                figures[S.S_NOISE, sensor, b], figures[S.S_OFFSET, sensor, b], s_ref[b])
        np.testing.assert_array_equal(out, o_ref)
    np.testing.assert_array_equal(states, s_ref)
    # a run's sample does not depend on the batch it is in
    one = np.zeros(1)
    s1 = states[5:6].copy()
    S.sense_rows(2, np.ascontiguousarray(filtered[:, 5:6]),
                 np.ascontiguousarray(figures[:, :, 5:6]), s1, one)
    S.sense_rows(2, filtered, figures, states, out)
    assert one[0] == out[5] and s1[0] == states[5]


def test_batched_vehicle_load_equals_the_scalar_one_in_every_lane():
    """vehicle_load_rows (the simulator's, one vectorised loop) gives each run the bits of
    vehicle_load, also for a deflection beyond the sine's reduction (libm's path)."""
    from tvcfdi.plant import layout as L
    from tvcfdi.plant.parameters import pack_plant
    from tvcfdi.tvc import load_params

    rng = np.random.default_rng(11)
    base = pack_plant(load_params(), load_at="nozzle")
    n = 37
    P = np.tile(base, (n, 1))
    P[:, L.P_M_E] *= 1.0 + 0.2 * rng.random(n)
    P[:, L.P_L_E] *= 1.0 + 0.2 * rng.random(n)
    X = np.zeros((n, L.N_STATES))
    X[:, L.BETA] = rng.normal(size=n) * 0.05
    X[5, L.BETA] = 3.0 * math.pi / 4.0   # each quadrant of the reduction
    X[6, L.BETA] = -2.0
    X[7, L.BETA] = 1e3
    X[8, L.BETA] = 2e5                   # beyond SIN_REDUCTION_LIMIT
    out = np.empty(n)
    a_x, a_z, pitch, offset = 35.0, -1.5, 0.02, 12.0
    K.vehicle_load_rows(X, a_x, a_z, pitch, offset, P, out)
    ref = np.array([K.vehicle_load(X[b, L.BETA], a_x, a_z, pitch, offset, P[b])
                    for b in range(n)])
    assert out.tobytes() == ref.tobytes()
    assert abs(X[8, L.BETA]) > K.SIN_REDUCTION_LIMIT
