"""Scenarios: what the GNC commands and what the vehicle does to the nozzle, over a run.

A :class:`Scenario` holds, at the GNC command rate (100 Hz, held between samples):

* ``beta_cmd``: the nozzle deflection command [rad];
* the vehicle motion at the gimbal that loads the nozzle: axial specific force ``a_x``
  [m/s^2], lateral specific force ``a_z`` [m/s^2] and pitch acceleration ``theta_ddot``
  [rad/s^2]; the simulator turns them into the load torque about the gimbal with the nozzle
  equation of ``docs/parameters.md`` §11 (standard rigid-body derivation),

      tau_load = - J_G theta_ddot - M_e L_e (a_z cos(beta) + a_x sin(beta)),

  so the axial term loads the nozzle only while it is deflected (why the paper's loads act only
  while delta != 0); thrust misalignment and other moments are left out;
* or, instead of the vehicle motion, a load torque ``load`` [N m] given directly.

Built-ins (:data:`BUILT_IN`): ``step``, ``sweep`` and ``paper-reference``, a Fig. 5-like ascent
run: 20 s of steps and band-limited motion within +-3 degrees, with the specific forces of a
3.5 t, 40 kN vehicle burning 10.7 kg/s (``docs/parameters.md`` §2.2) and band-limited lateral
gusts. A user scenario comes from a record file (:func:`scenario_from_file`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from tvcfdi.errors import InputError, Problem

__all__ = ["BUILT_IN", "COMMAND_RATE", "Scenario", "built_in", "scenario_from_file"]

#: The rate at which the GNC sends deflection commands [Hz].
COMMAND_RATE = 100.0

#: Vehicle figures of the paper-reference ascent (docs/parameters.md §2.2).
THRUST = 40e3            # N
LIFT_OFF_MASS = 3500.0   # kg
MASS_FLOW = 10.7         # kg/s
G0 = 9.80665             # m/s^2


@dataclass(frozen=True, eq=False)
class Scenario:
    """A run's command and vehicle motion, sampled at :data:`COMMAND_RATE` from t = 0.

    A scenario is data that ends: each sample holds for one command period, and it covers
    :attr:`duration` seconds. The built-ins are such data too (``step`` 1 s, ``sweep`` 10 s,
    ``paper-reference`` 20 s), so :func:`tvcfdi.sim.highfidelity.simulate` refuses a run longer
    than its scenario rather than hold the last command and load for the rest of it.

    Examples
    --------
    >>> s = built_in("step")
    >>> s.duration, s.n_samples, round(float(np.degrees(s.beta_cmd.max())), 6)
    (1.0, 100, 1.0)
    """

    name: str
    beta_cmd: np.ndarray
    a_x: np.ndarray
    a_z: np.ndarray
    theta_ddot: np.ndarray
    load: np.ndarray | None = None
    description: str = ""
    rate: float = COMMAND_RATE
    units: dict[str, str] = field(default_factory=lambda: {
        "beta_cmd": "rad", "a_x": "m/s^2", "a_z": "m/s^2", "theta_ddot": "rad/s^2",
        "load": "N m"})

    def __post_init__(self) -> None:
        n = self.beta_cmd.size
        for name in ("a_x", "a_z", "theta_ddot") + (("load",) if self.load is not None else ()):
            arr = getattr(self, name)
            if arr.shape != (n,):
                raise ValueError(f"scenario {self.name!r}: {name} has {arr.size} samples, "
                                 f"beta_cmd {n}")
        if n < 1:
            raise ValueError(f"scenario {self.name!r} has no samples")

    @property
    def n_samples(self) -> int:
        return int(self.beta_cmd.size)

    @property
    def duration(self) -> float:
        """Seconds covered: one command period per sample."""
        return self.n_samples / self.rate

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.n_samples) / self.rate

    def table(self) -> np.ndarray:
        """``(n_samples, 5)`` for the kernel: beta_cmd, a_x, a_z, theta_ddot, direct load
        (NaN in the last column when the load comes from the vehicle motion)."""
        load = self.load if self.load is not None else np.full(self.n_samples, np.nan)
        return np.column_stack([self.beta_cmd, self.a_x, self.a_z, self.theta_ddot, load])

    def truncated(self, duration: float) -> Scenario:
        """The command periods that the first ``duration`` seconds reach into (a run of
        ``duration`` fits in the result; at most the whole scenario)."""
        n = max(1, min(self.n_samples, math.ceil(duration * self.rate - 1e-9)))
        cut = {k: getattr(self, k)[:n] for k in ("beta_cmd", "a_x", "a_z", "theta_ddot")}
        return Scenario(self.name, load=None if self.load is None else self.load[:n],
                        description=self.description, rate=self.rate, **cut)


def _band_limited(rng: np.random.Generator, n: int, dt: float, corner: float,
                  rms: float) -> np.ndarray:
    """White noise through a second-order low-pass at ``corner`` Hz, scaled to ``rms``."""
    w = 2 * math.pi * corner
    x = v = 0.0
    out = np.empty(n)
    for k, e in enumerate(rng.standard_normal(n)):
        # semi-implicit Euler of x'' + 1.4 w x' + w^2 x = w^2 e (dt << 1/w here)
        v += dt * (w * w * (e - x) - 1.4 * w * v)
        x += dt * v
        out[k] = x
    return out * (rms / max(float(np.sqrt(np.mean(out**2))), 1e-300))


def _step() -> Scenario:
    t = np.arange(100) / COMMAND_RATE
    beta = np.where(t >= 0.1, math.radians(1.0), 0.0)
    zero = np.zeros_like(t)
    return Scenario("step", beta, zero, zero.copy(), zero.copy(),
                    description="1 degree deflection step at 0.1 s, 1 s, no vehicle load")


def _sweep() -> Scenario:
    t = np.arange(1000) / COMMAND_RATE
    f0, f1, duration = 0.1, 10.0, 10.0
    phase = 2 * math.pi * (f0 * t + (f1 - f0) * t**2 / (2 * duration))
    beta = math.radians(0.5) * np.sin(phase)
    zero = np.zeros_like(t)
    return Scenario("sweep", beta, zero, zero.copy(), zero.copy(),
                    description="0.5 degree linear chirp from 0.1 to 10 Hz over 10 s, no load")


def _paper_reference() -> Scenario:
    rate, duration = COMMAND_RATE, 20.0
    n = int(duration * rate)
    t = np.arange(n) / rate
    rng = np.random.default_rng(20_240_520)  # fixed: the reference run is one run
    steps = np.select([t < 2, t < 5, t < 8, t < 11, t < 14, t < 17],
                      [0.0, 1.5, -1.0, 2.0, -2.0, 0.5], 0.0)
    motion = _band_limited(rng, n, 1 / rate, 1.5, 0.4)
    beta = np.radians(np.clip(steps + motion, -3.0, 3.0))
    mass = LIFT_OFF_MASS - MASS_FLOW * t
    a_x = THRUST / mass                                   # specific force along the axis
    a_z = _band_limited(rng, n, 1 / rate, 0.5, 0.3)       # lateral gusts, m/s^2 rms
    theta_ddot = _band_limited(rng, n, 1 / rate, 1.0, 0.05)  # pitch acceleration, rad/s^2
    return Scenario("paper-reference", beta, a_x, a_z, theta_ddot,
                    description="20 s ascent: steps and band-limited motion within +-3 deg, "
                                "axial specific force of a 3.5 t / 40 kN vehicle, lateral "
                                "gusts and pitch accelerations (Fig. 5-like)")


#: Built-in scenarios by name.
BUILT_IN: dict[str, Callable[[], Scenario]] = {
    "step": _step, "sweep": _sweep, "paper-reference": _paper_reference,
}


def built_in(name: str) -> Scenario:
    """A built-in scenario (:data:`BUILT_IN`).

    Examples
    --------
    >>> s = built_in("paper-reference")
    >>> s.duration, bool(np.abs(np.degrees(s.beta_cmd)).max() <= 3.0)
    (20.0, True)
    """
    if name not in BUILT_IN:
        raise InputError(name, [Problem("", None, f"unknown scenario; the built-ins are "
                                        f"{', '.join(BUILT_IN)}, or give a file")],
                         what="scenario")
    return BUILT_IN[name]()


#: The columns a scenario file may have besides the time ``t``: the command, and either the
#: direct load or the vehicle motion (:func:`scenario_from_file`).
COMMAND_COLUMN = "beta_cmd"
LOAD_COLUMN = "load"
MOTION_COLUMNS = ("a_x", "a_z", "theta_ddot")


def scenario_from_file(path: str | os.PathLike[str]) -> Scenario:
    """A user scenario from a record file (CSV or netCDF, see :mod:`tvcfdi.runtime.records`).

    Columns: ``t`` at the command rate (:data:`COMMAND_RATE`, every 10 ms from 0 s),
    ``beta_cmd`` [rad], and either ``load`` [N m] or all of ``a_x``, ``a_z``, ``theta_ddot``;
    no other column (a misspelt column would otherwise be dropped without a word).

    The scenario lasts as long as its data, one command period per row
    (:attr:`Scenario.duration`); :func:`tvcfdi.sim.highfidelity.simulate` refuses a longer run.

    Raises
    ------
    tvcfdi.errors.InputError
        For a missing, unknown, non-numeric or non-finite column, both ``load`` and a motion
        column, or a time step other than 10 ms.
    """
    from tvcfdi.runtime.records import SPACING_RTOL, read_record

    source = str(path)
    what = "scenario file"
    # the rate is checked below, with a scenario's remedy (a record's would name a bank)
    record = read_record(path, None, what=what)
    names = list(record.names)
    allowed = ("t", COMMAND_COLUMN, LOAD_COLUMN, *MOTION_COLUMNS)
    rule = (f"a scenario has the columns t, {COMMAND_COLUMN} and either {LOAD_COLUMN} (a load "
            f"torque given directly) or all of {', '.join(MOTION_COLUMNS)} (the vehicle "
            "motion), no other")
    problems = []
    unknown = [c for c in names if c not in allowed]
    if unknown:
        problems.append(Problem("columns", unknown, f"unknown column{'s' * (len(unknown) > 1)} "
                                f"{', '.join(repr(c) for c in unknown)}: {rule}"))
    motion = [c for c in MOTION_COLUMNS if c in names]
    if LOAD_COLUMN in names and motion:
        problems.append(Problem("columns", [LOAD_COLUMN, *motion], f"both {LOAD_COLUMN!r} and "
                                f"the motion column{'s' * (len(motion) > 1)} "
                                f"{', '.join(repr(c) for c in motion)}: give one load, {rule}"))
    missing = [c for c in (COMMAND_COLUMN,) if c not in names]
    if LOAD_COLUMN not in names:
        missing += [c for c in MOTION_COLUMNS if c not in names]
    if missing:
        problems.append(Problem("", None, f"missing "
                                f"{', '.join(f'column {c!r}' for c in missing)}: {rule}"))
    if abs(record.t[0]) > 1e-9:
        problems.append(Problem("column 't'", float(record.t[0]), "must start at 0 s"))
    if record.n_samples > 1:
        step = float(record.t[1] - record.t[0])
        expected = 1.0 / COMMAND_RATE
        if abs(step - expected) > SPACING_RTOL * expected:
            problems.append(Problem("column 't'", f"every {step:.6g} s", (
                f"a scenario is sampled at the GNC command rate, {COMMAND_RATE:g} Hz (every "
                f"{expected:g} s), and this one at {1 / step:.6g} Hz; it is not resampled: "
                f"resample the scenario to {COMMAND_RATE:g} Hz")))
    if problems:
        raise InputError(source, problems, what=what)
    if LOAD_COLUMN in names:
        load = record.column(LOAD_COLUMN)
        zero = np.zeros_like(load)
        return Scenario(source, record.column(COMMAND_COLUMN), zero, zero.copy(), zero.copy(),
                        load=load, description=f"from {path}")
    return Scenario(source, record.column(COMMAND_COLUMN), record.column("a_x"),
                    record.column("a_z"), record.column("theta_ddot"),
                    description=f"from {path}")
