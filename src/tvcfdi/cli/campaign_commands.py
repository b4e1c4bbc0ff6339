"""``tvcfdi campaign``: Monte Carlo campaigns on dask with resumable Zarr results."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from tvcfdi.cli.common import CONTEXT, app, console, fmt, user_errors
from tvcfdi.errors import option_error

campaign_app = typer.Typer(help="Monte Carlo campaigns: list, show, run, report.",
                           no_args_is_help=True, context_settings=CONTEXT)
app.add_typer(campaign_app, name="campaign")


@campaign_app.command("list")
@user_errors
def campaign_list() -> None:
    """The built-in campaigns (the paper's Section 5)."""
    from tvcfdi.campaign.definitions import built_in_names, load_definition

    table = Table(title="Built-in campaigns", title_justify="left")
    for col in ("name", "runs", "duration, s", "description"):
        table.add_column(col)
    for name in built_in_names():
        d = load_definition(name)
        table.add_row(name, str(d.runs), f"{d.duration:g}", escape(d.description))
    console().print(table)


@campaign_app.command("show")
@user_errors
def campaign_show(name: Annotated[str, typer.Argument(help="A built-in campaign or a TOML "
                                                      "file.")]) -> None:
    """Print a campaign's TOML (a built-in's, to start a file from; a file's, validated)."""
    from tvcfdi.campaign.definitions import built_in_names, built_in_text, load_definition

    d = load_definition(name)
    text = built_in_text(name) if name in built_in_names() else d.to_toml()
    sys.stdout.write(text)


@campaign_app.command("run")
@user_errors
def campaign_run(
    name: Annotated[str, typer.Argument(help="A built-in campaign or a TOML file.")],
    store_dir: Annotated[Path | None, typer.Option(
        "--out", "--store", help="The campaign's Zarr store (a directory; rerun the same "
                                 "command to resume).",
        show_default="NAME.zarr in the current directory")] = None,
    scheduler: Annotated[str | None, typer.Option(
        help="Address of a running dask scheduler, e.g. tcp://HOST:8786.",
        show_default="a LocalCluster")] = None,
    workers: Annotated[int | None, typer.Option(
        help="Worker processes of the LocalCluster.", show_default="the cores")] = None,
    runs: Annotated[int | None, typer.Option(
        help="Number of runs instead of the definition's (a store of N whole chunks grows "
             "to more runs of the same campaign).", show_default="the definition's")] = None,
    thresholds_from: Annotated[Path | None, typer.Option(
        "--thresholds-from", help="Set the thresholds from this fault-free campaign's store "
                                  "(the data policy: --margin x its largest |r|) instead of "
                                  "the definition's policy.")] = None,
    margin: Annotated[float, typer.Option(
        help="With --thresholds-from: the margin over the largest fault-free |r| (>= 1).")
    ] = 1.2,
) -> None:
    """Run a campaign, or resume it: only the chunks missing from the store are computed."""
    from tvcfdi.campaign.definitions import load_definition, parse_definition
    from tvcfdi.campaign.runner import run_campaign

    if runs is not None and runs < 1:
        raise option_error("--runs", runs, "must be an integer >= 1")

    if workers is not None and workers < 1:
        raise option_error("--workers", workers, "must be an integer >= 1")
    if workers is not None and scheduler is not None:
        raise option_error("--workers", workers, "goes with a LocalCluster, not --scheduler")
    if not (math.isfinite(margin) and margin >= 1.0):
        raise option_error("--margin", margin, "must be a number >= 1")
    d = load_definition(name)
    if runs is not None:
        d = parse_definition({**d.canonical(), "runs": runs}, name)
    if thresholds_from is not None:
        if not (thresholds_from / "zarr.json").is_file():
            raise option_error("--thresholds-from", str(thresholds_from),
                               "is not a campaign store (no zarr.json)")
        d = parse_definition({**d.canonical(), "thresholds": {
            "policy": "data", "store": str(thresholds_from), "margin": margin,
            "persistence": d.thresholds.persistence}}, name)
    if store_dir is None:
        store_dir = Path(f"{d.name}.zarr")
    err = console(stderr=True)
    started = time.perf_counter()
    state: dict = {}

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    progress = Progress("[progress.description]{task.description}", BarColumn(),
                        MofNCompleteColumn(), TextColumn("{task.fields[rate]}"),
                        TimeElapsedColumn(), TimeRemainingColumn(), console=err,
                        disable=not err.is_terminal)

    def plan(todo: int, done: int) -> None:
        state["todo"], state["done"] = todo, done
        if done:
            err.print(f"resuming: {done} of {d.runs} runs already in the store")
        state["task"] = progress.add_task(f"{d.name}: runs", total=d.runs, completed=done,
                                          rate="")

    def chunk(_start: int, count: int) -> None:
        state["new"] = state.get("new", 0) + count
        rate = state["new"] / (time.perf_counter() - started)
        progress.update(state["task"], advance=count, rate=f"{rate:.2f} runs/s")

    try:
        with progress:
            root = run_campaign(d, store_dir, scheduler=scheduler, workers=workers,
                                on_plan=plan, on_chunk=chunk)
    except KeyboardInterrupt:
        err.print(f"interrupted: the finished chunks are in {escape(str(store_dir))}; rerun "
                  "the same command to resume")
        raise typer.Exit(130) from None
    elapsed = time.perf_counter() - started
    out = console()
    out.print(f"[bold]{escape(d.name)}[/]: {state.get('todo', 0)} runs computed in "
              f"{elapsed:.1f} s, {state.get('done', 0)} already stored; store "
              f"{escape(str(root))}", soft_wrap=True)
    _report(out, root)


@campaign_app.command("report")
@user_errors
def campaign_report(
    stores: Annotated[list[Path] | None, typer.Argument(
        metavar="STORE...",
        help="Campaign stores (one or more), e.g. fault-free.zarr bias-y_a.zarr.",
        show_default=False)] = None,
    store_dir: Annotated[Path | None, typer.Option(
        "--store", help="A campaign store (the same as giving it as an argument).")] = None,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", help="Write the figures (Figs. 5-8 like, PNG and SVG) and the metrics "
                      "(metrics.md, metrics.json) into this folder, made if missing.")] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite existing files.")] = False,
) -> None:
    """The metrics of campaign stores: detection, false alarms, worst margins; with --out,
    the figures and the tables as files."""
    from tvcfdi.campaign import store

    paths = list(stores or []) + ([store_dir] if store_dir is not None else [])
    if not paths:
        raise option_error("STORE", None, "give at least one campaign store")
    if out_dir is not None and out_dir.exists() and not out_dir.is_dir():
        raise option_error("--out", str(out_dir), "is a file; give a folder")
    out = console()
    loaded = [store.load(p) for p in paths]
    for path, ds in zip(paths, loaded, strict=True):
        _report(out, path, ds)
    if out_dir is None:
        return
    from tvcfdi.report.campaign import report_files, write_report

    existing = [n for n in report_files(loaded) if (out_dir / n).exists()]
    if existing and not force:
        raise option_error("--out", str(out_dir), f"already holds {', '.join(existing[:3])}"
                           + (" ..." if len(existing) > 3 else "") + "; give --force to "
                           "overwrite them or another folder")
    if not out_dir.exists():
        out_dir.mkdir(parents=True)
        out.print(f"made {escape(str(out_dir))}")
    with console(stderr=True).status("drawing the figures"):
        written = write_report(loaded, out_dir)
    out.print(f"wrote {len(written)} files into {escape(str(out_dir))}: "
              + ", ".join(escape(p.name) for p in written if p.suffix != ".svg"),
              soft_wrap=True)


