"""Command-line interface: ``tvcfdi --help``.

Every command turns bad user input (:class:`tvcfdi.errors.InputError`, or a ``ValueError``
raised while checking options) into one paragraph on stderr and exit code 2.
"""

from __future__ import annotations

import functools
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from tvcfdi.errors import EXIT_INPUT_ERROR, InputError

app = typer.Typer(
    help="tvcfdi: model-based sensor fault detection and isolation for EMA-driven TVC.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
params_app = typer.Typer(help="Show or check parameter sets.", no_args_is_help=True)
app.add_typer(params_app, name="params")


def _console(stderr: bool = False) -> Console:
    # Off a terminal (CI logs, pipes) rich would wrap tables at 80 columns.
    stream = sys.stderr if stderr else sys.stdout
    return Console(file=stream, width=None if stream.isatty() else 120, highlight=False)


def _fail(message: str) -> None:
    _console(stderr=True).print(f"[bold red]error:[/] {message}", soft_wrap=True)
    raise typer.Exit(EXIT_INPUT_ERROR)


def user_errors(func):
    """Report bad input as one paragraph and exit 2, never a traceback."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except InputError as error:
            _fail(str(error))
        except ValueError as error:
            _fail(f"{func.__name__.replace('_cmd', '')}: {error}")

    return wrapper


class Disturbance(StrEnum):
    motor = "motor"
    nozzle = "nozzle"


ParamsOption = Annotated[
    str | None,
    typer.Option("--params", "-p", help="Parameter file (TOML) or shipped set name.",
                 show_default="callisto_class"),
]


def _fmt(x: float) -> str:
    return f"{x:.6g}"


@params_app.command("show")
@user_errors
def params_show(
    file: Annotated[str | None, typer.Argument(help="Parameter file or shipped set name.")] = None,
) -> None:
    """Print a parameter set: every value, its SI unit and its source."""
    from tvcfdi.tvc import load_params, shipped_sets

    p = load_params(file)
    out = _console()
    table = Table(title=f"{p.name}: {p.description}", title_justify="left")
    for col in ("quantity", "value", "unit", "source"):
        table.add_column(col, justify="right" if col == "value" else "left")
    for path, value, unit, source in p.entries():
        table.add_row(path, _fmt(value), unit, source)
    out.print(table)
    out.print(f"shipped sets: {', '.join(shipped_sets())}; parameter hash {p.content_hash()[:16]}")


@params_app.command("validate")
@user_errors
def params_validate(
    file: Annotated[Path, typer.Argument(help="Parameter file to check.")],
) -> None:
    """Check a parameter file: field rules, then the physical budgets. Exit 2 on any failure."""
    from tvcfdi.tvc import budgets, load_params

    p = load_params(file)
    out = _console()
    _print_budgets(out, p)
    failed = [b for b in budgets(p) if not b.ok]
    if failed:
        rules = " ".join(f"{b.name}: need {_fmt(b.need)} {b.unit}, have {_fmt(b.have)} {b.unit} "
                         f"({b.rule})." for b in failed)
        _fail(f"Invalid parameter file '{file}': physical budget failed. {rules}")
    out.print(f"[green]ok[/]: '{file}' is a valid parameter set ({p.name}).")


def _print_budgets(out: Console, p) -> None:
    from tvcfdi.tvc import budgets

    table = Table(title="Physical budgets", title_justify="left")
    for col in ("budget", "need", "have", "unit", "margin", ""):
        table.add_column(col)
    for b in budgets(p):
        table.add_row(b.name, _fmt(b.need), _fmt(b.have), b.unit, f"{b.margin:.2f}",
                      "[green]ok[/]" if b.ok else "[red]FAIL[/]")
    out.print(table)


@app.command("model")
@user_errors
def model_cmd(
    params: ParamsOption = None,
    case: Annotated[str, typer.Option(help="Table 1 configuration, case1 ... case5.")] = "case1",
    disturbance: Annotated[Disturbance, typer.Option(
        help="Where d enters: motor shaft (paper Eq. 16) or nozzle gimbal.")] = Disturbance.motor,
    back_emf: Annotated[bool, typer.Option(
        "--back-emf", help="Add the back-EMF term that Eq. 8 neglects.")] = False,
) -> None:
    """Summarise the linear TVC synthesis model: parameters, states, modes and DC gains."""
    from tvcfdi.tvc import CASES, dc_gains, load_params, structural_mode, synthesis_model

    p = load_params(params)
    if case not in CASES:
        raise ValueError(f"--case {case!r} is unknown: choose from {', '.join(CASES)}")
    sys_ = synthesis_model(p, case=case, disturbance=disturbance.value, back_emf=back_emf)
    out = _console()
    out.print(f"[bold]TVC synthesis model[/] {p.name} / {case} ({CASES[case].description}); "
              f"d at the {disturbance.value}{', with back-EMF' if back_emf else ''}")

    n, m = p.nozzle, p.motor
    table = Table(title="Linear-model parameters (SI)", title_justify="left")
    for col in ("symbol", "value", "unit", "meaning"):
        table.add_column(col)
    rows = [
        ("R_m", m.R_m, "ohm", "winding resistance"), ("L_m", m.L_m, "H", "winding inductance"),
        ("k_t", m.k_t, "N m/A", "torque constant"), ("b_a", m.b_a, "N m s/rad", "motor viscous"),
        ("J_a", p.J_a, "kg m^2", "motor-side inertia (rotor+screw+rod)"),
        ("L_g", p.L_g, "m/rad", "transmission ratio"),
        ("eta_e", p.transmission.eta_direct, "1", "direct efficiency"),
        ("k_s", p.compliance.k_s, "N/m", "anchorage stiffness"),
        ("c_s", p.compliance.c_s, "N s/m", "anchorage damping"),
        ("J_G", n.J_G, "kg m^2", "nozzle inertia about gimbal, J_e + M_e L_e^2"),
        ("k_e", n.k_e, "N m/rad", "gimbal stiffness"), ("b_e", n.b_e, "N m s/rad",
                                                          "gimbal damping"),
        ("L_a", n.L_a, "m", "lever arm"),
    ]
    for sym, val, unit, meaning in rows:
        table.add_row(sym, _fmt(val), unit, meaning)
    out.print(table)
    out.print("states: " + ", ".join(sys_.state_labels) + "; inputs: "
              + ", ".join(sys_.input_labels) + "; outputs: " + ", ".join(sys_.output_labels))

    eig = Table(title="Eigenvalues", title_justify="left")
    for col in ("eigenvalue [1/s]", "|lambda| [rad/s]", "f [Hz]", "damping"):
        eig.add_column(col, justify="right")
    for lam in sorted(np.linalg.eigvals(sys_.A), key=lambda z: (abs(z), -z.imag)):
        if lam.imag < 0:
            continue
        mag = abs(lam)
        eig.add_row(f"{lam.real:.5g}{'' if lam.imag == 0 else f' ± {lam.imag:.5g}j'}",
                    _fmt(mag), _fmt(mag / (2 * np.pi)), f"{-lam.real / mag:.3f}")
    out.print(eig)
    modes = structural_mode(p)
    out.print(f"structural (two-mass) mode: {modes['structural']:.1f} rad/s = "
              f"{modes['structural'] / (2 * np.pi):.2f} Hz (estimate "
              f"sqrt(k_s(L_a^2/J_G + L_g^2/(eta J_a)) + k_e/J_G) = "
              f"{modes['two_mass_estimate'] / (2 * np.pi):.2f} Hz); "
              f"gimbal-spring mode {modes['rigid'] / (2 * np.pi):.2f} Hz")

    gains = dc_gains(sys_)
    dc = Table(title="DC gains", title_justify="left")
    dc.add_column("output")
    for name in sys_.input_labels[:2]:
        dc.add_column(f"from {name}", justify="right")
    for i, name in enumerate(sys_.output_labels):
        dc.add_row(name, *(_fmt(g) for g in gains[i, :2]))
    out.print(dc)
    _print_budgets(out, p)


def main() -> None:  # pragma: no cover - console-script entry
    app()
