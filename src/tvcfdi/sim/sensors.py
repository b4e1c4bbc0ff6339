"""The simulated sensors: what each measures, how often, and with which imperfections.

Each sensor samples at the rate of the loop that uses it (issue 7, item 3): the stroke LVDT
``y_a`` at the position-loop rate, the motor speed ``omega_m`` at the speed-loop rate, the
currents ``i_q``, ``i_d``, the resolver angle ``theta_m`` and the load cell ``F_e`` at the
current-loop rate; between samples the ACC (and the FDI bank) see the last sample. A sample is
the true signal through a first-order low-pass at the sensor's ``bandwidth`` (an analogue
filter in front of the ADC: it runs at every current-loop tick, whatever the sample rate), plus an
``offset`` (currents only, default 0), plus white noise of standard deviation ``noise``, then
quantised to ``resolution`` (all from the parameter set's ``[sensors.*]`` tables).

``omega_m`` is either measured (default) or the resolver angle differentiated over the
speed-loop period (``speed_from_angle=True``), as many EMA drives do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvcfdi.sim.faults import SIM_SENSORS
from tvcfdi.tvc.params import ParameterSet

__all__ = ["SensorOptions", "pack_sensors", "sensor_divisors"]


@dataclass(frozen=True)
class SensorOptions:
    """Choices the parameter set does not make.

    Examples
    --------
    >>> SensorOptions().speed_from_angle
    False
    """

    speed_from_angle: bool = False
    current_offset: float = 0.0   # A, added to i_q and i_d
    ideal: bool = False           # no bandwidth, noise, offset or quantisation


def sensor_divisors(params: ParameterSet) -> np.ndarray:
    """Current-loop ticks between two samples of each sensor, in :data:`SIM_SENSORS` order.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> dict(zip(SIM_SENSORS, sensor_divisors(load_params()).tolist()))["y_a"]
    20
    """
    c = params.controller
    speed = int(round(c.current_rate / c.speed_rate))
    position = int(round(c.current_rate / c.position_rate))
    return np.array([{"omega_m": speed, "y_a": position}.get(s, 1) for s in SIM_SENSORS],
                    dtype=np.int64)


def pack_sensors(params: ParameterSet, options: SensorOptions = SensorOptions()) -> np.ndarray:
    """``(len(SIM_SENSORS), 5)``: resolution, noise, lag coefficient ``alpha``, offset and lag
    weight ``lag`` per sensor (the columns ``S_*`` of :mod:`tvcfdi.sim.kernels`).

    A sensor's bandwidth ``f_b`` is an analogue first-order lag, ``tau = 1 / (2 pi f_b)``,
    that runs at every current-loop tick ``h`` whatever the sensor's sample rate:
    ``alpha = exp(-h / tau)`` and ``lag = tau (1 - alpha) / h`` make its update exact for a true
    signal linear between the ticks (:func:`tvcfdi.sim.kernels.lag_scalar`), so that a ramp is
    read exactly ``tau`` late. ``i_d`` takes the ``i_q`` sensor's figures (the same current
    sensor chain).

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> rows = pack_sensors(load_params(), SensorOptions(ideal=True))
    >>> bool((rows == 0).all())   # no lag, noise, offset or quantisation
    True
    """
    from tvcfdi.sim.kernels import S_ALPHA, S_LAG, S_NOISE, S_OFFSET, S_RESOLUTION, SENSOR_COLUMNS

    rows = np.zeros((len(SIM_SENSORS), SENSOR_COLUMNS))
    if options.ideal:
        return rows
    h = 1.0 / params.controller.current_rate
    for i, name in enumerate(SIM_SENSORS):
        sensor = getattr(params.sensors, "i_q" if name == "i_d" else name)
        tau = 1.0 / (2.0 * math.pi * sensor.bandwidth)
        alpha = math.exp(-h / tau)
        rows[i, S_RESOLUTION] = sensor.resolution
        rows[i, S_NOISE] = sensor.noise
        rows[i, S_ALPHA] = alpha
        # -expm1 keeps 1 - alpha accurate for a slow lag (h << tau)
        rows[i, S_LAG] = tau * -math.expm1(-h / tau) / h
        rows[i, S_OFFSET] = options.current_offset if name in ("i_q", "i_d") else 0.0
    return rows
