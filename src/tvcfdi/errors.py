"""User-input errors shared by every layer.

An :class:`InputError` is raised for anything a user supplied that breaks a rule: a parameter
file, a campaign definition, a CLI argument, a filter file. Its message is one paragraph that
names the file, the field, the offending value and the rule, so that the CLI can print it as it
is and exit with code 2 (:data:`EXIT_INPUT_ERROR`) instead of showing a traceback.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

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
