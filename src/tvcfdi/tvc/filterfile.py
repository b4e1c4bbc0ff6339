"""Versioned JSON filter files: a bank of residual generators, saved and validated.

A filter file holds a bank of residual generators ``Q(s)`` (inputs ``z = [y; u]``, one filter
per residual group) in continuous time and discretised at the sample time, with what is needed
to check that it belongs to the plant it is used with: the Table 1 case, the parameter set's
name and :meth:`~tvcfdi.tvc.params.ParameterSet.content_hash`, the signal names and the
structure matrix. The simulator, Monte Carlo campaigns and C code generation read it.

Layout (``format_version`` 1)
-----------------------------
One JSON object; every key below is required unless marked optional, and no other key is
accepted (an unknown key is reported by name, so a typo is not silently ignored)::

    {
      "format_version": 1,                  # integer; this module reads exactly FORMAT_VERSION
      "created_by": "tvcfdi 0.1.0",         # optional: the writer's version
      "case": "case1",                      # Table 1 case the bank was synthesised for
      "params_name": "callisto_class",      # ParameterSet.name
      "params_hash": "<64 hex digits>",     # ParameterSet.content_hash()
      "sample_time": 0.0001,                # seconds, finite and > 0
      "discretization": "tustin",           # "tustin" or "zoh"
      "inputs": ["theta_m", "omega_m", "y_a", "i_q", "v_q"],   # names of z = [y; u]
      "controls": ["v_q"],                  # the u part: the last entries of "inputs"
      "faults": ["f_omega_m", "f_y_a", "f_i_q"],
      "structure_matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],   # residual rows x faults, 0/1
      "poles_requested": [[-10.0, 0.0]],    # optional: the design poles, [re, im] pairs
      "residuals": [
        {
          "name": "r1",
          "order": 1,                       # number of states n
          "poles": [[-10.0, 0.0]],          # eig(A) as [re, im] pairs (real ones as [re, 0.0])
          "A": [[-10.0]], "B": [[...]], "C": [[...]], "D": [[...]],      # continuous
          "Ad": [[...]], "Bd": [[...]], "Cd": [[...]], "Dd": [[...]]     # discrete, dt
        }
      ]
    }

Matrices are lists of rows; a matrix with no rows is ``[]`` (for a static filter ``A`` and
``B`` are ``[]`` and ``C`` is ``[[]]`` per output row). Shapes: ``A`` n x n, ``B`` n x m
(m = number of inputs), ``C`` p x n, ``D`` p x m, with p >= 1 residual rows per filter; the
discrete matrices have the same shapes. Floats are written with ``repr``, so they read back
bit for bit.

Besides the field rules, :func:`load_bank` checks that ``order`` is the size of ``A``, that the
stored poles are the eigenvalues of ``A`` (each within ``1e-6 max(1, |p|)``), that both the
continuous (``Re s < 0``) and the discrete (``|z| < 1``) filters are stable, and that the
discrete matrices are those of :func:`tvcfdi.fdi.evaluation.discretize` applied to the
continuous ones (within ``1e-9`` relative to the largest entry, for files written with
another LAPACK), so a hand-edited or stale half of a file is caught.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import control as ct
import numpy as np

from tvcfdi import __version__
from tvcfdi.errors import MISSING, InputError, Problem
from tvcfdi.fdi.evaluation import ResidualGenerator, discretize
from tvcfdi.tvc.model import CASES

if TYPE_CHECKING:
    from tvcfdi.tvc.params import ParameterSet

__all__ = [
    "FORMAT_VERSION",
    "METHODS",
    "FilterBank",
    "ResidualFilter",
    "load_bank",
    "save_bank",
]

#: The filter-file format this module writes and reads.
FORMAT_VERSION = 1

#: Discretisation methods a filter file may name.
METHODS = ("tustin", "zoh")

_REQUIRED_KEYS = (
    "format_version", "case", "params_name", "params_hash", "sample_time", "discretization",
    "inputs", "controls", "faults", "structure_matrix", "residuals",
)
_OPTIONAL_KEYS = ("created_by", "poles_requested")
_RESIDUAL_KEYS = ("name", "order", "poles", "A", "B", "C", "D", "Ad", "Bd", "Cd", "Dd")
_MATRICES = ("A", "B", "C", "D", "Ad", "Bd", "Cd", "Dd")
_HASH = re.compile(r"^[0-9a-f]{64}$")
_POLE_RTOL = 1e-6
_DISC_RTOL = 1e-9
_WHAT = "filter file"


# --------------------------------------------------------------------------- objects


@dataclass(frozen=True, eq=False)
class ResidualFilter:
    """One residual generator of a bank: the continuous filter and its discretisation.

    Attributes
    ----------
    name : str
        Residual (group) name, unique in the bank.
    sys : control.StateSpace
        Continuous-time filter (``dt = 0``), inputs ``z = [y; u]``, p >= 1 outputs.
    sysd : control.StateSpace
        The discrete filter, ``dt`` = the bank's sample time.

    Examples
    --------
    >>> from tvcfdi.tvc import design_bank, load_params
    >>> r = design_bank(load_params(), "case1").residuals[0]
    >>> r.name, r.order, r.poles.real.tolist()
    ('r_omega_m', 1, [-10.0])
    """

    name: str
    sys: ct.StateSpace
    sysd: ct.StateSpace

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.sys.nstates)

    @property
    def n_outputs(self) -> int:
        """Number of residual rows p."""
        return int(self.sys.noutputs)

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of the continuous ``A`` (complex, possibly empty)."""
        return np.linalg.eigvals(np.asarray(self.sys.A, dtype=float)).astype(complex)

    @property
    def residual_names(self) -> tuple[str, ...]:
        """Names of the residual rows: ``name``, or ``name[k]`` when p > 1."""
        if self.n_outputs == 1:
            return (self.name,)
        return tuple(f"{self.name}[{k}]" for k in range(self.n_outputs))


