"""Campaign definitions: a TOML file validated with pydantic, and the built-ins of the paper.

A definition says what to simulate (scenario, duration, runs, seed), how to perturb the plant,
which faults to inject, which filter bank runs online and how its thresholds are set. Every
broken rule raises :class:`tvcfdi.errors.InputError` (one paragraph: file, field, value, rule).

Perturbation (``[perturbation]``): run ``i`` multiplies each perturbed plant parameter by
``1 + e``, ``e`` drawn from the parameter's own random stream ``(seed, i, parameter)``:

* ``uniform-magnitude`` (the default, ``low = 0.10, high = 0.20``): ``|e|`` uniform in
  ``[low, high]`` and its sign + or - with equal probability: every parameter is off by 10 to
  20 % of its nominal value, our reading of the paper's "perturbed uniformly by 10-20 %";
* ``uniform``: ``e`` uniform in ``[low, high]`` (e.g. ``low = -0.2, high = 0.2``);
* ``none``: the nominal value.

Efficiencies are capped at 1 after the draw (a screw gives out no more than it takes in).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from tvcfdi.errors import MISSING, FieldError, InputError, Problem, problems_from_validation
from tvcfdi.sim.faults import FAULT_KINDS, SIM_SENSORS, FaultSpec
from tvcfdi.sim.seeds import seed_rule

__all__ = ["BUILT_IN", "PERTURBABLE", "CampaignDefinition", "built_in_names",
           "built_in_text", "load_definition", "parse_definition"]

#: The plant parameters a campaign perturbs (the float entries of the packed plant vector that
#: are physical quantities; not the integers pole_pairs and cogging_periods, not the switches).
PERTURBABLE: tuple[str, ...] = (
    "motor.R_m", "motor.L_m", "motor.k_t", "motor.J_r", "motor.b_a", "transmission.J_screw",
    "transmission.ratio", "transmission.eta_direct", "transmission.eta_back", "compliance.k_s",
    "compliance.c_s", "nozzle.J_e", "nozzle.M_e", "nozzle.L_e", "nozzle.k_e", "nozzle.b_e",
    "nozzle.L_a", "nonlinear.coulomb_force", "nonlinear.stribeck_force",
    "nonlinear.stribeck_velocity", "nonlinear.viscous_friction",
    "nonlinear.load_friction_coefficient", "nonlinear.motor_coulomb_torque",
    "nonlinear.backlash", "nonlinear.cogging_torque", "nonlinear.hysteresis_torque",
    "nonlinear.rod_mass",
)

TOML_RULES = {"model_type": "must be a table", "dict_type": "must be a table",
              "list_type": "must be an array", "tuple_type": "must be an array"}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class Distribution(_Strict):
    """A relative error ``e``; the parameter becomes ``nominal (1 + e)``."""

    distribution: Literal["uniform-magnitude", "uniform", "none"] = "uniform-magnitude"
    low: float = 0.10
    high: float = 0.20

    @model_validator(mode="after")
    def _range(self) -> Distribution:
        if self.distribution == "none":
            return self
        if self.low > self.high:
            raise FieldError("low", self.low, f"must not exceed high = {self.high}")
        if self.distribution == "uniform-magnitude" and not 0.0 <= self.low:
            raise FieldError("low", self.low, "a magnitude must be >= 0")
        if self.distribution == "uniform-magnitude" and self.high >= 1.0:
            raise FieldError("high", self.high, "must be below 1 (a parameter may not vanish "
                             "or change sign)")
        if self.distribution == "uniform" and self.low <= -1.0:
            raise FieldError("low", self.low, "must be above -1 (a parameter may not vanish "
                             "or change sign)")
        return self


class Perturbation(_Strict):
    """The default distribution and per-parameter overrides (dotted names of PERTURBABLE)."""

    default: Distribution = Distribution()
    parameters: dict[str, Distribution] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _known(self) -> Perturbation:
        for name in self.parameters:
            if name not in PERTURBABLE:
                raise FieldError(f"parameters.{name}", name, "not a perturbable plant "
                                 f"parameter; choose from {', '.join(PERTURBABLE)}")
        return self

    def of(self, name: str) -> Distribution:
        return self.parameters.get(name, self.default)


def _built_in_length(name: str) -> float:
    """The duration [s] of a built-in scenario (tvcfdi.sim.scenarios)."""
    from tvcfdi.sim.scenarios import built_in

    return built_in(name).duration


def _range_of(value: list[float]) -> tuple[float, float]:
    return value[0], value[1]


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


class Fault(_Strict):
    """One fault per run: ``size`` and ``onset`` a number or ``[min, max]`` (uniform); a
    stuck-at fault (which holds the value measured at its onset) takes no size."""

    sensor: str
    kind: str = "bias"
    size: list[float] | None = None
    onset: list[float]

    @model_validator(mode="before")
    @classmethod
    def _stuck_has_no_size(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("kind") == "stuck" and "size" not in data:
            return {**data, "size": 0.0}
        return data

    @field_validator("size", "onset", mode="before")
    @classmethod
    def _number_or_range(cls, v: Any) -> Any:
        if _number(v):
            return [float(v), float(v)]
        if isinstance(v, list) and len(v) == 2 and all(_number(x) for x in v):
            return [float(x) for x in v]
        raise ValueError("must be a finite number or a range [min, max] of two numbers")

    @model_validator(mode="after")
    def _rules(self) -> Fault:
        if self.size is None:
            raise FieldError("size", MISSING, "is required (a number or [min, max]); only a "
                             "stuck-at fault takes none")
        if self.sensor not in SIM_SENSORS:
            raise FieldError("sensor", self.sensor, f"unknown sensor; choose from "
                             f"{', '.join(SIM_SENSORS)}")
        if self.kind not in FAULT_KINDS:
            raise FieldError("kind", self.kind, f"unknown fault kind; choose from "
                             f"{', '.join(FAULT_KINDS)}")
        for name in ("size", "onset"):
            value = getattr(self, name)
            if value[0] > value[1]:
                raise FieldError(name, value, "min must not exceed max")
        lo, hi = _range_of(self.onset)
        if lo < 0:
            raise FieldError("onset", self.onset, "must be >= 0 s")
        lo, hi = _range_of(self.size)
        if self.kind not in ("stuck", "dropout") and lo < 0 < hi:
            raise FieldError("size", self.size, "must not contain 0 (a zero fault changes "
                             "nothing; give a negative range for a negative fault)")
        # both ends of the range obey the simulator's rules for one fault (FaultSpec)
        for size in sorted({lo, hi}):
            why = FaultSpec(self.sensor, self.kind, size, self.onset[0]).problems()
            if why:
                raise FieldError("size", self.size if lo != hi else lo, why[0])
        return self

    def onset_problem(self, duration: float, dt: float | None = None) -> str | None:
        """Why an onset this fault can draw is not one a run of ``duration`` s acts on (None
        when both ends are), by the simulator's rule (:meth:`FaultSpec.problems`; with the
        current-loop sample time ``dt``, tick by tick)."""
        for onset in self.onset_range:
            why = FaultSpec(self.sensor, self.kind, self.size_range[1], onset).problems(
                duration, dt)
            if why:
                return why[0]
        return None

    @property
    def size_range(self) -> tuple[float, float]:
        assert self.size is not None  # _rules refuses a missing size
        return _range_of(self.size)

    @property
    def onset_range(self) -> tuple[float, float]:
        return _range_of(self.onset)


class Bank(_Strict):
    """The online bank: a filter file, or a Table 1 case designed here (with back-EMF: the
    simulated plant has it)."""

    file: str | None = None
    case: str | None = None
    back_emf: bool = True

    @model_validator(mode="after")
    def _one(self) -> Bank:
        if (self.file is None) == (self.case is None):
            raise ValueError("give exactly one of 'file' (a filter file) and 'case' (case1.."
                             "case5, designed at the start of the campaign)")
        if self.case is not None and self.case not in {f"case{k}" for k in range(1, 6)}:
            raise FieldError("case", self.case, "choose case1 ... case5")
        return self


class Thresholds(_Strict):
    """How the bank's thresholds are set.

    * ``range``: the paper's policy, ``fraction`` of each sensor's normal operating range;
    * ``file``: the filter file's own decision block;
    * ``data``: ``margin`` times the largest fault-free ``|r|`` of the campaign in ``store``.
    """

    policy: Literal["range", "file", "data"] = "range"
    fraction: float = Field(default=0.05, gt=0, le=1)
    persistence: int = Field(default=1, ge=1)
    store: str | None = None
    margin: float = Field(default=1.2, ge=1)

    @model_validator(mode="after")
    def _store(self) -> Thresholds:
        if (self.policy == "data") != (self.store is not None):
            raise FieldError("store", self.store, "the 'data' policy needs a fault-free "
                             "campaign store, and only it takes one")
        return self


class CampaignDefinition(_Strict):
    """A campaign: ``runs`` closed-loop runs of ``scenario``, perturbed and faulted."""

    name: str = Field(min_length=1)
    description: str = ""
    scenario: str = "paper-reference"
    params: str | None = None
    duration: float = Field(gt=0)
    runs: int = Field(ge=1)
    seed: int = Field(default=0, ge=0)
    chunk_size: int = Field(default=10, ge=1)
    decimation: int = Field(default=20, ge=1)
    trace_decimation: int = Field(default=10, ge=1)
    perturbation: Perturbation = Perturbation()
    faults: list[Fault] = Field(default_factory=list)
    bank: Bank = Bank(case="case1")
    thresholds: Thresholds = Thresholds()

    @field_validator("scenario")
    @classmethod
    def _scenario(cls, v: str) -> str:
        from tvcfdi.sim.scenarios import BUILT_IN as SCENARIOS

        if v not in SCENARIOS and Path(v).suffix.lower() not in (".csv", ".nc"):
            raise ValueError(f"unknown scenario; the built-ins are {', '.join(SCENARIOS)}, "
                             "or give a .csv/.nc scenario file")
        return v

    @field_validator("seed")
    @classmethod
    def _seed(cls, v: int) -> int:
        rule = seed_rule(v)
        if rule:
            raise ValueError(rule)
        return v

    @model_validator(mode="after")
    def _onsets(self) -> CampaignDefinition:
        from tvcfdi.sim.scenarios import BUILT_IN as SCENARIOS

        if self.scenario in SCENARIOS:   # a file's length is checked when it is read
            length = _built_in_length(self.scenario)
            if self.duration > length:
                raise FieldError("duration", self.duration, f"is longer than the scenario "
                                 f"{self.scenario!r} ({length:g} s): a scenario is not "
                                 "extended")
        for k, f in enumerate(self.faults):
            rule = f.onset_problem(self.duration)
            if rule:
                raise FieldError(f"faults[{k}].onset", f.onset, rule)
        if self.thresholds.policy == "file" and self.bank.file is None:
            raise FieldError("thresholds.policy", "file", "needs bank.file (a designed case "
                             "has no decision block)")
        return self

    def canonical(self) -> dict[str, Any]:
        """The definition as plain data (what a store records and compares)."""
        return json.loads(self.model_dump_json())

    def to_toml(self) -> str:
        return _to_toml(self.canonical())


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else "nan"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()
                                if x is not None) + " }"
    raise TypeError(type(v))


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _to_toml(data: dict[str, Any]) -> str:
    lines, tables = [], []
    for k, v in data.items():
        if v is None:
            continue
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            tables.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_toml_value(v)}")
    for k, v in tables:
        if isinstance(v, list):
            for item in v:
                lines += ["", f"[[{k}]]"] + [f"{_key(a)} = {_toml_value(b)}"
                                              for a, b in item.items() if b is not None]
        else:
            lines += ["", f"[{k}]"] + [f"{_key(a)} = {_toml_value(b)}" for a, b in v.items()
                                       if b is not None]
    return "\n".join(lines) + "\n"


def parse_definition(data: dict[str, Any], source: str = "<dict>") -> CampaignDefinition:
    """Validate a parsed TOML table; every problem in one :class:`InputError`."""
    try:
        return CampaignDefinition.model_validate(data)
    except ValidationError as error:
        raise InputError(source, problems_from_validation(error, TOML_RULES, container="<table>"),
                         what="campaign file") from None


def load_definition(name_or_path: str | Path) -> CampaignDefinition:
    """A built-in by name or a TOML file."""
    text = str(name_or_path)
    if text in built_in_names():
        return parse_definition(tomllib.loads(built_in_text(text)), f"built-in {text}")
    path = Path(text)
    if not path.is_file():
        raise InputError(text, [Problem("", None, f"is neither a built-in campaign "
                                        f"({', '.join(built_in_names())}) nor a file")],
                         what="campaign file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(text, [Problem("", None, f"is not valid TOML ({error})")],
                         what="campaign file") from None
    return parse_definition(data, text)


_COMMON = """scenario = "paper-reference"
duration = 20.0
runs = 100
chunk_size = 10
decimation = 20
trace_decimation = 10

