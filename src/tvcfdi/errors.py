"""User-input errors shared by every layer.

An :class:`InputError` is raised for anything a user supplied that breaks a rule: a parameter
file, a campaign definition, a CLI argument, a filter file. Its message is one paragraph that
names the file, the field, the offending value and the rule, so that the CLI can print it as it
is and exit with code 2 (:data:`EXIT_INPUT_ERROR`) instead of showing a traceback.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

EXIT_INPUT_ERROR = 2


@dataclass(frozen=True)
class Problem:
    """One broken rule: where (``field``), what (``value``) and which ``rule``."""

    field: str
    value: object
    rule: str

    def sentence(self) -> str:
        value = _show(self.value)
        if self.field:
            return f"field '{self.field}' = {value}: {self.rule}."
        return f"{self.rule}."


def _show(value: object) -> str:
    if value is _MISSING:
        return "<missing>"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()
MISSING: object = _MISSING
"""Sentinel for the value of a field that is absent."""


class InputError(ValueError):
    """Bad user input, reported as one paragraph.

    Parameters
    ----------
    source
        What the input came from: a file path, or a description such as ``"option --poles"``.
    problems
        Every broken rule found; all are reported together so that a user fixes a file in one go.
    what
        The kind of input, used in the message (``"parameter file"``, ``"filter file"``...).

    Examples
    --------
    >>> err = InputError("p.toml", [Problem("motor.R_m", -0.5, "must be greater than 0")],
    ...                  what="parameter file")
    >>> print(err)
    Invalid parameter file 'p.toml': field 'motor.R_m' = -0.5: must be greater than 0.
    """

    def __init__(self, source: str, problems: Sequence[Problem], *, what: str = "input"):
        self.source = str(source)
        self.problems = tuple(problems)
        self.what = what
        body = " ".join(p.sentence() for p in self.problems)
        super().__init__(f"Invalid {what} '{self.source}': {body}")


def argument_error(owner: str, name: str, value: object, rule: str) -> InputError:
    """An :class:`InputError` for a bad argument of a public function or class.

    The same one-paragraph form as a bad file, with ``owner`` (the function or class) as the
    source, so API callers and the CLI see one error style.

    Examples
    --------
    >>> print(argument_error("DecisionLogic", "persistence", 0, "must be an integer >= 1"))
    Invalid argument to 'DecisionLogic': field 'persistence' = 0: must be an integer >= 1.
    """
    return InputError(owner, [Problem(name, value, rule)], what="argument to")


class FieldError(ValueError):
    """Raised inside a pydantic validator to point at one field below the validated object.

    ``field`` is appended to the validator's location (``"B"`` after ``residuals[0]`` gives
    ``residuals[0].B``; ``"[2].name"`` after ``residuals`` gives ``residuals[2].name``), so a
    cross-field rule still names the exact field, its value and the rule.
    """

    def __init__(self, field: str, value: object, rule: str) -> None:
        self.field, self.value, self.rule = field, value, rule
        super().__init__(rule)


#: How a pydantic error type reads in a problem sentence (the rest use pydantic's message).
PYDANTIC_RULES: Mapping[str, str] = {
    "missing": "the field is required",
    "extra_forbidden": "unknown field (check the spelling)",
    "finite_number": "must be a finite number (no nan or inf)",
    "float_type": "must be a number",
    "int_type": "must be an integer",
    "bool_type": "must be true or false",
    "string_type": "must be a string",
    "list_type": "must be a list",
    "tuple_type": "must be a list",
    "model_type": "must be an object",
    "dict_type": "must be an object",
}


def _location(loc: Iterable[Any]) -> str:
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


def problems_from_validation(error: Any, rules: Mapping[str, str] | None = None,
                             container: str = "<object>") -> list[Problem]:
    """One :class:`Problem` per entry of a pydantic ``ValidationError``.

    Field paths read as in the file: ``residuals[1].Ad[0][2]``. ``rules`` overrides the
    wording of :data:`PYDANTIC_RULES` for one kind of input (a TOML file says "table" where a
    JSON file says "object"), and ``container`` is what a cross-field rule shows as the value of
    the object it judges (``"<table>"`` in a TOML file).

    Examples
    --------
    >>> from pydantic import BaseModel, ValidationError
    >>> class M(BaseModel):
    ...     x: list[float]
    >>> try:
    ...     M.model_validate({"x": [1.0, "a"]})
    ... except ValidationError as err:
    ...     print(problems_from_validation(err)[0].sentence())
    field 'x[1]' = 'a': must be a valid number, unable to parse string as a number.
    """
    table = {**PYDANTIC_RULES, **(rules or {})}
    problems = []
    for item in error.errors():
        cause = (item.get("ctx") or {}).get("error")
        if isinstance(cause, FieldError):
            where = _location(item["loc"])
            sep = "" if cause.field.startswith("[") or not where or not cause.field else "."
            problems.append(Problem(where + sep + cause.field, cause.value, cause.rule))
            continue
        rule = table.get(item["type"])
        if rule is None:
            rule = item["msg"].removeprefix("Value error, ").removeprefix("Assertion failed, ")
            rule = rule[0].lower() + rule[1:] if rule else rule
            rule = rule.replace("input should be", "must be").rstrip(".")
        value = MISSING if item["type"] == "missing" else item.get("input", MISSING)
        if isinstance(value, dict):  # a cross-field rule: point at the object, show no dump
            value = container
        problems.append(Problem(_location(item["loc"]), value, rule))
    return problems


def option_error(option: str, value: object, rule: str) -> InputError:
    """An :class:`InputError` for a bad command-line option, in the same one-paragraph form.

    Examples
    --------
    >>> print(option_error("--rate", -5.0, "must be a positive number of Hz"))
    Invalid option '--rate': got -5.0; must be a positive number of Hz.
    """
    return InputError(option, [Problem("", MISSING, f"got {value!r}; {rule}")], what="option")
