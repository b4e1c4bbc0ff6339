"""Sensor faults for the simulator: what can go wrong with a measurement, and when.

A fault acts on one sensor's measured value (after the sensor model: quantisation, noise,
bandwidth), from its onset sample on. The kinds (issue 7, item 4; paper Eq. 19 is the bias):

=========  =====================================================================  ==============
kind       measured value from the onset on                                        size unit
=========  =====================================================================  ==============
bias       ``y + size``                                                            sensor unit
drift      ``y + size (t - onset)`` (a ramp)                                       sensor unit/s
gain       ``y (1 + size)``                                                        1
stuck      the value measured at the onset, held (no size: omit it or give 0)      -
noise      ``y + size n``, ``n`` a fresh standard normal each sample (size > 0)    sensor unit
dropout    ``0`` with probability ``size`` each sample (lost frames), else ``y``   1 (0 < p <= 1)
=========  =====================================================================  ==============

A run may have several faults, on the same or on different sensors; they apply in the order
given. The same fault twice (every field equal) is refused: it would be applied twice, which is
never what was meant (give the summed size once). On the command line a fault reads
``SENSOR:KIND:SIZE@ONSET``, e.g. ``y_a:bias:1e-3@5``; a stuck-at fault may leave out its size,
``y_a:stuck@5``.

The onset acts from the first current-loop tick at or after the onset time
(:func:`onset_tick`); a run of ``n`` ticks (``round(duration / dt)``) samples ticks
``0 .. n - 1``, so the last possible onset is ``(n - 1) dt``, not the duration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tvcfdi.errors import InputError, option_error

__all__ = ["FAULT_KINDS", "SENSOR_UNITS", "SIM_SENSORS", "FaultSpec", "duplicate_faults",
           "onset_tick", "pack_faults", "parse_fault"]

#: The sensors the simulator models (the TVC outputs of Eq. 17 and Eq. 29, and i_d).
SIM_SENSORS = ("theta_m", "omega_m", "y_a", "i_q", "i_d", "F_e")

#: SI unit of each sensor's measurement.
SENSOR_UNITS = {"theta_m": "rad", "omega_m": "rad/s", "y_a": "m", "i_q": "A", "i_d": "A",
                "F_e": "N"}

#: Fault kinds, in the code the kernel uses for them.
FAULT_KINDS = {"bias": 0, "drift": 1, "gain": 2, "stuck": 3, "noise": 4, "dropout": 5}


def onset_tick(onset: float, dt: float) -> int:
    """The first current-loop tick at or after ``onset`` seconds (ticks of ``dt`` seconds from
    0): the tick from which the kernel applies a fault.

    Examples
    --------
    >>> onset_tick(0.5, 1e-3), onset_tick(0.49999, 1e-3), onset_tick(0.0, 1e-3)
    (500, 500, 0)
    """
    return math.ceil(onset / dt - 1e-9)


def duplicate_faults(faults: Sequence[FaultSpec]) -> list[FaultSpec]:
    """The faults given more than once (every field equal), each listed once.

    Examples
    --------
    >>> f = FaultSpec("y_a", "bias", 1e-3, 5.0)
    >>> duplicate_faults([f, FaultSpec("y_a", "bias", 2e-3, 5.0), f])
    [FaultSpec(sensor='y_a', kind='bias', size=0.001, onset=5.0)]
    """
    seen: list[FaultSpec] = []
    twice: list[FaultSpec] = []
    for f in faults:
        if f in seen and f not in twice:
            twice.append(f)
        seen.append(f)
    return twice


@dataclass(frozen=True)
class FaultSpec:
    """One sensor fault: ``kind`` of ``size`` on ``sensor`` from ``onset`` seconds.

    Examples
    --------
    >>> FaultSpec("y_a", "bias", 1e-3, 5.0).describe()
    'y_a bias +0.001 m from t = 5 s'
    """

    sensor: str
    kind: str
    size: float
    onset: float

    def problems(self, duration: float | None = None, dt: float | None = None) -> list[str]:
        """Every rule this fault breaks (empty when it is valid).

        With ``duration`` the onset must lie inside the run; with the current-loop sample time
        ``dt`` as well, its tick (:func:`onset_tick`) must be one the run samples."""
        out = []
        if self.sensor not in SIM_SENSORS:
            out.append(f"unknown sensor '{self.sensor}': the simulator measures "
                       f"{', '.join(SIM_SENSORS)}")
        if self.kind not in FAULT_KINDS:
            out.append(f"unknown fault kind '{self.kind}': choose from "
                       f"{', '.join(FAULT_KINDS)}")
        if not math.isfinite(self.size):
            out.append("the size must be finite")
        elif self.kind == "dropout" and not 0.0 < self.size <= 1.0:
            out.append("a dropout's size is the probability of losing a sample, in (0, 1]")
        elif self.kind == "stuck" and self.size != 0.0:
            out.append(f"a stuck-at fault holds the value measured at its onset and takes no "
                       f"size (got {self.size:g}): leave the size out (SENSOR:stuck@ONSET) "
                       "or give 0")
        elif self.kind == "noise" and self.size < 0.0:
            out.append(f"a noise increase's size is a standard deviation and must be > 0 "
                       f"(got {self.size:g})")
        elif self.kind not in ("stuck", "dropout") and self.size == 0.0:
            out.append("the size must be nonzero (a zero fault changes nothing)")
        if not math.isfinite(self.onset) or self.onset < 0.0:
            out.append("the onset must be a finite time >= 0 s")
        elif duration is not None and self.onset >= duration:
            out.append(f"the onset {self.onset:g} s is not inside the run (duration "
                       f"{duration:g} s)")
        elif duration is not None and dt is not None:
            n_ticks = int(round(duration / dt))
            tick = onset_tick(self.onset, dt)
            if tick >= n_ticks:
                out.append(f"the onset {self.onset:g} s is not inside the run: it acts from "
                           f"current-loop tick {tick} (the first at or after it, ticks of "
                           f"{dt:g} s), and the run samples ticks 0 to {n_ticks - 1} "
                           f"(duration {duration:g} s); the last possible onset is "
                           f"{(n_ticks - 1) * dt:.9g} s")
        return out

    def describe(self) -> str:
        unit = {"gain": "", "dropout": "", "drift": f" {SENSOR_UNITS.get(self.sensor, '')}/s",
                "stuck": ""}.get(self.kind, f" {SENSOR_UNITS.get(self.sensor, '')}")
        size = "" if self.kind == "stuck" else f" {self.size:+g}{unit}"
        return f"{self.sensor} {self.kind}{size} from t = {self.onset:g} s"


def parse_fault(text: str, option: str = "--fault", duration: float | None = None,
                dt: float | None = None) -> FaultSpec:
    """``SENSOR:KIND:SIZE@ONSET`` into a :class:`FaultSpec` (``@ONSET`` optional: 0 s;
    ``SENSOR:stuck@ONSET`` for a stuck-at fault, which has no size).

    ``duration`` and the current-loop sample time ``dt`` check the onset against the run
    (:meth:`FaultSpec.problems`).

    Raises
    ------
    tvcfdi.errors.InputError
        One paragraph naming the text and the rule it breaks.

    Examples
    --------
    >>> parse_fault("y_a:bias:1e-3@5")
    FaultSpec(sensor='y_a', kind='bias', size=0.001, onset=5.0)
    >>> try:
    ...     parse_fault("y_a:wobble:1@2")
    ... except ValueError as err:
    ...     print(err)
    Invalid option '--fault': got 'y_a:wobble:1@2'; unknown fault kind 'wobble': choose from \
