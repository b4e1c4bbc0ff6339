"""The high-fidelity simulator: batches of nonlinear closed-loop runs, as an xarray Dataset.

:func:`simulate` builds the arrays of the compiled closed loop (:mod:`tvcfdi.sim.closed_loop`)
for a batch of runs, each with its own parameter set, faults and random stream, calls it once,
and wraps the decimated records in an :class:`xarray.Dataset` with dims ``(run, time)``.

What it simulates (issue 7): the nonlinear plant of :mod:`tvcfdi.plant` (every effect of
:class:`~tvcfdi.plant.parameters.PlantSwitches`), the embedded ACC at its three rates with the
GNC command shaping (:mod:`tvcfdi.acc.law`), the sensors at their loops' rates with
quantisation, noise and bandwidth (:mod:`tvcfdi.sim.sensors`), the faults
(:mod:`tvcfdi.sim.faults`), the vehicle-induced load of the scenario (:mod:`tvcfdi.sim.
scenarios`) and, given a bank, the online FDI: the bank's discrete filters and decision logic
on the measured outputs and the commanded ``v_q``.

Runs are deterministic for a given ``seed``: run ``i`` draws its noise from the stream of
``(seed, i)`` alone, whatever the batch it is in. A seed is an integer from 0 to
``2**63 - 1`` (:data:`SEED_LIMIT`: the kernel seeds its streams from a signed 64-bit integer).

Every argument is checked before anything is tuned, compiled or simulated (the rules are
also exported, for the command line to check its options with them): the run must fit in its
scenario's data (a scenario is not extended), its records in memory (:func:`record_bytes`
against :func:`record_limit`), every fault's onset on a tick the run samples, the current-loop
rate a whole multiple of the scenario's command rate, and a bank at the current-loop rate
divided by an integer.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tvcfdi.acc import law
from tvcfdi.acc.cascade import tune_cascade
from tvcfdi.errors import InputError, Problem, argument_error
from tvcfdi.plant import layout
from tvcfdi.plant.parameters import PlantSwitches, pack_plant
from tvcfdi.sim import closed_loop
from tvcfdi.sim.faults import SENSOR_UNITS, SIM_SENSORS, FaultSpec, duplicate_faults, pack_faults
from tvcfdi.sim.scenarios import Scenario
from tvcfdi.sim.seeds import SEED_LIMIT, seed_rule
from tvcfdi.sim.sensors import SensorOptions, pack_sensors, sensor_divisors
from tvcfdi.tvc.params import ParameterSet

__all__ = ["MODEL_REVISION", "RECORD_MEMORY_FRACTION", "SEED_LIMIT", "SimulationOptions",
           "bank_arrays", "bank_problems", "command_rate_rule", "load_at_rule", "record_bytes",
           "record_limit", "record_rule", "scenario_length_rule", "seed_rule", "simulate"]

#: The revision of the simulated model: changed whenever a closed-loop run's results change by
#: more than round-off (the physics, the sensors, the random streams, the integration). A
#: campaign store records it, so that a store of another revision is not resumed with this
#: one's runs (tvcfdi.campaign.runner.input_hashes); a Dataset carries it in its attrs.
#: 2026-12-17: the sensors' lags run every tick, each fault has its own random stream, the
#: ACC limits its voltage vector to the inverter's circle.
MODEL_REVISION = "2026-12-17"


#: The records of one call (every run, every recorded tick, every variable) may take at most
#: this fraction of the machine's physical memory (:func:`record_limit`); the rest is left to
#: the Dataset built on them, the writing of files and everything else running.
RECORD_MEMORY_FRACTION = 0.5

#: The bound of :func:`record_limit` where the physical memory cannot be read [bytes].
RECORD_LIMIT_FALLBACK = 8 * 2**30

TRUE_UNITS = {"beta": "rad", "beta_dot": "rad/s", "theta_m": "rad", "omega_m": "rad/s",
              "i_d": "A", "i_q": "A", "y_a": "m", "F_e": "N"}
COMMAND_UNITS = {"beta_cmd": "rad", "stroke_ref": "m", "v_d": "V", "v_q": "V", "load": "N m"}


@dataclass(frozen=True)
class SimulationOptions:
    """How to simulate (the fidelity and the records), the same for every run of a batch.

    Attributes
    ----------
    switches : PlantSwitches
        The plant's nonlinear effects (all on by default).
    sensors : SensorOptions
        Speed from the angle, current offset, or ideal sensors.
    saturate : bool
        The ACC's limits and the command shaping (on).
    delay : bool
        The ACC's one-tick computation delay: the inverter applies the voltage computed at the
        previous tick (on).
    n_sub : int
        Plant integration steps per current-loop tick (1: 50 us at 20 kHz; 4 or more with
        backlash, docs/plant.md).
    decimation : int
        Record every ``decimation``-th tick (1: every tick).
    load_at : {"nozzle", "motor"}
        Where the scenario's load acts. The vehicle motion loads the nozzle (the physical
        entry); a scenario's direct ``load`` column may be meant at the motor (Eq. 16's d).

    Examples
    --------
    >>> SimulationOptions(decimation=20).n_sub
    1
    """

    switches: PlantSwitches = field(default_factory=PlantSwitches)
    sensors: SensorOptions = field(default_factory=SensorOptions)
    saturate: bool = True
    delay: bool = True
    n_sub: int = 1
    decimation: int = 1
    load_at: str = "nozzle"


def command_rate_rule(current_rate: float, command_rate: float) -> str | None:
    """Why a current-loop rate cannot run a scenario's commands (None when it can): the
    commands are held for a whole number of current-loop ticks."""
    ratio = current_rate / command_rate
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        return (f"must be a whole multiple of the GNC command rate {command_rate:g} Hz (each "
                f"command is held for a whole number of current-loop ticks): "
                f"{current_rate:g} / {command_rate:g} = {ratio:.6g}")
    return None


def scenario_length_rule(scenario: Scenario, n_ticks: int, dt: float) -> str | None:
    """Why ``n_ticks`` ticks of ``dt`` are too long for ``scenario`` (None when they fit): a
    scenario is data that ends, and the run must not go past it."""
    n_command = int(round(1.0 / (dt * scenario.rate)))
    if n_ticks > scenario.n_samples * n_command:
        return (f"is longer than the scenario {scenario.name!r}, whose data end at "
                f"{scenario.duration:g} s: a scenario is not extended (its last command and "
                f"load would be held for the rest of the run); give at most "
                f"{scenario.duration:g} s, or a longer scenario")
    return None


def record_bytes(n_runs: int, n_ticks: int, decimation: int, n_residuals: int) -> int:
    """The bytes of the records :func:`simulate` allocates: every run, every ``decimation``-th
    tick, the true signals, measurements and commands (float64), the residuals (float64), the
    alarms (bool) and the isolation verdict (int64).

    Examples
    --------
    >>> record_bytes(1, 20_000, 20, 3)  # 1 s at 20 kHz, every 20th tick, 3 residuals
    187000
    """
    n_rec = (n_ticks - 1) // decimation + 1
    per_record = 8 * (closed_loop.N_TRUE + closed_loop.N_MEASURED + closed_loop.N_COMMANDS
                      + n_residuals + 1) + n_residuals
    return n_runs * n_rec * per_record


def record_limit() -> int:
    """The most bytes the records of one :func:`simulate` call may take:
    :data:`RECORD_MEMORY_FRACTION` of the machine's physical memory (or
    :data:`RECORD_LIMIT_FALLBACK` where that cannot be read)."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return RECORD_LIMIT_FALLBACK
    return int(total * RECORD_MEMORY_FRACTION) if total > 0 else RECORD_LIMIT_FALLBACK


