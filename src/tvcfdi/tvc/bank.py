"""The TVC residual-generator bank: nullspace synthesis of one filter per monitored sensor.

:func:`design_bank` builds the synthesis model of a Table 1 case, solves the exact fault
detection and isolation problem with :func:`tvcfdi.fdi.efdisyn` (by default the identity
specification, strong detection at DC, filter poles at -10 rad/s as in the paper's Section 4.2)
and discretises the bank at the ACC rate into a :class:`tvcfdi.tvc.filterfile.FilterBank`,
ready to be saved as a versioned filter file.
"""

from __future__ import annotations

from collections.abc import Sequence

import control as ct
import numpy as np

from tvcfdi.fdi import FDISynthesisError, efdisyn, fdichkspec, fdimodset
from tvcfdi.tvc.filterfile import FilterBank
from tvcfdi.tvc.model import CASES, dc_gains, synthesis_model
from tvcfdi.tvc.params import ParameterSet

DEFAULT_POLES = (-10.0,)


class NumericalSynthesisError(RuntimeError):
    """The specification is achievable (the structural analysis says so) but the numerical
    synthesis failed its own checks: a defect or a limit of the numerics, not of the input."""


def check_poles(poles: Sequence[complex]) -> list[complex]:
    """Validate requested filter poles: finite, stable and closed under conjugation.

    Raises
    ------
    ValueError
        Naming the offending pole and the rule.

    Examples
    --------
    >>> check_poles([-5 + 3j, -5 - 3j])
    [(-5+3j), (-5-3j)]
    >>> check_poles([-1 + 2j])
    Traceback (most recent call last):
    ...
    ValueError: pole -1+2j has no conjugate -1-2j in the list: the pole set must be self-conjugate
    """
    out = [complex(p) for p in poles]
    if not out:
        raise ValueError("the pole list is empty: give at least one pole, e.g. -10")
    for p in out:
        if not np.isfinite(p.real) or not np.isfinite(p.imag):
            raise ValueError(f"pole {p} is not finite")
        if p.real >= 0:
            raise ValueError(f"pole {_show(p)} is not stable: every pole needs a negative real "
                             "part")
    for p in out:
        if p.imag != 0:
            mates = sum(1 for q in out if abs(q - p.conjugate()) <= 1e-12 * max(1, abs(p)))
            twins = sum(1 for q in out if abs(q - p) <= 1e-12 * max(1, abs(p)))
            if mates != twins:
                raise ValueError(f"pole {_show(p)} has no conjugate {_show(p.conjugate())} in "
                                 "the list: the pole set must be self-conjugate")
    return out