bias, drift, gain, stuck, noise, dropout.
    """
    rule = ("must be SENSOR:KIND:SIZE@ONSET, e.g. y_a:bias:1e-3@5 (KIND one of "
            f"{', '.join(FAULT_KINDS)}; SI units; ONSET in seconds, 0 if left out)")

    def fail(why: str) -> InputError:
        return option_error(option, text, why)

    parts = text.split(":")
    if len(parts) == 2 and parts[1].partition("@")[0].strip() == "stuck":
        # SENSOR:stuck@ONSET: a stuck-at fault has no size
        kind_text, at, onset_text = parts[1].partition("@")
        parts = [parts[0], kind_text, "0" + at + onset_text]
    if len(parts) != 3:
        raise fail(rule)
    sensor, kind, rest = (p.strip() for p in parts)
    size_text, at, onset_text = rest.partition("@")
    try:
        size = float(size_text)
        onset = float(onset_text) if at else 0.0
    except ValueError:
        raise fail(rule) from None
    spec = FaultSpec(sensor, kind, size, onset)
    problems = spec.problems(duration, dt)
    if problems:
        raise fail("; ".join(problems))
    return spec


def pack_faults(faults_per_run: Sequence[Sequence[FaultSpec]], dt: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Fault tables for the kernel: ``(n_runs, n_max, 4)`` floats and ``(n_runs,)`` counts.

    Each row is ``[sensor index (SIM_SENSORS), kind code (FAULT_KINDS), size, onset tick]``,
    the onset tick being the first current-loop sample at or after the onset time.

    Examples
    --------
    >>> table, count = pack_faults([[FaultSpec("y_a", "bias", 1e-3, 0.5)], []], 1e-3)
    >>> table.shape, count.tolist(), table[0, 0].tolist()
    ((2, 1, 4), [1, 0], [2.0, 0.0, 0.001, 500.0])
    """
    n_max = max([len(f) for f in faults_per_run] + [1])
    table = np.zeros((len(faults_per_run), n_max, 4))
    count = np.zeros(len(faults_per_run), dtype=np.int64)
    for i, faults in enumerate(faults_per_run):
        count[i] = len(faults)
        for j, f in enumerate(faults):
            table[i, j] = (SIM_SENSORS.index(f.sensor), FAULT_KINDS[f.kind], f.size,
                           onset_tick(f.onset, dt))
    return table, count