@dataclass(frozen=True, eq=False)
class FilterBank:
    """A bank of residual generators with the metadata of its filter file.

    Construct it with :meth:`from_filters` (which discretises), or read it with
    :func:`load_bank`. The constructor checks the same rules as :func:`load_bank` and raises
    ``ValueError`` naming every broken one.

    Attributes
    ----------
    case, params_name, params_hash : str
        Table 1 case and the parameter set (name and ``content_hash()``) the bank is for.
    sample_time : float
        Seconds, > 0: the ``dt`` of every ``sysd``.
    discretization : {"tustin", "zoh"}
    inputs : tuple of str
        Names of ``z = [y; u]``.
    controls : tuple of str
        The ``u`` names, the last entries of ``inputs``.
    faults : tuple of str
        Fault names, the structure-matrix columns.
    structure_matrix : ndarray of bool, shape (n_r, n_f)
        Read-only; rows are residual rows in bank order.
    residuals : tuple of ResidualFilter
    created_by : str or None
        Writer's version (``"tvcfdi X.Y.Z"``).
    poles_requested : tuple of complex or None
        Design poles asked for at synthesis, kept for the record.

    Examples
    --------
    >>> from tvcfdi.tvc import design_bank, load_params
    >>> p = load_params()
    >>> bank = design_bank(p, "case1")
    >>> bank.n_y, bank.n_u, [r.order for r in bank.residuals]
    (4, 1, [1, 0, 1])
    >>> gen = bank.generator()
    >>> # consistent signals at rest: theta_m = 1, y_a = L_g, i_q = v_q / R_m
    >>> Y = np.tile([1.0, 0.0, p.L_g, 2.0], (3, 1))
    >>> r = gen.run(Y, np.full((3, 1), 2.0 * p.motor.R_m))
    >>> bool(abs(r).max() < 1e-9)   # zero to round-off, from the first sample
    True
    """

    case: str
    params_name: str
    params_hash: str
    sample_time: float
    discretization: str
    inputs: tuple[str, ...]
    controls: tuple[str, ...]
    faults: tuple[str, ...]
    structure_matrix: np.ndarray
    residuals: tuple[ResidualFilter, ...]
    created_by: str | None = None
    poles_requested: tuple[complex, ...] | None = field(default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "controls", tuple(self.controls))
        object.__setattr__(self, "faults", tuple(self.faults))
        object.__setattr__(self, "residuals", tuple(self.residuals))
        if self.poles_requested is not None:
            object.__setattr__(self, "poles_requested",
                               tuple(complex(p) for p in self.poles_requested))
        S = np.array(self.structure_matrix)
        if S.dtype != bool and S.size and np.all((S == 0) | (S == 1)):
            S = S.astype(bool)
        S.setflags(write=False)
        object.__setattr__(self, "structure_matrix", S)
        problems = _bank_problems(self)
        if problems:
            raise ValueError("invalid FilterBank: " + " ".join(p.sentence() for p in problems))

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_filters(
        cls,
        filters: Sequence[ct.StateSpace],
        *,
        names: Sequence[str],
        case: str,
        params: ParameterSet,
        sample_time: float,
        inputs: Sequence[str],
        controls: Sequence[str],
        faults: Sequence[str],
        structure_matrix: Any,
        method: str = "tustin",
        poles_requested: Sequence[complex] | None = None,
    ) -> FilterBank:
        """Build a bank from continuous filters, discretising each at ``sample_time``.

        Parameters
        ----------
        filters : sequence of control.StateSpace
            Continuous-time (``dt = 0``), stable filters with inputs ``z = [y; u]``
            (``len(inputs)`` columns). Transfer functions are converted with ``ct.ss``.
        names : sequence of str
            One unique name per filter.
        case : str
            Table 1 case (``"case1"`` ...).
        params : ParameterSet
            The parameters the filters were synthesised with (name and hash are stored).
        sample_time : float
            Seconds, > 0.
        inputs, controls, faults : sequence of str
            Names of ``z``, of its control tail ``u`` and of the faults.
        structure_matrix : array_like of 0/1, shape (n_r, n_f)
            One row per residual row (all filters' outputs in order), one column per fault.
        method : {"tustin", "zoh"}, optional
            Passed to :func:`tvcfdi.fdi.evaluation.discretize`.
        poles_requested : sequence of complex, optional
            Design poles, kept for the record.

        Returns
        -------
        FilterBank

        Raises
        ------
        ValueError
            For a filter that cannot be discretised (unstable, not continuous, sample rate
            too low) or any broken bank rule.
        """
        if isinstance(filters, (ct.StateSpace, ct.TransferFunction)):
            filters = [filters]
        names = [str(n) for n in names]
        if len(names) != len(filters):
            raise ValueError(f"names = {names!r} is invalid: need one name per filter "
                             f"({len(filters)})")
        if not isinstance(method, str) or method.lower() not in METHODS:
            raise ValueError(f"method = {method!r} is invalid: must be one of {list(METHODS)}")
        method = method.lower()
        inputs = [str(s) for s in inputs]
        residuals = []
        for i, (f, name) in enumerate(zip(filters, names, strict=True)):
            sys = ct.ss(f) if isinstance(f, ct.TransferFunction) else f
            if not isinstance(sys, ct.StateSpace):
                raise ValueError(f"filters[{i}] = {f!r} is invalid: must be a control.StateSpace")
            if sys.dt not in (0, None):
                raise ValueError(f"filters[{i}].dt = {sys.dt!r} is invalid: filters must be "
                                 "continuous-time (dt = 0)")
            try:
                sysd = discretize(sys, sample_time, method=method)
            except ValueError as exc:
                raise ValueError(f"filters[{i}] ({name!r}) cannot be discretised: {exc}") \
                    from exc
            residuals.append(_make_filter(name, sys.A, sys.B, sys.C, sys.D,
                                          sysd.A, sysd.B, sysd.C, sysd.D,
                                          float(sample_time), inputs))
        return cls(
            case=case, params_name=params.name, params_hash=params.content_hash(),
            sample_time=float(sample_time), discretization=method, inputs=tuple(inputs),
            controls=tuple(str(s) for s in controls), faults=tuple(str(s) for s in faults),
            structure_matrix=np.asarray(structure_matrix), residuals=tuple(residuals),
            created_by=f"tvcfdi {__version__}",
            poles_requested=None if poles_requested is None else tuple(poles_requested),
        )

    # ---------------------------------------------------------------- views
    @property
    def n_u(self) -> int:
        """Number of control inputs (tail of ``z``)."""
        return len(self.controls)

    @property
    def n_y(self) -> int:
        """Number of measured outputs (head of ``z``)."""
        return len(self.inputs) - len(self.controls)

    @property
    def n_r(self) -> int:
        """Total number of residual rows."""
        return sum(r.n_outputs for r in self.residuals)

    @property
    def residual_names(self) -> tuple[str, ...]:
        """Names of every residual row, in bank order."""
        return tuple(n for r in self.residuals for n in r.residual_names)

    def generator(self, **kwargs: Any) -> ResidualGenerator:
        """The discrete bank as a :class:`~tvcfdi.fdi.evaluation.ResidualGenerator`.

        Keyword arguments (``x0=``) are passed on.

        Examples
        --------
        >>> import control as ct
        >>> from tvcfdi.tvc.params import load_params
        >>> from tvcfdi.tvc import design_bank
        >>> bank = design_bank(load_params(), "case1")
        >>> gen = bank.generator()
        >>> gen.n_y, gen.n_u, gen.dt, gen.residual_names
        (4, 1, 5e-05, ('r_omega_m', 'r_y_a', 'r_i_q'))
        """
        return ResidualGenerator([r.sysd for r in self.residuals], dt=self.sample_time,
                                 n_y=self.n_y, method=self.discretization,
                                 residual_names=self.residual_names, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of the filter file (plain Python types)."""
        out: dict[str, Any] = {"format_version": FORMAT_VERSION}
        if self.created_by is not None:
            out["created_by"] = self.created_by
        out.update(
            case=self.case, params_name=self.params_name, params_hash=self.params_hash,
            sample_time=float(self.sample_time), discretization=self.discretization,
            inputs=list(self.inputs), controls=list(self.controls), faults=list(self.faults),
            structure_matrix=[[int(v) for v in row] for row in self.structure_matrix],
        )
        if self.poles_requested is not None:
            out["poles_requested"] = _pairs(self.poles_requested)
        out["residuals"] = [
            {"name": r.name, "order": r.order, "poles": _pairs(r.poles),
             **{k: _rows(getattr(r.sys, k)) for k in "ABCD"},
             **{k + "d": _rows(getattr(r.sysd, k)) for k in "ABCD"}}
            for r in self.residuals
        ]
        return out


def _pairs(values: Any) -> list[list[float]]:
    return [[float(complex(v).real), float(complex(v).imag)] for v in values]


def _rows(m: Any) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.asarray(m, dtype=float)]


def _make_filter(name: str, A: Any, B: Any, C: Any, D: Any, Ad: Any, Bd: Any, Cd: Any, Dd: Any,
                 dt: float, inputs: Sequence[str]) -> ResidualFilter:
    A, B, C, D, Ad, Bd, Cd, Dd = (np.array(m, dtype=float) for m in (A, B, C, D, Ad, Bd, Cd, Dd))
    p = D.shape[0]
    outs = [name] if p == 1 else [f"{name}[{k}]" for k in range(p)]
    labels: dict[str, Any] = {"outputs": outs}
    if len(inputs) == B.shape[1] and len(set(inputs)) == len(inputs):
        labels["inputs"] = list(inputs)
    return ResidualFilter(name, ct.ss(A, B, C, D, 0, **labels),
                          ct.ss(Ad, Bd, Cd, Dd, dt, **labels))


# --------------------------------------------------------------------------- rules


# A filter entry below this fraction of its residual's largest fault response is round-off
# (the synthesis refines its null vectors to ~1e-16; see docs/fdi.md).
STRUCTURE_ZERO = 1e-9


def _case_problems(case: object) -> list[Problem]:
    if isinstance(case, str) and case and case not in CASES:
        return [Problem("case", case, f"must be one of the Table 1 cases {list(CASES)}")]
    return []


def _content_problems(case: str, inputs: Sequence[str], controls: Sequence[str],
                      faults: Sequence[str], structure: np.ndarray,
                      systems: Sequence[ct.StateSpace]) -> list[Problem]:
    """The bank must fit its case: its inputs, its faults, and a structure matrix that the
    filters themselves produce (a file edited to claim another signature is rejected)."""
    if case not in CASES:
        return []
    spec = CASES[case]
    want_inputs = [*spec.outputs, "v_q"]
    want_faults = [f"f_{f}" for f in spec.faults]
    problems = []
    if list(inputs) != want_inputs:
        problems.append(Problem("inputs", list(inputs), f"{case} filters take {want_inputs}"))
    if list(controls) != ["v_q"]:
        problems.append(Problem("controls", list(controls), f"{case} filters take ['v_q']"))
    if list(faults) != want_faults:
        problems.append(Problem("faults", list(faults), f"{case} monitors {want_faults}"))
    if problems or structure.shape[1] != len(want_faults):
        return problems
    # A sensor fault f_x adds to input x, so residual i sees it through its own transfer from
    # x: the structure matrix can be read off the filters (weakly: nonzero anywhere).
    columns = [list(inputs).index(f[2:]) for f in want_faults]
    rows = []
    for sys in systems:
        A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
        gains = np.zeros((D.shape[0], len(columns)))
        for w in (0.0, *np.logspace(-2, 5, 8)):
            if A.shape[0]:
                H = C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B[:, columns])
            else:
                H = np.zeros_like(D[:, columns])
            gains = np.maximum(gains, np.abs(H + D[:, columns]))
        scale = gains.max(axis=1, keepdims=True)
        rows.append(gains > STRUCTURE_ZERO * np.where(scale > 0, scale, 1.0))
    produced = np.vstack(rows)
    if produced.shape == structure.shape and not np.array_equal(produced, structure):
        problems.append(Problem("structure_matrix", np.asarray(structure, dtype=int).tolist(),
                                "must be the signature the filters produce, "
                                f"{produced.astype(int).tolist()}"))
    return problems


def _bank_problems(bank: FilterBank) -> list[Problem]:
    """Every rule of a constructed bank (the checks shared with :func:`load_bank`)."""
    problems: list[Problem] = []
    add = problems.append
    for key in ("case", "params_name"):
        v = getattr(bank, key)
        if not isinstance(v, str) or not v:
            add(Problem(key, v, "must be a non-empty string"))
    problems += _case_problems(bank.case)
    try:
        S = np.asarray(bank.structure_matrix, dtype=bool)
        systems = [r.sys for r in bank.residuals]
    except (TypeError, ValueError, AttributeError):
        pass  # malformed parts are reported by the checks below
    else:
        if S.ndim == 2:
            problems += _content_problems(bank.case, bank.inputs, bank.controls, bank.faults,
                                          S, systems)
    if not isinstance(bank.params_hash, str) or not _HASH.match(bank.params_hash):
        add(Problem("params_hash", bank.params_hash,
                    "must be 64 lower-case hex digits (ParameterSet.content_hash())"))
    problems += _sample_time_problems(bank.sample_time)
    if bank.discretization not in METHODS:
        add(Problem("discretization", bank.discretization, f"must be one of {list(METHODS)}"))
    problems += _names_problems("inputs", bank.inputs)
    problems += _names_problems("faults", bank.faults)
    problems += _controls_problems(bank.controls, bank.inputs)
    if not bank.residuals:
        add(Problem("residuals", [], "must hold at least one residual filter"))
    seen: dict[str, int] = {}
    rows = 0
    m = len(bank.inputs)
    for i, r in enumerate(bank.residuals):
        where = f"residuals[{i}]"
        if not isinstance(r, ResidualFilter):
            add(Problem(where, r, "must be a ResidualFilter"))
            continue
        problems += _name_problem(f"{where}.name", r.name, seen, i)
        mats = {k: np.asarray(getattr(r.sys, k), dtype=float) for k in "ABCD"}
        mats.update({k + "d": np.asarray(getattr(r.sysd, k), dtype=float) for k in "ABCD"})
        if r.sys.dt != 0:
            add(Problem(f"{where}.sys.dt", r.sys.dt, "must be 0 (continuous time)"))
        if not (isinstance(r.sysd.dt, (int, float)) and not isinstance(r.sysd.dt, bool)
                and math.isclose(r.sysd.dt, bank.sample_time, rel_tol=1e-12)):
            add(Problem(f"{where}.sysd.dt", r.sysd.dt, "must equal sample_time"))
        shape_probs = _shape_problems(where, mats, m)
        problems += shape_probs
        if not shape_probs:
            problems += _dynamics_problems(where, mats, bank.sample_time, bank.discretization)
        rows += mats["D"].shape[0]
    problems += _structure_problems(bank.structure_matrix, rows, len(bank.faults))
    if bank.poles_requested is not None:
        for k, p in enumerate(bank.poles_requested):
            if not (math.isfinite(p.real) and math.isfinite(p.imag)) or p.real >= 0:
                add(Problem(f"poles_requested[{k}]", [p.real, p.imag],
                            "must be finite with a negative real part"))
    return problems


def _sample_time_problems(dt: Any) -> list[Problem]:
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) \
            or dt <= 0:
        return [Problem("sample_time", dt, "must be a finite number of seconds > 0")]
    return []


def _names_problems(key: str, names: Any) -> list[Problem]:
    if not isinstance(names, (list, tuple)) or not names:
        return [Problem(key, names, "must be a non-empty list of names")]
    out = []
    seen: dict[str, int] = {}
    for k, n in enumerate(names):
        out += _name_problem(f"{key}[{k}]", n, seen, k, key)
    return out


def _name_problem(where: str, name: Any, seen: dict[str, int], i: int,
                  key: str = "residuals") -> list[Problem]:
    if not isinstance(name, str) or not name:
        return [Problem(where, name, "must be a non-empty string")]
    if name in seen:
        first = f"{key}[{seen[name]}].name" if key == "residuals" else f"{key}[{seen[name]}]"
        return [Problem(where, name, f"duplicates {first}; names must be unique")]
    seen[name] = i
    return []


def _controls_problems(controls: Any, inputs: Any) -> list[Problem]:
    if not isinstance(controls, (list, tuple)) or \
            not all(isinstance(c, str) for c in controls):
        return [Problem("controls", controls, "must be a list of names")]
    if not isinstance(inputs, (list, tuple)):
        return []
    n_u = len(controls)
    if n_u >= len(inputs) or tuple(inputs[len(inputs) - n_u:]) != tuple(controls):
        return [Problem("controls", list(controls),
                        f"must be the last entries of inputs {list(inputs)!r} (the u part of "
                        "z = [y; u]), leaving at least one measured output")]
    return []


def _structure_problems(S: Any, n_rows: int, n_faults: int) -> list[Problem]:
    arr = np.asarray(S)
    if arr.ndim != 2 or arr.shape != (n_rows, n_faults):
        return [Problem("structure_matrix", _short(S),
                        f"must have shape ({n_rows}, {n_faults}) (residual rows x faults); "
                        f"got {arr.shape}")]
    if arr.dtype != bool and not np.all((arr == 0) | (arr == 1)):
        return [Problem("structure_matrix", _short(S), "entries must be 0 or 1")]
    return []


def _short(S: Any) -> Any:
    return S.tolist() if isinstance(S, np.ndarray) else S


def _shape_problems(where: str, mats: dict[str, np.ndarray], m: int | None) -> list[Problem]:
    """Shapes: A n x n, B n x m, C p x n, D p x m (p >= 1); the discrete ones alike."""
    A, D = mats["A"], mats["D"]
    n, p = A.shape[0], D.shape[0]
    m = D.shape[1] if m is None else m
    want = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m)}
    dims = {"A": "n x n", "B": "n x m", "C": "p x n", "D": "p x m"}
    out = []
    for k in _MATRICES:
        if mats[k].shape != want[k[0]]:
            out.append(Problem(f"{where}.{k}", f"shape {mats[k].shape}",
                               f"{k} must be {dims[k[0]]}, i.e. {want[k[0]]} (n = {n} states "
                               f"from A, m = {m} inputs, p = {p} residual rows from D)"))
    if p == 0 and not out:
        out.append(Problem(f"{where}.D", "shape (0, m)", "a filter needs p >= 1 residual rows"))
    return out


def _dynamics_problems(where: str, mats: dict[str, np.ndarray], dt: Any,
                       method: Any) -> list[Problem]:
    """Stability of both filters and agreement of the discrete matrices with discretize()."""
    out = []
    A, Ad = mats["A"], mats["Ad"]
    if A.shape[0]:
        s = np.linalg.eigvals(A)
        i = int(np.argmax(s.real))
        if s[i].real >= 0:
            out.append(Problem(f"{where}.A", f"pole {complex(s[i]):.6g}",
                               "the continuous filter must be stable (Re s < 0)"))
        z = np.linalg.eigvals(Ad)
        j = int(np.argmax(np.abs(z)))
        if abs(z[j]) >= 1:
            out.append(Problem(f"{where}.Ad", f"pole {complex(z[j]):.6g}",
                               "the discrete filter must be stable (|z| < 1)"))
    if out or _sample_time_problems(dt) or method not in METHODS:
        return out
    try:
        ref = discretize(tuple(mats[k] for k in "ABCD"), dt, method=method)
    except ValueError as exc:
        return [Problem(where, "A", f"cannot be discretised: {exc}")]
    for k in "ABCD":
        got, exp = mats[k + "d"], np.asarray(getattr(ref, k), dtype=float)
        if got.size == 0:
            continue
        err = float(np.max(np.abs(got - exp)))
        if err > _DISC_RTOL * max(1.0, float(np.max(np.abs(exp)))):
            out.append(Problem(f"{where}.{k}d", f"max deviation {err:.3g}",
                               f"must equal discretize(A, B, C, D, sample_time, "
                               f"method={method!r}) (relative tolerance {_DISC_RTOL:g}); the "
                               "discrete and continuous halves disagree"))
    return out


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
    """Write a bank as a filter file, atomically.

    The JSON is written to a temporary file in the target's directory, flushed and
    ``fsync``-ed, then moved over ``path`` with ``os.replace``: a reader sees the old file or
    the new one, never a partial one, and a failure leaves the old file as it was (the
    temporary file is removed).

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
    >>> import tempfile, control as ct
    >>> from tvcfdi.tvc.params import load_params
    >>> from tvcfdi.tvc import design_bank
    >>> bank = design_bank(load_params(), "case1")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = save_bank(bank, Path(d) / "bank.json")
    ...     text = out.read_text()
    >>> text.splitlines()[1]
    '  "format_version": 1,'
    """
    path = Path(path)
    data = bank.to_dict()
    try:
        mode = path.stat().st_mode & 0o777
    except OSError:
        mode = 0o644
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            _write(fh, data)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:  # make the rename durable; not possible on every platform
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass
    return path


# --------------------------------------------------------------------------- reading


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _matrix(where: str, value: Any, cols: int | None,
            problems: list[Problem]) -> np.ndarray | None:
    """A list of rows of finite numbers; ``[]`` is a matrix with no rows (and ``cols``)."""
    if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
        problems.append(Problem(where, value, "must be a matrix: a list of rows (lists)"))
        return None
    if not value:
        return np.zeros((0, cols or 0))
    widths = {len(r) for r in value}
    if len(widths) != 1:
        problems.append(Problem(where, f"row lengths {[len(r) for r in value]}",
                                "must be rectangular (every row the same length)"))
        return None
    for i, row in enumerate(value):
        for j, v in enumerate(row):
            if not _is_number(v):
                problems.append(Problem(f"{where}[{i}][{j}]", v, "must be a number"))
                return None
            if not math.isfinite(v):
                problems.append(Problem(f"{where}[{i}][{j}]", v, "must be finite"))
                return None
    return np.array(value, dtype=float).reshape(len(value), widths.pop())


def _pole_list(where: str, value: Any, problems: list[Problem]) -> list[complex] | None:
    if not isinstance(value, list) or not all(
            isinstance(p, list) and len(p) == 2 and all(_is_number(x) and math.isfinite(x)
                                                        for x in p) for p in value):
        problems.append(Problem(where, value, "must be a list of [re, im] pairs of finite "
                                "numbers"))
        return None
    return [complex(p[0], p[1]) for p in value]


def _keys(where: str, obj: dict[str, Any], required: Sequence[str], optional: Sequence[str],
          problems: list[Problem]) -> None:
    prefix = f"{where}." if where else ""
    for k in required:
        if k not in obj:
            problems.append(Problem(f"{prefix}{k}", MISSING, "is required"))
    known = set(required) | set(optional)
    for k in obj:
        if k not in known:
            problems.append(Problem(f"{prefix}{k}", obj[k],
                                    f"unknown key; known keys are {sorted(known)}"))


def _match_poles(stored: list[complex], computed: np.ndarray) -> bool:
    """Each stored pole within 1e-6 max(1, |p|) of a distinct eigenvalue (nearest first)."""
    if len(stored) != computed.size:
        return False
    left = list(np.sort_complex(computed))
    for p in sorted(stored, key=lambda c: (c.real, c.imag)):
        d = [abs(p - q) for q in left]
        k = int(np.argmin(d))
        if d[k] > _POLE_RTOL * max(1.0, abs(p)):
            return False
        left.pop(k)
    return True


def _parse_residual(i: int, entry: Any, m: int | None, problems: list[Problem]
                    ) -> tuple[Any, dict[str, np.ndarray]] | None:
    where = f"residuals[{i}]"
    if not isinstance(entry, dict):
        problems.append(Problem(where, entry, "must be an object"))
        return None
    _keys(where, entry, _RESIDUAL_KEYS, (), problems)
    before = len(problems)
    mats: dict[str, np.ndarray] = {}
    for k in ("D", "Dd", "A", "B", "C", "Ad", "Bd", "Cd"):
        if k in entry:
            # an empty B has no row to show its width: m, else the width of D
            cols = (m if m is not None else mats["D"].shape[1] if "D" in mats else None) \
                if k[0] == "B" else None
            arr = _matrix(f"{where}.{k}", entry[k], cols, problems)
            if arr is not None:
                mats[k] = arr
    if len(mats) != len(_MATRICES):
        return None
    # C and Ad/Cd of a static filter: [] has no columns to show; fix them from A.
    n = mats["A"].shape[0]
    for k in ("C", "Cd"):
        if mats[k].size == 0 and mats[k].shape[0] == 0:
            mats[k] = np.zeros((0, n))
    for k in ("A", "Ad"):
        if mats[k].shape[0] == 0:
            mats[k] = np.zeros((0, 0))
    shape_probs = _shape_problems(where, mats, m)
    problems += shape_probs
    if "order" in entry:
        order = entry["order"]
        if isinstance(order, bool) or not isinstance(order, int) or order < 0:
            problems.append(Problem(f"{where}.order", order, "must be an integer >= 0"))
        elif order != n:
            problems.append(Problem(f"{where}.order", order,
                                    f"must be the number of states, the size of A ({n})"))
    if "poles" in entry:
        stored = _pole_list(f"{where}.poles", entry["poles"], problems)
        if stored is not None and not shape_probs:
            computed = np.linalg.eigvals(mats["A"]) if n else np.zeros(0, complex)
            if not _match_poles(stored, computed):
                shown = [[round(float(z.real), 6), round(float(z.imag), 6)]
                         for z in np.sort_complex(computed)]
                problems.append(Problem(
                    f"{where}.poles", entry["poles"],
                    f"must be the eigenvalues of A, {shown}, each within {_POLE_RTOL:g} "
                    "max(1, |p|)"))
    if len(problems) > before or shape_probs:
        return None
    return entry.get("name"), mats


def load_bank(path: str | os.PathLike[str], params: ParameterSet | None = None) -> FilterBank:
    """Read and validate a filter file.

    Parameters
    ----------
    path : str or path-like
    params : ParameterSet, optional
        When given, the file's ``params_hash`` must be ``params.content_hash()``: the bank was
        synthesised for these parameters.

    Returns
    -------
    FilterBank

    Raises
    ------
    tvcfdi.errors.InputError
        One paragraph naming the file and, for every broken rule found, the field (dotted and
        indexed, e.g. ``residuals[1].Ad``), its value and the rule (see the module docstring).

    Examples
    --------
    >>> import json, tempfile, control as ct
    >>> from tvcfdi.tvc.params import load_params
    >>> from tvcfdi.tvc import design_bank
    >>> bank = design_bank(load_params(), "case1")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = save_bank(bank, Path(d) / "bank.json")
    ...     back = load_bank(f, params=load_params())
    ...     data = json.loads(f.read_text()); data["format_version"] = 2
    ...     _ = f.write_text(json.dumps(data))
    ...     try:
    ...         load_bank(f)
    ...     except InputError as err:
    ...         msg = str(err)
    >>> bool((back.residuals[0].sysd.A == bank.residuals[0].sysd.A).all())
    True
    >>> msg.split(": ", 1)[1]
    "field 'format_version' = 2: this tvcfdi reads format_version 1."
    """
    source = str(path)

    def fail(problems: list[Problem]) -> InputError:
        return InputError(source, problems, what=_WHAT)

    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise fail([Problem("", MISSING, f"cannot be read: not UTF-8 text ({exc.reason})")]) \
            from exc
    except OSError as exc:
        raise fail([Problem("", MISSING, f"cannot be read: {exc.strerror or exc}")]) from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise fail([Problem("", MISSING, f"is not valid JSON: {exc.msg} at line {exc.lineno} "
                            f"column {exc.colno}")]) from exc
    except RecursionError as exc:
        raise fail([Problem("", MISSING, "is not valid JSON: nested too deeply")]) from exc
    if not isinstance(data, dict):
        raise fail([Problem("", MISSING, f"must hold a JSON object, not a "
                            f"{type(data).__name__}")])

    # The version decides how the rest reads: report it alone.
    version = data.get("format_version", MISSING)
    if isinstance(version, bool) or not isinstance(version, int) or version != FORMAT_VERSION:
        raise fail([Problem("format_version", version,
                            f"this tvcfdi reads format_version {FORMAT_VERSION}")])

    problems: list[Problem] = []
    add = problems.append
    _keys("", data, _REQUIRED_KEYS, _OPTIONAL_KEYS, problems)
    get = data.get

    for key in ("case", "params_name"):
        if key in data and (not isinstance(data[key], str) or not data[key]):
            add(Problem(key, data[key], "must be a non-empty string"))
    if isinstance(data.get("case"), str) and data["case"]:
        problems += _case_problems(data["case"])
    if "created_by" in data and not isinstance(data["created_by"], str):
        add(Problem("created_by", data["created_by"], "must be a string"))
    h = get("params_hash")
    if "params_hash" in data:
        if not isinstance(h, str) or not _HASH.match(h):
            add(Problem("params_hash", h,
                        "must be 64 lower-case hex digits (ParameterSet.content_hash())"))
        elif params is not None and h != params.content_hash():
            add(Problem("params_hash", h[:12],
                        f"the bank was synthesised for parameters "
                        f"'{get('params_name')}' (hash {h[:12]}) but the given parameter set "
                        f"'{params.name}' has hash {params.content_hash()[:12]}; re-run "
                        f"`tvcfdi synthesize` with these parameters"))
    dt = get("sample_time")
    if "sample_time" in data:
        problems += _sample_time_problems(dt)
    method = get("discretization")
    if "discretization" in data and method not in METHODS:
        add(Problem("discretization", method, f"must be one of {list(METHODS)}"))

    inputs = get("inputs")
    m = None
    if "inputs" in data:
        in_probs = _names_problems("inputs", inputs)
        problems += in_probs
        if not in_probs:
            m = len(inputs)
    if "faults" in data:
        problems += _names_problems("faults", get("faults"))
    if "controls" in data:
        problems += _controls_problems(get("controls"), inputs if m is not None else None)
    poles_req = None
    if "poles_requested" in data:
        poles_req = _pole_list("poles_requested", data["poles_requested"], problems)
        for k, p in enumerate(poles_req or ()):
            if p.real >= 0:
                add(Problem(f"poles_requested[{k}]", [p.real, p.imag],
                            "must have a negative real part"))

    parsed: list[tuple[Any, dict[str, np.ndarray]] | None] = []
    entries = get("residuals")
    if "residuals" in data:
        if not isinstance(entries, list) or not entries:
            add(Problem("residuals", entries, "must be a non-empty list of residual objects"))
        else:
            parsed = [_parse_residual(i, e, m, problems) for i, e in enumerate(entries)]
            seen: dict[str, int] = {}
            for i, e in enumerate(entries):
                if isinstance(e, dict) and "name" in e:
                    problems += _name_problem(f"residuals[{i}].name", e["name"], seen, i)

    good = [p for p in parsed if p is not None]
    dt_ok = "sample_time" in data and not _sample_time_problems(dt)
    if len(good) == len(parsed) and parsed:
        rows = sum(p[1]["D"].shape[0] for p in good)
        S = get("structure_matrix")
        faults = get("faults")
        if "structure_matrix" in data and isinstance(faults, list):
            s_probs = _structure_json_problems(S, rows, len(faults))
            problems += s_probs
    for i, p in enumerate(parsed):
        if p is not None:
            problems += _dynamics_problems(f"residuals[{i}]", p[1], dt if dt_ok else None,
                                           method)
    if problems:
        raise fail(problems)

    residuals = tuple(_make_filter(name, *(mats[k] for k in _MATRICES), float(dt), inputs)
                      for name, mats in good)
    content = _content_problems(data["case"], inputs, data["controls"], data["faults"],
                                np.array(data["structure_matrix"], dtype=bool),
                                [r.sys for r in residuals])
    if content:
        raise fail(content)
    try:
        return FilterBank(
            case=data["case"], params_name=data["params_name"], params_hash=h,
            sample_time=float(dt), discretization=method, inputs=tuple(inputs),
            controls=tuple(data["controls"]), faults=tuple(data["faults"]),
            structure_matrix=np.array(data["structure_matrix"], dtype=bool),
            residuals=residuals, created_by=data.get("created_by"),
            poles_requested=None if poles_req is None else tuple(poles_req),
        )
    except ValueError as exc:  # a rule the checks above missed: still one paragraph
        raise fail([Problem("", MISSING, str(exc))]) from exc


def _structure_json_problems(S: Any, n_rows: int, n_faults: int) -> list[Problem]:
    if not isinstance(S, list) or not all(isinstance(r, list) for r in S):
        return [Problem("structure_matrix", S, "must be a list of rows of 0/1")]
    for i, row in enumerate(S):
        for j, v in enumerate(row):
            if isinstance(v, bool) or v not in (0, 1) or not isinstance(v, int):
                return [Problem(f"structure_matrix[{i}][{j}]", v, "entries must be 0 or 1")]
    shape = (len(S), len(S[0]) if S else n_faults)
    if len({len(r) for r in S}) > 1 or shape != (n_rows, n_faults):
        return [Problem("structure_matrix", f"rows of lengths {[len(r) for r in S]}",
                        f"must have shape ({n_rows}, {n_faults}) (one row per residual row, "
                        "one column per fault)")]
    return []
