"""The high-fidelity closed loop: linear limit, FDI on the nominal and faulty reference run,
determinism, and the command line."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from numba.core import types
from typer.testing import CliRunner

from tvcfdi.cli import app
from tvcfdi.plant.parameters import PlantSwitches
from tvcfdi.runtime import thresholds_from_data
from tvcfdi.sim.faults import parse_fault
from tvcfdi.sim.highfidelity import SimulationOptions, simulate
from tvcfdi.sim.linear import simulate_linear
from tvcfdi.sim.scenarios import built_in
from tvcfdi.sim.sensors import SensorOptions
from tvcfdi.tvc import design_bank, load_params, range_decision


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def bank(params):
    # the plant has back-EMF (Eq. 8 neglects it): the bank for it is designed with it
    b = design_bank(params, "case1", back_emf=True)
    return b.with_decision(range_decision(b, params, fraction=0.05, persistence=3))


@pytest.fixture(scope="module")
def nominal(params, bank):
    return simulate(params, built_in("paper-reference"), bank=bank,
                    options=SimulationOptions(decimation=10))


def test_linear_configuration_equals_the_linear_closed_loop(params):
    # every nonlinearity, the delay, the sensor models and the limits off: the loop is the
    # linear synthesis model under the same discrete controller (simulate_linear samples that
    # model exactly; the plant integrates it with RK4 at 50 us)
    duration = 0.3
    ds = simulate(params, built_in("step"), duration=duration, options=SimulationOptions(
        switches=PlantSwitches.linear(), sensors=SensorOptions(ideal=True), saturate=False,
        delay=False, load_at="motor"))
    step = params.nozzle.L_a * math.radians(1.0)
    run = simulate_linear(params, duration, stroke_ref=lambda t: np.where(t >= 0.1, step, 0.0))
    assert ds.sizes["time"] == run.t.size
    for name in ("y_a", "omega_m", "i_q", "theta_m"):
        ours, ref = ds[f"true_{name}"].values[0], run.output(name)
        peak = float(np.max(np.abs(ref)))
        assert peak > 0
        assert np.max(np.abs(ours - ref)) <= 1e-4 * peak, name
    np.testing.assert_allclose(ds["v_q"].values[0], run.u[:, 0],
                               atol=1e-4 * np.max(np.abs(run.u)))


def test_nominal_reference_run_raises_no_alarm(nominal, bank):
    for name, thr in zip(bank.residual_names, bank.decision.thresholds, strict=True):
        assert not nominal[f"alarm_{name}"].values.any(), name
        assert np.max(np.abs(nominal[f"r_{name}"].values)) < 0.5 * thr, name
    assert (nominal["isolated"].values == -2).all()
    # the run is a real ascent: +-3 degrees commanded and tracked, the load acting
    assert np.degrees(np.max(np.abs(nominal["true_beta"].values))) > 2.0
    assert np.max(np.abs(nominal["load"].values)) > 1.0


def test_y_a_bias_trips_only_the_stroke_residual(params, bank, nominal):
    # 1 mm (the size) is below the 5 % range threshold (3.5 mm): thresholds from the
    # fault-free run instead (twice its peaks, as a campaign would set them)
    R = np.stack([nominal[f"r_{n}"].values[0] for n in bank.residual_names], axis=-1)
    thr = thresholds_from_data(R, margin=2.0)
    tight = bank.with_decision({"thresholds": thr.tolist(), "persistence": 3})
    ds = simulate(params, built_in("paper-reference"), bank=tight,
                  faults=[parse_fault("y_a:bias:1e-3@5")], options=SimulationOptions(
                      decimation=10))
    alarms = {n: ds[f"alarm_{n}"].values[0] for n in bank.residual_names}
    assert alarms["r_y_a"].any() and not alarms["r_omega_m"].any() and \
        not alarms["r_i_q"].any()
    first = float(ds.time.values[alarms["r_y_a"].argmax()])
    assert 5.0 <= first <= 5.01
    assert int(ds["isolated"].values[0, -1]) == list(bank.faults).index("f_y_a")
    # the ACC follows the biased measurement: the true stroke is off by the bias (Fig. 8)
    late = ds.time.values > 6.0
    offset = ds["stroke_ref"].values[0, late] - ds["true_y_a"].values[0, late]
    assert np.median(offset) == pytest.approx(1e-3, rel=0.1)


def test_runs_do_not_depend_on_the_batch(params, bank):
    scenario = built_in("step")
    faults = [parse_fault("i_q:noise:0.05@0.2")]
    batch = simulate(params, scenario, bank=bank, runs=3, seed=9, faults=faults,
                     options=SimulationOptions(decimation=5))
    alone = simulate(params, scenario, bank=bank, seed=9, first_run=2, faults=faults,
                     options=SimulationOptions(decimation=5))
    for name in ("meas_i_q", "meas_theta_m", "r_r_i_q", "true_y_a"):
        np.testing.assert_array_equal(batch[name].values[2], alone[name].values[0])
    assert not np.array_equal(batch["meas_i_q"].values[0], batch["meas_i_q"].values[1])


runner = CliRunner()


def test_cli_simulate_writes_a_netcdf_the_summary_and_a_record(tmp_path, params, bank):
    import xarray as xr

    from tvcfdi.tvc import save_bank

    filters = save_bank(bank, tmp_path / "bank.json")
    out, record = tmp_path / "run.nc", tmp_path / "run.csv"
    result = runner.invoke(app, ["simulate", "--scenario", "step", "--filters", str(filters),
                                 "--fault", "y_a:bias:5e-3@0.5", "--out", str(out),
                                 "--record", str(record)])
    assert result.exit_code == 0, result.output
    assert "fault in sensor y_a" in result.output
    ds = xr.open_dataset(out)
    assert ds.sizes["time"] == 1000 and "r_r_y_a" in ds
    ds.close()
    evaluated = runner.invoke(app, ["evaluate", "--filters", str(filters), "--data",
                                    str(record)])
    assert evaluated.exit_code == 0, evaluated.output
    assert "fault in sensor y_a" in evaluated.output


def _summary_rows(output):
    rows = {}
    for line in output.splitlines():
        cells = [c.strip() for c in line.strip("│┃ ").split("│")]
        if len(cells) == 5 and cells[0].startswith("r_"):
            rows[cells[0]] = cells
    return rows


def test_cli_default_bank_sees_a_1_mm_stroke_bias_and_nothing_without_it(tmp_path):
    # the command, without --filters: the default bank (case 1 with back-EMF, data
    # thresholds calibrated on a fault-free run with another noise realisation)
    import xarray as xr

    out = tmp_path / "run.nc"
    result = runner.invoke(app, ["simulate", "--scenario", "paper-reference", "--fault",
                                 "y_a:bias:1e-3@5", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = _summary_rows(result.output)
    assert set(rows) == {"r_omega_m", "r_y_a", "r_i_q"}, result.output
    assert float(rows["r_y_a"][3]) > 1 and 5.0 <= float(rows["r_y_a"][4]) <= 5.01
    for name in ("r_omega_m", "r_i_q"):
        assert float(rows[name][3]) < 1 and rows[name][4] == "-", result.output
    assert "fault in sensor y_a" in result.output
    with xr.open_dataset(out) as ds:
        assert ds["alarm_r_y_a"].values.any()
        assert not ds["alarm_r_omega_m"].values.any() and not ds["alarm_r_i_q"].values.any()

    nominal = runner.invoke(app, ["simulate", "--scenario", "paper-reference", "--seed", "3"])
    assert nominal.exit_code == 0, nominal.output
    assert "no fault detected" in nominal.output
    assert all(float(r[3]) < 1 for r in _summary_rows(nominal.output).values())


@pytest.mark.parametrize("args, expect", [
    (("--thresholds", "tight"), "must be 'data' or 'range'"),
    (("--no-fdi", "--filters", "bank.json"), "cannot be combined with --no-fdi"),
    (("--fault", "y_a:bias:1e-3@30"), "is not inside the run"),
    (("--fault", "y_a:wobble:1@1"), "unknown fault kind"),
    (("--scenario", "hover"), "neither a built-in scenario"),
    (("--duration", "-1"), "positive number of seconds"),
    (("--out", "run.txt"), "must end in .nc"),
])
def test_cli_simulate_bad_input(args, expect):
    result = runner.invoke(app, ["simulate", *args])
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit), result.output
    assert expect in result.output and "\n" not in result.output.strip()


def test_controller_tuned_on_nominal_values(params):
    # a perturbed plant under the nominal controller differs from the same plant under a
    # controller retuned to it; with the nominal set itself both are the same run
    slower = params.model_copy(update={"motor": params.motor.model_copy(
        update={"L_m": params.motor.L_m * 1.2})})
    scenario = built_in("step")
    own = simulate(slower, scenario, duration=0.2)
    nominal = simulate(slower, scenario, duration=0.2, controller_params=params)
    same = simulate(params, scenario, duration=0.2, controller_params=params)
    np.testing.assert_array_equal(same["true_y_a"].values, simulate(
        params, scenario, duration=0.2)["true_y_a"].values)
    assert not np.array_equal(own["v_q"].values, nominal["v_q"].values)


def test_one_compiled_closed_loop_serves_every_call(params, bank):
    """The closed loop compiles once (about a minute on a fresh install): with and without a
    bank, faults or none, it is called with the same argument types. A read-only array (a
    bank's structure matrix is one) once made a second full compilation."""
    from tvcfdi.sim import closed_loop

    assert not bank.structure_matrix.flags.writeable
    scenario = built_in("step")
    for kwargs in ({"bank": bank}, {"bank": None},
                   {"bank": bank, "faults": [parse_fault("y_a:bias:1e-3@0.001")]}):
        simulate(params, scenario, duration=0.002, **kwargs)
    # (a bank on the general FDI path is a second specialisation, by design: the slow test
    # below; count the batched-path ones)
    general = list(inspect.signature(closed_loop.run_batch.py_func).parameters).index("general")
    batched = [sig for sig in closed_loop.run_batch.signatures
               if isinstance(sig[general], types.NoneType)]
    assert len(batched) == 1, batched


def _online_equals_offline(params, bank):
    """The residuals and alarms the closed loop computes online equal the bank's
    ResidualGenerator.run and DecisionLogic.evaluate on the run's own records (issue 7,
    item 5), the filters started where the simulator starts them: at rest under 0 V."""
    faults = [parse_fault("y_a:bias:5e-3@0.1"), parse_fault("omega_m:noise:2@0.2")]
    ds = simulate(params, built_in("paper-reference"), bank=bank, faults=faults, seed=2,
                  duration=0.3, options=SimulationOptions(decimation=1))
    div = int(round(bank.sample_time * params.controller.current_rate))
    Y = np.stack([ds[f"meas_{n}"].values[0, ::div] for n in bank.outputs], axis=-1)
    U = ds["v_q"].values[0, ::div, None]
    gen = bank.generator()
    Ad, Bd, _, _ = gen.matrices
    x0 = np.linalg.solve(np.eye(Ad.shape[0]) - Ad, Bd @ np.append(Y[0], 0.0))
    offline = gen.run(Y, U, x0=x0)
    online = np.stack([ds[f"r_{n}"].values[0, ::div] for n in bank.residual_names], axis=-1)
    peak = np.abs(offline).max(axis=0)
    assert np.all(np.abs(online - offline) <= 1e-12 * peak)
    decided = bank.decision_logic().evaluate(offline)
    alarms = np.stack([ds[f"alarm_{n}"].values[0, ::div] for n in bank.residual_names], axis=-1)
    np.testing.assert_array_equal(alarms, decided.alarms)
    assert alarms.any() and not alarms[0].any()   # the bias raised an alarm, not at the start
    return ds


def test_online_bank_equals_the_offline_generator_and_logic(params, bank):
    from tvcfdi.sim.closed_loop import bank_runs_batched
    from tvcfdi.sim.highfidelity import bank_arrays

    arrays = bank_arrays(bank, 1.0 / params.controller.current_rate)
    assert bank_runs_batched(arrays["M"], arrays["cfg"])   # the batched path
    _online_equals_offline(params, bank)


@pytest.mark.slow   # a second compilation of the closed loop (its general FDI path), ~40 s
def test_general_bank_path_equals_the_offline_generator_and_logic(params, bank):
    from tvcfdi.sim.closed_loop import bank_runs_batched
    from tvcfdi.sim.highfidelity import bank_arrays

    rms = bank.with_decision({"thresholds": list(bank.decision.thresholds), "filter": "rms",
                              "window": 5, "persistence": 3})
    arrays = bank_arrays(rms, 1.0 / params.controller.current_rate)
    assert not bank_runs_batched(arrays["M"], arrays["cfg"])   # the general path
    _online_equals_offline(params, rms)
