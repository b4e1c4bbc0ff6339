"""Filter files (format version 2): a bank of residual generators and its decision logic.

A filter file is one JSON object holding a bank of residual generators ``Q(s)`` (inputs
``z = [y; u]``, one filter per residual group), continuous and discretised at the sample time,
the faults it monitors and the structure matrix it achieves, where it came from (``design``,
optional) and how its residuals become alarms (``decision``, optional). The simulator, the
Monte Carlo campaigns and the C code generator read it. The layout, the discrete update
equations and the order-0 convention are documented in ``docs/filter-file.md``.

Reading is in two stages, each run once:

1. **Schema** (:class:`~tvcfdi.runtime.filterschema.FilterDocument`, pydantic): keys
   (unknown ones are errors, so a typo is never ignored), types, finiteness and shapes.
2. **Semantics** (:class:`FilterBank`): stored poles are the eigenvalues of ``A``, ``order`` is
   the size of ``A``, both filters are stable, the discrete matrices are those of
   :func:`~tvcfdi.runtime.discretization.discretize_matrices` applied to the continuous ones, and
   the structure matrix is the one the filters produce for the faults that act on a filter
   input (additive sensor faults).

Every broken rule is reported together, in one paragraph naming the file, the field (dotted
and indexed, e.g. ``residuals[1].Ad``), its value and the rule
(:class:`~tvcfdi.errors.InputError`). Older versions are migrated on load
(:data:`MIGRATIONS`); files are always written in the current version.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from pydantic import BaseModel, ValidationError

from tvcfdi import __version__
from tvcfdi.errors import MISSING, InputError, Problem, problems_from_validation
from tvcfdi.runtime.arguments import Arguments, BoolArray, FloatArray
from tvcfdi.runtime.decision import DecisionConfig, DecisionLogic
from tvcfdi.runtime.discretization import Matrices, discretize_matrices, method_name, split_system
from tvcfdi.runtime.files import atomic_path
from tvcfdi.runtime.filterschema import (
    FORMAT_VERSION,
    METHODS,
    MIGRATIONS,
    DesignInfo,
    FaultEntry,
    FilterDocument,
    Matrix,
    ResidualEntry,
    migrate,
)
from tvcfdi.runtime.generator import ResidualGenerator
from tvcfdi.runtime.structure import STRUCTURE_ZERO, peak_gains, structure_of

__all__ = [
    "FORMAT_VERSION",
    "METHODS",
    "MIGRATIONS",
    "STRUCTURE_ZERO",
    "DesignInfo",
    "FaultEntry",
    "FilterBank",
    "FilterDocument",
    "ResidualEntry",
    "ResidualFilter",
    "load_bank",
    "peak_gains",
    "read_document",
    "save_bank",
    "structure_of",
]

#: Stored poles must match eig(A) within this, relative to max(1, |p|).
POLE_RTOL = 1e-6

#: Discrete matrices must match the discretisation of the continuous ones within this,
#: relative to the largest entry (files written with another LAPACK differ by round-off).
DISCRETIZATION_RTOL = 1e-9

_WHAT = "filter file"


# --------------------------------------------------------------------------- objects


@dataclass(frozen=True, eq=False)
class ResidualFilter:
    """One residual generator of a bank: the continuous filter and its discretisation.

    Attributes
    ----------
    name : str
        Residual (group) name, unique in the bank.
    continuous, discrete : tuple of ndarray
        ``(A, B, C, D)`` and ``(Ad, Bd, Cd, Dd)`` (read-only), inputs ``z = [y; u]``.
    sample_time : float
        Seconds.
    input_names : tuple of str

    Examples
    --------
    >>> r = ResidualFilter.from_matrices("r1", (np.array([[-10.0]]), np.ones((1, 2)),
    ...                                         np.ones((1, 1)), np.zeros((1, 2))),
    ...                                  0.01, ("y", "u"))
    >>> r.order, r.poles.real.tolist(), r.residual_names
    (1, [-10.0], ('r1',))
    """

    name: str
    continuous: Matrices
    discrete: Matrices
    sample_time: float
    input_names: tuple[str, ...]

    @classmethod
    def from_matrices(cls, name: str, continuous: Matrices, sample_time: float,
                      input_names: Sequence[str], method: str = "tustin",
                      discrete: Matrices | None = None) -> ResidualFilter:
        """A filter from continuous matrices, discretised here unless ``discrete`` is given."""
        cont = tuple(np.array(m, dtype=float) for m in continuous)
        if discrete is None:
            discrete = discretize_matrices(*cont, sample_time, method,  # type: ignore[misc]
                                           name=name, owner="ResidualFilter")
        disc = tuple(np.array(m, dtype=float) for m in discrete)
        for m in (*cont, *disc):
            m.setflags(write=False)
        return cls(name, cont, disc, float(sample_time), tuple(input_names))  # type: ignore[arg-type]

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.continuous[0].shape[0])

    @property
    def n_outputs(self) -> int:
        """Number of residual rows p."""
        return int(self.continuous[3].shape[0])

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of the continuous ``A`` (complex, possibly empty)."""
        return np.linalg.eigvals(self.continuous[0]).astype(complex) if self.order else \
            np.zeros(0, dtype=complex)

    @property
    def residual_names(self) -> tuple[str, ...]:
        """Names of the residual rows: ``name``, or ``name[k]`` when p > 1."""
        if self.n_outputs == 1:
            return (self.name,)
        return tuple(f"{self.name}[{k}]" for k in range(self.n_outputs))

    def _labels(self) -> dict[str, Any]:
        labels: dict[str, Any] = {"outputs": list(self.residual_names)}
        if len(self.input_names) == self.continuous[1].shape[1] or not self.order:
            labels["inputs"] = list(self.input_names)
        return labels

    @property
    def sys(self) -> Any:
        """The continuous filter as a ``control.StateSpace`` (``dt = 0``)."""
        import control as ct

        return ct.ss(*self.continuous, 0, **self._labels())

    @property
    def sysd(self) -> Any:
        """The discrete filter as a ``control.StateSpace`` (``dt = sample_time``)."""
        import control as ct

        return ct.ss(*self.discrete, self.sample_time, **self._labels())


