"""What every command shares: the typer apps, the console, error reporting, option
helpers and the printing of a bank."""

from __future__ import annotations

import contextlib
import functools
import sys
from collections.abc import Callable, Iterator
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from typer.core import TyperGroup

from tvcfdi.errors import EXIT_INPUT_ERROR, InputError, option_error


class OneParagraphErrors(TyperGroup):
    """The command group, with usage errors (unknown option, bad choice, missing argument)
    reported in the same one-paragraph form as bad files, naming the option, exit code 2."""

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            code = super().main(*args, standalone_mode=False, **kwargs)
        except Exception as error:
            if type(error).__name__ == "Abort":
                console(stderr=True).print("aborted")
                sys.exit(1)
            if not (hasattr(error, "format_message") and hasattr(error, "exit_code")):
                raise  # not a usage error: a bug, shown as the traceback it is
            ctx = getattr(error, "ctx", None)
            if type(error).__name__ == "NoArgsIsHelpError":
                console().print(error.format_message(), markup=False, highlight=False)
                sys.exit(0)
            where = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            message = error.format_message().replace("Value error, ", "").rstrip(".")
            console(stderr=True).print(f"[bold red]error:[/] {escape(message)}{escape(where)}.",
                                       soft_wrap=True)
            sys.exit(error.exit_code)
        sys.exit(code if isinstance(code, int) else 0)


CONTEXT = {"help_option_names": ["-h", "--help"]}

app = typer.Typer(
    cls=OneParagraphErrors,
    help="tvcfdi: model-based sensor fault detection and isolation for EMA-driven TVC.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings=CONTEXT,
)
params_app = typer.Typer(help="Show or check parameter sets.", no_args_is_help=True,
                         context_settings=CONTEXT)
app.add_typer(params_app, name="params")
filter_app = typer.Typer(help="Check or show filter files.", no_args_is_help=True,
                         context_settings=CONTEXT)
app.add_typer(filter_app, name="filter")


def _version(value: bool) -> None:
    if value:
        from tvcfdi import __version__

        typer.echo(f"tvcfdi {__version__}")
        raise typer.Exit(0)


@app.callback()
def root(
    version: Annotated[bool, typer.Option(
        "--version", callback=_version, is_eager=True,
        help="Print the version and exit.")] = False,
) -> None:
    """tvcfdi: model-based sensor fault detection and isolation for EMA-driven TVC."""


def console(stderr: bool = False) -> Console:
    # Off a terminal (CI logs, pipes) rich would wrap tables at 80 columns.
    stream = sys.stderr if stderr else sys.stdout
    return Console(file=stream, width=None if stream.isatty() else 120, highlight=False)


def fail(message: str) -> None:
    console(stderr=True).print(f"[bold red]error:[/] {escape(message)}", soft_wrap=True)
    raise typer.Exit(EXIT_INPUT_ERROR)


EXIT_NUMERICAL_FAILURE = 1


def typed_error(error: Exception, module: str, name: str) -> bool:
    """Whether ``error`` is ``module.name``, without importing the module (if it was never
    imported, nothing could have raised its error)."""
    mod = sys.modules.get(module)
    return mod is not None and isinstance(error, getattr(mod, name))


