"""Bad input to ``tvcfdi simulate`` and :func:`tvcfdi.sim.highfidelity.simulate` (issue 7,
"Bad input"): one paragraph naming the option or file, the field, the value and the rule, exit
code 2, before anything is designed or simulated, and no output written. One case simulates
(the seed's round trip through the .nc file); every other is refused before the kernels run."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tvcfdi.cli import app
from tvcfdi.errors import InputError
from tvcfdi.sim import highfidelity
from tvcfdi.sim.faults import FaultSpec, duplicate_faults, onset_tick, parse_fault
from tvcfdi.sim.highfidelity import SimulationOptions, load_at_rule, record_rule, simulate
from tvcfdi.sim.scenarios import built_in, scenario_from_file
from tvcfdi.tvc import load_params

runner = CliRunner()
DATA = Path(__file__).resolve().parents[2] / "src" / "tvcfdi" / "tvc" / "data"


def _refused(*args: str) -> str:
    """The one-paragraph error of a refused ``simulate`` (exit 2, no traceback)."""
    result = runner.invoke(app, ["simulate", *args])
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit), result.exception
    text = result.output.strip()
    assert text.startswith("error: Invalid ") and "\n" not in text, text
    return text


@pytest.fixture(scope="module")
def params():
    return load_params()


def _params_file(tmp_path: Path, **controller: float) -> Path:
    """The shipped default set with some controller fields changed, as a TOML file."""
    text = (DATA / "callisto_class.toml").read_text()
    lines = []
    for line in text.splitlines():
        key = line.split("=", 1)[0].strip()
        if key in controller:
            line = (f'{key} = {{ value = {controller[key]!r}, unit = "Hz", source = "test" }}')
        lines.append(line)
    path = tmp_path / "rates.toml"
    path.write_text("\n".join(lines) + "\n")
    tomllib.loads(path.read_text())  # still TOML
    return path


# --- 1. tracebacks --------------------------------------------------------------------------

@pytest.mark.parametrize("seed", ["99999999999999999999999", "-1", str(2**63)])
def test_a_seed_outside_the_64_bit_range_is_refused(seed):
    msg = _refused("--seed", seed, "--no-fdi", "--scenario", "step")
    assert "option '--seed'" in msg and seed in msg and "2**63 - 1" in msg


def test_the_api_refuses_the_same_seeds(params):
    for seed in (2**63, -1, 1.5, True):
        with pytest.raises(InputError, match="field 'seed'"):
            simulate(params, built_in("step"), seed=seed, duration=0.01)


def test_a_record_that_does_not_fit_in_memory_is_refused_before_simulating(
        tmp_path, monkeypatch, params):
    monkeypatch.setattr(highfidelity, "record_limit", lambda: 10_000)
    msg = _refused("--scenario", "step", "--no-fdi", "--duration", "0.5")
    assert "option '--duration'" in msg and "--decimation 20" in msg and "GiB" in msg
    assert "shorten --duration or raise --decimation" in msg
    # the full-rate record is counted too
    monkeypatch.setattr(highfidelity, "record_limit", lambda: 500_000)
    msg = _refused("--scenario", "step", "--no-fdi", "--duration", "0.5",
                   "--record", str(tmp_path / "r.csv"))
    assert "option '--record'" in msg and "keeps every tick" in msg
    assert not (tmp_path / "r.csv").exists()
    with pytest.raises(InputError, match="options.decimation"):
        simulate(params, built_in("step"), duration=0.5)


def test_record_rule_counts_runs_records_and_variables():
    need = highfidelity.record_bytes(100, 20 * 20_000, 20, 3)
    assert need == 100 * 20_000 * (8 * (8 + 6 + 5 + 3 + 1) + 3)
    # the reviewer's --duration 1e9: 58 TiB at full rate
    assert record_rule(1, int(1e9 * 20_000), 1, 0, "x") is not None
    assert record_rule(1, 20_000, 20, 3, "x") is None


def test_a_duration_of_1e9_is_refused_without_allocating():
    msg = _refused("--duration", "1e9", "--no-fdi")
    assert "option '--duration'" in msg and "1000000000.0" in msg


@pytest.mark.parametrize("option, suffix", [("--out", "run.nc"), ("--plot", "run.png"),
                                            ("--record", "run.csv")])
def test_an_output_in_an_unwritable_folder_is_refused_before_anything_runs(
        tmp_path, option, suffix):
    other = tmp_path / "other.nc"
    args = ["--scenario", "step", "--no-fdi", option, f"/proc/{suffix}"]
    if option != "--out":
        args += ["--out", str(other)]
    msg = _refused(*args)
    assert f"option '{option}'" in msg and f"/proc/{suffix}" in msg
    assert "cannot create a file in its folder '/proc'" in msg
    assert not other.exists()


# --- 2. silently wrong ----------------------------------------------------------------------

def test_two_outputs_on_one_file_are_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    msg = _refused("--scenario", "step", "--no-fdi", "--out", "same.nc", "--record",
                   "./sub/../same.nc")
    assert "option '--record'" in msg and "the same file as --out" in msg


def test_an_onset_that_rounds_past_the_last_tick_is_refused():
    # 0.5 s at 20 kHz: ticks 0..9999; 0.49999 s acts from tick 10000, never
    msg = _refused("--scenario", "step", "--no-fdi", "--duration", "0.5", "--fault",
                   "y_a:bias:1e-3@0.49999")
    assert "option '--fault'" in msg and "y_a:bias:1e-3@0.49999" in msg
    assert "tick 10000" in msg and "last possible onset is 0.49995 s" in msg
    dt = 1 / 20_000
    assert onset_tick(0.49995, dt) == 9999
    assert parse_fault("y_a:bias:1e-3@0.49995", duration=0.5, dt=dt).onset == 0.49995


def test_the_api_checks_the_onset_tick_too(params):
    with pytest.raises(InputError, match="last possible onset is 0.49995 s"):
        simulate(params, built_in("step"), duration=0.5,
                 faults=[FaultSpec("y_a", "bias", 1e-3, 0.49999)])


def test_a_run_longer_than_its_scenario_is_refused(params):
    msg = _refused("--scenario", "step", "--duration", "3", "--no-fdi")
    assert "option '--duration'" in msg and "longer than the scenario 'step'" in msg
    assert "data end at 1 s" in msg and "give at most 1 s" in msg
    with pytest.raises(InputError, match="longer than the scenario 'step'"):
        simulate(params, built_in("step"), duration=1.001)
    # the scenario's own length is fine (checked without simulating: the rule alone)
    dt = 1 / params.controller.current_rate
    assert highfidelity.scenario_length_rule(built_in("step"), 20_000, dt) is None
    assert highfidelity.scenario_length_rule(built_in("step"), 20_001, dt) is not None


def _scenario(tmp_path: Path, header: str, step: float = 0.01, rows: int = 5) -> Path:
    n = len(header.split(","))
    lines = [header] + [",".join([repr(k * step)] + ["0.0"] * (n - 1)) for k in range(rows)]
    path = tmp_path / "scenario.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_scenario_with_both_loads_is_refused(tmp_path):
    path = _scenario(tmp_path, "t,beta_cmd,load,a_x,a_z,theta_ddot")
    with pytest.raises(InputError) as info:
        scenario_from_file(path)
    msg = str(info.value)
    assert msg.startswith(f"Invalid scenario file '{path}'")
    assert "both 'load' and the motion columns 'a_x', 'a_z', 'theta_ddot'" in msg
    assert "either load" in msg


def test_a_scenario_with_an_unknown_column_is_refused(tmp_path):
    path = _scenario(tmp_path, "t,beta_cmd,load,Load_typo")
    msg = _refused("--scenario", str(path), "--no-fdi")
    assert str(path) in msg and "unknown column 'Load_typo'" in msg and "no other" in msg


def test_missing_scenario_columns_are_one_sentence(tmp_path):
    path = _scenario(tmp_path, "t,a_x")
    with pytest.raises(InputError) as info:
        scenario_from_file(path)
    msg = str(info.value)
    assert "missing column 'beta_cmd', column 'a_z', column 'theta_ddot': a scenario" in msg
    body = msg.split("': ", 1)[1]  # after the file name
    assert body.count("missing") == 1 and "None" not in body


def test_a_scenario_at_another_rate_is_told_to_resample(tmp_path):
    path = _scenario(tmp_path, "t,beta_cmd,load", step=0.02)
    with pytest.raises(InputError) as info:
        scenario_from_file(path)
    msg = str(info.value)
    assert "column 't'" in msg and "100 Hz" in msg and "50 Hz" in msg
    assert "resample the scenario" in msg and "filter bank" not in msg
    good = scenario_from_file(_scenario(tmp_path, "t,beta_cmd,load"))
    assert good.load is not None and good.duration == pytest.approx(0.05)


@pytest.mark.parametrize("text, rule", [
    ("y_a:stuck:5@0.2", "takes no size (got 5)"),
    ("y_a:noise:-1e-3@0.2", "standard deviation and must be > 0"),
])
def test_fault_sizes_that_were_ignored_or_meaningless(text, rule):
    msg = _refused("--scenario", "step", "--no-fdi", "--fault", text)
    assert "option '--fault'" in msg and text in msg and rule in msg


def test_a_stuck_fault_needs_no_size():
    assert parse_fault("y_a:stuck@0.2") == FaultSpec("y_a", "stuck", 0.0, 0.2)
    assert parse_fault("y_a:stuck:0@0.2") == FaultSpec("y_a", "stuck", 0.0, 0.2)


def test_the_same_fault_twice_is_refused(params):
    msg = _refused("--scenario", "step", "--no-fdi", "--fault", "y_a:bias:1e-3@0.5",
                   "--fault", "y_a:bias:2e-3@0.5", "--fault", "y_a:bias:1e-3@0.5")
    assert "option '--fault'" in msg and "y_a:bias:1e-3@0.5" in msg and "given twice" in msg
    f = FaultSpec("y_a", "bias", 1e-3, 0.5)
    assert duplicate_faults([f, FaultSpec("y_a", "bias", 1e-3, 0.6)]) == []
    with pytest.raises(InputError, match="is given twice"):
        simulate(params, built_in("step"), faults=[f, f], duration=1.0)


@pytest.mark.parametrize("rates, field, rule", [
    ({"position_rate": 4000.0}, "controller.position_rate",
     "controller.speed_rate / controller.position_rate = 2000 / 4000 = 0.5"),
    ({"current_rate": 6000.0, "speed_rate": 2000.0, "position_rate": 1500.0},
     "controller.position_rate", "= 2000 / 1500 = 1.33333"),
])
def test_a_sample_rate_hierarchy_that_does_not_nest_is_refused(tmp_path, rates, field, rule):
    path = _params_file(tmp_path, **rates)
    msg = _refused("--params", str(path), "--scenario", "step", "--no-fdi")
    assert f"Invalid parameter file '{path}'" in msg and f"field '{field}'" in msg
    assert rule in msg and "current_rate >= speed_rate >= position_rate" in msg


def test_tune_cascade_checks_the_hierarchy_of_an_unvalidated_set(params):
    from tvcfdi.acc.cascade import tune_cascade

    odd = params.model_copy(update={"controller": params.controller.model_copy(update={
        "current_rate": 6000.0, "speed_rate": 2000.0, "position_rate": 1500.0})})
    with pytest.raises(InputError, match="field 'controller.position_rate' = 1500.0"):
        tune_cascade(odd)


def test_a_vehicle_motion_load_cannot_act_at_the_motor(params):
    reference = built_in("paper-reference")
    with pytest.raises(InputError) as info:
        simulate(params, reference, duration=0.01, options=SimulationOptions(load_at="motor"))
    msg = str(info.value)
    assert "field 'options.load_at' = 'motor'" in msg and "about the gimbal" in msg
    # no motion (the step) or a direct load column: the motor is a valid entry
    assert load_at_rule(built_in("step"), "motor") is None
    direct = built_in("step")
    direct = type(direct)("direct", direct.beta_cmd, direct.a_x, direct.a_z, direct.theta_ddot,
                          load=np.ones(direct.n_samples))
    assert load_at_rule(direct, "motor") is None
    assert load_at_rule(reference, "nozzle") is None


# --- 3. messages that named the wrong thing -------------------------------------------------

def test_a_current_rate_the_commands_do_not_divide_names_the_parameter_file(tmp_path):
    path = _params_file(tmp_path, current_rate=20050.0, speed_rate=2005.0,
                        position_rate=1002.5)
    msg = _refused("--params", str(path), "--scenario", "step")
    assert f"Invalid parameter file '{path}'" in msg
    assert "field 'controller.current_rate' = 20050.0" in msg
    assert "whole multiple of the GNC command rate 100 Hz" in msg and "paper-reference" not in msg


def test_a_bank_the_simulator_cannot_run_names_its_file(tmp_path, params):
    from tvcfdi.tvc import design_bank, save_bank

    nodec = save_bank(design_bank(params, "case1", back_emf=True), tmp_path / "nodec.json")
    msg = _refused("--scenario", "step", "--filters", str(nodec))
    assert f"Invalid filter file '{nodec}'" in msg and "field 'decision'" in msg
    assert "'filter bank'" not in msg
    from tvcfdi.tvc import range_decision

    slow = design_bank(params, "case1", back_emf=True, rate=3000.0)
    slow = save_bank(slow.with_decision(range_decision(slow, params)), tmp_path / "b3k.json")
    msg = _refused("--scenario", "step", "--filters", str(slow))
    assert f"Invalid filter file '{slow}'" in msg and "field 'sample_time'" in msg
    assert "runs at 3000 Hz" in msg and "current-loop rate 20000 Hz" in msg


def test_a_too_short_duration_names_the_option():
    msg = _refused("--scenario", "step", "--no-fdi", "--duration", "0.00001")
    assert "option '--duration'" in msg and "1e-05" in msg and "shorter than one" in msg
    assert "argument to 'simulate'" not in msg


# --- the one simulation: a seed beyond 32 bits round-trips through the .nc file ----------

def test_a_64_bit_seed_round_trips_through_the_netcdf_file(tmp_path, params):
    import xarray as xr

    out = tmp_path / "x.nc"
    seed = 2**63 - 1
    result = runner.invoke(app, ["simulate", "--scenario", "step", "--no-fdi", "--duration",
                                 "0.01", "--seed", str(seed), "--out", str(out)])
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out) as ds:
        assert int(ds.attrs["seed"]) == seed
        assert ds.sizes["time"] == math.ceil(200 / 20)
    again = simulate(params, built_in("step"), seed=seed, duration=0.01,
                     options=SimulationOptions(decimation=20))
    with xr.open_dataset(out) as ds:
        np.testing.assert_array_equal(ds["meas_i_q"].values, again["meas_i_q"].values)