def record_rule(n_runs: int, n_ticks: int, decimation: int, n_residuals: int,
                remedy: str) -> str | None:
    """Why the records of a call do not fit in memory (None when they do); ``remedy`` says
    what to change (the options or arguments of the caller)."""
    need, limit = record_bytes(n_runs, n_ticks, decimation, n_residuals), record_limit()
    if need <= limit:
        return None
    n_rec = (n_ticks - 1) // decimation + 1
    return (f"the records would take {need / 2**30:.4g} GiB ({n_runs} run(s) x {n_rec} "
            f"records, every {decimation}-th of {n_ticks} current-loop ticks, x "
            f"{need // (n_runs * n_rec)} bytes), more than the bound of {limit / 2**30:.4g} GiB "
            f"({RECORD_MEMORY_FRACTION:g} of this machine's memory): {remedy}")


def load_at_rule(scenario: Scenario, load_at: str) -> str | None:
    """Why a scenario's load cannot act at ``load_at`` (None when it can): the vehicle motion
    loads the nozzle about the gimbal (the nozzle equation); only a direct ``load`` column can
    be meant at the motor (Eq. 16's d)."""
    if load_at not in ("nozzle", "motor"):
        return "must be 'nozzle' or 'motor'"
    moving = any(bool(np.any(getattr(scenario, c) != 0.0))
                 for c in ("a_x", "a_z", "theta_ddot"))
    if load_at == "motor" and scenario.load is None and moving:
        return (f"the scenario {scenario.name!r} loads the nozzle through the vehicle motion "
                "(a_x, a_z, theta_ddot), a torque about the gimbal that cannot act on the "
                "motor shaft: use load_at='nozzle', or a scenario with a direct 'load' column")
    return None


