"""``tvcfdi simulate``: the high-fidelity (nonlinear) closed loop with the online FDI bank."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from tvcfdi.cli.common import (
    ParamsOption,
    app,
    check_distinct,
    check_target,
    console,
    fmt,
    user_errors,
)
from tvcfdi.errors import InputError, Problem, option_error

SCENARIO_HELP = "Built-in scenario (step, sweep, paper-reference) or a CSV/netCDF file."
OUT_SUFFIXES = (".nc",)
RECORD_SUFFIXES = (".csv", ".nc")


@app.command("simulate")
@user_errors
def simulate_cmd(
    scenario: Annotated[str, typer.Option(help=SCENARIO_HELP)] = "paper-reference",
    params: ParamsOption = None,
    filters: Annotated[Path | None, typer.Option(
        help="Filter file whose bank and decision logic run online (tvcfdi synthesize; for "
             "this plant design it with --back-emf).",
        show_default="the case-1 bank with back-EMF, see --thresholds")] = None,
    thresholds: Annotated[str, typer.Option(
        help="Thresholds of the default bank (no --filters): 'data', twice the peaks of a "
             "fault-free paper-reference run of these parameters; 'range', 5 % of each "
             "sensor's operating range (the paper's policy).")] = "data",
    fdi: Annotated[bool, typer.Option(
        "--fdi/--no-fdi", help="Run the online FDI bank.")] = True,
    fault: Annotated[list[str] | None, typer.Option(
        "--fault", help="Sensor fault SENSOR:KIND:SIZE@TIME (kinds bias, drift, gain, stuck, "
                        "noise, dropout; SI units; seconds), e.g. y_a:bias:1e-3@5; "
                        "repeatable.")] = None,
    duration: Annotated[float | None, typer.Option(
        help="Seconds to simulate.", show_default="the scenario's")] = None,
    speed_from_angle: Annotated[bool, typer.Option(
        "--speed-from-angle/--speed-sensor",
        help="Measure omega_m as the resolver angle differentiated over the speed-loop "
             "period, as many EMA drives do, instead of with a speed sensor.")] = False,
    current_offset: Annotated[float, typer.Option(
        help="Offset of the current sensors (i_q, i_d) [A].")] = 0.0,
    seed: Annotated[int, typer.Option(
        help="Seed of the sensor noise, 0 to 2**63 - 1 (stored in --out as its decimal text: "
             "netCDF-3 attributes hold 32-bit integers only).")] = 0,
    decimation: Annotated[int, typer.Option(
        help="Record every N-th current-loop tick.")] = 20,
    out_file: Annotated[Path | None, typer.Option(
        "--out", help="Write the run as netCDF (.nc): true and measured signals, commands, "
                      "residuals, alarms.")] = None,
    record: Annotated[Path | None, typer.Option(
        help="Also write the measured signals at the full rate as a record (.csv or .nc) "
             "for 'tvcfdi evaluate'.")] = None,
    plot: Annotated[Path | None, typer.Option(
        help="Write a figure (.png, .pdf, .svg): command and stroke, residuals and "
             "thresholds.")] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite existing outputs.")] = False,
) -> None:
    """Simulate one EMA-TVC axis on the high-fidelity nonlinear plant under the embedded ACC,
    with sensor models, faults and, given --filters, the online FDI bank.

    Every option, file and output path is checked before anything is designed or simulated:
    the run must fit in the scenario's data (a scenario is not extended) and its records in
    memory, each fault's onset must fall on a tick the run samples, and no two outputs may be
    one file."""
    from tvcfdi.sim.faults import duplicate_faults, parse_fault
    from tvcfdi.sim.highfidelity import command_rate_rule, record_rule, scenario_length_rule
    from tvcfdi.sim.seeds import seed_rule

    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise option_error("--duration", duration, "must be a positive number of seconds")
    if decimation < 1:
        raise option_error("--decimation", decimation, "must be an integer >= 1")
    rule = seed_rule(seed)
    if rule:
        raise option_error("--seed", seed, rule)
    if not math.isfinite(current_offset):
        raise option_error("--current-offset", current_offset, "must be a finite current (A)")
    if thresholds not in ("data", "range"):
        raise option_error("--thresholds", thresholds, "must be 'data' or 'range'")
    if filters is not None and not fdi:
        raise option_error("--filters", str(filters), "cannot be combined with --no-fdi")
    outputs = {"--out": out_file, "--record": record, "--plot": plot}
    for option, path, suffixes in (("--out", out_file, OUT_SUFFIXES),
                                   ("--record", record, RECORD_SUFFIXES),
                                   ("--plot", plot, (".png", ".pdf", ".svg"))):
        if path is not None:
            if path.suffix.lower() not in suffixes:
                raise option_error(option, str(path), f"the name must end in "
                                   f"{' or '.join(suffixes)}")
            check_target(option, path, force)
    check_distinct(outputs)
    from tvcfdi.sim.scenarios import BUILT_IN, built_in, scenario_from_file

    if scenario in BUILT_IN:
        run_scenario = built_in(scenario)
    elif Path(scenario).suffix.lower() in RECORD_SUFFIXES:
        run_scenario = scenario_from_file(scenario)
    else:
        raise option_error("--scenario", scenario, f"is neither a built-in scenario "
                           f"({', '.join(BUILT_IN)}) nor a .csv/.nc file")
    from tvcfdi.tvc.params import load_params

    p = load_params(params)
    rate = p.controller.current_rate
    rule = command_rate_rule(rate, run_scenario.rate)
    if rule:
        raise InputError(_params_source(params), [Problem("controller.current_rate", rate,
                                                          rule)], what="parameter file")
    dt = 1.0 / rate
    length = run_scenario.duration if duration is None else duration
    n_ticks = int(round(length / dt))
    if n_ticks < 1:
        raise option_error("--duration", duration, f"is shorter than one current-loop tick "
                           f"({dt:g} s at controller.current_rate = {rate:g} Hz)")
    rule = scenario_length_rule(run_scenario, n_ticks, dt)
    if rule:
        raise option_error("--duration", duration, rule)
    faults = [parse_fault(text, duration=length, dt=dt) for text in (fault or [])]
    twice = duplicate_faults(faults)
    if twice:
        text = next(t for t, f in zip(fault or [], faults, strict=True) if f == twice[0])
        raise option_error("--fault", text, "is given twice; the same fault twice would be "
                           "applied twice (give the summed size once)")
    bank = None
    if filters is not None:
        from tvcfdi.sim.highfidelity import bank_problems
        from tvcfdi.tvc.filterfile import load_bank

        bank = load_bank(filters, params=p)
        problems = bank_problems(bank, dt)
        if problems:
            raise InputError(str(filters), problems, what="filter file")
    n_residuals = len(bank.residual_names) if bank is not None else (3 if fdi else 0)
    rule = record_rule(1, n_ticks, decimation, n_residuals,
                       "shorten --duration or raise --decimation")
    if rule:
        raise option_error("--duration", length, f"with --decimation {decimation}, {rule}")
    if record is not None:
        rule = record_rule(1, n_ticks, 1, 0, "shorten --duration (the record keeps every tick)")
        if rule:
            raise option_error("--record", str(record), f"for --duration {length:g}, {rule}")
    if bank is None and fdi:
        from tvcfdi.sim.calibration import default_bank

        what = ("calibrating its thresholds on a fault-free paper-reference run"
                if thresholds == "data" else "setting its thresholds from the operating ranges")
        with console(stderr=True).status(f"designing the case-1 bank with back-EMF and {what}"):
            bank = default_bank(p, thresholds=thresholds, speed_from_angle=speed_from_angle)
    from tvcfdi.sim.highfidelity import SimulationOptions, simulate
    from tvcfdi.sim.sensors import SensorOptions

    sensors = SensorOptions(speed_from_angle=speed_from_angle, current_offset=current_offset)

    started = time.perf_counter()
    with console(stderr=True).status(f"simulating {length:g} s of the nonlinear closed loop "
                                     "(the first run on a machine compiles the kernels)"):
        ds = simulate(p, run_scenario, faults=faults, bank=bank, seed=seed, duration=length,
                      options=SimulationOptions(decimation=decimation, sensors=sensors))
        if record is not None:
            full = simulate(p, run_scenario, faults=faults, bank=None, seed=seed,
                            duration=length,
                            options=SimulationOptions(decimation=1, sensors=sensors))
    elapsed = time.perf_counter() - started
    out = console()
    fault_text = "; ".join(f.describe() for f in faults) or "none"
    out.print(f"[bold]High-fidelity closed loop[/] ({escape(p.name)}): scenario "
              f"{escape(run_scenario.name)}, {length:g} s at {p.controller.current_rate:g} Hz "
              f"in {elapsed:.2f} s; faults: {escape(fault_text)}", soft_wrap=True)
    if bank is not None:
        if filters is None:
            policy = bank.decision.policy
            how = policy.note if policy.kind == "data" else (
                f"{policy.fraction:g} of each sensor's operating range")
            out.print(f"online FDI: the case-1 bank with back-EMF; thresholds {escape(how)}, "
                      f"persistence {bank.decision.persistence}", soft_wrap=True)
        if not (bank.design is not None and bank.design.back_emf):
            out.print("[yellow]note:[/] the bank was designed without back-EMF (Eq. 8), which "
                      "this plant has: residuals that use i_q see k_t omega_m / R_m as a fault "
                      "(design it with 'tvcfdi synthesize --back-emf')", soft_wrap=True)
        _summary(out, ds, bank)
    if out_file is not None:
        _write_netcdf(ds, out_file)
        out.print(f"wrote {escape(str(out_file))}")
    if record is not None:
        from tvcfdi.runtime.records import write_record
        from tvcfdi.sim.faults import SENSOR_UNITS

        names = ("theta_m", "omega_m", "y_a", "i_q", "F_e")
        columns = {n: full[f"meas_{n}"].values[0] for n in names}
        columns["v_q"] = full["v_q"].values[0]
        units = {**{n: SENSOR_UNITS[n] for n in names}, "v_q": "V"}
        write_record(record, full.time.values, columns, units=units,
                     attrs={"title": "tvcfdi simulate: measured signals (high-fidelity loop)"})
        out.print(f"wrote {escape(str(record))} (t, {', '.join(columns)})")
    if plot is not None:
        from tvcfdi.report.figures import save_figure, simulation_figure

        save_figure(simulation_figure(ds, bank), plot)
        out.print(f"wrote {escape(str(plot))}")


def _summary(out, ds, bank) -> None:
    import numpy as np

    table = Table(title="Online FDI", title_justify="left")
    for col in ("residual", "peak |r|", "threshold", "peak / threshold", "first alarm, s"):
        table.add_column(col, justify="left" if col == "residual" else "right")
    t = ds.time.values
    for name, thr in zip(bank.residual_names, bank.decision.thresholds, strict=True):
        peak = float(np.max(np.abs(ds[f"r_{name}"].values[0])))
        alarm = ds[f"alarm_{name}"].values[0]
        first = f"{t[int(alarm.argmax())]:.4g}" if alarm.any() else "-"
        table.add_row(name, fmt(peak), fmt(thr), f"{peak / thr:.3g}", first)
    out.print(table)
    iso = ds["isolated"].values[0]
    labels = ds["isolated"].attrs["faults"].split(",")
    alarmed = iso != -2
    if not alarmed.any():
        out.print("no fault detected")
        return
    k = int(alarmed.argmax())
    final = int(iso[-1])
    verdict = (f"fault in sensor {labels[final]}" if final >= 0 else
               "fault detected but unisolable")
    out.print(f"{verdict} (first alarm at t = {t[k]:.4g} s)")


def _params_source(params: str | None) -> str:
    """How :func:`tvcfdi.tvc.params.load_params` names the parameter file in its messages."""
    from tvcfdi.tvc.params import DEFAULT_PARAMS, shipped_sets

    name = DEFAULT_PARAMS if params is None else params
    if not Path(name).suffix and name in shipped_sets():
        return f"{name} (shipped)"
    return str(Path(name))


def _write_netcdf(ds, path: Path) -> None:
    """The run as netCDF-3 (scipy), atomically. netCDF-3 has no boolean type (alarms are
    written as int8) and its integer attributes are 32-bit: the seed, up to 2**63 - 1, is
    written as its decimal text (``int(ds.attrs["seed"])`` reads it back)."""
    from tvcfdi.runtime.files import atomic_path

    out = ds.copy()
    out.attrs["seed"] = str(ds.attrs["seed"])
    for name in list(out.data_vars):
        if out[name].dtype == bool:  # netCDF-3 has no boolean type
            out[name] = out[name].astype("int8")
    with atomic_path(path) as tmp:
        out.to_netcdf(tmp, engine="scipy")
