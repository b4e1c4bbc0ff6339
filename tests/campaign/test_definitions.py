"""Campaign definitions: the TOML schema, its one-paragraph errors, the built-ins."""

import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from tvcfdi.campaign.definitions import (
    PERTURBABLE,
    built_in_names,
    built_in_text,
    load_definition,
    parse_definition,
)
from tvcfdi.campaign.runner import draw_faults, draw_parameters
from tvcfdi.cli import app
from tvcfdi.errors import InputError
from tvcfdi.tvc import load_params

BASE = {"name": "t", "scenario": "step", "duration": 0.5, "runs": 3}


def test_the_built_ins_load_and_round_trip_through_toml():
    paper = {"fault-free", "bias-omega_m", "bias-y_a", "bias-i_q"}
    assert set(built_in_names()) == paper | {"closed-loop-consequence"}
    for name in built_in_names():
        d = load_definition(name)
        if name in paper:
            assert d.runs == 100 and d.duration == 20.0 and d.scenario == "paper-reference"
        assert parse_definition(tomllib.loads(d.to_toml())) == d
        assert parse_definition(tomllib.loads(built_in_text(name))) == d
    assert [f.sensor for f in load_definition("bias-i_q").faults] == ["i_q"]
    assert load_definition("fault-free").faults == []
    consequence = load_definition("closed-loop-consequence")
    assert consequence.perturbation.default.distribution == "none"
    assert consequence.faults[0].onset == [consequence.duration / 2] * 2


@pytest.mark.parametrize("change, field, rule", [
    ({"runs": 0}, "runs", "greater than or equal to 1"),
    ({"bogus": 1}, "bogus", "unknown field"),
    ({"faults": [{"sensor": "y_a", "size": [2.0, 1.0], "onset": 0.1}]}, "faults[0].size",
     "min must not exceed max"),
    ({"faults": [{"sensor": "y_a", "size": 1e-3, "onset": 0.6}]}, "faults[0].onset",
     "is not inside the run (duration 0.5 s)"),
    ({"faults": [{"sensor": "nose", "size": 1e-3, "onset": 0.1}]}, "faults[0].sensor",
     "unknown sensor"),
    ({"faults": [{"sensor": "y_a", "kind": "wobble", "size": 1e-3, "onset": 0.1}]},
     "faults[0].kind", "unknown fault kind"),
    ({"faults": [{"sensor": "y_a", "size": [-1e-3, 1e-3], "onset": 0.1}]}, "faults[0].size",
     "must not contain 0"),
    ({"perturbation": {"default": {"low": 0.3, "high": 0.2}}}, "perturbation.default.low",
     "must not exceed high"),
    ({"perturbation": {"parameters": {"motor.R_x": {"distribution": "none"}}}},
     "perturbation.parameters.motor.R_x", "not a perturbable plant parameter"),
    ({"runs": "3"}, "runs", "must be an integer"),
    ({"scenario": "nope"}, "scenario", "unknown scenario"),
    ({"faults": [{"sensor": "y_a", "size": "big", "onset": 0.1}]}, "faults[0].size",
     "must be a finite number or a range [min, max]"),
    ({"faults": [{"sensor": "y_a", "size": 1e-3, "onset": [0.1, 0.2, 0.3]}]},
     "faults[0].onset", "must be a finite number or a range [min, max]"),
    ({"faults": [{"sensor": "y_a", "size": 1e-3, "onset": -0.1}]}, "faults[0].onset",
     "must be >= 0 s"),
    ({"bank": {"case": "case9"}}, "bank.case", "choose case1"),
    ({"thresholds": {"policy": "data"}}, "thresholds.store", "needs a fault-free"),
    # the simulator's own rules, checked when the definition is read, not at the first chunk
    ({"seed": 2**63}, "seed", "from 0 to 2**63 - 1"),
    ({"faults": [{"sensor": "y_a", "kind": "stuck", "size": 5.0, "onset": 0.1}]},
     "faults[0].size", "takes no size"),
    ({"faults": [{"sensor": "y_a", "kind": "noise", "size": [-2e-3, -1e-3], "onset": 0.1}]},
     "faults[0].size", "must be > 0"),
    ({"faults": [{"sensor": "y_a", "kind": "dropout", "size": [0.5, 1.5], "onset": 0.1}]},
     "faults[0].size", "in (0, 1]"),
    ({"duration": 2.0}, "duration", "longer than the scenario 'step'"),
    ({"faults": [{"sensor": "y_a", "onset": 0.1}]}, "faults[0].size", "is required"),
])
def test_a_bad_definition_is_one_paragraph_naming_field_and_rule(change, field, rule):
    with pytest.raises(InputError) as info:
        parse_definition({**BASE, **change}, "c.toml")
    text = str(info.value)
    assert text.startswith("Invalid campaign file 'c.toml': ")
    assert f"field '{field}'" in text and rule in text, text
    assert "\n" not in text