def user_errors(func):
    """Report bad input (exit 2) and numerical failures (exit 1) as one paragraph."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except InputError as error:
            fail(str(error))
        except Exception as error:
            if typed_error(error, "tvcfdi.tvc.bank", "NumericalSynthesisError") or \
                    typed_error(error, "tvcfdi.fdi.errors", "FDINumericalError"):
                console(stderr=True).print(f"[bold red]failed:[/] {escape(str(error))}",
                                            soft_wrap=True)
                raise typer.Exit(EXIT_NUMERICAL_FAILURE) from None
            if typed_error(error, "tvcfdi.fdi.errors", "FDISynthesisError"):
                fail(f"{func.__name__.replace('_cmd', '')}: {error}")  # not achievable
            raise

    return wrapper


class Disturbance(StrEnum):
    motor = "motor"
    nozzle = "nozzle"


ParamsOption = Annotated[
    str | None,
    typer.Option("--params", "-p", help="Parameter file (TOML) or shipped set name.",
                 show_default="callisto_class"),
]


def split_names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def fmt(x: float) -> str:
    return f"{x:.6g}"


DISPLAY_CUTOFF = 1e-7


def tf_text(num: Any, den: Any) -> str:
    def poly(c: Any) -> str:
        terms = []
        deg = len(c) - 1
        for k, a in enumerate(c):
            if a == 0:
                continue
            power = deg - k
            mono = "" if power == 0 else ("s" if power == 1 else f"s^{power}")
            coef = f"{a:.6g}" if (mono == "" or abs(a) != 1) else ("-" if a < 0 else "")
            terms.append(f"{coef}{' ' if coef not in ('', '-') and mono else ''}{mono}")
        return " + ".join(terms).replace("+ -", "- ") or "0"

    return f"({poly(num)}) / ({poly(den)})" if len(den) > 1 else poly(num / den[0])


def residual_rows(q) -> list[tuple[str, str]]:
    """Nonzero entries of a one-output filter as transfer functions, for display only.

    Coefficients below DISPLAY_CUTOFF of the row's largest are round-off of the synthesis on
    this badly scaled plant (its entries span 1e-4 to 1e8) and are not printed; the filter file
    keeps every digit.
    """
    import control as ct
    import numpy as np

    rows = []
    tf = ct.ss2tf(q)
    nums = [np.atleast_1d(np.ravel(tf.num[0][j])).astype(float) for j in range(q.ninputs)]
    dens = [np.atleast_1d(np.ravel(tf.den[0][j])).astype(float) for j in range(q.ninputs)]
    scale = max(float(np.abs(n).max()) for n in nums) or 1.0
    for j, name in enumerate(q.input_labels):
        num = np.where(np.abs(nums[j]) < DISPLAY_CUTOFF * scale, 0.0, nums[j])
        if not num.any():
            continue
        num = np.trim_zeros(num, "f")
        rows.append((name, tf_text(num, dens[j])))
    return rows


def print_bank(out: Console, bank, params_name: str) -> None:
    import numpy as np

    inputs = escape("[" + ", ".join(bank.inputs) + "]")
    what = bank.case or "a custom sensor set"
    out.print(f"[bold]Residual generators[/] for {what} ({params_name}), inputs {inputs}, "
              f"sampled at {1 / bank.sample_time:g} Hz ({bank.discretization})")
    for r in bank.residuals:
        poles_text = ", ".join(show_pole(z) for z in r.poles) or "none (static)"
        out.print(f"\n[bold]{r.name}[/]: order {r.order}, poles {poles_text}")
        for name, text in residual_rows(r.sys):
            out.print(f"    from {name:8s} {escape(text)}", soft_wrap=True)
    total = sum(r.order for r in bank.residuals)
    out.print(f"\n(coefficients below {DISPLAY_CUTOFF:g} of a residual's largest not shown)")
    out.print(f"total order {total}; structure matrix (rows residuals, columns "
              f"{', '.join(bank.faults)}):")
    for row in np.asarray(bank.structure_matrix, dtype=int):
        out.print("    " + " ".join(str(v) for v in row))
    print_decision(out, bank)


def describe_evaluation(cfg) -> str:
    """The evaluation signal a decision configuration compares with its thresholds."""
    if cfg.filter == "rms":
        return f"moving RMS of r over {cfg.window} samples"
    if cfg.filter == "lowpass":
        return f"low-passed |r| (alpha {cfg.alpha:g})"
    return "|r|"


def print_decision(out: Console, bank) -> None:
    cfg = bank.decision
    if cfg is None:
        out.print("no decision block (thresholds): residuals only")
        return
    evaluation = describe_evaluation(cfg)
    policy = cfg.policy
    if policy.kind == "range":
        how = f"{policy.fraction:g} x normal operating range x |static gain|"
    elif policy.kind == "data":
        how = f"{policy.margin:g} x the largest fault-free residual"
    else:
        how = "fixed by hand"
    out.print(f"decision logic: {evaluation} above threshold for {cfg.persistence} "
              f"sample(s), {'latching' if cfg.latch else 'non-latching'}; thresholds {how}",
              soft_wrap=True)
    table = Table()
    table.add_column("residual")
    table.add_column("threshold", justify="right")
    for name, thr in zip(bank.residual_names, cfg.thresholds, strict=True):
        table.add_row(name, fmt(thr))
    out.print(table)


def show_pole(z: complex) -> str:
    # a repeated pole splits by ~eps^(1/k) under round-off; print it as the real pole it is
    if abs(z.imag) <= 1e-4 * max(1.0, abs(z)):
        return f"{z.real:.4g}"
    return f"{z.real:.4g}{z.imag:+.4g}j"


def print_budgets(out: Console, p) -> None:
    from tvcfdi.tvc import budgets

    table = Table(title="Physical budgets", title_justify="left")
    for col in ("budget", "need", "have", "unit", "margin", ""):
        table.add_column(col)
    for b in budgets(p):
        table.add_row(b.name, fmt(b.need), fmt(b.have), b.unit, f"{b.margin:.2f}",
                      "[green]ok[/]" if b.ok else "[red]FAIL[/]")
    out.print(table)


def check_target(option: str, target: Path, force: bool) -> None:
    """An output path must not be a folder, must have an existing parent folder that this
    process can create files in, and is overwritten only with --force (a parameter file is
    never silently replaced by a filter file).

    Checked before a command computes anything, so that bad output paths cost no work and no
    output is written when another is refused. Writability is probed the way the output will
    be written (:func:`tvcfdi.runtime.files.atomic_path`): a temporary file created beside the
    target and removed again, which also catches folders ``os.access`` calls writable but the
    filesystem refuses (``/proc``, a read-only mount, running as root).
    """
    import os
    import tempfile

    if target.is_dir():
        raise option_error(option, str(target), "is a folder; give a file name")
    if target.parent.exists() and not target.parent.is_dir():
        raise option_error(option, str(target), f"'{target.parent}' is a file, not a folder")
    if not target.parent.is_dir():
        raise option_error(option, str(target), f"its folder '{target.parent}' does not exist "
                           "(create it first)")
    if target.exists() and not force:
        raise option_error(option, str(target), "the file exists; give --force to overwrite it")
    try:
        fd, probe = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                     suffix=".probe")
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise option_error(option, str(target), f"cannot create a file in its folder "
                           f"'{target.parent}' ({reason.lower()}); give a writable "
                           "folder") from None
    os.close(fd)
    try:
        os.unlink(probe)
    except OSError:
        pass


def check_distinct(outputs: dict[str, Path | None]) -> None:
    """Two outputs of one command must not be one file (the later would replace the
    earlier): compared after resolving links, ``..`` and the working folder.

    ``outputs`` maps each option to its path (None: not given).
    """
    seen: dict[Path, str] = {}
    for option, path in outputs.items():
        if path is None:
            continue
        try:
            key = path.resolve()
        except (OSError, RuntimeError):  # a link loop: compare as written
            key = path.absolute()
        if key in seen:
            raise option_error(option, str(path), f"is the same file as {seen[key]}; give "
                               "each output its own path (one would overwrite the other)")
        seen[key] = option


@contextlib.contextmanager
def progress_bar(label: str, total: int) -> Iterator[Callable[..., None]]:
    """A rich progress bar on stderr (only on a terminal: logs and pipes stay clean); yields
    the function to call after each step."""
    if not sys.stderr.isatty():
        yield lambda *_: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    with Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console(stderr=True), transient=True) as bar:
        task = bar.add_task(label, total=total)

        def advance(*_: Any) -> None:
            bar.advance(task)

        yield advance
