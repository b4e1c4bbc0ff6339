"""The measurement chain inside the compiled closed loop (issue 7, items 3 and 4).

tests/sim/test_measurement_chain.py checks the sensor and fault functions one call at a time;
here they run in the kernel, with its sensor schedule, random streams and feedback: a fault
changes exactly its own signal from its onset sample, the speed can be the differentiated
resolver angle, and the current offset reaches the measurement.
"""

from __future__ import annotations

import numpy as np
import pytest

from tvcfdi.sim.faults import FAULT_KINDS, SIM_SENSORS, FaultSpec
from tvcfdi.sim.highfidelity import SimulationOptions, simulate
from tvcfdi.sim.scenarios import built_in
from tvcfdi.sim.sensors import SensorOptions, sensor_divisors
from tvcfdi.tvc import load_params

SIZES = {"bias": 50.0, "drift": 400.0, "gain": 0.1, "stuck": 0.0, "noise": 5.0,
         "dropout": 0.5}
DURATION = 0.2
ONSET = 0.1          # a sample instant of every sensor (2000 ticks of 50 us)


@pytest.fixture(scope="module")
def params():
    return load_params()


def _batch(params, faults, sensors=None):
    sensors = SensorOptions() if sensors is None else sensors
    return simulate(params, built_in("step"), faults=faults, runs=len(faults), seed=4,
                    duration=DURATION, options=SimulationOptions(decimation=1, sensors=sensors))


def _first_differences(clean, faulty):
    """Per run: the first record index where any variable differs, and those variables."""
    names = list(clean.data_vars)
    n_runs, n_rec = clean["meas_y_a"].shape
    first, which = np.full(n_runs, n_rec), [set() for _ in range(n_runs)]
    for name in names:
        a, b = clean[name].values, faulty[name].values
        differs = (a != b).reshape(n_runs, n_rec, -1).any(axis=2)
        for i in range(n_runs):
            if differs[i].any():
                k = int(differs[i].argmax())
                if k < first[i]:
                    first[i], which[i] = k, {name}
                elif k == first[i]:
                    which[i].add(name)
    return first, which


def test_a_fault_on_an_unread_sensor_changes_that_measurement_alone(params):
    # nothing in the loop reads F_e (neither the ACC nor a bank here), so a fault on it must
    # leave every other record bit-identical: the truth, the commands and the other sensors'
    # noise (a fault's random draws come from a stream of its own)
    kinds = list(FAULT_KINDS)
    clean = _batch(params, [[] for _ in kinds])
    faulty = _batch(params, [[FaultSpec("F_e", kind, SIZES[kind], ONSET)] for kind in kinds])
    onset = int(np.searchsorted(clean.time.values, ONSET - 1e-12))
    for name in clean.data_vars:
        if name != "meas_F_e":
            assert clean[name].values.tobytes() == faulty[name].values.tobytes(), name
    first, which = _first_differences(clean, faulty)
    changed = clean["meas_F_e"].values != faulty["meas_F_e"].values
    for i, kind in enumerate(kinds):
        assert which[i] == {"meas_F_e"}, kind
        # bias, gain, noise act at the onset sample; a drift is 0 there and a stuck sensor
        # holds it, so both depart one sample later; a dropout at its first lost sample
        assert first[i] == onset + (kind in ("drift", "stuck")) or (
            kind == "dropout" and first[i] >= onset), (kind, first[i], onset)
        if kind != "stuck":
            assert changed[i, onset + 1:].mean() > 0.3, kind


def test_a_fault_on_a_fed_back_sensor_acts_from_its_onset_sample(params):
    # y_a feeds the position loop: every record is the clean run's until the fault first
    # shows, no earlier than its onset sample; there the y_a measurement differs, and of the
    # rest only the ACC's voltages, which read it in the same tick (the plant gets them a tick
    # later, so the truth and the other sensors depart afterwards)
    kinds = list(FAULT_KINDS)
    sizes = {"bias": 1e-3, "drift": 0.05, "gain": 0.1, "stuck": 0.0, "noise": 1e-3,
             "dropout": 0.9}
    clean = _batch(params, [[] for _ in kinds])
    faulty = _batch(params, [[FaultSpec("y_a", kind, sizes[kind], ONSET)] for kind in kinds])
    onset = int(np.searchsorted(clean.time.values, ONSET - 1e-12))
    first, which = _first_differences(clean, faulty)
    n_rec = clean["meas_y_a"].shape[1]
    for i, kind in enumerate(kinds):
        assert onset <= first[i] < n_rec, (kind, first[i])
        assert "meas_y_a" in which[i] and which[i] <= {"meas_y_a", "v_q", "v_d"}, (kind,
                                                                                 which[i])
    # bias, gain and noise show at the onset sample itself
    for kind in ("bias", "gain", "noise"):
        assert first[kinds.index(kind)] == onset, kind


def test_speed_from_angle_is_the_resolver_difference(params):
    ds = _batch(params, [[]], SensorOptions(speed_from_angle=True))
    n = int(sensor_divisors(params)[SIM_SENSORS.index("omega_m")])
    dt = 1.0 / params.controller.current_rate
    theta, omega = ds["meas_theta_m"].values[0], ds["meas_omega_m"].values[0]
    k = np.arange(n, theta.size - n, n)   # the speed samples after the first
    np.testing.assert_array_equal(omega[k], (theta[k] - theta[k - n]) / (n * dt))
    held = omega[k[0] + 1 : k[0] + n]
    assert (held == omega[k[0]]).all()   # held between its samples
    # and it follows the true speed, to the resolver's quantisation over one speed period
    quantum = params.sensors.theta_m.resolution / (n * dt)
    true = ds["true_omega_m"].values[0]
    assert np.abs(omega[k] - true[k]).max() < 10 * quantum + 0.05 * np.abs(true).max()


def test_current_offset_reaches_the_current_measurements(params):
    offset = 0.5
    plain = _batch(params, [[]])
    shifted = _batch(params, [[]], SensorOptions(current_offset=offset))
    for name in ("meas_i_q", "meas_i_d"):
        delta = shifted[name].values[0] - plain[name].values[0]
        # same noise draws, so the difference is the offset to the quantiser's step; it
        # acts from the first sample (the loop then reacts to it)
        step = params.sensors.i_q.resolution
        assert abs(delta[0] - offset) <= step / 2 + 1e-12, name
    # the offset is not in the truth at the first tick
    assert shifted["true_i_q"].values[0, 0] == plain["true_i_q"].values[0, 0]


def test_the_cli_sets_the_sensor_options(tmp_path, params):
    import xarray as xr
    from typer.testing import CliRunner

    from tvcfdi.cli import app

    out = tmp_path / "run.nc"
    result = CliRunner().invoke(app, [
        "simulate", "--scenario", "step", "--no-fdi", "--duration", str(DURATION), "--seed",
        "4", "--decimation", "1", "--speed-from-angle", "--current-offset", "0.5", "--out",
        str(out)])
    assert result.exit_code == 0, result.output
    api = _batch(params, [[]], SensorOptions(speed_from_angle=True, current_offset=0.5))
    with xr.open_dataset(out) as ds:
        for name in ("meas_omega_m", "meas_i_q", "meas_theta_m"):
            np.testing.assert_array_equal(ds[name].values, api[name].values, err_msg=name)
    bad = CliRunner().invoke(app, ["simulate", "--no-fdi", "--current-offset", "nan"])
    assert bad.exit_code == 2 and "--current-offset" in bad.output
