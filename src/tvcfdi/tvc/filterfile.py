"""The TVC binding of filter files: what a bank for an EMA-TVC axis must look like.

The filter-file format itself is generic (:mod:`tvcfdi.runtime.filterfile`, version 2). A TVC
bank adds these rules, checked by :func:`load_bank` and :func:`tvc_problems`:

* its measured inputs are TVC sensors (``theta_m, omega_m, y_a, i_q, F_e``) and its only
  control is the quadrature voltage ``v_q``;
* each fault is an additive sensor fault named ``f_<sensor>`` on a measured input;
* ``design.case``, when given, is a Table 1 case, and the bank takes exactly that case's
  outputs and monitors exactly its faults;
* given a parameter set, ``design.params_hash`` must be its content hash, and the filters must
  do what they claim on the model built from those parameters (:func:`model_problems`): be
  decoupled from ``v_q`` and ``d`` and produce the structure matrix. A hash is only a label;
  this check is the proof.

Banks for custom sensor sets (``synthesis_model(outputs=...)``) carry no case and pass every
other rule.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from tvcfdi.errors import InputError, Problem
from tvcfdi.runtime.filterfile import (
    FORMAT_VERSION,
    STRUCTURE_ZERO,
    DesignInfo,
    FilterBank,
    ResidualFilter,
    save_bank,
)
from tvcfdi.runtime.filterfile import load_bank as load_generic_bank
from tvcfdi.transfer import structure_rows
from tvcfdi.tvc.model import CASES, SENSORS
from tvcfdi.tvc.params import HASH_LABEL_LENGTH, HASH_SCHEME

if TYPE_CHECKING:
    from tvcfdi.tvc.params import ParameterSet

__all__ = [
    "CONTROL",
    "DECOUPLING_RTOL",
    "FORMAT_VERSION",
    "FilterBank",
    "ResidualFilter",
    "design_info",
    "load_bank",
    "model_problems",
    "save_bank",
    "tvc_problems",
]

#: The control input of every TVC bank: the quadrature voltage.
CONTROL = "v_q"

#: A residual is decoupled from v_q and d on the model when its response to them stays below
#: this fraction of the terms that cancel in it, ``|Q_y| |G| + |Q_u|``, at every test frequency.
#: Designed banks reach 1e-14 (docs/fdi.md); the filters of another parameter set miss by O(1).
DECOUPLING_RTOL = 1e-7



def design_info(params: ParameterSet, *, case: str | None = None, disturbance: str = "motor",
                back_emf: bool = False, poles: Sequence[complex] | None = None,
                fd_freq: Sequence[float] = (0.0,)) -> DesignInfo:
    """The ``design`` block of a TVC bank synthesised with ``params``.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> info = design_info(load_params(), case="case1", poles=[-10.0])
    >>> info.case, info.params_name, info.poles_requested
    ('case1', 'callisto_class', [[-10.0, 0.0]])
    """
    return DesignInfo(
        params_name=params.name, params_hash=params.content_hash(), case=case,
        disturbance=disturbance, back_emf=back_emf,
        poles_requested=None if poles is None else [[float(complex(p).real),
                                                     float(complex(p).imag)] for p in poles],
        fd_freq=[float(w) for w in fd_freq])


def tvc_problems(bank: FilterBank, params: ParameterSet | None = None) -> list[Problem]:
    """Every TVC rule the bank breaks (the module docstring), as problems to report.

    Examples
    --------
    >>> from tvcfdi.tvc import design_bank, load_params
    >>> tvc_problems(design_bank(load_params(), "case1"))
    []
    """
    problems: list[Problem] = []
    if list(bank.controls) != [CONTROL]:
        problems.append(Problem("controls", list(bank.controls),
                                f"a TVC bank's only control is {CONTROL!r}"))
    for k, name in enumerate(bank.outputs):
        if name not in SENSORS:
            problems.append(Problem(f"inputs[{k}]", name, f"must be a TVC sensor, one of "
                                    f"{list(SENSORS)}"))
    for k, (fault, sensor) in enumerate(zip(bank.faults, bank.fault_sensors, strict=True)):
        if sensor is None or fault != f"f_{sensor}":
            problems.append(Problem(f"faults[{k}]", fault, "a TVC fault is an additive sensor "
                                    "fault named f_<sensor> with 'sensor' set to that measured "
                                    "input"))
    case = bank.case
    if case is not None:
        if case not in CASES:
            problems.append(Problem("design.case", case, f"must be one of the Table 1 cases "
                                    f"{list(CASES)} (leave it out for a custom sensor set)"))
        else:
            spec = CASES[case]
            if list(bank.outputs) != list(spec.outputs):
                problems.append(Problem("inputs", list(bank.inputs), f"{case} filters take "
                                        f"{[*spec.outputs, CONTROL]}"))
            want = [f"f_{f}" for f in spec.faults]
            if list(bank.faults) != want:
                problems.append(Problem("faults", list(bank.faults), f"{case} monitors {want}"))
    scheme = bank.design.params_hash_scheme if bank.design is not None else None
    if params is not None and bank.params_hash != params.content_hash(scheme or HASH_SCHEME):
        have = bank.params_hash[:HASH_LABEL_LENGTH] if bank.params_hash else "none"
        problems.append(Problem(
            "design.params_hash", have,
            f"the bank was synthesised for parameters '{bank.params_name}' (hash {have}) but "
            f"the given parameter set '{params.name}' has hash {params.hash_label()}; "
            "re-run `tvcfdi synthesize` with these parameters"))
    return problems


def _response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, w: float
              ) -> np.ndarray:
    if A.shape[0] == 0:
        return D.astype(complex)
    return C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D


def model_problems(bank: FilterBank, params: ParameterSet) -> list[Problem]:
    """Whether the filters decouple v_q and d and give their structure on the model of ``params``.

    The model is :func:`tvcfdi.tvc.synthesis_model` for the bank's outputs and sensor faults,
    with the disturbance placement and back-EMF of its ``design`` block (default: motor, no
    back-EMF). On a grid from two decades below the slowest pole of the model and the filters to
    two decades above the fastest, each residual row ``r = Q_y y + Q_u v_q`` must satisfy

    * decoupling: ``|Q_y G_u + Q_u| <= DECOUPLING_RTOL (||Q_y|| ||G_u|| + |Q_u|)`` and
      ``|Q_y G_d| <= DECOUPLING_RTOL ||Q_y|| ||G_d||`` at every frequency (2-norms over the
      outputs);
    * structure: the faults that ``Q_y G_f`` responds to by the one structure rule
      (:func:`tvcfdi.transfer.structure_rows`, at the generic filter-file check's threshold
      ``STRUCTURE_ZERO``) are the ones of its structure-matrix row.

    Examples
    --------
    >>> from tvcfdi.tvc import design_bank, load_params
    >>> model_problems(design_bank(load_params(), "case1"), load_params())
    []
    >>> problems = model_problems(design_bank(load_params("vega_p80_class"), "case1"),
    ...                           load_params())
    >>> sorted({p.rule.split(":")[0] for p in problems})   # designed for other parameters
    ['not decoupled from d on the model of callisto_class', 'not decoupled from v_q on the \
model of callisto_class']
    """
    from tvcfdi.tvc.model import synthesis_model

    design = bank.design
    disturbance = (design.disturbance if design and design.disturbance else "motor")
    back_emf = bool(design.back_emf) if design and design.back_emf is not None else False
    sensors = [s for s in bank.fault_sensors if s is not None]
    plant = synthesis_model(params, outputs=list(bank.outputs), faults=sensors,
                            disturbance=disturbance, back_emf=back_emf)  # type: ignore[arg-type]
    Ap, Bp, Cp, Dp = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    labels = list(plant.input_labels)
    u, d = labels.index(CONTROL), labels.index("d")
    fault_cols = [labels.index(f"f_{s}") if s is not None else None for s in bank.fault_sensors]
    sizes = [abs(z) for z in np.linalg.eigvals(Ap)]
    for r in bank.residuals:
        sizes += [abs(z) for z in r.poles]
    sizes = [x for x in sizes if x > 0] or [1.0]
    grid = np.logspace(np.log10(min(sizes)) - 2, np.log10(max(sizes)) + 2, 60)
    n_y = bank.n_y
    problems: list[Problem] = []
    row = 0
    for i, r in enumerate(bank.residuals):
        A, B, C, D = r.continuous
        worst_u = worst_d = 0.0
        for w in grid:
            Q = _response(A, B, C, D, w)
            G = _response(Ap, Bp, Cp, Dp, w)
            Qy, Qu = Q[:, :n_y], Q[:, n_y:]
            Ru = Qy @ G[:, [u]] + Qu
            Rd = Qy @ G[:, [d]]
            # the size of the terms that cancel: |Q_y| |G| with vector norms, so that an output
            # the model does not couple to d (G entry ~ round-off) cannot make a 0/0 ratio
            size_q = np.linalg.norm(Qy, axis=1, keepdims=True)
            scale_u = size_q * np.linalg.norm(G[:, u]) + np.abs(Qu)
            scale_d = size_q * np.linalg.norm(G[:, d])
            worst_u = max(worst_u, float(np.max(np.abs(Ru) / np.maximum(scale_u, 1e-300))))
            worst_d = max(worst_d, float(np.max(np.abs(Rd) / np.maximum(scale_d, 1e-300))))
        where = f"residuals[{i}]"
        for name, worst in ((CONTROL, worst_u), ("d", worst_d)):
            if worst > DECOUPLING_RTOL:
                problems.append(Problem(where, r.name, f"not decoupled from {name} on the model "
                                        f"of {params.name}: relative residual response "
                                        f"{worst:.3g} > {DECOUPLING_RTOL:g}; the filters were "
                                        "designed for other parameters or another model"))
        known = [j for j, col in enumerate(fault_cols) if col is not None]
        if known and not any(p.field == where for p in problems):
            # R_f = Q_y G_f in series, judged by the one structure rule (tvcfdi.transfer) at the
            # filter-file check's threshold (physical units, see tvcfdi.runtime.structure)
            cols = [fault_cols[j] for j in known]
            By, Dy = B[:, :n_y], D[:, :n_y]
            n_p, n_q = Ap.shape[0], A.shape[0]
            Af = np.block([[Ap, np.zeros((n_p, n_q))], [By @ Cp, A]])
            Bf = np.vstack([Bp[:, cols], By @ Dp[:, cols]])
            produced = structure_rows(Af, Bf, np.hstack([Dy @ Cp, C]), Dy @ Dp[:, cols],
                                      fd_tol=STRUCTURE_ZERO)
            claimed = bank.structure_matrix[row:row + r.n_outputs][:, known]
            if not np.array_equal(produced, claimed):
                seen = [bank.faults[j] for j, on in zip(known, produced.any(axis=0), strict=True)
                        if on]
                said = [bank.faults[j] for j, on in zip(known, claimed.any(axis=0), strict=True)
                        if on]
                problems.append(Problem(where, r.name, f"on the model of {params.name} it "
                                        f"responds to {seen}, not to the structure-matrix "
                                        f"row's {said}"))
        row += r.n_outputs
    return problems


def load_bank(path: str | os.PathLike[str], params: ParameterSet | None = None) -> FilterBank:
    """Read a filter file and check it as a TVC bank (the generic rules, then the TVC ones).

    Parameters
    ----------
    path : str or path-like
        A filter file of any known version (version 1 files are migrated).
    params : ParameterSet, optional
        When given, the bank must have been synthesised for these parameters: the hash must
        match and the filters must decouple and isolate on their model (:func:`model_problems`).

    Raises
    ------
    tvcfdi.errors.InputError
        One paragraph naming the file and every broken rule.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from tvcfdi.tvc import design_bank, load_params
    >>> bank = design_bank(load_params(), "case1")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     back = load_bank(save_bank(bank, Path(d) / "bank.json"), params=load_params())
    >>> back.case, [r.order for r in back.residuals]
    ('case1', [1, 0, 1])
    """
    bank = load_generic_bank(path)
    problems = tvc_problems(bank, params)
    if params is not None and not problems:
        problems = model_problems(bank, params)
    if problems:
        raise InputError(str(path), problems, what="filter file")
    return bank