def _report(out, root: Path, ds=None) -> None:
    import json

    from tvcfdi.campaign import metrics, store

    ds = store.load(root) if ds is None else ds
    d = json.loads(ds.attrs["campaign"])
    s = metrics.summary(ds)
    missing = d["runs"] - s["runs"]
    out.print(f"campaign [bold]{escape(d['name'])}[/]: {s['runs']} of {d['runs']} runs"
              + (f" ([yellow]{missing} missing: rerun to resume[/])" if missing else ""),
              soft_wrap=True)
    table = Table(title="Campaign metrics", title_justify="left")
    for col in ("metric", "value"):
        table.add_column(col, justify="left" if col == "metric" else "right")
    table.add_row("false alarms (runs)", f"{s['false_alarms']} / {s['runs']}")
    if s["faulty_runs"]:
        n = s["faulty_runs"]
        table.add_row("detected", f"{s['detected']} / {n}")
        table.add_row("correctly isolated (of the detected)", f"{s['correctly_isolated']} / {n}")
        table.add_row("wrongly isolated", f"{s['wrongly_isolated']} / {n}")
        table.add_row("unisolable", f"{s['unisolable']} / {n}")
        if s["max_detection_delay"] is not None:
            table.add_row("worst detection delay, s", f"{s['max_detection_delay']:.4g}")
        if "min_detection_margin" in s:
            table.add_row("min margin above threshold (detecting residuals)",
                          f"{100 * s['min_detection_margin']:+.0f} %")
        if "stroke_error_end" in s and any(f["sensor"] == "y_a" for f in d["faults"]):
            lo, hi = s["stroke_error_end"]
            table.add_row("stroke error at the end (cmd - true), mm",
                          f"{lo * 1e3:.4g} .. {hi * 1e3:.4g}")
    out.print(table)
    res = Table(title="Per residual", title_justify="left")
    cols = ["residual", "threshold", "max |r| / tau (whole run)"]
    if s["faulty_runs"]:
        cols.append("min |r| / tau after onset")
    for col in cols:
        res.add_column(col, justify="left" if col == "residual" else "right")
    for name, r in s["residuals"].items():
        row = [name, fmt(r["threshold"]), f"{r['max_peak_ratio']:.3g}"]
        if s["faulty_runs"]:
            row.append(f"{r['min_fault_peak_ratio']:.3g}")
        res.add_row(*row)
    out.print(res)


