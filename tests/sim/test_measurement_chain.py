"""The simulator's measurement chain: random streams, sensor models, fault kinds, scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvcfdi.errors import InputError
from tvcfdi.sim import kernels
from tvcfdi.sim.faults import FAULT_KINDS, SIM_SENSORS, FaultSpec, pack_faults, parse_fault
from tvcfdi.sim.scenarios import BUILT_IN, built_in, scenario_from_file
from tvcfdi.sim.sensors import SensorOptions, pack_sensors, sensor_divisors
from tvcfdi.tvc import load_params


def _stream(seed, run, n):
    state = np.zeros(1, dtype=np.uint64)
    kernels.rng_seed(seed, run, state)
    return np.array([kernels.rng_uniform(state) for _ in range(n)])


def test_random_streams_depend_only_on_seed_and_run():
    a, b = _stream(7, 3, 1000), _stream(7, 3, 1000)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, _stream(7, 4, 1000))
    assert not np.array_equal(a, _stream(8, 3, 1000))
    assert a.min() >= 0.0 and a.max() < 1.0


def test_normals_have_unit_variance():
    state = np.zeros(1, dtype=np.uint64)
    kernels.rng_seed(1, 0, state)
    x = np.array([kernels.rng_normal(state) for _ in range(40_000)])
    # standard errors: mean 1/sqrt(n) = 0.005, variance sqrt(2/n) = 0.007; 5 sigma bounds
    assert abs(x.mean()) < 0.025 and abs(x.var() - 1.0) < 0.035
    assert abs(np.mean(x**4) - 3.0) < 0.2          # Gaussian kurtosis, not uniform's 1.8


def test_compiled_and_interpreted_streams_agree_bit_for_bit():
    state_c = np.zeros(1, dtype=np.uint64)
    state_p = np.zeros(1, dtype=np.uint64)
    kernels.rng_seed(11, 5, state_c)
    with np.errstate(over="ignore"):             # uint64 arithmetic wraps by design
        kernels.rng_seed.py_func(11, 5, state_p)
    assert state_c[0] == state_p[0]


def test_sensor_model_by_hand():
    rng = np.zeros(1, dtype=np.uint64)
    # pure quantisation: 0.26 on a 0.1 grid reads 0.3; 0.24 reads 0.2; negative rounds too
    row = np.zeros(kernels.SENSOR_COLUMNS)
    row[kernels.S_RESOLUTION] = 0.1
    assert [round(kernels.sense(v, row, np.array([v, v]), rng), 12)
            for v in (0.26, 0.24, -0.26)] == [0.3, 0.2, -0.3]
    # the offset adds before the quantiser: 0.22 + 0.05 reads 0.3
    row[kernels.S_OFFSET] = 0.05
    assert round(kernels.sense(0.22, row, np.array([0.22, 0.22]), rng), 12) == 0.3


def _lag_row(bandwidth, h):
    tau = 1.0 / (2 * math.pi * bandwidth)
    row = np.zeros(kernels.SENSOR_COLUMNS)
    row[kernels.S_ALPHA] = math.exp(-h / tau)
    row[kernels.S_LAG] = tau * -math.expm1(-h / tau) / h
    return row, tau


@pytest.mark.parametrize("bandwidth", [500.0, 5000.0, 20.0])
def test_sensor_lag_reads_a_ramp_exactly_tau_late(bandwidth):
    # tau y' = u - y with u = c t: y = c (t - tau) once settled, for any tau against the tick
    # (the LVDT's 318 us is 6.4 ticks of 50 us; the current sensor's 32 us less than one)
    h, c = 50e-6, 3.0
    row, tau = _lag_row(bandwidth, h)
    rng = np.zeros(1, dtype=np.uint64)
    lag = np.array([c * (-h - tau), -c * h])   # settled on the ramp at the tick before 0
    got = np.array([kernels.sense(c * k * h, row, lag, rng) for k in range(400)])
    want = c * (np.arange(400) * h - tau)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * c * 400 * h)


def test_sensor_lag_follows_a_sine_with_the_first_order_gain_and_phase():
    # a sine at the bandwidth: gain 1/sqrt 2, phase -45 degrees. The update is exact for an
    # input linear between ticks, so its error is at most the linear interpolation's,
    # (w h)^2 / 8 of the amplitude (the lag's impulse response is positive with unit area)
    f_b, h = 500.0, 50e-6
    row, tau = _lag_row(f_b, h)
    w = 2 * math.pi * f_b
    rng = np.zeros(1, dtype=np.uint64)
    t = np.arange(4000) * h
    u = np.sin(w * t)
    lag = np.zeros(2)
    got = np.array([kernels.sense(x, row, lag, rng) for x in u])
    settled = t > 10 * tau
    want = np.sin(w * t - math.pi / 4) / math.sqrt(2)
    error = np.abs(got - want)[settled].max()
    assert error <= (w * h) ** 2 / 8


def test_sensor_rows_follow_the_parameter_set():
    p = load_params()
    rows = pack_sensors(p)
    i = SIM_SENSORS.index("y_a")
    h = 1.0 / p.controller.current_rate   # the lag runs every tick, whatever the sample rate
    tau = 1.0 / (2 * math.pi * p.sensors.y_a.bandwidth)
    assert rows[i, kernels.S_RESOLUTION] == p.sensors.y_a.resolution
    assert rows[i, kernels.S_NOISE] == p.sensors.y_a.noise
    assert rows[i, kernels.S_ALPHA] == pytest.approx(math.exp(-h / tau), rel=1e-15)
    assert rows[i, kernels.S_LAG] == pytest.approx(tau * (1 - math.exp(-h / tau)) / h,
                                                   rel=1e-12)
    assert sensor_divisors(p)[SIM_SENSORS.index("omega_m")] == round(
        p.controller.current_rate / p.controller.speed_rate)
    assert (pack_sensors(p, SensorOptions(ideal=True)) == 0).all()


KINDS = {"bias": 0.5, "drift": 2.0, "gain": 0.1, "stuck": 0.0, "noise": 0.3, "dropout": 0.5}


@pytest.mark.parametrize("kind", list(FAULT_KINDS))
def test_each_fault_kind_changes_its_signal_from_its_onset_sample_only(kind):
    dt, onset_tick, n = 1e-3, 40, 120
    table, count = pack_faults([[FaultSpec("y_a", kind, KINDS[kind], onset_tick * dt)]], dt)
    clean = 1.0 + 0.01 * np.arange(n)          # a changing signal, so stuck-at shows
    out = {name: np.empty(n) for name in SIM_SENSORS}
    memory = np.full(1, np.nan)
    streams = np.array([kernels.fault_stream(3, 0, 0)], dtype=np.uint64)
    for k in range(n):
        for s, name in enumerate(SIM_SENSORS):
            out[name][k] = kernels.apply_faults(s, clean[k], k, dt, table[0], int(count[0]),
                                                memory, streams)
    for name in SIM_SENSORS:
        if name != "y_a":
            np.testing.assert_array_equal(out[name], clean)       # other sensors untouched
    y = out["y_a"]
    np.testing.assert_array_equal(y[:onset_tick], clean[:onset_tick])
    after, ref = y[onset_tick:], clean[onset_tick:]
    steps = np.arange(n - onset_tick)
    if kind == "bias":
        np.testing.assert_allclose(after, ref + 0.5, rtol=0, atol=1e-15)
    elif kind == "drift":
        np.testing.assert_allclose(after, ref + 2.0 * steps * dt, rtol=0, atol=1e-14)
    elif kind == "gain":
        np.testing.assert_allclose(after, 1.1 * ref, rtol=1e-15)
    elif kind == "stuck":
        np.testing.assert_array_equal(after, np.full(after.size, clean[onset_tick]))
    elif kind == "noise":
        jitter = after - ref
        assert np.all(jitter != 0) and 0.2 < jitter.std() < 0.4
    else:
        lost = after == 0.0
        assert 0.3 < lost.mean() < 0.7 and np.array_equal(after[~lost], ref[~lost])


def test_faults_on_one_sensor_apply_in_order():
    dt = 1e-3
    table, count = pack_faults([[FaultSpec("i_q", "gain", 1.0, 0.0),
                                 FaultSpec("i_q", "bias", 1.0, 0.0)]], dt)
    got = kernels.apply_faults(SIM_SENSORS.index("i_q"), 2.0, 0, dt, table[0], 2,
                               np.full(2, np.nan), np.zeros(2, dtype=np.uint64))
    assert got == 2.0 * 2.0 + 1.0


@pytest.mark.parametrize("text, rule", [
    ("y_a:bias", "must be SENSOR:KIND:SIZE@ONSET"),
    ("y_a:bias:x@1", "must be SENSOR:KIND:SIZE@ONSET"),
    ("speed:bias:1@1", "unknown sensor 'speed'"),
    ("y_a:wobble:1@1", "unknown fault kind 'wobble'"),
    ("y_a:bias:0@1", "must be nonzero"),
    ("y_a:dropout:1.5@1", "probability of losing a sample, in (0, 1]"),
    ("y_a:bias:1@-2", "onset must be a finite time >= 0"),
    ("y_a:bias:1@30", "is not inside the run"),
])
def test_bad_fault_specs_are_one_paragraph(text, rule):
    with pytest.raises(InputError) as info:
        parse_fault(text, duration=20.0)
    msg = str(info.value)
    assert msg.startswith("Invalid option '--fault': got ") and rule in msg and "\n" not in msg


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(list(FAULT_KINDS)), st.sampled_from(SIM_SENSORS),
       st.floats(0.01, 0.9), st.floats(0.0, 19.0))
def test_parse_round_trips(kind, sensor, size, onset):
    size = 0.0 if kind == "stuck" else size   # stuck-at holds the onset value: no size
    spec = parse_fault(f"{sensor}:{kind}:{size!r}@{onset!r}", duration=20.0)
    assert spec == FaultSpec(sensor, kind, size, onset)
    if kind == "stuck":
        assert parse_fault(f"{sensor}:stuck@{onset!r}", duration=20.0) == spec


def test_scenarios():
    for name in BUILT_IN:
        s = built_in(name)
        assert s.table().shape == (s.n_samples, 5) and np.isfinite(s.table()[:, :4]).all()
    ref = built_in("paper-reference")
    assert ref.duration == 20.0 and np.abs(np.degrees(ref.beta_cmd)).max() <= 3.0
    # the axial specific force of a 3.5 t, 40 kN vehicle burning 10.7 kg/s (docs/parameters §2.2)
    assert ref.a_x[0] == pytest.approx(40e3 / 3500) and ref.a_x[-1] > ref.a_x[0]
    with pytest.raises(InputError, match="unknown scenario"):
        built_in("hover")


def test_scenario_files(tmp_path):
    t = (np.arange(50) / 100.0).tolist()
    good = tmp_path / "cmd.csv"
    good.write_text("t,beta_cmd,load\n" + "".join(f"{a!r},{0.01 * a!r},{5.0!r}\n" for a in t))
    s = scenario_from_file(good)
    assert s.n_samples == 50 and s.load is not None and s.load[0] == 5.0
    bad = tmp_path / "bad.csv"
    bad.write_text("t,beta_cmd,a_x\n" + "".join(f"{a!r},0.0,1.0\n" for a in t))
    with pytest.raises(InputError) as info:
        scenario_from_file(bad)
    assert "column 'a_z'" in str(info.value) and "column 'theta_ddot'" in str(info.value)


@pytest.mark.parametrize("name", ["faults", "sensors", "seeds", "scenarios", "highfidelity",
                                  "calibration"])
def test_docstring_examples_run(name):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(f"tvcfdi.sim.{name}"))
    assert result.attempted > 0 and result.failed == 0
