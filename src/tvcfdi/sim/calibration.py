"""The default online bank of the high-fidelity simulator, with thresholds from a fault-free run.

``tvcfdi simulate`` without ``--filters`` runs this bank: the case-1 bank (residuals for
``omega_m``, ``y_a``, ``i_q``) designed for the parameter set *with* the back-EMF term that the
nonlinear plant has (the paper's Eq. 8 leaves it out, and a residual without it sees
``k_t omega_m / R_m``, about 100 A on the reference run, as a current fault), and the decision
logic calibrated the way a test engineer sets thresholds: ``margin`` times the largest
residual of a fault-free run of the ``paper-reference`` scenario (Fig. 5), with a noise
realisation of its own (:data:`CALIBRATION_SEED`, distinct from the seeds users run with).

Why not the paper's range policy (3-10 % of the normal operating range) by default: on the
full +-35 mm stroke that is 2.1-7 mm for ``y_a``, so the 1 mm bias the validation asks to see
cannot cross it. The range policy stays one option away (``tvcfdi simulate --thresholds
range``, or a filter file from ``tvcfdi synthesize``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tvcfdi.tvc.params import ParameterSet

__all__ = ["CALIBRATION_MARGIN", "CALIBRATION_PERSISTENCE", "CALIBRATION_SEED", "default_bank"]

CALIBRATION_SEED = 99991
"""Seed of the fault-free calibration run (its sensor noise), apart from the users' seeds."""
CALIBRATION_MARGIN = 2.0
"""Thresholds are this many times the calibration run's peak |r|."""
CALIBRATION_PERSISTENCE = 3
"""Samples a residual must stay above its threshold before it alarms."""


def default_bank(params: ParameterSet, *, thresholds: str = "data",
                 margin: float = CALIBRATION_MARGIN,
                 persistence: int = CALIBRATION_PERSISTENCE,
                 fraction: float = 0.05, speed_from_angle: bool = False) -> Any:
    """The case-1 bank with back-EMF for ``params`` and its decision logic.

    Parameters
    ----------
    params : ParameterSet
        The plant the bank is designed for (and calibrated on).
    thresholds : {"data", "range"}
        ``"data"``: ``margin`` times the peaks of a fault-free ``paper-reference`` run of
        ``params`` (20 s of simulation, about 2 s of wall time). ``"range"``: the paper's
        policy, ``fraction`` of each sensor's operating range
        (:func:`tvcfdi.tvc.range_decision`).
    margin, persistence, fraction : see above.
    speed_from_angle : bool
        Whether the calibration run measures the speed as the differentiated resolver angle
        (:class:`tvcfdi.sim.sensors.SensorOptions`), as the runs it will monitor do: its
        quantisation noise is what the speed residual's threshold must allow for.

    Returns
    -------
    tvcfdi.runtime.FilterBank
        With a ``decision`` block whose policy records how its thresholds were set.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> bank = default_bank(load_params(), thresholds="range")
    >>> bank.residual_names, bank.decision.policy.kind
    (('r_omega_m', 'r_y_a', 'r_i_q'), 'range')
    """
    from tvcfdi.tvc import design_bank, range_decision

    bank = design_bank(params, "case1", back_emf=True)
    if thresholds == "range":
        return bank.with_decision(range_decision(bank, params, fraction=fraction,
                                                 persistence=persistence))
    if thresholds != "data":
        raise ValueError(f"thresholds must be 'data' or 'range', not {thresholds!r}")
    from tvcfdi.runtime import thresholds_from_data
    from tvcfdi.sim.highfidelity import SimulationOptions, simulate
    from tvcfdi.sim.scenarios import built_in

    # the kernel needs a decision block to run the bank; a provisional one records the residuals
    provisional = bank.with_decision(range_decision(bank, params, persistence=persistence))
    from tvcfdi.sim.sensors import SensorOptions

    sensors = SensorOptions(speed_from_angle=speed_from_angle)
    run = simulate(params, built_in("paper-reference"), bank=provisional,
                   seed=CALIBRATION_SEED, options=SimulationOptions(decimation=1,
                                                                    sensors=sensors))
    R = np.stack([run[f"r_{n}"].values[0] for n in bank.residual_names], axis=-1)
    values = thresholds_from_data(R, margin=margin)
    speed = ", speed from the resolver angle" if speed_from_angle else ""
    note = (f"{margin:g} x the peak |r| of a fault-free paper-reference run of "
            f"{params.name} (seed {CALIBRATION_SEED}{speed})")
    return bank.with_decision({"thresholds": values.tolist(), "persistence": persistence,
                               "policy": {"kind": "data", "margin": margin, "note": note}})