def _measured_minus_estimated(q: ct.StateSpace, inputs: list[str], sensors: Sequence[str],
                              row: np.ndarray) -> ct.StateSpace:
    """Fix the sign the nullspace leaves free: a positive bias on the monitored sensor with the
    largest DC gain drives the residual positive, as in r = measured - estimated."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (q.A, q.B, q.C, q.D))
    dc = dc_gains(q)
    gains = [dc[0, inputs.index(sensor)] if flag else 0.0
             for sensor, flag in zip(sensors, row, strict=True)]
    sign = -1.0 if gains[int(np.argmax(np.abs(gains)))] < 0 else 1.0
    return ct.ss(A, B, sign * C, sign * D)


def _show(p: complex) -> str:
    return f"{p.real:g}" if p.imag == 0 else f"{p.real:g}{p.imag:+g}j"


def design_bank(
    params: ParameterSet,
    case: str = "case1",
    *,
    poles: Sequence[complex] = DEFAULT_POLES,
    rate: float | None = None,
    method: str = "tustin",
    structure: np.ndarray | None = None,
    disturbance: str = "motor",
    back_emf: bool = False,
) -> FilterBank:
    """Synthesise and discretise the residual-generator bank of a Table 1 case.

    Parameters
    ----------
    params
        Parameter set.
    case
        ``"case1"`` ... ``"case5"``.
    poles
        Desired filter poles [rad/s] (stable, self-conjugate). Each least-order filter takes as
        many of them as its order needs (:func:`tvcfdi.fdi.efdisyn`).
    rate
        Sample rate [Hz] of the discrete bank; default the current-loop rate
        ``params.controller.current_rate``. The current residual compares ``i_q`` with the
        voltage ``v_q``, which the current loop changes at that rate: sampled slower, the
        voltage aliases (on the linear loop of the tests, with a 3 mm / 1.5 Hz stroke command,
        the Tustin bank's current residual deviates from the continuous one by 5.6 mA at 20 kHz,
        0.19 A at 2 kHz and 1.6 A at 1 kHz, against a 0.75 A threshold at 5 % of the current
        range). A bank of total order 2 costs nothing at 20 kHz.
    method
        ``"tustin"`` (default) or ``"zoh"`` (:func:`tvcfdi.fdi.evaluation.discretize`).
    structure
        Specification SFDI (rows residuals, columns faults); default the identity, i.e. one
        residual isolating each fault, with strong detection at DC.

    Raises
    ------
    tvcfdi.fdi.FDISynthesisError
        If the specification is not achievable for this case (e.g. the identity in case 2).
    NumericalSynthesisError
        If it is achievable but the numerical synthesis fails its own checks.
    ValueError
        For an unknown case, bad poles, or a rate below twice the fastest filter pole.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> bank = design_bank(load_params(), "case1")
    >>> [r.order for r in bank.residuals]
    [1, 0, 1]
    """
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}: choose from {', '.join(CASES)}")
    poles = check_poles(poles)
    if rate is None:
        rate = params.controller.current_rate
    if not np.isfinite(rate) or rate <= 0:
        raise ValueError(f"rate = {rate} Hz must be a positive, finite sample rate")
    spec = CASES[case]
    sys = synthesis_model(params, case=case, disturbance=disturbance, back_emf=back_emf)
    faults = [f"f_{f}" for f in spec.faults]
    model = fdimodset(sys, controls=["v_q"], disturbances=["d"], faults=faults)
    if structure is None:
        structure = np.eye(len(faults), dtype=int)
    structure = np.atleast_2d(np.asarray(structure, dtype=int))
    try:
        Qs, _, infos = efdisyn(model, structure, poles=poles, fd_freq=0.0)
    except FDISynthesisError as error:
        rdims, _, _ = fdichkspec(model, structure, fd_freq=0.0)
        infeasible = [i for i, r in enumerate(np.ravel(rdims)) if r <= 0]
        if infeasible:
            raise FDISynthesisError(
                f"the specification is not achievable for {case}: rows {infeasible} of "
                f"{structure.tolist()} have no residual generator ({error}); run "
                "'tvcfdi analyze' to see the achievable signatures") from None
        fastest = max(abs(p) for p in poles)
        raise NumericalSynthesisError(
            f"{case}: every row of {structure.tolist()} is achievable, but the numerical "
            f"synthesis failed: {error}. Poles far from the plant's own frequencies cost "
            f"accuracy like (|p|/w)^order (the fastest requested is {fastest:g} rad/s): try "
            "slower poles") from None
    names = [f"r_{spec.faults[int(np.argmax(row))]}" if row.sum() == 1 else f"r{i + 1}"
             for i, row in enumerate(structure)]
    inputs = [*spec.outputs, "v_q"]
    filters = [_measured_minus_estimated(q.sys, inputs, spec.faults, row)
               for q, row in zip(Qs, structure, strict=True)]
    achieved = np.vstack([np.asarray(info.S, dtype=int) for info in infos])
    return FilterBank.from_filters(
        filters, names=names, case=case, params=params, sample_time=1.0 / rate,
        inputs=inputs, controls=["v_q"], faults=faults,
        structure_matrix=achieved, method=method,
        poles_requested=poles,
    )
