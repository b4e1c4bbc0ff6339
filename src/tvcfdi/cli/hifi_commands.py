"""``tvcfdi simulate``: the high-fidelity (nonlinear) closed loop with the online FDI bank."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from tvcfdi.cli.common import ParamsOption, app, check_target, console, fmt, user_errors
from tvcfdi.errors import option_error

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
    seed: Annotated[int, typer.Option(help="Seed of the sensor noise.")] = 0,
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
    with sensor models, faults and, given --filters, the online FDI bank."""
    from tvcfdi.sim.faults import parse_fault

    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise option_error("--duration", duration, "must be a positive number of seconds")
    if decimation < 1:
        raise option_error("--decimation", decimation, "must be an integer >= 1")
    if thresholds not in ("data", "range"):
        raise option_error("--thresholds", thresholds, "must be 'data' or 'range'")
    if filters is not None and not fdi:
        raise option_error("--filters", str(filters), "cannot be combined with --no-fdi")
    for option, path, suffixes in (("--out", out_file, OUT_SUFFIXES),
                                   ("--record", record, RECORD_SUFFIXES),
                                   ("--plot", plot, (".png", ".pdf", ".svg"))):
        if path is not None:
            if path.suffix.lower() not in suffixes:
                raise option_error(option, str(path), f"the name must end in "
                                   f"{' or '.join(suffixes)}")
            check_target(option, path, force)
    from tvcfdi.sim.scenarios import BUILT_IN, built_in, scenario_from_file

    if scenario in BUILT_IN:
        run_scenario = built_in(scenario)
    elif Path(scenario).suffix.lower() in RECORD_SUFFIXES:
        run_scenario = scenario_from_file(scenario)
    else:
        raise option_error("--scenario", scenario, f"is neither a built-in scenario "
                           f"({', '.join(BUILT_IN)}) nor a .csv/.nc file")
    length = run_scenario.duration if duration is None else duration
    faults = [parse_fault(text, duration=length) for text in (fault or [])]

    from tvcfdi.tvc.params import load_params

    p = load_params(params)
    bank = None
    if filters is not None:
        from tvcfdi.tvc.filterfile import load_bank

        bank = load_bank(filters, params=p)
    elif fdi:
        from tvcfdi.sim.calibration import default_bank

        what = ("calibrating its thresholds on a fault-free paper-reference run"
                if thresholds == "data" else "setting its thresholds from the operating ranges")
        with console(stderr=True).status(f"designing the case-1 bank with back-EMF and {what}"):
            bank = default_bank(p, thresholds=thresholds)
    from tvcfdi.sim.highfidelity import SimulationOptions, simulate

    started = time.perf_counter()
    with console(stderr=True).status(f"simulating {length:g} s of the nonlinear closed loop "
                                     "(the first run on a machine compiles the kernels)"):
        ds = simulate(p, run_scenario, faults=faults, bank=bank, seed=seed, duration=length,
                      options=SimulationOptions(decimation=decimation))
        if record is not None:
            full = simulate(p, run_scenario, faults=faults, bank=None, seed=seed,
                            duration=length, options=SimulationOptions(decimation=1))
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


def _write_netcdf(ds, path: Path) -> None:
    from tvcfdi.runtime.files import atomic_path

    out = ds.copy()
    for name in list(out.data_vars):
        if out[name].dtype == bool:  # netCDF-3 has no boolean type
            out[name] = out[name].astype("int8")
    with atomic_path(path) as tmp:
        out.to_netcdf(tmp, engine="scipy")
