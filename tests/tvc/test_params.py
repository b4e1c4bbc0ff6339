"""Parameter files: loading, provenance and every validation rule."""

from __future__ import annotations

import math

import pytest

from tvcfdi.errors import InputError
from tvcfdi.tvc import ParameterSet, budgets, load_params, parse_params, shipped_sets
from tvcfdi.tvc.plausibility import plausibility_problems


def _dump_toml(data: dict) -> str:
    """Minimal TOML writer for the two-level parameter layout (tomllib has no writer)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace('"', '\\"') + '"'
        if isinstance(v, float) and math.isnan(v):
            return "nan"
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return repr(v)

    lines, tables = [], []
    for key, item in data.items():
        if isinstance(item, dict) and any(isinstance(x, dict) and "value" not in x
                                          for x in item.values()):
            for sub, entries in item.items():
                tables.append((f"{key}.{sub}", entries))
        elif isinstance(item, dict) and all(isinstance(x, dict) for x in item.values()):
            tables.append((key, item))
        else:
            lines.append(f"{key} = {value(item)}")
    for name, entries in tables:
        lines.append(f"\n[{name}]")
        lines.extend(f"{k} = {value(v)}" for k, v in entries.items())
    return "\n".join(lines) + "\n"


def _write(tmp_path, data, name="bad.toml"):
    path = tmp_path / name
    path.write_text(_dump_toml(data) if isinstance(data, dict) else data)
    return path


def _error_for(tmp_path, data) -> InputError:
    path = _write(tmp_path, data)
    with pytest.raises(InputError) as info:
        load_params(path)
    message = str(info.value)
    assert str(path) in message, message
    assert "\n" not in message, "the error must be one paragraph"
    return info.value


def test_default_set_is_callisto():
    assert load_params().name == "callisto_class"
    assert set(shipped_sets()) == {"callisto_class", "vega_p80_class"}


@pytest.mark.parametrize("name", ["callisto_class", "vega_p80_class"])
def test_shipped_sets_load_with_a_source_for_every_value(name):
    p = load_params(name)
    assert isinstance(p, ParameterSet)
    for path, value, unit, source in p.entries():
        assert source, f"{name}: {path} has no source"
        assert math.isfinite(value)
        assert unit, f"{name}: {path} has no SI unit in the schema"


@pytest.mark.parametrize("name", ["callisto_class", "vega_p80_class"])
def test_shipped_sets_pass_their_physical_budgets(name):
    failed = [b.name for b in budgets(load_params(name)) if not b.ok]
    assert failed == []


@pytest.mark.parametrize("name", ["callisto_class", "vega_p80_class"])
def test_shipped_sets_pass_the_plausibility_check(name):
    assert plausibility_problems(load_params(name)) == []


def test_round_trip_through_our_writer(tmp_path, raw_params):
    # Guards the test helper itself: the unchanged default written back must load identically.
    assert load_params(_write(tmp_path, raw_params, "same.toml")) == load_params()


def test_parameter_set_is_frozen(params):
    with pytest.raises(Exception):  # noqa: B017 - pydantic raises ValidationError
        params.motor.R_m = 1.0


def test_derived_quantities(params):
    assert params.L_g == pytest.approx(5e-3 / (2 * math.pi))
    # Eq. 15 corrected: J_G = J_e + M_e L_e^2 = 7.75 + 100 * 0.35^2
    assert params.nozzle.J_G == pytest.approx(20.0)
    assert params.J_a == pytest.approx(2.0e-4 + 3.7e-5 + 3.0 * params.L_g**2)


def test_vega_lead_and_gear_ratio():
    p = load_params("vega_p80_class")
    assert p.L_g == pytest.approx(0.01 / (2 * math.pi * 1.3))  # 1.22 mm/rad, as sourced


def test_hash_tracks_values_not_sources(raw_params):
    base = parse_params(raw_params)
    raw_params["motor"]["R_m"]["source"] = "another source"
    assert parse_params(raw_params).content_hash() == base.content_hash()
    raw_params["motor"]["R_m"]["value"] = 0.51
    assert parse_params(raw_params).content_hash() != base.content_hash()


# --- every validation rule -------------------------------------------------------------------

def test_missing_field(tmp_path, raw_params):
    del raw_params["motor"]["R_m"]
    err = _error_for(tmp_path, raw_params)
    assert "motor.R_m" in str(err) and "required" in str(err)


def test_missing_group(tmp_path, raw_params):
    del raw_params["nonlinear"]
    assert "'nonlinear'" in str(_error_for(tmp_path, raw_params))


def test_unknown_field_is_a_typo_not_ignored(tmp_path, raw_params):
    raw_params["motor"]["R_mm"] = {"value": 0.5, "source": "x"}
    err = _error_for(tmp_path, raw_params)
    assert "motor.R_mm" in str(err) and "unknown field" in str(err)


def test_unknown_top_level_table(tmp_path, raw_params):
    raw_params["motors"] = {"R_m": {"value": 0.5, "source": "x"}}
    assert "'motors'" in str(_error_for(tmp_path, raw_params))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_non_finite(tmp_path, raw_params, bad):
    raw_params["compliance"]["k_s"]["value"] = bad
    err = _error_for(tmp_path, raw_params)
    assert "compliance.k_s" in str(err) and "finite" in str(err)


@pytest.mark.parametrize("field", [("motor", "R_m"), ("motor", "L_m"), ("nozzle", "L_a"),
                                   ("compliance", "k_s"), ("limits", "stroke")])
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_non_positive(tmp_path, raw_params, field, bad):
    group, name = field
    raw_params[group][name]["value"] = bad
    err = _error_for(tmp_path, raw_params)
    assert f"{group}.{name}" in str(err) and f"= {bad!r}" in str(err)
    assert "greater than 0" in str(err)


def test_negative_where_zero_is_allowed(tmp_path, raw_params):
    raw_params["nonlinear"]["backlash"]["value"] = -1e-5
    assert "greater than or equal to 0" in str(_error_for(tmp_path, raw_params))


@pytest.mark.parametrize("bad", [0.0, -0.2, 1.0001, 1.5])
def test_efficiency_outside_unit_interval(tmp_path, raw_params, bad):
    raw_params["transmission"]["eta_back"]["value"] = bad
    err = _error_for(tmp_path, raw_params)
    assert "transmission.eta_back" in str(err)


def test_efficiency_of_one_is_allowed(raw_params):
    raw_params["transmission"]["eta_direct"]["value"] = 1.0
    assert parse_params(raw_params).transmission.eta_direct == 1.0


@pytest.mark.parametrize("bad", ["0.5", True, [0.5]])
def test_wrong_type(tmp_path, raw_params, bad):
    raw_params["motor"]["R_m"]["value"] = bad
    err = _error_for(tmp_path, raw_params)
    assert "motor.R_m" in str(err) and "must be a number" in str(err)


def test_integer_field_rejects_float(tmp_path, raw_params):
    raw_params["motor"]["pole_pairs"]["value"] = 4.5
    assert "must be an integer" in str(_error_for(tmp_path, raw_params))


def test_malformed_toml(tmp_path):
    err = _error_for(tmp_path, 'name = "x"\n[motor\nR_m = 1\n')
    assert "malformed TOML" in str(err) and "line" in str(err)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_params(tmp_path / "nope.toml")


def test_value_without_source(tmp_path, raw_params):
    del raw_params["motor"]["R_m"]["source"]
    err = _error_for(tmp_path, raw_params)
    assert "motor.R_m.source" in str(err)


def test_bare_number_without_provenance(tmp_path, raw_params):
    raw_params["motor"]["R_m"] = 0.5
    err = _error_for(tmp_path, raw_params)
    assert "where it comes from" in str(err)


def test_non_si_unit_rejected(tmp_path, raw_params):
    raw_params["limits"]["stroke"] = {"value": 35.0, "unit": "mm", "source": "x"}
    err = _error_for(tmp_path, raw_params)
    assert "limits.stroke.unit" in str(err) and "'m'" in str(err)


def test_unknown_key_in_a_quantity(tmp_path, raw_params):
    raw_params["motor"]["R_m"]["tolerance"] = 0.1
    assert "tolerance" in str(_error_for(tmp_path, raw_params))


def test_lead_and_ratio_are_exclusive(tmp_path, raw_params):
    raw_params["transmission"]["L_g"] = {"value": 8e-4, "source": "x"}
    assert "exactly one of 'lead'" in str(_error_for(tmp_path, raw_params))


def test_torque_constant_must_match_flux(tmp_path, raw_params):
    raw_params["motor"]["flux"]["value"] = 0.2
    assert "Eq. 7" in str(_error_for(tmp_path, raw_params))


def test_controller_rates_respect_nyquist(tmp_path, raw_params):
    raw_params["controller"]["position_rate"]["value"] = 10.0
    assert "Nyquist" in str(_error_for(tmp_path, raw_params))


def test_loop_rates_must_divide_the_current_loop_rate(tmp_path, raw_params):
    raw_params["controller"]["speed_rate"]["value"] = 3000.0  # 20 kHz / 3 kHz = 6.67
    text = str(_error_for(tmp_path, raw_params))
    assert "field 'controller.speed_rate' = 3000.0" in text and "whole number" in text


def test_all_problems_reported_together(tmp_path, raw_params):
    raw_params["motor"]["R_m"]["value"] = -1.0
    raw_params["nozzle"]["k_e"]["value"] = float("nan")
    err = _error_for(tmp_path, raw_params)
    assert len(err.problems) == 2
    assert "motor.R_m" in str(err) and "nozzle.k_e" in str(err)


def test_gear_ratio_needs_lead(tmp_path, raw_params):
    del raw_params["transmission"]["lead"]
    raw_params["transmission"]["L_g"] = {"value": 8e-4, "source": "x"}
    raw_params["transmission"]["gear_ratio"] = {"value": 1.3, "source": "x"}
    assert "'gear_ratio' needs 'lead'" in str(_error_for(tmp_path, raw_params))


def test_controller_bandwidths_must_nest(tmp_path, raw_params):
    raw_params["controller"]["speed_bandwidth"]["value"] = 900.0
    raw_params["controller"]["current_bandwidth"]["value"] = 800.0
    assert "must nest" in str(_error_for(tmp_path, raw_params))


def test_sources_key_is_reserved(tmp_path, raw_params):
    raw_params["sources"] = {"motor.R_m": "x"}
    assert "'sources' is reserved" in str(_error_for(tmp_path, raw_params))


def test_load_friction_coefficient_below_one(tmp_path, raw_params):
    raw_params["nonlinear"]["load_friction_coefficient"]["value"] = 1.0
    err = _error_for(tmp_path, raw_params)
    assert "nonlinear.load_friction_coefficient" in str(err) and "less than 1" in str(err)


# --- plausibility and conditioning (tvcfdi.tvc.plausibility; each rule in test_plausibility) ---

@pytest.mark.parametrize("group, name, value, rule", [
    ("motor", "L_m", 1e-15, "electrical time constant"),  # Table 1 all "strong", orders 0
    ("motor", "L_m", 1e-9, "electrical time constant"),  # "inconsistent Kronecker structure"
    ("compliance", "k_s", 1e30, "stiffness ratio"),  # a wrong table, or "Singular matrix"
])
def test_implausible_values_of_issue_12_refused_on_load(tmp_path, raw_params, group, name,
                                                          value, rule):
    raw_params[group][name]["value"] = value
    err = _error_for(tmp_path, raw_params)
    assert len(err.problems) == 1
    assert err.problems[0].field == f"{group}.{name}" and rule in err.problems[0].rule
    assert f"field '{group}.{name}' = {value!r}" in str(err)


def test_field_rules_come_before_the_plausibility_check(tmp_path, raw_params):
    # a set that breaks a field rule is not judged as a whole (its values may be meaningless)
    raw_params["motor"]["L_m"]["value"] = 1e-15
    raw_params["motor"]["R_m"]["value"] = -1.0
    err = _error_for(tmp_path, raw_params)
    assert [p.field for p in err.problems] == ["motor.R_m"]


def test_content_hash_covers_values_and_units_only(raw_params):
    from tvcfdi.tvc.params import parse_params

    base = parse_params(raw_params)
    renamed = dict(raw_params, name="my_axis", description="another text")
    renamed["motor"] = dict(raw_params["motor"])
    renamed["motor"]["R_m"] = dict(raw_params["motor"]["R_m"], source="bench test 2026")
    assert parse_params(renamed).content_hash() == base.content_hash()
    changed = dict(raw_params)
    changed["motor"] = dict(raw_params["motor"])
    changed["motor"]["R_m"] = dict(raw_params["motor"]["R_m"], value=0.5000001)
    assert parse_params(changed).content_hash() != base.content_hash()
    # one printed form, 12 hex digits, and the legacy scheme of tvcfdi 0.1 (which also hashed
    # the name) for the filter files that version wrote
    assert base.hash_label() == base.content_hash()[:12]
    assert parse_params(renamed).content_hash(1) != base.content_hash(1)
    with pytest.raises(ValueError, match="unknown hash scheme 3"):
        base.content_hash(3)