def _matrix(rows: Matrix, shape: tuple[int, int]) -> FloatArray:
    return np.array(rows, dtype=float).reshape(shape)


def _entry_matrices(entry: ResidualEntry, m: int) -> tuple[Matrices, Matrices]:
    n, p = entry.order, entry.n_outputs
    shapes = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m)}
    cont = tuple(_matrix(getattr(entry, k), shapes[k]) for k in "ABCD")
    disc = tuple(_matrix(getattr(entry, k + "d"), shapes[k]) for k in "ABCD")
    return cont, disc  # type: ignore[return-value]


def _pairs(values: Any) -> list[list[float]]:
    return [[float(complex(v).real), float(complex(v).imag)] for v in values]


def _rows(m: Any) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.asarray(m, dtype=float)]


def _match_poles(stored: list[complex], computed: np.ndarray) -> bool:
    """Each stored pole within POLE_RTOL max(1, |p|) of a distinct eigenvalue."""
    left = list(np.sort_complex(computed))
    for p in sorted(stored, key=lambda c: (c.real, c.imag)):
        d = [abs(p - q) for q in left]
        k = int(np.argmin(d))
        if d[k] > POLE_RTOL * max(1.0, abs(p)):
            return False
        left.pop(k)
    return True


def _semantic_problems(doc: FilterDocument, filters: Sequence[ResidualFilter],
                       verify_discretization: bool) -> list[Problem]:
    """The rules a schema cannot state: poles, stability, discretisation, structure."""
    problems: list[Problem] = []
    for i, (entry, r) in enumerate(zip(doc.residuals, filters, strict=True)):
        where = f"residuals[{i}]"
        computed = r.poles
        if not _match_poles([complex(a, b) for a, b in entry.poles], computed):
            shown = [[round(float(z.real), 6), round(float(z.imag), 6)]
                     for z in np.sort_complex(computed)]
            problems.append(Problem(f"{where}.poles", entry.poles,
                                    f"must be the eigenvalues of A, {shown}, each within "
                                    f"{POLE_RTOL:g} max(1, |p|)"))
        unstable = False
        if r.order:
            s = computed[int(np.argmax(computed.real))]
            if s.real >= 0:
                unstable = True
                problems.append(Problem(f"{where}.A", f"pole {complex(s):.6g}",
                                        "the continuous filter must be stable (Re s < 0)"))
            z = np.linalg.eigvals(r.discrete[0])
            j = int(np.argmax(np.abs(z)))
            if abs(z[j]) >= 1:
                unstable = True
                problems.append(Problem(f"{where}.Ad", f"pole {complex(z[j]):.6g}",
                                        "the discrete filter must be stable (|z| < 1)"))
        if verify_discretization and not unstable:
            problems += _discretization_problems(where, r, doc.discretization)
    measured = doc.inputs[:len(doc.inputs) - len(doc.controls)]
    known = [j for j, f in enumerate(doc.faults) if f.sensor is not None]
    if known:
        columns = [measured.index(doc.faults[j].sensor) for j in known]  # type: ignore[arg-type]
        produced = np.vstack([structure_of(r.continuous, columns) for r in filters])
        claimed = np.array(doc.structure_matrix, dtype=bool)[:, known]
        if not np.array_equal(produced, claimed):
            full = np.array(doc.structure_matrix, dtype=int)
            full[:, known] = produced
            problems.append(Problem("structure_matrix", doc.structure_matrix,
                                    "must be the signature the filters produce for the sensor "
                                    f"faults, {full.tolist()}"))
    return problems


