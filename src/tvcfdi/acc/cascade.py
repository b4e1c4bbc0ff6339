"""Embedded actuator control computer (ACC): the cascaded position, speed and current loops.

The paper (Section 2, Fig. 2) assumes three nested loops: an outer stroke-position loop on the
LVDT, a speed loop on the motor speed sensor and an inner current (torque) loop on the current
sensor. This module tunes them from the bandwidth targets of a parameter set and runs them as
discrete, multi-rate controllers.

Tuning (docs/parameters.md §8):

* current PI, technical optimum on the electrical plant 1/(R_m + L_m s): the PI zero cancels
  the electrical pole, ``k_p = L_m w_c``, ``k_i = R_m w_c``, closed loop ``w_c / (s + w_c)``;
* speed PI on the motor-side inertia J_a: ``k_p = J_a w_s / k_t`` (A per rad/s) with the PI
  zero a quarter of the bandwidth below it;
* position P on the stroke: ``k_p = w_p / L_g`` (rad/s of motor speed per metre).

Each PI output saturates at its limit (bus voltage, current limit) with conditional-integration
anti-windup; the position loop output saturates at the speed limit.

The control law itself is written once, in :mod:`tvcfdi.acc.law` (compiled array functions):
:class:`CascadeController` holds its state array and calls :func:`tvcfdi.acc.law.acc_tick`,
and so does the compiled simulator. The GNC deflection command (100 Hz by default) is shaped
into the stroke reference by :func:`tvcfdi.acc.law.shape_command`, with the deflection and
rate limits of the parameter set's stroke and speed limits (``docs/acc.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tvcfdi.errors import InputError, argument_error
from tvcfdi.tvc.params import ParameterSet

#: The rate of the GNC deflection commands [Hz] (docs/parameters.md section 8: 50 to 100 Hz).
COMMAND_RATE = 100.0


@dataclass(frozen=True)
class CascadeGains:
    """Gains and rates of the three loops (SI: V/A, A/(rad/s), (rad/s)/m; rates in Hz).

    The command shaping takes the GNC rate ``command_rate`` [Hz], the lever arm
    ``lever_arm`` = L_a [m] (stroke = L_a beta) and the deflection and deflection-rate limits
    [rad, rad/s]: the stroke and speed limits over L_a. ``voltage_limit`` [V] is the radius of
    the inverter's voltage circle ``|(v_d, v_q)|`` (``limits.dq_voltage_limit``, the SVPWM
    limit), ``current_limit`` [A] and ``speed_limit`` [rad/s] bound the loops' references.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> tune_cascade(load_params()).divisors()  # current ticks per speed / position sample
    (10, 20)
    """

    current_kp: float
    current_ki: float
    speed_kp: float
    speed_ki: float
    position_kp: float
    current_rate: float
    speed_rate: float
    position_rate: float
    voltage_limit: float
    current_limit: float
    speed_limit: float
    command_rate: float
    lever_arm: float
    deflection_limit: float
    deflection_rate_limit: float

    @property
    def base_dt(self) -> float:
        """The current-loop sample time, the base tick of the controller."""
        return 1.0 / self.current_rate

    def divisors(self) -> tuple[int, int]:
        """Base ticks per speed-loop and per position-loop sample (integers by construction)."""
        return (round(self.current_rate / self.speed_rate),
                round(self.current_rate / self.position_rate))

    def command_divisor(self) -> int:
        """Base ticks per GNC command sample (an integer by construction)."""
        return round(self.current_rate / self.command_rate)


def tune_cascade(params: ParameterSet, *, command_rate: float = COMMAND_RATE) -> CascadeGains:
    """Tune the cascade from the controller bandwidth targets of ``params``.

    ``command_rate`` is the rate [Hz] of the GNC deflection commands (default 100 Hz; the
    parameter sets do not carry it). The command limits are the stroke and speed limits over
    the lever arm: ``limits.stroke / L_a`` [rad] and ``limits.speed / L_a`` [rad/s].

    Raises
    ------
    tvcfdi.errors.InputError
        If the loop rates do not nest (``current_rate >= speed_rate >= position_rate``, each
        a whole multiple of the next: :func:`tvcfdi.tvc.plausibility.rate_problems`), or the
        command rate does not divide the current-loop rate.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> g = tune_cascade(load_params())
    >>> round(g.current_kp, 3)  # L_m * 2 pi * 1 kHz
    6.283
    """
    from tvcfdi.tvc.plausibility import rate_problems

    c, m = params.controller, params.motor
    problems = rate_problems(params)
    if problems:
        raise InputError(params.name, problems, what="parameter set")
    ratio = c.current_rate / command_rate if command_rate > 0 else math.nan
    if not math.isfinite(ratio) or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise argument_error("tune_cascade", "command_rate", command_rate,
                             f"must divide controller.current_rate = {c.current_rate:g} Hz a "
                             "whole number of times (Hz)")
    w_c = 2 * math.pi * c.current_bandwidth
    w_s = 2 * math.pi * c.speed_bandwidth
    w_p = 2 * math.pi * c.position_bandwidth
    speed_kp = params.J_a * w_s / m.k_t
    return CascadeGains(
        current_kp=m.L_m * w_c, current_ki=m.R_m * w_c,
        speed_kp=speed_kp, speed_ki=speed_kp * w_s / 4.0,
        position_kp=w_p / params.L_g,
        current_rate=c.current_rate, speed_rate=c.speed_rate, position_rate=c.position_rate,
        voltage_limit=params.limits.dq_voltage_limit, current_limit=params.limits.current,
        speed_limit=params.limits.speed / params.L_g,
        command_rate=float(command_rate), lever_arm=params.nozzle.L_a,
        deflection_limit=params.limits.stroke / params.nozzle.L_a,
        deflection_rate_limit=params.limits.speed / params.nozzle.L_a,
    )


@dataclass
class CascadeController:
    """Discrete multi-rate cascade: call :meth:`tick` once per current-loop sample.

    ``saturate=False`` removes every limit, which makes the loop exactly linear (for the linear
    verification of residual generators).

    The law is :func:`tvcfdi.acc.law.acc_tick` on the controller's state array (layout in
    :mod:`tvcfdi.acc.law`); :meth:`tick` measures ``i_d = 0`` (the linear model has no d axis),
    :meth:`tick_dq` takes it.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> ctrl = CascadeController(tune_cascade(load_params()))
    >>> v = ctrl.tick(stroke_ref=1e-3, y_a=0.0, omega_m=0.0, i_q=0.0)
    >>> v > 0  # a positive stroke error asks for positive voltage
    True
    """

    gains: CascadeGains
    saturate: bool = True
    _state: np.ndarray = field(init=False, repr=False)
    _out: np.ndarray = field(init=False, repr=False)
    _g: np.ndarray = field(init=False, repr=False)
    _packed: bool = field(init=False, repr=False)
    _law: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from tvcfdi.acc import law  # numba: loaded with the first controller, not on import

        self._law = law
        self._state = np.zeros(law.ACC_STATE_SIZE)
        self._out = np.zeros(2)
        self._pack()

    def _pack(self) -> None:
        self._g = self._law.pack_gains(self.gains, bool(self.saturate))
        self._packed = bool(self.saturate)

    @property
    def state(self) -> np.ndarray:
        """A copy of the state array (layout: the ``S_*`` constants of :mod:`tvcfdi.acc.law`)."""
        return self._state.copy()

    @property
    def packed_gains(self) -> np.ndarray:
        """A copy of the gains array ``g`` that :func:`~tvcfdi.acc.law.acc_tick` receives."""
        if self._packed != bool(self.saturate):
            self._pack()
        return self._g.copy()

    def reset(self) -> None:
        """Back to the initial state: tick 0, references, integrators and shaping at zero."""
        self._law.acc_reset(self._state)

    def tick(self, stroke_ref: float, y_a: float, omega_m: float, i_q: float) -> float:
        """Advance one current-loop sample with the measured signals; return the voltage v_q."""
        return self.tick_dq(stroke_ref, y_a, omega_m, i_q, 0.0)[1]

    def tick_dq(self, stroke_ref: float, y_a: float, omega_m: float, i_q: float,
                i_d: float) -> tuple[float, float]:
        """One current-loop sample with both current axes; return ``(v_d, v_q)``."""
        if self._packed != bool(self.saturate):
            self._pack()
        self._law.acc_tick(self._state, self._g, float(stroke_ref), float(y_a),
                           float(omega_m), float(i_q), float(i_d), self._out)
        return float(self._out[0]), float(self._out[1])

    def shape(self, beta_cmd: float) -> float:
        """The stroke reference [m] for this tick from the GNC deflection command [rad].

        :func:`tvcfdi.acc.law.shape_command`; call it before :meth:`tick` of the same sample.
        """
        if self._packed != bool(self.saturate):
            self._pack()
        return float(self._law.shape_command(self._state, self._g, float(beta_cmd)))
