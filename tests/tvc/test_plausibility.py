"""The plausibility and conditioning check of a parameter set (tvcfdi.tvc.plausibility).

Three kinds of test:

* the bad inputs of issue 12 (``L_m = 1e-15``, ``L_m = 1e-9``, ``k_s = 1e30``) are refused by
  every command that loads a set: exit code 2, one paragraph, the field named;
* each rule refuses just outside its bound and accepts just inside it, and the shipped sets pass
  every rule with margin;
* the property: a random parameter set, over wide log-uniform ranges and with extreme values,
  is either refused with a named field, or its computed Table 1 equals an independent oracle.

The oracle uses neither ``tvcfdi.fdi`` nor ``tvcfdi.lti``. Its per-fault flags follow
tests/tvc/test_table1.py: normal ranks from SLICOT's AB08ND (Eq. 24), and the DC limit of the
pointwise left nullspace of G_d(eps) for strong detection. Here the limit is taken on the
system's own frequency scale (eps times its slowest mode), so that it works for any parameter
set. The least order of each isolating residual is the smallest degree of a polynomial row
``n(s)`` with ``n(s) [G_u G_dec; I 0] = 0``. It is found as the null space of the coefficient
equations at sample points. The isolating nullspaces of these cases are one-dimensional, so that
degree is the least order whenever the fault is strongly isolable. AB08ND's left Kronecker
indices are not used for the orders: with its default tolerance AB08ND gives 4 for case 3,
f_omega_m, where a degree-3 annihilator exists (a singular-value gap of 1e-22 against 1e-8).

One disagreement is known and not the check's to prevent: the FDI library's default rank
tolerance misjudges a structural term on about 1 % of plausible sets (:data:`KNOWN_DEFECT`). A
draw that hits it makes the property test an expected failure (xfail, with the set), never a
pass; any other disagreement fails the test.
"""

from __future__ import annotations

import math
import re
import tomllib
from importlib import resources

import numpy as np
import pytest
import scipy.linalg
import slycot
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from tvcfdi.cli import app
from tvcfdi.errors import InputError
from tvcfdi.tvc import CASES, load_params, parse_params, shipped_sets, synthesis_model
from tvcfdi.tvc import plausibility as pl
from tvcfdi.tvc.model import state_matrices
from tvcfdi.tvc.params import ParameterSet
from tvcfdi.tvc.table1 import analyze

runner = CliRunner()


def _raw(name: str = "callisto_class") -> dict:
    text = (resources.files("tvcfdi.tvc") / "data" / f"{name}.toml").read_text()
    return tomllib.loads(text)