def bank_problems(bank: Any, base_dt: float) -> list[Problem]:
    """Why the simulator cannot run ``bank`` online at the current-loop sample time
    ``base_dt`` (empty when it can): an input it does not measure, no decision block, or a
    sample time that is not ``base_dt`` times an integer."""
    problems = []
    for name in bank.inputs:
        if name != "v_q" and name not in SIM_SENSORS:
            problems.append(Problem("inputs", name, f"is not a simulated signal "
                                    f"({', '.join(SIM_SENSORS)}, v_q)"))
    ratio = bank.sample_time / base_dt
    fdi_div = int(round(ratio))
    if fdi_div < 1 or abs(ratio - fdi_div) > 1e-9 * max(1.0, ratio):
        problems.append(Problem("sample_time", bank.sample_time, (
            f"the bank runs at {1 / bank.sample_time:.6g} Hz, and must run at the parameter "
            f"set's current-loop rate {1 / base_dt:.6g} Hz (controller.current_rate) divided "
            "by a whole number: design the bank for this parameter set's rates")))
    if bank.decision is None:
        problems.append(Problem("decision", None, "the online FDI needs a decision block "
                                "(thresholds); `tvcfdi synthesize` writes one"))
    return problems


def bank_arrays(bank: Any, base_dt: float, source: str | None = None) -> dict[str, Any]:
    """The arrays of a bank for the closed-loop kernel: ``M``, ``n_x``, ``P``, ``z_index``,
    ``cfg``, ``S``, ``fdi_div`` and the residual names.

    Raises
    ------
    tvcfdi.errors.InputError
        :func:`bank_problems`, naming ``source`` (the filter file), else the bank's name.
    """
    from tvcfdi.runtime import kernels as fdi

    problems = bank_problems(bank, base_dt)
    if problems:
        raise InputError(source or bank.name or "filter bank", problems, what="filter bank")
    z_index = [-1 if name == "v_q" else SIM_SENSORS.index(name) for name in bank.inputs]
    fdi_div = int(round(bank.sample_time / base_dt))
    gen = bank.generator()
    Ad, Bd, Cd, Dd = gen.matrices
    n_x = Ad.shape[0]
    M = np.ascontiguousarray(np.block([[Ad, Bd], [Cd, Dd]]) if n_x else np.hstack(
        [np.zeros((Dd.shape[0], 0)), Dd]))
    P = np.linalg.solve(np.eye(n_x) - Ad, Bd) if n_x else np.zeros((0, Bd.shape[1]))
    d = bank.decision
    cfg = fdi.decision_config(np.array(d.thresholds), d.filter, window=d.window, alpha=d.alpha,
                              persistence=d.persistence, latch=d.latch)
    return {"M": M, "n_x": n_x, "P": np.ascontiguousarray(P),
            "z_index": np.array(z_index, dtype=np.int64), "cfg": cfg,
            # a writable copy: a bank's read-only matrix would be a second signature of the
            # kernel (another compilation of the whole closed loop, about 40 s)
            "S": np.array(bank.structure_matrix, dtype=np.bool_, order="C"), "fdi_div": fdi_div,
            "names": bank.residual_names, "faults": [s or f for f, s in
                                                    zip(bank.faults, bank.fault_sensors,
                                                        strict=True)]}