def _discretization_problems(where: str, r: ResidualFilter, method: str) -> list[Problem]:
    try:
        ref = discretize_matrices(*r.continuous, r.sample_time, method, name=where,
                                  owner="FilterBank")
    except ValueError as exc:
        return [Problem(where, "A", f"cannot be discretised: {exc}")]
    out = []
    for k, got, exp in zip("ABCD", r.discrete, ref, strict=True):
        if got.size == 0:
            continue
        err = float(np.max(np.abs(got - exp)))
        if err > DISCRETIZATION_RTOL * max(1.0, float(np.max(np.abs(exp)))):
            out.append(Problem(f"{where}.{k}d", f"max deviation {err:.3g}",
                               f"must equal the {method} discretisation of (A, B, C, D) at "
                               f"sample_time (relative tolerance {DISCRETIZATION_RTOL:g}); the "
                               "discrete and continuous halves disagree"))
    return out


class FilterBank:
    """A bank of residual generators with the metadata and decision logic of its filter file.

    Build one with :meth:`from_filters` (which discretises) or read one with
    :func:`load_bank`; both go through the same checks (the module docstring). The bank is
    immutable; :meth:`with_decision` returns a copy with another decision block.

    Parameters
    ----------
    document : FilterDocument or mapping
        The file's content, in the current format version.
    verify_discretization : bool, optional
        Re-discretise the continuous filters and compare (default). Off only where the
        discrete matrices were computed from these continuous ones a moment ago.
    source : str, optional
        The file the document was read from, named in error messages.

    Raises
    ------
    tvcfdi.errors.InputError
        Naming every broken rule.

    Examples
    --------
    >>> A, B, C, D = [[-10.0]], [[-100.0, -10.0]], [[1.0]], [[10.0, 0.0]]
    >>> bank = FilterBank.from_filters(
    ...     [(A, B, C, D)], names=["r_omega"], sample_time=1e-3, inputs=["theta", "omega"],
    ...     controls=[], faults=["f_omega"], fault_sensors=["omega"], structure_matrix=[[1]])
    >>> bank.n_y, bank.n_u, bank.residual_names, bank.structure_matrix.tolist()
    (2, 0, ('r_omega',), [[True]])
    >>> gen = bank.generator()
    >>> theta = np.linspace(0.0, 1.0, 50)        # omega = d theta / dt = 1 / 0.049 ...
    >>> Y = np.column_stack([theta, np.full(50, 1.0 / 49e-3)])
    >>> gen.run(Y).shape
    (50, 1)
    """

    def __init__(self, document: FilterDocument | Mapping[str, Any], *,
                 verify_discretization: bool = True, source: str | None = None) -> None:
        self._doc, self._filters = _build(
            document, "FilterBank" if source is None else source,
            "filter bank" if source is None else _WHAT, verify_discretization)

    @classmethod
    def from_filters(
        cls,
        filters: Any,
        *,
        names: Sequence[str],
        sample_time: float,
        inputs: Sequence[str],
        controls: Sequence[str],
        faults: Sequence[str],
        structure_matrix: Any,
        fault_sensors: Sequence[str | None] | None = None,
        method: str = "tustin",
        design: DesignInfo | Mapping[str, Any] | None = None,
        decision: DecisionConfig | Mapping[str, Any] | None = None,
        name: str | None = None,
    ) -> FilterBank:
        """Build a bank from continuous filters, discretising each once at ``sample_time``.

        Parameters
        ----------
        filters : sequence of control.StateSpace, TransferFunction or (A, B, C, D)
            Continuous-time, stable filters with inputs ``z = [y; u]`` (``len(inputs)``).
        names : sequence of str
            One unique name per filter.
        sample_time : float
            Seconds, > 0.
        inputs, controls : sequence of str
            Names of ``z`` and of its control tail ``u``.
        faults : sequence of str
            Fault names, the structure-matrix columns.
        structure_matrix : array_like of 0/1, shape (n_r, n_f)
            One row per residual row (all filters' outputs in order), one column per fault.
        fault_sensors : sequence of str or None, optional
            For each fault, the measured input it adds to (additive sensor fault), or None.
            Default: None for every fault (no structure check from the filters alone).
        method : {"tustin", "zoh"}, optional
        design : DesignInfo or mapping, optional
            Provenance (parameter set, case, requested poles...).
        decision : DecisionConfig or mapping, optional
            The decision logic that goes with the bank.
        name : str, optional
            A label for the bank.

        Returns
        -------
        FilterBank

        Raises
        ------
        tvcfdi.errors.InputError
            For a filter that cannot be discretised (unstable, not continuous, sample rate too
            low) or any broken rule.
        """
        check = Arguments("FilterBank.from_filters")
        items = [filters] if hasattr(filters, "A") or hasattr(filters, "num") \
            else list(filters)
        names = [str(n) for n in names]
        if len(names) != len(items):
            raise check.error("names", names, f"need one name per filter ({len(items)})")
        method = method_name(method, "FilterBank.from_filters")
        if fault_sensors is not None and len(fault_sensors) != len(faults):
            raise check.error("fault_sensors", list(fault_sensors),
                              f"need one entry per fault ({len(faults)})")
        entries = []
        for i, (f, label) in enumerate(zip(items, names, strict=True)):
            A, B, C, D, dt = split_system(f, f"filters[{i}]", "FilterBank.from_filters")
            if dt not in (0, None):
                raise check.error(f"filters[{i}].dt", dt, "filters must be continuous-time "
                                  "(dt = 0)")
            disc = discretize_matrices(A, B, C, D, sample_time, method,
                                       name=f"filters[{i}] ({label!r})",
                                       owner="FilterBank.from_filters")
            entries.append(_entry(label, (A, B, C, D), disc))
        sensors = list(fault_sensors) if fault_sensors is not None else [None] * len(faults)
        document = {
            "format_version": FORMAT_VERSION, "created_by": f"tvcfdi {__version__}",
            "name": name, "sample_time": float(sample_time), "discretization": method,
            "inputs": [str(s) for s in inputs], "controls": [str(s) for s in controls],
            "faults": [{"name": str(f), "sensor": s} for f, s in zip(faults, sensors,
                                                                        strict=True)],
            "design": _plain(design), "residuals": entries,
            "structure_matrix": [[int(v) for v in row]
                                 for row in np.atleast_2d(np.asarray(structure_matrix))],
            "decision": _plain(decision),
        }
        return cls(document, verify_discretization=False)

    # ---------------------------------------------------------------- views
    @property
    def document(self) -> FilterDocument:
        """The validated file content (frozen)."""
        return self._doc

    @property
    def residuals(self) -> tuple[ResidualFilter, ...]:
        return self._filters

    @property
    def sample_time(self) -> float:
        return self._doc.sample_time

    @property
    def discretization(self) -> str:
        return self._doc.discretization

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names of ``z = [y; u]``."""
        return tuple(self._doc.inputs)

    @property
    def controls(self) -> tuple[str, ...]:
        """The ``u`` names, the last entries of :attr:`inputs`."""
        return tuple(self._doc.controls)

    @property
    def outputs(self) -> tuple[str, ...]:
        """The measured outputs ``y``, the head of :attr:`inputs`."""
        return self.inputs[:self.n_y]

    @property
    def faults(self) -> tuple[str, ...]:
        """Fault names, the structure-matrix columns."""
        return tuple(f.name for f in self._doc.faults)

    @property
    def fault_sensors(self) -> tuple[str | None, ...]:
        """The measured input each fault adds to, or None."""
        return tuple(f.sensor for f in self._doc.faults)

    @property
    def structure_matrix(self) -> BoolArray:
        """Read-only ``(n_r, n_f)`` booleans; rows are residual rows in bank order."""
        S = np.array(self._doc.structure_matrix, dtype=bool).reshape(self.n_r, len(self.faults))
        S.setflags(write=False)
        return S

    @property
    def design(self) -> DesignInfo | None:
        return self._doc.design

    @property
    def decision(self) -> DecisionConfig | None:
        return self._doc.decision

    @property
    def created_by(self) -> str | None:
        return self._doc.created_by

    @property
    def name(self) -> str | None:
        return self._doc.name

    def _design_field(self, key: str) -> Any:
        return None if self._doc.design is None else getattr(self._doc.design, key)

    @property
    def case(self) -> str | None:
        """``design.case``: the configuration the bank was designed for, if recorded."""
        return self._design_field("case")

    @property
    def params_name(self) -> str | None:
        return self._design_field("params_name")

    @property
    def params_hash(self) -> str | None:
        return self._design_field("params_hash")

    @property
    def poles_requested(self) -> tuple[complex, ...] | None:
        pairs = self._design_field("poles_requested")
        return None if pairs is None else tuple(complex(a, b) for a, b in pairs)

    @property
    def n_u(self) -> int:
        """Number of control inputs (tail of ``z``)."""
        return len(self._doc.controls)

    @property
    def n_y(self) -> int:
        """Number of measured outputs (head of ``z``)."""
        return len(self._doc.inputs) - len(self._doc.controls)

    @property
    def n_r(self) -> int:
        """Total number of residual rows."""
        return sum(r.n_outputs for r in self._filters)

    @property
    def residual_names(self) -> tuple[str, ...]:
        """Names of every residual row, in bank order."""
        return tuple(n for r in self._filters for n in r.residual_names)

    # ---------------------------------------------------------------- runtime objects
    def generator(self, **kwargs: Any) -> ResidualGenerator:
        """The discrete bank as a :class:`~tvcfdi.runtime.generator.ResidualGenerator`.

        Keyword arguments (``x0=``) are passed on.
        """
        return ResidualGenerator.from_discrete(
            [r.discrete for r in self._filters], self.sample_time, n_y=self.n_y,
            method=self.discretization, residual_names=self.residual_names, **kwargs)

    def decision_logic(self, config: DecisionConfig | Mapping[str, Any] | None = None
                       ) -> DecisionLogic:
        """The :class:`~tvcfdi.runtime.decision.DecisionLogic` of the ``decision`` block.

        ``config`` replaces the block; without either, an error says what is missing. Sensor
        faults are named by their sensor in the decisions (``"fault in sensor y_a"``).
        """
        config = config if config is not None else self._doc.decision
        if config is None:
            raise Arguments("FilterBank.decision_logic").error(
                "config", None, "this bank has no decision block: give a DecisionConfig "
                "(thresholds...) or use with_decision()")
        if not isinstance(config, DecisionConfig):
            config = DecisionConfig.model_validate(config)
        if len(config.thresholds) != self.n_r:
            raise Arguments("FilterBank.decision_logic").error(
                "config.thresholds", config.thresholds, f"needs one threshold per residual "
                f"row ({self.n_r})")
        # a sensor fault is reported by its sensor ("fault in sensor y_a"), others by name
        labels = [s if s is not None else f for f, s in zip(self.faults, self.fault_sensors,
                                                              strict=True)]
        return DecisionLogic.from_config(config, structure=self.structure_matrix,
                                         fault_names=labels,
                                         residual_names=self.residual_names)

    def with_decision(self, config: DecisionConfig | Mapping[str, Any] | None) -> FilterBank:
        """A copy of the bank with another ``decision`` block (None removes it)."""
        data = self.to_dict()
        data["decision"] = _plain(config)
        return FilterBank(data, verify_discretization=False)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of the filter file (plain Python types, None entries left out)."""
        return _without_none(self._doc.model_dump(mode="python"))


