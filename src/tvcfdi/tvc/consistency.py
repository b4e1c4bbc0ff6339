"""Physical-consistency budgets of a parameter set.

A parameter file can satisfy every field rule and still describe an actuator that cannot work:
a motor that cannot reach the rated speed on the bus voltage, a structural mode inside the
position loop. These budgets check the set as a whole. They are reported by
``tvcfdi params validate`` and ``tvcfdi model``; a failed budget makes ``validate`` exit 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tvcfdi.tvc.model import structural_mode
from tvcfdi.tvc.params import ParameterSet

# The structural mode should sit well above the position loop; 5x is a common separation rule.
MODE_SEPARATION = 5.0
# Reflected motor inertia vs nozzle equivalent mass: outside a decade either way the pairing of
# motor and load is implausible (docs/parameters.md §5.1 pairs 316 kg against 320 kg).
INERTIA_RATIO_RANGE = (0.1, 10.0)


@dataclass(frozen=True)
class Budget:
    """One budget: ``need`` must not exceed ``have`` (both in ``unit``).

    Examples
    --------
    >>> b = Budget("bus voltage", need=75.4, have=270.0, unit="V", rule="...")
    >>> b.ok, round(b.margin, 2)
    (True, 3.58)
    """

    name: str
    need: float
    have: float
    unit: str
    rule: str

    @property
    def ok(self) -> bool:
        return self.need <= self.have

    @property
    def margin(self) -> float:
        """``have / need``: above 1 the budget holds."""
        return self.have / self.need if self.need > 0 else math.inf


def budgets(params: ParameterSet) -> list[Budget]:
    """Force, torque, voltage, mode-separation and inertia budgets of ``params``.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> from tvcfdi.tvc.consistency import budgets
    >>> all(b.ok for b in budgets(load_params()))
    True
    """
    m, n, lim = params.motor, params.nozzle, params.limits
    eta, L_g = params.transmission.eta_direct, params.L_g
    max_deflection = math.atan(lim.stroke / n.L_a)
    motor_speed = lim.speed / L_g
    torque_needed = L_g * lim.force / eta
    mode_hz = structural_mode(params)["structural"] / (2 * math.pi)
    reflected_motor = params.J_a / L_g**2
    nozzle_mass = n.J_G / n.L_a**2
    ratio = reflected_motor / nozzle_mass
    lo, hi = INERTIA_RATIO_RANGE
    return [
        Budget("gimbal static load at full stroke", n.k_e * max_deflection / n.L_a, lim.force,
               "N", "the actuator force limit must hold the gimbal spring at full deflection"),
        Budget("torque for the force limit", torque_needed, m.k_t * lim.current, "N m",
               "k_t * current limit must give L_g * force / eta_direct (Eq. 2)"),
        Budget("bus voltage at full speed and current",
               m.k_t * motor_speed + m.R_m * lim.current, lim.dq_voltage_limit, "V",
               "back-EMF k_t*omega_max plus R_m*I_max must stay within the inverter's voltage "
               "circle, dc_bus_voltage / sqrt(2) (SVPWM)"),
        Budget("structural mode separation", MODE_SEPARATION * params.controller.position_bandwidth,
               mode_hz, "Hz",
               f"the load resonance must lie {MODE_SEPARATION:g}x above the position bandwidth"),
        Budget("reflected inertia ratio (lower)", lo, ratio, "1",
               "J_a/L_g^2 over J_G/L_a^2 must exceed 0.1"),
        Budget("reflected inertia ratio (upper)", ratio, hi, "1",
               "J_a/L_g^2 over J_G/L_a^2 must stay below 10"),
    ]