def _faults_per_run(faults: Sequence[Any], n_runs: int) -> list[list[FaultSpec]]:
    """The same faults for every run, or one list per run."""
    items = list(faults)
    if all(isinstance(f, FaultSpec) for f in items):
        return [items] * n_runs
    if len(items) == n_runs and all(isinstance(f, (list, tuple)) for f in items) and \
            all(isinstance(g, FaultSpec) for f in items for g in f):
        return [list(f) for f in items]
    raise argument_error("simulate", "faults", f"{len(items)} items", "give FaultSpecs (the "
                         f"same for every run) or one list of FaultSpecs per run ({n_runs})")


def simulate(params: ParameterSet | Sequence[ParameterSet], scenario: Scenario, *,
             faults: Sequence[FaultSpec] | Sequence[Sequence[FaultSpec]] = (),
             bank: Any = None, seed: int = 0, runs: int | None = None,
             duration: float | None = None, options: SimulationOptions | None = None,
             first_run: int = 0, controller_params: ParameterSet | None = None) -> Any:
    """Simulate a batch of closed-loop runs of the nonlinear EMA-TVC axis.

    Parameters
    ----------
    params : ParameterSet or sequence of ParameterSet
        One set for every run, or one per run (a Monte Carlo batch); all must share the
        controller rates.
    scenario : Scenario
        The GNC command and the vehicle motion (:func:`tvcfdi.sim.scenarios.built_in`).
    faults : sequence of FaultSpec, or one sequence per run
        The sensor faults (:func:`tvcfdi.sim.faults.parse_fault`).
    bank : FilterBank, optional
        The residual generators and decision logic run online (its ``decision`` block).
    seed : int
        Campaign seed, ``0 <= seed < 2**63`` (:data:`SEED_LIMIT`); run ``i`` uses the random
        stream of ``(seed, first_run + i)``.
    runs : int, optional
        Number of runs (default: one per parameter set given).
    duration : float, optional
        Seconds (default: the scenario's); at most the scenario's (a scenario is data that
        ends and is not extended), and the records of the call must fit in memory
        (:func:`record_rule`).
    options : SimulationOptions, optional
    first_run : int
        Index of the batch's first run in its campaign (for the random streams).
    controller_params : ParameterSet, optional
        The set the ACC is tuned on, for every run. Default: each run's own set. A Monte Carlo
        campaign gives the nominal set here: a real controller is tuned once, on nominal
        values, and meets the perturbed plant.

    Returns
    -------
    xarray.Dataset
        Dims ``(run, time)``; variables ``true_<signal>``, ``meas_<sensor>``, the commands,
        ``r_<residual>``, ``alarm_<residual>`` and ``isolated`` (the structure column of the
        isolated fault, -1 unisolable, -2 none), with units in ``attrs``.

    Raises
    ------
    tvcfdi.errors.InputError
        Before anything is tuned or simulated, for any argument that breaks a rule (the module
        docstring lists them), including ``options.load_at = "motor"`` with a scenario whose
        load comes from the vehicle motion (a torque about the gimbal, not on the shaft).

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> from tvcfdi.sim.scenarios import built_in
    >>> ds = simulate(load_params(), built_in("step"), duration=0.05,
    ...               options=SimulationOptions(decimation=20))
    >>> ds.sizes["run"], ds.sizes["time"], float(ds.time[1])
    (1, 50, 0.001)
    """
    import xarray as xr

    options = options or SimulationOptions()
    sets = list(params) if isinstance(params, (list, tuple)) else [params]
    n_runs = runs if runs is not None else len(sets)
    check = "simulate"
    if n_runs < 1:
        raise argument_error(check, "runs", runs, "must be at least 1")
    if len(sets) not in (1, n_runs):
        raise argument_error(check, "params", f"{len(sets)} sets", f"give one set or one per run "
                             f"({n_runs})")
    sets = sets * n_runs if len(sets) == 1 else sets
    base = sets[0]
    dt = 1.0 / base.controller.current_rate
    for i, s in enumerate(sets):
        if s.controller != base.controller:
            raise argument_error(check, f"params[{i}].controller", s.name,
                                 "every run of a batch shares the controller rates")
    rule = seed_rule(seed)
    if rule:
        raise argument_error(check, "seed", seed, rule)
    if isinstance(first_run, bool) or not isinstance(first_run, (int, np.integer)) or \
            not (0 <= first_run and first_run + n_runs <= SEED_LIMIT):
        raise argument_error(check, "first_run", first_run, f"must be an integer from 0 to "
                             f"2**63 - runs ({n_runs}): the run indices seed the random "
                             "streams as signed 64-bit integers")
    duration = scenario.duration if duration is None else float(duration)
    if not (math.isfinite(duration) and duration > 0):
        raise argument_error(check, "duration", duration, "must be a positive number of seconds")
    rule = command_rate_rule(base.controller.current_rate, scenario.rate)
    if rule:
        raise InputError(base.name, [Problem("controller.current_rate",
                                             base.controller.current_rate, rule)],
                         what="parameter set")
    n_command = int(round(base.controller.current_rate / scenario.rate))
    n_ticks = int(round(duration / dt))
    if n_ticks < 1:
        raise argument_error(check, "duration", duration, f"is shorter than one tick ({dt} s)")
    rule = scenario_length_rule(scenario, n_ticks, dt)
    if rule:
        raise argument_error(check, "duration", duration, rule)
    if options.decimation < 1 or options.n_sub < 1:
        raise argument_error(check, "options", options, "decimation and n_sub must be >= 1")
    rule = load_at_rule(scenario, options.load_at)
    if rule:
        raise argument_error(check, "options.load_at", options.load_at, rule)
    per_run_faults = _faults_per_run(faults, n_runs)
    for i, fs in enumerate(per_run_faults):
        for f in fs:
            problems = f.problems(duration, dt)
            if problems:
                raise argument_error(check, f"faults of run {i}", f.describe(),
                                     "; ".join(problems))
        twice = duplicate_faults(fs)
        if twice:
            raise argument_error(check, f"faults of run {i}", twice[0].describe(),
                                 "is given twice; the same fault twice would be applied twice "
                                 "(give the summed size once)")
    if bank is not None:
        problems = bank_problems(bank, dt)
        if problems:
            raise InputError(bank.name or "filter bank", problems, what="filter bank")
    n_residuals = len(bank.residual_names) if bank is not None else 0
    rule = record_rule(n_runs, n_ticks, options.decimation, n_residuals,
                       "shorten the duration, raise options.decimation or simulate fewer runs "
                       "per call")
    if rule:
        raise argument_error(check, "duration", duration, rule)

    x0 = np.zeros((n_runs, layout.N_STATES))
    p = np.vstack([pack_plant(s, load_at=options.load_at, switches=options.switches)
                   for s in sets])
    if controller_params is not None and controller_params.controller != base.controller:
        raise argument_error(check, "controller_params", controller_params.name,
                             "must share the runs' controller rates")
    tuned = [controller_params] * n_runs if controller_params is not None else sets
    gains = np.vstack([law.pack_gains(tune_cascade(s, command_rate=scenario.rate),
                                      options.saturate) for s in tuned])
    sensors = np.stack([pack_sensors(s, options.sensors) for s in sets])
    divisors = sensor_divisors(base)
    fault_table, n_faults = pack_faults(per_run_faults, dt)
    seeds = np.array([[seed, first_run + i] for i in range(n_runs)], dtype=np.int64)
    table = np.ascontiguousarray(scenario.table())

    if bank is not None:
        arrays = bank_arrays(bank, dt)
    else:
        arrays = {"M": np.zeros((0, 1)), "n_x": 0, "P": np.zeros((0, 1)),
                  "z_index": np.zeros(1, dtype=np.int64), "cfg": np.array([0, 1, 1, 1, 1.0]),
                  "S": np.zeros((0, 0), dtype=np.bool_), "fdi_div": 1, "names": (),
                  "faults": []}
    n_r = arrays["M"].shape[0] - arrays["n_x"]
    n_rec = (n_ticks - 1) // options.decimation + 1
    true_out = np.zeros((n_runs, n_rec, closed_loop.N_TRUE))
    meas_out = np.zeros((n_runs, n_rec, closed_loop.N_MEASURED))
    cmd_out = np.zeros((n_runs, n_rec, closed_loop.N_COMMANDS))
    r_out = np.zeros((n_runs, n_rec, n_r))
    alarm_out = np.zeros((n_runs, n_rec, n_r), dtype=np.bool_)
    iso_out = np.full((n_runs, n_rec), -2, dtype=np.int64)
    # None: the bank (if any) runs as one batch; an array: the general path (compiled only then)
    general = (None if bank is None or closed_loop.bank_runs_batched(arrays["M"], arrays["cfg"])
               else np.ones(1))
    closed_loop.run_batch(
        x0, p, gains, sensors, divisors, options.sensors.speed_from_angle, fault_table,
        n_faults, seeds, table, n_command, n_ticks, options.n_sub, options.delay,
        bank is not None, general, arrays["fdi_div"], arrays["M"], arrays["n_x"], arrays["P"],
        arrays["z_index"], arrays["cfg"], arrays["S"], options.decimation, true_out,
        meas_out, cmd_out, r_out, alarm_out, iso_out)

    t = np.arange(n_rec) * options.decimation * dt
    data: dict[str, Any] = {}
    for j, name in enumerate(closed_loop.TRUE_SIGNALS):
        data[f"true_{name}"] = (("run", "time"), true_out[:, :, j],
                                {"units": TRUE_UNITS[name], "long_name": f"true {name}"})
    for j, name in enumerate(SIM_SENSORS):
        data[f"meas_{name}"] = (("run", "time"), meas_out[:, :, j],
                                {"units": SENSOR_UNITS[name], "long_name": f"measured {name}"})
    for j, name in enumerate(closed_loop.COMMANDS):
        data[name] = (("run", "time"), cmd_out[:, :, j], {"units": COMMAND_UNITS[name]})
    for j, name in enumerate(arrays["names"]):
        data[f"r_{name}"] = (("run", "time"), r_out[:, :, j], {"long_name": f"residual {name}"})
        data[f"alarm_{name}"] = (("run", "time"), alarm_out[:, :, j],
                                 {"long_name": f"alarm on {name}"})
    if bank is not None:
        data["isolated"] = (("run", "time"), iso_out, {
            "long_name": "isolated fault: structure column, -1 unisolable, -2 none",
            "faults": ",".join(arrays["faults"])})
    ds = xr.Dataset(data, coords={"run": np.arange(first_run, first_run + n_runs),
                                  "time": ("time", t, {"units": "s"})})
    ds.attrs.update({
        "model_revision": MODEL_REVISION, "scenario": scenario.name, "seed": seed,
        "params": ",".join(sorted({s.name for s in sets})),
        "params_hash": ",".join(sorted({s.content_hash() for s in sets})),
        "current_rate": base.controller.current_rate, "decimation": options.decimation,
        "faults": ";".join("|".join(f.describe() for f in fs) for fs in per_run_faults),
        "residuals": ",".join(arrays["names"]),
        "thresholds": ",".join(repr(t) for t in (bank.decision.thresholds if bank is not None
                                                  else ())),
    })
    return ds