[perturbation.default]
# every plant parameter off by 10 to 20 % of its nominal value, sign at random
distribution = "uniform-magnitude"
low = 0.10
high = 0.20

[bank]
case = "case1"
back_emf = true

[thresholds]
# the paper's policy: 5 % of each sensor's normal operating range
policy = "range"
fraction = 0.05
"""

_BIAS = """
[[faults]]
# a bias at about one third of the run
sensor = "{sensor}"
kind = "bias"
size = {size}
onset = [6.0, 7.0]
"""

#: Built-in campaigns: the paper's Section 5.1-5.2 (100 runs of the 20 s reference ascent) and
#: the closed-loop consequence of a stroke-sensor bias (Fig. 8).
BUILT_IN: dict[str, str] = {
    "fault-free": 'name = "fault-free"\ndescription = "100 fault-free runs, every plant '
                  'parameter perturbed (paper Section 5.1)"\nseed = 1\n' + _COMMON,
    **{f"bias-{sensor}": (f'name = "bias-{sensor}"\ndescription = "100 runs with a {size} '
                          f'{unit} bias on {sensor} from t = 6..7 s (paper Section 5.2)"\n'
                          f'seed = {seed}\n' + _COMMON
                          + _BIAS.format(sensor=sensor, size=size))
       for sensor, size, unit, seed in (("omega_m", 20.0, "rad/s", 2), ("y_a", 5e-3, "m", 3),
                                        ("i_q", 3.0, "A", 4))},
    "closed-loop-consequence": """name = "closed-loop-consequence"
description = "Fig. 8-like: a 1 degree step at 1/4 of the run, a 5 mm y_a bias at 1/2, nominal \
plant; the ACC follows the biased measurement, so the true stroke is off by the bias"
seed = 5
scenario = "step"
duration = 0.4
runs = 10
chunk_size = 5
decimation = 20
trace_decimation = 1

[perturbation.default]
# the nominal plant (sensor noise differs per run): the consequence, not the robustness
distribution = "none"

[bank]
case = "case1"
back_emf = true

[thresholds]
policy = "range"
fraction = 0.05

[[faults]]
sensor = "y_a"
kind = "bias"
size = 5e-3
onset = 0.2
""",
}


def built_in_names() -> tuple[str, ...]:
    return tuple(BUILT_IN)


def built_in_text(name: str) -> str:
    """The TOML of a built-in (what ``tvcfdi campaign show`` prints)."""
    return BUILT_IN[name]