def _edited(raw: dict, **values: float) -> dict:
    """``raw`` with ``group__field=value`` replaced (a fresh copy of the mapping)."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    for key, value in values.items():
        group, name = key.split("__")
        out[group] = {**out[group], name: {**out[group][name], "value": value}}
    return out


def _refusal(raw: dict) -> InputError:
    with pytest.raises(InputError) as info:
        parse_params(raw, "edited.toml")
    message = str(info.value)
    assert "\n" not in message and message.startswith("Invalid parameter file 'edited.toml'")
    return info.value


def _fields(err: InputError) -> list[str]:
    return [p.field for p in err.problems]


SCHEMA_FIELDS = {path for path, *_ in load_params().entries()}


# --- the bad inputs of issue 12, through the command line ------------------------------------

ISSUE_12 = [
    ("L_m        = { value = 1.0e-3,", "L_m        = { value = 1e-15,", "motor.L_m",
     "electrical time constant"),
    ("L_m        = { value = 1.0e-3,", "L_m        = { value = 1e-9,", "motor.L_m",
     "electrical time constant"),
    ("k_s = { value = 3.0e7,", "k_s = { value = 1e30,", "compliance.k_s", "stiffness ratio"),
]
COMMANDS = [("params", "validate"), ("model", "--params"), ("analyze", "--params"),
            ("synthesize", "--params")]


@pytest.mark.parametrize("old, new, field, reason", ISSUE_12)
@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_issue_12_inputs_exit_2_naming_the_field(tmp_path, old, new, field, reason, command):
    text = (resources.files("tvcfdi.tvc") / "data" / "callisto_class.toml").read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    args = [*command, str(path)]
    if command[0] == "synthesize":
        args += ["--out", str(tmp_path / "f.json")]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)  # a clean exit, not an escaped exception
    error_text = result.output[result.output.index("error:"):].strip()
    assert "\n" not in error_text, "one paragraph"
    assert str(path) in error_text and f"field '{field}'" in error_text and reason in error_text
    assert not (tmp_path / "f.json").exists()


@pytest.mark.parametrize("old, new, field, reason", ISSUE_12)
def test_issue_12_inputs_refused_by_parse_params(old, new, field, reason):
    value = float(re.search(r"value = ([^,]+),", new).group(1))
    key = {"motor.L_m": "motor__L_m", "compliance.k_s": "compliance__k_s"}[field]
    err = _refusal(_edited(_raw(), **{key: value}))
    assert _fields(err)[0] == field and reason in err.problems[0].rule


# --- the shipped sets --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["callisto_class", "vega_p80_class"])
def test_shipped_sets_pass_every_rule_with_margin(name):
    p = load_params(name)
    assert pl.plausibility_problems(p) == []
    tau = p.motor.L_m / p.motor.R_m
    kappa, zeta = pl.stiffness_ratio(p), pl.compliance_damping(p)
    margins = {
        "tau_e low": tau * p.controller.current_rate / pl.TAU_E_MIN_SAMPLES,
        "tau_e high": pl.TAU_E_MAX / tau,
        "kappa low": kappa / pl.STIFFNESS_RATIO_RANGE[0],
        "kappa high": pl.STIFFNESS_RATIO_RANGE[1] / kappa,
        "damper low": p.compliance.c_s * pl.frequency_scale(p) / p.compliance.k_s
        / pl.COMPLIANCE_DAMPING_MIN,
        "zeta high": pl.COMPLIANCE_DAMPING_MAX / zeta,
        "spread": pl.MODE_SPREAD_MAX / pl.mode_spread(p),
    }
    # the tightest is callisto's stiffness ratio, 1875 against 1e4 (5.3x)
    assert min(margins.values()) > 5.0, margins


def test_docstring_examples_run():
    import doctest

    result = doctest.testmod(pl)
    assert result.attempted > 0 and result.failed == 0


def test_the_check_runs_on_every_load():
    assert all(isinstance(load_params(name), ParameterSet) for name in shipped_sets())
    with pytest.raises(InputError, match="electrical time constant"):
        parse_params(_edited(_raw(), motor__L_m=1e-15))


# --- the model the rules are judged on ---------------------------------------------------------

def _variants():
    p = load_params()
    yield p
    yield load_params("vega_p80_class")
    for group, update in [("compliance", {"c_s": 0.0}), ("nozzle", {"b_e": 0.0}),
                          ("motor", {"b_a": 0.0}), ("nozzle", {"J_e": 0.0}),
                          ("transmission", {"eta_direct": 0.4})]:
        yield p.model_copy(update={group: getattr(p, group).model_copy(update=update)})


@pytest.mark.parametrize("p", list(_variants()))
def test_mechanical_block_and_modes_are_those_of_state_matrices(p):
    A = state_matrices(p)[0]
    # equal up to rounding (the model multiplies by 1/J_G, the check divides by J_G)
    np.testing.assert_allclose(pl.mechanical_matrix(p), A[:4, :4], rtol=1e-15, atol=0)
    np.testing.assert_array_equal(A[:4, 4:], np.array([[0.0], [0.0], [0.0], [p.motor.k_t / p.J_a]]))
    np.testing.assert_array_equal(A[4, :4], np.zeros(4))  # block triangular: its modes are those
    np.testing.assert_allclose(np.sort_complex(pl.modes(p)), np.sort_complex(np.linalg.eigvals(A)),
                               rtol=1e-9)


def test_structural_mode_is_that_of_the_model():
    from tvcfdi.tvc import structural_mode

    for p in _variants():
        assert pl.structural_mode_frequency(p) == pytest.approx(
            structural_mode(p)["structural"], rel=1e-12)


# --- each rule: refused just outside, accepted just inside --------------------------------------

def test_electrical_time_constant_lower_bound():
    # R_m = 0.5 ohm, 20 kHz: the bound is L_m = 0.5 * 0.5 / 20000 = 1.25e-5 H
    assert parse_params(_edited(_raw(), motor__L_m=1.26e-5))
    err = _refusal(_edited(_raw(), motor__L_m=1.24e-5))
    assert _fields(err) == ["motor.L_m"]
    assert "motor.R_m = 0.5" in str(err) and "controller.current_rate = 20000" in str(err)


def test_electrical_time_constant_lower_bound_follows_the_current_rate():
    # the same motor, on a current loop sampled at half the rate (the nested loops with it)
    raw = _edited(_raw(), motor__L_m=1.26e-5)
    slower = {f"controller__{name}": _raw()["controller"][name]["value"] / 2
              for name in ("current_rate", "speed_rate", "position_rate", "current_bandwidth",
                           "speed_bandwidth", "position_bandwidth")}
    err = _refusal(_edited(raw, **slower))
    assert _fields(err) == ["motor.L_m"] and "controller.current_rate = 10000" in str(err)


def test_electrical_time_constant_upper_bound():
    assert parse_params(_edited(_raw(), motor__L_m=0.49))  # tau_e = 0.98 s
    err = _refusal(_edited(_raw(), motor__L_m=0.51))
    assert _fields(err) == ["motor.L_m"] and "exceeds 1 s" in str(err)


def test_stiffness_ratio_upper_bound():
    # kappa = k_s * 0.25^2 / 1000: 1e4 at k_s = 1.6e8
    assert parse_params(_edited(_raw(), compliance__k_s=1.59e8))
    err = _refusal(_edited(_raw(), compliance__k_s=1.61e8))
    assert _fields(err) == ["compliance.k_s"]
    assert "stiffness ratio" in str(err) and "nozzle.k_e = 1000" in str(err)


def test_stiffness_ratio_lower_bound():
    # kappa = 10 at k_s = 1.6e5; c_s scaled down with it keeps the damping ratio plausible
    assert parse_params(_edited(_raw(), compliance__k_s=1.61e5, compliance__c_s=300.0))
    err = _refusal(_edited(_raw(), compliance__k_s=1.59e5, compliance__c_s=300.0))
    assert _fields(err) == ["compliance.k_s"] and "of the stroke" in str(err)


def test_soft_gimbal_spring_is_the_same_rule():
    err = _refusal(_edited(_raw(), nozzle__k_e=10.0))  # kappa = 1.9e5
    assert _fields(err) == ["compliance.k_s"] and "nozzle.k_e = 10 " in str(err)


def test_free_gimbal_refused():
    err = _refusal(_edited(_raw(), nozzle__k_e=0.0))
    assert _fields(err) == ["nozzle.k_e"]
    assert "s = 0" in str(err) and "k_s L_a^2 / 10000 = 188 " in str(err)  # callisto


def _with_c_s(c_s: float) -> ParameterSet:
    p = load_params()
    return p.model_copy(update={"compliance": p.compliance.model_copy(update={"c_s": c_s})})


def test_compliance_damping_lower_bound():
    # c_s w_c / k_s = 1e-4: about 40.6 N s/m for callisto (w_c hardly moves with c_s)
    k_s = load_params().compliance.k_s
    bound = 40.0
    for _ in range(3):
        bound = pl.COMPLIANCE_DAMPING_MIN * k_s / pl.frequency_scale(_with_c_s(bound))
    assert 40.0 < bound < 41.0
    assert pl.compliance_damping(_with_c_s(bound)) == pytest.approx(2.9e-4, rel=0.02)  # as doc
    assert parse_params(_edited(_raw(), compliance__c_s=1.01 * bound))
    err = _refusal(_edited(_raw(), compliance__c_s=0.99 * bound))
    assert _fields(err) == ["compliance.c_s"] and "c_s = 0" in str(err)


def test_compliance_damping_upper_bound():
    bound = 4000.0
    for _ in range(3):  # zeta_s = c_s w_s / (2 k_s) = 1; w_s does not depend on c_s
        bound = bound / pl.compliance_damping(_with_c_s(bound))
    assert parse_params(_edited(_raw(), compliance__c_s=0.99 * bound))
    err = _refusal(_edited(_raw(), compliance__c_s=1.01 * bound))
    assert _fields(err) == ["compliance.c_s"] and "overdamped" in str(err)


def test_undamped_compliance_is_exact_and_allowed():
    assert parse_params(_edited(_raw(), compliance__c_s=0.0)).compliance.c_s == 0.0


def test_massless_nozzle_refused():
    err = _refusal(_edited(_raw(), nozzle__J_e=0.0, nozzle__L_e=0.0))
    assert _fields(err) == ["nozzle.J_e"] and "J_G" in str(err)


def test_mode_spread_names_the_field_that_pushed_the_mode_out():
    # a gimbal damper of 1e5 N m s/rad (callisto has 30) makes a slow real mode, about k_e / b_e
    p = load_params()
    damped = p.model_copy(update={"nozzle": p.nozzle.model_copy(update={"b_e": 1e5})})
    assert pl.mode_spread(damped) > pl.MODE_SPREAD_MAX
    err = _refusal(_edited(_raw(), nozzle__b_e=1e5))
    assert _fields(err) == ["nozzle.b_e"] and "the slowest mode" in str(err)


def test_mode_spread_bound_is_where_it_is_stated():
    # b_e such that the spread crosses 1e4 between two nearby values
    p = load_params()

    def spread(b_e):
        return pl.mode_spread(p.model_copy(update={"nozzle": p.nozzle.model_copy(
            update={"b_e": b_e})}))

    lo, hi = 30.0, 1e6
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if spread(mid) <= pl.MODE_SPREAD_MAX else (lo, mid)
    assert parse_params(_edited(_raw(), nozzle__b_e=lo * 0.999))
    assert _fields(_refusal(_edited(_raw(), nozzle__b_e=hi * 1.001))) == ["nozzle.b_e"]


@pytest.mark.parametrize("key, value", [
    ("transmission__lead", 1e300), ("nozzle__L_a", 1e200), ("nozzle__L_e", 1e200),
    ("motor__L_m", 1e-300), ("compliance__k_s", 1e-300), ("motor__J_r", 1e300),
    ("nozzle__k_e", 1e300), ("motor__R_m", 1e-300),
])
def test_extreme_values_refused_with_a_field_not_an_exception(key, value):
    err = _refusal(_edited(_raw(), **{key: value}))
    assert err.problems and all(f in SCHEMA_FIELDS for f in _fields(err))


# --- the property: refused with a named field, or the right Table 1 ----------------------------

def _normal_rank(A, B, C, D) -> int:
    if B.shape[1] == 0:
        return 0
    return int(slycot.ab08nd(A.shape[0], B.shape[1], C.shape[0], A, B, C, D, equil="S")[1])


def _G(A, B, C, D, s):
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


EPS = (1e-7, 1e-8)  # as tests/tvc/test_table1.py, here times the slowest mode


def _scaled(p: ParameterSet, case: str):
    """The synthesis model, state-balanced, each output row and each of u, d scaled to unit size
    (the transfer function's structure is unchanged; the tolerances become relative)."""
    sys = synthesis_model(p, case=case)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (sys.A, sys.B, sys.C, sys.D))
    _, (sc, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    A, B, C = A / sc[:, None] * sc[None, :], B / sc[:, None], C * sc[None, :]
    rows = np.abs(C).max(axis=1)
    C, D = C / rows[:, None], D.copy()
    D[:, :2] /= rows[:, None]
    cols = np.abs(np.vstack([B[:, :2], D[:, :2]])).max(axis=0)
    B = B.copy()
    B[:, :2] /= cols
    D[:, :2] /= cols
    return A, B, C, D


def _least_degree(A, B, C, D, dec, max_degree=6):
    """Smallest degree of a polynomial row n(s) with n(s) [G_dec(s); I 0] = 0 (``dec[0]`` is the
    control input), from the null space of its coefficient equations at sample points."""
    sizes = np.abs(np.linalg.eigvals(A))
    sizes = sizes[sizes > 1e-9 * sizes.max()]  # a mode at s = 0 sets no frequency scale
    lo, hi = sizes.min(), sizes.max()
    scale = math.sqrt(lo * hi)
    points = np.geomspace(lo / 10, hi * 10, 24) * np.exp(1j * np.linspace(0.3, 1.3, 24))
    ratios = []
    for degree in range(max_degree + 1):
        blocks = []
        for s in points:
            Ga = np.vstack([_G(A, B[:, dec], C, D[:, dec], s),
                            np.hstack([np.ones((1, 1)), np.zeros((1, len(dec) - 1))])])
            Ga = Ga / np.linalg.norm(Ga)
            z = s / scale
            blocks.append(np.hstack([z**k * Ga.T / max(1.0, abs(z)) ** degree
                                     for k in range(degree + 1)]))
        M = np.vstack(blocks)
        M = np.vstack([M.real, M.imag])
        M = M / np.maximum(np.linalg.norm(M, axis=0), 1e-300)
        sv = np.linalg.svd(M, compute_uv=False)
        ratios.append(sv[-1] / sv[0])
        if ratios[-1] < 1e-11:  # rounding level: an exact annihilator of this degree
            # with a clear gap to the degree below, or the oracle cannot decide (and says so)
            assert degree == 0 or ratios[-1] < 1e-4 * ratios[-2], f"no clear degree: {ratios}"
            return degree
    raise AssertionError(f"no annihilator up to degree {max_degree}: {ratios}")


def _oracle(p: ParameterSet, case: str):
    """Per-fault flags and least orders of ``case`` without tvcfdi.fdi (see the module doc)."""
    A, B, C, D = _scaled(p, case)
    sizes = np.abs(np.linalg.eigvals(A))
    slowest = sizes[sizes > 1e-9 * sizes.max()].min()  # the DC limit is taken below every mode
    faults = CASES[case].faults
    cols = {name: 2 + j for j, name in enumerate(faults)}

    def weak_and_strong(dec, j):
        rank = _normal_rank(A, B[:, dec], C, D[:, dec])
        weak = _normal_rank(A, B[:, [*dec, j]], C, D[:, [*dec, j]]) > rank
        if not weak:
            return False, False
        gains = []
        for eps in EPS:
            s = eps * slowest
            U = np.linalg.svd(_G(A, B[:, dec], C, D[:, dec], s))[0]
            g = _G(A, B[:, [j]], C, D[:, [j]], s)
            gains.append(np.linalg.norm(U[:, rank:].conj().T @ g) / np.linalg.norm(g))
        return True, bool(gains[1] > 0.5 * gains[0] and gains[1] > 1e-13)

    flags, orders = {}, {}
    for name in faults:
        others = [cols[f] for f in faults if f != name]
        detectable, strongly_detectable = weak_and_strong([1], cols[name])
        isolable, strongly_isolable = weak_and_strong([1, *others], cols[name])
        flags[name] = {"detectable": detectable, "strongly_detectable": strongly_detectable,
                       "isolable": isolable, "strongly_isolable": strongly_isolable}
        orders[name] = _least_degree(A, B, C, D, [0, 1, *others]) if strongly_isolable else -1
    return flags, orders


def _expected_row(flags: dict) -> dict:
    """The Table 1 entries that follow from the per-fault flags (tvcfdi.tvc.table1's rules)."""
    values = flags.values()
    if all(v["strongly_isolable"] for v in values):
        isolability = "strong"
    elif any(v["isolable"] for v in values):
        isolability = "weak"
    else:
        isolability = "none"
    return {"complete_detectability": all(v["detectable"] for v in values),
            "strong_detectability": all(v["strongly_detectable"] for v in values),
            "isolability": isolability}


# fields drawn, and those that may be exactly zero in the schema
DRAWN = [("motor", "R_m"), ("motor", "L_m"), ("motor", "flux"), ("motor", "J_r"), ("motor", "b_a"),
         ("transmission", "lead"), ("transmission", "J_screw"), ("compliance", "k_s"),
         ("compliance", "c_s"), ("nozzle", "J_e"), ("nozzle", "M_e"), ("nozzle", "L_e"),
         ("nozzle", "k_e"), ("nozzle", "b_e"), ("nozzle", "L_a"), ("nonlinear", "rod_mass")]
MAY_BE_ZERO = {"b_a", "J_screw", "c_s", "J_e", "L_e", "k_e", "b_e", "rod_mass"}
CONTROLLER = ("current_rate", "speed_rate", "position_rate", "current_bandwidth",
              "speed_bandwidth", "position_bandwidth")


@st.composite
def parameter_files(draw):
    """A random parameter file: a shipped set with every model parameter multiplied by
    ``10^u``, ``u`` uniform in ``[-w, w]`` for a drawn width ``w`` of up to eight decades; now
    and then a value exactly zero (where the schema allows it) or at the extremes of double
    precision."""
    raw = _raw(draw(st.sampled_from(["callisto_class", "vega_p80_class"])))
    width = draw(st.sampled_from([0.3, 1.0, 2.0, 4.0, 8.0]))
    values = {}
    for group, name in DRAWN:
        value = raw[group][name]["value"]
        kind = draw(st.integers(0, 39))
        if kind == 0 and name in MAY_BE_ZERO:
            value = 0.0
        elif kind == 1:
            value = draw(st.sampled_from([1e-300, 1e-100, 1e100, 1e300]))
        else:
            value *= 10.0 ** draw(st.floats(-width, width))
        values[f"{group}__{name}"] = value
    values["motor__k_t"] = values["motor__flux"] * raw["motor"]["pole_pairs"]["value"]
    values["transmission__eta_direct"] = draw(st.floats(0.3, 1.0))
    rate = 10.0 ** draw(st.floats(-1.0, 1.0))
    for name in CONTROLLER:  # one factor for all, so the loops stay nested and sampled
        values[f"controller__{name}"] = raw["controller"][name]["value"] * rate
    return _edited(raw, **values)


def _fdi_answers(p: ParameterSet, case: str, rtol: float):
    """Per-fault flags and least orders of ``case`` from tvcfdi.fdi with rank tolerance ``rtol``
    (as tvcfdi.tvc.table1 computes them). Not part of the oracle: it only tells the known
    defect of the FDI library (see :data:`KNOWN_DEFECT`) from any other disagreement."""
    from tvcfdi.fdi import fdichkspec, fdigenspec, fdimodset
    from tvcfdi.fdi.analysis import detectable_faults

    faults = CASES[case].faults
    model = fdimodset(synthesis_model(p, case=case), controls=["v_q"], disturbances=["d"],
                      faults=[f"f_{f}" for f in faults])
    n = len(faults)
    weak = {tuple(int(x) for x in r) for r in np.atleast_2d(fdigenspec(model, rtol=rtol))}
    strong = {tuple(int(x) for x in r)
              for r in np.atleast_2d(fdigenspec(model, fd_freq=0.0, rtol=rtol))}
    det, sdet = (detectable_faults(model, rtol=rtol, **kw) for kw in ({}, {"fd_freq": 0.0}))
    orders = np.ravel(fdichkspec(model, np.eye(n, dtype=int), fd_freq=0.0, rtol=rtol)[2])
    flags = {}
    for j, name in enumerate(faults):
        unit = tuple(int(k == j) for k in range(n))
        flags[name] = {"detectable": bool(det[j]), "strongly_detectable": bool(sdet[j]),
                       "isolable": unit in weak, "strongly_isolable": unit in strong}
    return flags, dict(zip(faults, (int(o) for o in orders), strict=True))


#: The one kind of wrong table the check does not prevent, found by this test: on some
#: physically plausible sets the FDI library's default rank tolerance (rtol = size 1e3 eps)
#: misjudges a small but structural term. Mostly it is the DC constraint of case 3's f_omega_m
#: (whose DC gain comes from the gimbal spring alone), reported as not strongly isolable; once in
#: 1221 random sets it was the compliance damper, judged absent (the least orders of c_s = 0).
#: With rtol = 1e-13 the library agrees with the oracle. The parameter rules cannot single these
#: sets out (their modes, stiffness ratio and damping are ordinary), so the defect is the FDI
#: library's to fix. The case-3 one is fixed (test_case3_strong_isolation_on_the_former_defect_
#: set); the property test still reports, as an xfail, any set where the default tolerance
#: disagrees with the oracle and rtol = 1e-13 agrees.
KNOWN_DEFECT = ("FDI library: its default rank tolerance misjudges a structural term "
                "(rtol=1e-13 agrees)")
_known_hits: list[str] = []


def _refused_or_right(raw: dict) -> None:
    values = {k: {f: e["value"] for f, e in v.items()} for k, v in raw.items()
              if k in ("motor", "transmission", "compliance", "nozzle", "nonlinear")}
    note(values)
    try:
        p = parse_params(raw, "drawn")
    except InputError as err:
        event("refused")
        assert err.problems
        for problem in err.problems:
            assert problem.field in SCHEMA_FIELDS, problem
            assert problem.rule
        return
    event("accepted")
    table = analyze(p)
    for row in table["cases"]:
        flags, orders = _oracle(p, row["name"])
        computed = dict(zip(row["faults"], row["identity_spec"]["least_orders"], strict=True))
        if (row["per_fault"], computed) != (flags, orders) \
                and _fdi_answers(p, row["name"], rtol=1e-13) == (flags, orders):
            event("known FDI defect")
            _known_hits.append(f"{row['name']} of {values}")
            continue
        assert row["per_fault"] == flags, row["name"]
        assert {k: row[k] for k in _expected_row(flags)} == _expected_row(flags), row["name"]
        assert computed == orders, row["name"]


def _property(max_examples: int) -> None:
    @settings(max_examples=max_examples, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(parameter_files())
    def check(raw):
        _refused_or_right(raw)

    _known_hits.clear()
    check()
    if _known_hits:
        pytest.xfail(f"{KNOWN_DEFECT}, {len(_known_hits)} time(s), first: {_known_hits[0]}")


def test_random_sets_are_refused_or_give_the_oracles_table():
    _property(15)


@pytest.mark.slow
def test_random_sets_are_refused_or_give_the_oracles_table_many():
    _property(200)


# a set the property test found: every rule passes with room (modes spread 900, stiffness ratio
# 155, compliance damping 10 %, tau_e 57 current-loop samples)
DEFECT_SET = dict(
    motor__R_m=1.3178, motor__L_m=0.00754228, motor__k_t=0.27744, motor__flux=0.06936,
    motor__J_r=4.62168e-05, motor__b_a=0.000115838, transmission__lead=0.0327835,
    transmission__eta_direct=0.848377, transmission__J_screw=4.45377e-06,
    compliance__k_s=7.17216e7, compliance__c_s=2691.35, nozzle__J_e=2.75166,
    nozzle__M_e=140.348, nozzle__L_e=0.386442, nozzle__k_e=911.33, nozzle__b_e=225.468,
    nozzle__L_a=0.0443789, controller__current_rate=10000.0, controller__speed_rate=1000.0,
    controller__position_rate=500.0, controller__current_bandwidth=500.0,
    controller__speed_bandwidth=75.0, controller__position_bandwidth=4.0)


def test_oracle_on_the_known_defect_set():
    p = parse_params(_edited(_raw(), **DEFECT_SET))  # accepted by the check
    flags, orders = _oracle(p, "case3")
    # the residual L_g P(s) (k_s + c_s s) omega_m - s (P(s) + L_a^2 (k_s + c_s s)) F_e, with
    # P(s) = J_G s^2 + b_e s + k_e, sees f_omega_m at DC through k_e: order 3, strong
    assert flags["omega_m"]["strongly_isolable"] and orders == {"omega_m": 3, "y_a": 3, "i_q": 1}
    assert _fdi_answers(p, "case3", rtol=1e-13) == (flags, orders)


def test_case3_strong_isolation_on_the_former_defect_set():
    # a strict xfail until the FDI library measured the strong (DC) constraint on the solution
    # space rather than on the ill-conditioned polynomial system (issue 10); now it agrees
    from tvcfdi.tvc.table1 import analyze_case

    row = analyze_case(parse_params(_edited(_raw(), **DEFECT_SET)), "case3")
    assert row.per_fault["omega_m"]["strongly_isolable"] and row.identity_orders == [3, 3, 1]


# --- the current loop's stability ---------------------------------------------------------------


@pytest.mark.parametrize("name", ["callisto_class", "vega_p80_class"])
def test_current_loop_margin_estimate_matches_the_python_control_analysis(name):
    # the closed form (technical optimum, 1.5 samples of dead time, the sensor lag) against
    # the discrete margins of the linearised cascade with the delay and the lags, at the
    # crossover near the current bandwidth (without back-EMF, which adds a low-frequency one)
    from tvcfdi.acc.linearised import analyse_cascade

    p = load_params(name)
    current = analyse_cascade(p, computation_delay=True, sensor_lags=True).loops[0]
    assert current.name == "current"
    assert current.crossover == pytest.approx(p.controller.current_bandwidth, rel=0.05)
    assert pl.current_loop_phase_margin(p) == pytest.approx(current.phase_margin, abs=1.5)


def test_a_current_loop_sampled_too_slowly_is_refused_and_really_unstable():
    from tvcfdi.acc.linearised import analyse_cascade

    slow = {"controller__current_rate": 4000.0, "controller__speed_rate": 2000.0,
            "controller__position_rate": 1000.0}
    err = _refusal(_edited(_raw(), **slow))
    assert _fields(err) == ["controller.current_bandwidth"]
    assert "would be unstable" in str(err) and "4000 Hz" in str(err)
    # the refused set's loop is unstable (pole radius > 1); one at 8 kHz passes, and is stable
    p = load_params()
    unchecked = p.model_copy(update={"controller": p.controller.model_copy(update={
        "current_rate": 4000.0, "speed_rate": 2000.0, "position_rate": 1000.0})})
    assert analyse_cascade(unchecked, back_emf=True, computation_delay=True,
                           sensor_lags=True).pole_radius > 1.0
    ok = parse_params(_edited(_raw(), **{**slow, "controller__current_rate": 8000.0}))
    assert 0.0 < pl.current_loop_phase_margin(ok) < 30.0
    assert analyse_cascade(ok, back_emf=True, computation_delay=True,
                           sensor_lags=True).pole_radius < 1.0
