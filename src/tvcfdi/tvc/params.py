"""EMA-TVC parameter sets: schema, TOML loading and validation.

A parameter file is TOML. Every quantity is SI and says where it comes from::

    name = "callisto_class"
    description = "40 kN VTVL demonstrator"

    [motor]
    R_m = { value = 0.5, unit = "ohm", source = "engineering estimate" }

``value`` and ``source`` are required for every quantity; ``unit`` is optional but, when given,
must be the SI unit of the schema (a file in mm is rejected rather than silently misread);
``note`` is free text. The file loads into a frozen :class:`ParameterSet` whose fields are plain
floats (``params.motor.R_m``), and whose ``sources`` map each dotted field name to its source.

Every broken rule raises :class:`tvcfdi.errors.InputError` with one paragraph that names the
file, the field, the value and the rule. A set that passes the field rules is then checked as a
whole for plausibility and conditioning (:mod:`tvcfdi.tvc.plausibility`: electrical time
constant against the current-loop rate, stiffness ratio, compliance damping, spread of the
modes), so that no command computes on a set whose answers would be silently wrong.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from tvcfdi.errors import MISSING, FieldError, InputError, Problem, problems_from_validation

DEFAULT_PARAMS = "callisto_class"

#: ``|v_dq| <= V_dc / sqrt(2)``: SVPWM's phase amplitude ``V_dc/sqrt(3)`` in power-invariant dq
#: (``|v_dq| = sqrt(3/2)`` times the phase amplitude). See :attr:`Limits.dq_voltage_limit`.
SVPWM_DQ_VOLTAGE_FACTOR = 1.0 / math.sqrt(2.0)

#: The content-hash definition this tvcfdi writes (1: tvcfdi 0.1, values + name/description).
HASH_SCHEME = 2
#: Hex digits of a printed hash.
HASH_LABEL_LENGTH = 12
_ENTRY_KEYS = {"value", "source", "unit", "note"}


def _q(unit: str, doc: str, **constraints: Any) -> Any:
    """A quantity field: its SI unit travels in the schema, for the unit check and the docs."""
    return Field(description=doc, json_schema_extra={"unit": unit}, **constraints)


class _Group(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class Motor(_Group):
    """Permanent-magnet synchronous motor, dq model (paper Eqs. 1, 3-8)."""

    R_m: float = _q("ohm", "winding resistance", gt=0)
    L_m: float = _q("H", "winding inductance", gt=0)
    k_t: float = _q("N m/A", "torque constant, k_t = n_p Psi_pm (Eq. 7)", gt=0)
    pole_pairs: int = _q("1", "number of magnetic pole pairs n_p", gt=0)
    flux: float = _q("Wb", "permanent-magnet flux linkage Psi_pm", gt=0)
    J_r: float = _q("kg m^2", "rotor inertia", gt=0)
    b_a: float = _q("N m s/rad", "viscous friction at the motor shaft", ge=0)

    @model_validator(mode="after")
    def _torque_constant_matches_flux(self) -> Motor:
        # Eq. 7 with the paper's (power-invariant) dq convention: k_t = n_p * Psi_pm.
        expected = self.pole_pairs * self.flux
        if abs(self.k_t - expected) > 0.01 * expected:
            raise ValueError(
                f"k_t = {self.k_t} N m/A disagrees with pole_pairs * flux = {expected:.6g} "
                "by more than 1 % (paper Eq. 7: k_t = n_p Psi_pm)"
            )
        return self


class Transmission(_Group):
    """Roller or ball screw: rotation to stroke (Eqs. 2, 9-11).

    Give either ``lead`` (m/rev, with an optional ``gear_ratio``) or ``L_g`` (m/rad), not both.
    """

    lead: float | None = _q("m/rev", "screw lead", default=None, gt=0)
    gear_ratio: float | None = _q("1", "motor turns per screw turn", default=None, gt=0)
    L_g: float | None = _q("m/rad", "overall transmission ratio (stroke per motor radian)",
                           default=None, gt=0)
    eta_direct: float = _q("1", "efficiency when the motor drives the load", gt=0, le=1)
    eta_back: float = _q("1", "efficiency when the load back-drives the motor", gt=0, le=1)
    J_screw: float = _q("kg m^2", "screw and nut inertia on the motor side", ge=0)

    @model_validator(mode="after")
    def _one_ratio(self) -> Transmission:
        if (self.lead is None) == (self.L_g is None):
            raise ValueError("give exactly one of 'lead' (m/rev) and 'L_g' (m/rad)")
        if self.gear_ratio is not None and self.lead is None:
            raise ValueError("'gear_ratio' needs 'lead'; with 'L_g' the ratio is already in it")
        return self

    @property
    def ratio(self) -> float:
        """Stroke per motor radian L_g [m/rad] (Eq. 9)."""
        if self.L_g is not None:
            return self.L_g
        return self.lead / (2.0 * math.pi * (self.gear_ratio or 1.0))


class Compliance(_Group):
    """Actuator, housing and anchorage compliance between screw and nozzle (Eq. 12)."""

    k_s: float = _q("N/m", "equivalent stiffness", gt=0)
    c_s: float = _q("N s/m", "equivalent damping (Eq. 12 neglects it; 0 gives the paper)", ge=0)


class Nozzle(_Group):
    """Gimballed nozzle (Eqs. 13-15)."""

    J_e: float = _q("kg m^2", "nozzle inertia about its own centre of mass", ge=0)
    M_e: float = _q("kg", "gimballed mass", gt=0)
    L_e: float = _q("m", "distance of the centre of mass aft of the gimbal", ge=0)
    k_e: float = _q("N m/rad", "gimbal (flexseal or bearing) stiffness", ge=0)
    b_e: float = _q("N m s/rad", "gimbal damping", ge=0)
    L_a: float = _q("m", "actuator lever arm about the gimbal", gt=0)

    @property
    def J_G(self) -> float:
        """Inertia about the gimbal, J_e + M_e L_e^2 (Eq. 15 with the parallel-axis term)."""
        return self.J_e + self.M_e * self.L_e * self.L_e  # x * x: inf, never OverflowError


class Limits(_Group):
    """Operating limits of one actuator."""

    stroke: float = _q("m", "half stroke, +/- from neutral", gt=0)
    force: float = _q("N", "maximum actuator force", gt=0)
    speed: float = _q("m/s", "maximum stroke speed", gt=0)
    dc_bus_voltage: float = _q("V", "DC bus voltage", gt=0)
    current: float = _q("A", "maximum quadrature current", gt=0)

    @property
    def dq_voltage_limit(self) -> float:
        """Largest voltage vector ``|(v_d, v_q)|`` the inverter can apply [V].

        SVPWM in its linear range gives a phase-voltage amplitude of at most ``V_dc/sqrt(3)``;
        in the power-invariant dq scaling of this project (docs/plant.md, "Inverter") that is
        ``V_dc / sqrt(2)``: 190.9 V on a 270 V bus. The plant's inverter and the ACC's current
        loops both limit at this radius, so the controller's anti-windup sees the saturation the
        plant has.

        Examples
        --------
        >>> from tvcfdi.tvc import load_params
        >>> round(load_params().limits.dq_voltage_limit, 2)
        190.92
        """
        return self.dc_bus_voltage * SVPWM_DQ_VOLTAGE_FACTOR


class Controller(_Group):
    """Embedded actuator control computer (ACC): three cascaded loops (paper Fig. 2)."""

    current_rate: float = _q("Hz", "current-loop sample rate", gt=0)
    speed_rate: float = _q("Hz", "speed-loop sample rate", gt=0)
    position_rate: float = _q("Hz", "position-loop sample rate", gt=0)
    current_bandwidth: float = _q("Hz", "current-loop bandwidth target", gt=0)
    speed_bandwidth: float = _q("Hz", "speed-loop bandwidth target", gt=0)
    position_bandwidth: float = _q("Hz", "position-loop bandwidth target", gt=0)

    @model_validator(mode="after")
    def _loops_nest(self) -> Controller:
        # Each loop must be sampled well above its own bandwidth, and inner loops must be faster.
        for loop in ("current", "speed", "position"):
            rate, bw = getattr(self, f"{loop}_rate"), getattr(self, f"{loop}_bandwidth")
            if rate < 2 * bw:
                raise ValueError(f"{loop}_rate = {rate} Hz is below twice {loop}_bandwidth = {bw} "
                                 "Hz (Nyquist)")
        if not self.current_bandwidth > self.speed_bandwidth > self.position_bandwidth:
            raise ValueError("bandwidths must nest: current > speed > position")
        # the ACC's multi-rate scheduler runs the slower loops every n-th current-loop tick
        for slow in ("speed_rate", "position_rate"):
            ratio = self.current_rate / getattr(self, slow)
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise FieldError(slow, getattr(self, slow), f"current_rate / {slow} = "
                                 f"{ratio:g} must be a whole number (the multi-rate scheduler "
                                 "runs the slower loops every n-th current-loop tick)")
        return self


class Sensor(_Group):
    """One sensor channel; units are those of the measured signal."""

    resolution: float = Field(ge=0, description="quantisation step")
    noise: float = Field(ge=0, description="white-noise standard deviation")
    bandwidth: float = _q("Hz", "first-order bandwidth", gt=0)


class Sensors(_Group):
    """The EMA sensors (paper Eq. 17 and Eq. 29)."""

    UNITS: ClassVar[dict[str, str]] = {
        "theta_m": "rad", "omega_m": "rad/s", "y_a": "m", "i_q": "A", "F_e": "N",
    }
    theta_m: Sensor
    omega_m: Sensor
    y_a: Sensor
    i_q: Sensor
    F_e: Sensor


class Nonlinear(_Group):
    """Effects of the high-fidelity model only (C_loss of Eq. 1 and F_loss of Eq. 11)."""

    coulomb_force: float = _q("N", "no-load Coulomb friction at the nut", ge=0)
    stribeck_force: float = _q("N", "static friction in excess of Coulomb", ge=0)
    stribeck_velocity: float = _q("m/s", "Stribeck velocity at the nut", gt=0)
    viscous_friction: float = _q("N s/m", "viscous friction at the nut", ge=0)
    load_friction_coefficient: float = _q(
        "1", "Coulomb friction added per newton of load (load-dependent friction)", ge=0, lt=1)
    motor_coulomb_torque: float = _q("N m", "motor bearing Coulomb friction", ge=0)
    backlash: float = _q("m", "total backlash at the nut (0 for a preloaded screw)", ge=0)
    cogging_torque: float = _q("N m", "cogging torque amplitude", ge=0)
    cogging_periods: int = _q("1", "cogging periods per motor revolution, lcm(slots, poles)",
                              gt=0)
    hysteresis_torque: float = _q("N m", "magnetic hysteresis torque", ge=0)
    rod_mass: float = _q("kg", "translating screw or rod mass", ge=0)


class ParameterSet(_Group):
    """A complete, validated EMA-TVC parameter set (frozen).

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> p = load_params()
    >>> p.name
    'callisto_class'
    >>> round(p.nozzle.J_G, 2)
    20.0
    """

    name: str = Field(min_length=1)
    description: str = ""
    motor: Motor
    transmission: Transmission
    compliance: Compliance
    nozzle: Nozzle
    limits: Limits
    controller: Controller
    sensors: Sensors
    nonlinear: Nonlinear
    sources: dict[str, str] = Field(default_factory=dict, exclude=True)

    @property
    def L_g(self) -> float:
        """Stroke per motor radian [m/rad]."""
        return self.transmission.ratio

    @property
    def J_a(self) -> float:
        """Motor-side inertia [kg m^2]: rotor + screw + translating rod reflected by L_g^2.

        This is the J_a of the paper's Eq. 16; Eq. 1 writes only the rotor inertia J_r.
        """
        L_g = self.L_g
        return self.motor.J_r + self.transmission.J_screw + self.nonlinear.rod_mass * L_g * L_g

    def content_hash(self, scheme: int = HASH_SCHEME) -> str:
        """SHA-256 of the numeric values and their SI units, so filters can name their parameters.

        It covers every quantity's dotted name, value and unit (:meth:`entries`), and nothing
        else: not the set's ``name`` or ``description``, not the sources or notes, so renaming
        or re-documenting a set keeps its filters valid. Printed, it is the first 12 hex digits
        (:meth:`hash_label`); files store all 64. ``scheme=1`` is tvcfdi 0.1's hash (it also
        covered the name and description), kept to check the filter files that version wrote.

        Examples
        --------
        >>> from tvcfdi.tvc import load_params
        >>> p = load_params()
        >>> p.content_hash() == p.model_copy(update={"name": "renamed"}).content_hash()
        True
        >>> len(p.content_hash()), p.hash_label() == p.content_hash()[:12]
        (64, True)
        """
        if scheme == 1:
            blob = json.dumps(self.model_dump(exclude={"sources"}), sort_keys=True)
        elif scheme == HASH_SCHEME:
            blob = json.dumps([[path, value, unit] for path, value, unit, _ in self.entries()])
        else:
            raise ValueError(f"unknown hash scheme {scheme}; this tvcfdi knows 1 and "
                             f"{HASH_SCHEME}")
        return hashlib.sha256(blob.encode()).hexdigest()

    def hash_label(self) -> str:
        """The printed form of :meth:`content_hash`: its first 12 hex digits."""
        return self.content_hash()[:HASH_LABEL_LENGTH]

    def entries(self) -> list[tuple[str, float, str, str]]:
        """Every quantity as ``(dotted name, value, SI unit, source)``, in schema order.

        Examples
        --------
        >>> from tvcfdi.tvc import load_params
        >>> load_params().entries()[0]
        ('motor.R_m', 0.5, 'ohm', 'engineering estimate, docs/parameters.md §5.1')
        """
        rows = []
        for path, field, value in _walk_values(type(self), self):
            rows.append((path, value, _unit_of(field, path), self.sources.get(path, "")))
        return rows


def _unit_of(field: Any, path: str) -> str:
    extra = field.json_schema_extra or {}
    if "unit" in extra:
        return extra["unit"]
    parts = path.split(".")
    if parts[0] == "sensors":
        return Sensors.UNITS[parts[1]]
    return ""


def _model_class(annotation: Any) -> type[BaseModel] | None:
    for candidate in (annotation, *get_args(annotation)):
        if isinstance(candidate, type) and issubclass(candidate, BaseModel):
            return candidate
    return None


def _walk_values(cls: type[BaseModel], obj: BaseModel, prefix: str = ""):
    for name, field in cls.model_fields.items():
        if name == "sources" or field.annotation is str:
            continue
        sub = _model_class(field.annotation)
        value = getattr(obj, name)
        if sub is not None:
            yield from _walk_values(sub, value, f"{prefix}{name}.")
        elif value is not None:
            yield f"{prefix}{name}", field, value


def _unwrap(cls: type[BaseModel], data: Any, prefix: str, sources: dict[str, str],
            problems: list[Problem]) -> Any:
    """Replace ``{value, source, unit}`` entries by their values, collecting sources.

    Keys the schema does not know are passed through untouched so that pydantic reports them as
    unknown fields.
    """
    if not isinstance(data, dict):
        return data
    out: dict[str, Any] = {}
    for key, item in data.items():
        path = f"{prefix}{key}"
        field = cls.model_fields.get(key)
        if field is None or key == "sources":
            if key == "sources" and not prefix:
                problems.append(Problem(path, item, "'sources' is reserved; give each value "
                                        "its own 'source' key"))
                continue
            out[key] = item
            continue
        sub = _model_class(field.annotation)
        if sub is not None:
            out[key] = _unwrap(sub, item, path + ".", sources, problems)
            continue
        if field.annotation is str:
            out[key] = item
            continue
        if not isinstance(item, dict):
            problems.append(Problem(path, item, "every quantity must say where it comes from: "
                                    f"write {key} = {{ value = ..., source = \"...\" }}"))
            continue
        unknown = set(item) - _ENTRY_KEYS
        if unknown:
            problems.append(Problem(path, sorted(unknown), "unknown key(s) in a quantity; "
                                    "allowed are value, source, unit, note"))
        if "value" not in item:
            problems.append(Problem(path + ".value", MISSING, "the value is required"))
            continue
        source = item.get("source")
        if not isinstance(source, str) or not source.strip():
            problems.append(Problem(path + ".source", source if "source" in item else MISSING,
                                    "a non-empty source is required (a reference, or "
                                    "\"engineering estimate\")"))
        else:
            sources[path] = source.strip()
        if "unit" in item:
            expected = _unit_of(field, path)
            if item["unit"] != expected:
                problems.append(Problem(path + ".unit", item["unit"],
                                        f"the unit must be the SI unit '{expected}'"))
        out[key] = item["value"]
    return out


_RULES = {
    "missing": "the field is required",
    "extra_forbidden": "unknown field (check the spelling; see 'tvcfdi params show')",
    "finite_number": "must be a finite number (no nan or inf)",
    "float_type": "must be a number",
    "int_type": "must be an integer",
    "string_type": "must be a string",
    "model_type": "must be a table",
    "dict_type": "must be a table",
}


def parse_params(data: dict[str, Any], source: str = "<dict>") -> ParameterSet:
    """Validate a parameter mapping (as read from TOML) into a :class:`ParameterSet`.

    Raises
    ------
    tvcfdi.errors.InputError
        Naming ``source``, each bad field, its value and the rule it breaks, including the
        plausibility and conditioning rules of :mod:`tvcfdi.tvc.plausibility`.

    Examples
    --------
    >>> import tomllib
    >>> from importlib import resources
    >>> text = (resources.files("tvcfdi.tvc") / "data" / "callisto_class.toml").read_text()
    >>> data = tomllib.loads(text)
    >>> data["motor"]["R_m"]["value"] = -0.5
    >>> try:
    ...     parse_params(data, "edited.toml")
    ... except InputError as error:
    ...     print(error)
    Invalid parameter file 'edited.toml': field 'motor.R_m' = -0.5: must be greater than 0.
    """
    params, problems = _field_checked(data)
    if params is not None and not problems:
        # the set as a whole: physically plausible and well enough conditioned for the analysis
        from tvcfdi.tvc.plausibility import plausibility_problems

        problems.extend(plausibility_problems(params))
    if problems:
        raise InputError(source, problems, what="parameter file")
    return params


def _field_checked(data: dict[str, Any]) -> tuple[ParameterSet | None, list[Problem]]:
    """The set and the problems of the field rules alone (no plausibility rules)."""
    sources: dict[str, str] = {}
    problems: list[Problem] = []
    cleaned = _unwrap(ParameterSet, data, "", sources, problems)
    try:
        params = ParameterSet.model_validate({**cleaned, "sources": sources})
    except ValidationError as error:
        problems.extend(problems_from_validation(error, _RULES, container="<table>"))
        params = None
    return params, problems


def load_params(path: str | Path | None = None) -> ParameterSet:
    """Load an EMA-TVC parameter set.

    Parameters
    ----------
    path
        A TOML parameter file, or the name of a shipped set (``"callisto_class"``,
        ``"vega_p80_class"``). ``None`` gives the default set, ``callisto_class``.

    Returns
    -------
    ParameterSet
        Frozen; every value in SI units.

    Raises
    ------
    tvcfdi.errors.InputError
        For an unreadable or malformed file, or any value that breaks a rule (the field rules
        and the plausibility rules of :mod:`tvcfdi.tvc.plausibility`).

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> p = load_params("vega_p80_class")
    >>> p.nozzle.L_a
    1.35
    """
    if path is None:
        path = DEFAULT_PARAMS
    text, source = _read(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(source, [Problem("", None, f"malformed TOML ({error})")],
                         what="parameter file") from None
    return parse_params(data, source)


def shipped_sets() -> list[str]:
    """Names of the parameter sets shipped with the package.

    Examples
    --------
    >>> shipped_sets()
    ['callisto_class', 'vega_p80_class']
    """
    folder = resources.files("tvcfdi.tvc") / "data"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir()
                  if p.name.endswith(".toml"))


def _read(path: str | Path) -> tuple[str, str]:
    candidate = Path(path)
    if not candidate.suffix and str(path) in shipped_sets():
        ref = resources.files("tvcfdi.tvc") / "data" / f"{path}.toml"
        return ref.read_text(encoding="utf-8"), f"{path} (shipped)"
    try:
        return candidate.read_text(encoding="utf-8"), str(candidate)
    except FileNotFoundError:
        rule = "no such file"
        if not candidate.suffix:
            rule += f"; shipped sets are {', '.join(shipped_sets())}"
        raise InputError(str(candidate), [Problem("", None, rule)],
                         what="parameter file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(str(candidate), [Problem("", None, f"cannot be read ({error})")],
                         what="parameter file") from None