@campaign_app.command("thresholds")
@user_errors
def campaign_thresholds(
    store_arg: Annotated[Path | None, typer.Argument(
        metavar="STORE", help="A fault-free campaign's store.", show_default=False)] = None,
    store_dir: Annotated[Path | None, typer.Option(
        "--store", help="The same as the argument.")] = None,
    margin: Annotated[float, typer.Option(help="Data policy: margin x max fault-free |r| "
                                          "(>= 1).")] = 1.2,
) -> None:
    """The thresholds a fault-free campaign gives: the campaign's own (its policy) and the
    data-driven ones (margin x the largest fault-free |r| over every run)."""
    import json

    import numpy as np

    from tvcfdi.campaign import store
    from tvcfdi.runtime.thresholds import thresholds_from_data

    if not (math.isfinite(margin) and margin >= 1.0):
        raise option_error("--margin", margin, "must be a number >= 1")
    store_dir = store_arg if store_arg is not None else store_dir
    if store_dir is None:
        raise option_error("STORE", None, "give a fault-free campaign's store")
    ds = store.load(store_dir)
    d = json.loads(ds.attrs["campaign"])
    if np.isfinite(ds["fault_onset"].values).any():
        raise option_error("--store", str(store_dir), "holds a campaign with faults; "
                           "thresholds come from a fault-free one")
    data = thresholds_from_data(ds["peak_abs"].values[:, None, :], margin)
    policy = d["thresholds"]["policy"]
    label = {"range": f"range ({d['thresholds']['fraction']:g} of the operating range)",
             "file": "the filter file's", "data": "data (another store)"}[policy]
    out = console()
    out.print(f"campaign [bold]{escape(d['name'])}[/]: {ds.sizes['run']} of {d['runs']} "
              "fault-free runs", soft_wrap=True)
    table = Table(title="Thresholds", title_justify="left")
    for col in ("residual", f"campaign's: {label}", "max fault-free |r|",
                f"data: {margin:g} x max |r|", "data / campaign's"):
        table.add_column(col, justify="left" if col == "residual" else "right")
    for j, name in enumerate(ds.residual.values):
        own = float(ds["threshold"].values[j])
        table.add_row(str(name), fmt(own), fmt(float(ds["peak_abs"].values[:, j].max())),
                      fmt(float(data[j])), f"{data[j] / own:.3g}")
    out.print(table)
    out.print("use them in a campaign file: \\[thresholds] policy = \"data\", store = "
              f"\"{escape(str(store_dir))}\", margin = {margin:g}; or run with "
              f"--thresholds-from {escape(str(store_dir))} --margin {margin:g}", soft_wrap=True)