def test_default_perturbation_puts_every_parameter_10_to_20_percent_off():
    d = parse_definition(BASE)
    p = load_params()
    factors = np.array([draw_parameters(d, p, i)[1] for i in range(40)])
    errors = np.abs(factors - 1.0)
    nonzero = [k for k, name in enumerate(PERTURBABLE)
               if name.partition(".")[2] != "ratio" and not name.startswith("transmission.eta")
               and getattr(getattr(p, name.partition(".")[0]), name.partition(".")[2]) != 0]
    assert nonzero
    e = errors[:, nonzero]
    assert e.min() >= 0.10 - 1e-12 and e.max() <= 0.20 + 1e-12
    # both signs occur, and runs differ
    assert (factors[:, nonzero] > 1).any() and (factors[:, nonzero] < 1).any()
    assert not np.array_equal(factors[0], factors[1])
    # the perturbed set carries the drawn values
    s, f = draw_parameters(d, p, 7)
    k = PERTURBABLE.index("motor.R_m")
    assert s.motor.R_m == pytest.approx(p.motor.R_m * f[k], rel=1e-15)
    assert s.L_g == pytest.approx(p.L_g * f[PERTURBABLE.index("transmission.ratio")])
    assert s.transmission.eta_direct <= 1.0 and s.transmission.eta_back <= 1.0


def test_draws_depend_only_on_seed_and_run_and_overrides_are_per_parameter():
    p = load_params()
    d = parse_definition({**BASE, "faults": [{"sensor": "y_a", "size": [1e-3, 2e-3],
                                              "onset": [0.1, 0.4]}]})
    one = draw_parameters(d, p, 5)[1]
    assert np.array_equal(one, draw_parameters(d, p, 5)[1])
    assert draw_faults(d, 5) == draw_faults(d, 5) != draw_faults(d, 6)
    f = draw_faults(d, 5)[0]
    assert 1e-3 <= f.size <= 2e-3 and 0.1 <= f.onset <= 0.4
    fixed = parse_definition({**BASE, "perturbation": {"parameters": {
        "motor.R_m": {"distribution": "none"},
        "motor.L_m": {"distribution": "uniform", "low": -0.01, "high": 0.01}}}})
    two = draw_parameters(fixed, p, 5)[1]
    k_r, k_l = PERTURBABLE.index("motor.R_m"), PERTURBABLE.index("motor.L_m")
    assert two[k_r] == 1.0 and abs(two[k_l] - 1.0) <= 0.01
    others = [k for k in range(len(PERTURBABLE)) if k not in (k_r, k_l)]
    assert np.array_equal(one[others], two[others])  # the other streams are untouched
    other_seed = parse_definition({**BASE, "seed": 1})
    assert not np.array_equal(one, draw_parameters(other_seed, p, 5)[1])


def test_cli_list_show_and_a_bad_file(tmp_path):
    runner = CliRunner()
    listed = runner.invoke(app, ["campaign", "list"])
    assert listed.exit_code == 0 and "bias-y_a" in listed.output
    shown = runner.invoke(app, ["campaign", "show", "bias-y_a"])
    assert shown.exit_code == 0
    assert parse_definition(tomllib.loads(shown.output)) == load_definition("bias-y_a")
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nduration = 1.0\nruns = -1\n')
    result = runner.invoke(app, ["campaign", "show", str(bad)])
    assert result.exit_code == 2
    assert "field 'runs' = -1" in result.output
    missing = runner.invoke(app, ["campaign", "run", "nope", "--store", str(tmp_path / "s")])
    assert missing.exit_code == 2 and "neither a built-in campaign" in missing.output


def test_a_stuck_fault_needs_no_size_and_odd_durations_run():
    # a stuck-at fault holds its onset value: no size; a duration that is not a whole number
    # of the scenario's 10 ms command periods still fits in the scenario's data
    from tvcfdi.campaign.runner import prepare

    d = parse_definition({**BASE, "duration": 0.405,
                          "faults": [{"sensor": "y_a", "kind": "stuck", "onset": 0.1}]})
    assert d.faults[0].size_range == (0.0, 0.0)
    prep = prepare(d)
    assert prep.scenario.duration >= 0.405


def test_an_onset_past_the_last_tick_is_refused_before_any_run():
    # 0.39999 s lies inside a 0.4 s run but after its last tick (0.39995 s at 20 kHz): the
    # definition cannot know the rate, prepare (before the first chunk) does
    from tvcfdi.campaign.runner import prepare

    d = parse_definition({**BASE, "duration": 0.4,
                          "faults": [{"sensor": "y_a", "size": 1e-3, "onset": [0.3, 0.39999]}]})
    with pytest.raises(InputError) as info:
        prepare(d)
    text = str(info.value)
    assert "field 'faults[0].onset'" in text and "last possible onset is 0.39995 s" in text