def _entry(label: str, continuous: Matrices, discrete: Matrices) -> dict[str, Any]:
    A = np.asarray(continuous[0], dtype=float)
    poles = np.linalg.eigvals(A) if A.shape[0] else []
    return {"name": label, "order": int(A.shape[0]), "poles": _pairs(poles),
            **{k: _rows(m) for k, m in zip("ABCD", continuous, strict=True)},
            **{k + "d": _rows(m) for k, m in zip("ABCD", discrete, strict=True)}}


def _plain(obj: Any) -> Any:
    if isinstance(obj, BaseModel):
        return obj.model_dump(mode="python")
    return None if obj is None else dict(obj)


def _without_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _without_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list):
        return [_without_none(v) for v in obj]
    return obj


def _build(document: FilterDocument | Mapping[str, Any], source: str, what: str,
           verify_discretization: bool) -> tuple[FilterDocument, tuple[ResidualFilter, ...]]:
    """Schema, then semantics: the one construction path of a :class:`FilterBank`."""
    if isinstance(document, FilterDocument):
        doc = document
    else:
        try:
            doc = FilterDocument.model_validate(dict(document))
        except ValidationError as error:
            raise InputError(source, problems_from_validation(error), what=what) from None
    m = len(doc.inputs)
    filters = []
    for entry in doc.residuals:
        cont, disc = _entry_matrices(entry, m)
        filters.append(ResidualFilter.from_matrices(entry.name, cont, doc.sample_time,
                                                    doc.inputs, doc.discretization, disc))
    problems = _semantic_problems(doc, filters, verify_discretization)
    if problems:
        raise InputError(source, problems, what=what)
    return doc, tuple(filters)


# --------------------------------------------------------------------------- reading


def read_document(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON object of a filter file, migrated to the current version (not yet validated).

    Raises
    ------
    tvcfdi.errors.InputError
        For an unreadable file, invalid JSON, a non-object or an unknown version.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = Path(d) / "bank.json"
    ...     _ = f.write_text('{"format_version": 9}')
    ...     try:
    ...         read_document(f)
    ...     except InputError as err:
    ...         print(str(err).split(": ", 1)[1])
    field 'format_version' = 9: this tvcfdi reads format_version 1, 2.
    """
    source = str(path)

    def fail(rule: str) -> InputError:
        return InputError(source, [Problem("", MISSING, rule)], what=_WHAT)

    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise fail(f"cannot be read: not UTF-8 text ({exc.reason})") from None
    except OSError as exc:
        raise fail(f"cannot be read: {exc.strerror or exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise fail(f"is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") \
            from None
    except RecursionError:
        raise fail("is not valid JSON: nested too deeply") from None
    if not isinstance(data, dict):
        raise fail(f"must hold a JSON object, not a {type(data).__name__}")
    return migrate(data, source)


def load_bank(path: str | os.PathLike[str]) -> FilterBank:
    """Read and validate a filter file (any known version; see :data:`MIGRATIONS`).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    FilterBank

    Raises
    ------
    tvcfdi.errors.InputError
        One paragraph naming the file and, for every broken rule found, the field, its value
        and the rule (see the module docstring).

    Examples
    --------
    >>> import tempfile
    >>> bank = FilterBank.from_filters([([[-1.0]], [[1.0, 0.0]], [[1.0]], [[0.0, 1.0]])],
    ...                                names=["r"], sample_time=0.01, inputs=["y", "u"],
    ...                                controls=["u"], faults=["f_y"], fault_sensors=["y"],
    ...                                structure_matrix=[[1]])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     back = load_bank(save_bank(bank, Path(d) / "bank.json"))
    >>> bool((back.residuals[0].discrete[0] == bank.residuals[0].discrete[0]).all())
    True
    """
    return FilterBank(read_document(path), source=str(path))


# --------------------------------------------------------------------------- writing


def _encode(value: Any) -> str:
    """One scalar or flat list as JSON text (floats by ``repr``: they round-trip exactly)."""
    return json.dumps(value, allow_nan=False)


def _write(fh: IO[str], obj: Any, level: int = 0) -> None:
    pad, inner = "  " * level, "  " * (level + 1)
    if isinstance(obj, dict):
        fh.write("{\n")
        for k, (key, value) in enumerate(obj.items()):
            fh.write(f"{inner}{_encode(key)}: ")
            _write(fh, value, level + 1)
            fh.write(",\n" if k < len(obj) - 1 else "\n")
        fh.write(pad + "}")
    elif isinstance(obj, list) and any(isinstance(v, (list, dict)) for v in obj):
        fh.write("[\n")
        for k, value in enumerate(obj):
            fh.write(inner)
            _write(fh, value, level + 1)
            fh.write(",\n" if k < len(obj) - 1 else "\n")
        fh.write(pad + "]")
    else:
        fh.write(_encode(obj))


def save_bank(bank: FilterBank, path: str | os.PathLike[str]) -> Path:
    """Write a bank as a filter file (current version), atomically.

    The JSON is written to a temporary file in the target's directory, flushed and
    ``fsync``-ed, then moved over ``path`` with ``os.replace``: a reader sees the old file or
    the new one, never a partial one, and a failure leaves the old file as it was (the
    temporary file is removed). Overwriting is the caller's decision (the CLI asks for
    ``--force``).

    Parameters
    ----------
    bank : FilterBank
    path : str or path-like

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import tempfile
    >>> bank = FilterBank.from_filters([([[-1.0]], [[1.0]], [[1.0]], [[0.0]])], names=["r"],
    ...                                sample_time=0.01, inputs=["y"], controls=[],
    ...                                faults=["f_y"], fault_sensors=["y"],
    ...                                structure_matrix=[[1]])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     text = save_bank(bank, Path(d) / "bank.json").read_text()
    >>> text.splitlines()[1]
    '  "format_version": 2,'
    """
    path = Path(path)
    data = bank.to_dict()
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        _write(fh, data)
        fh.write("\n")
    return path
