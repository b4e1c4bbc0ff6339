"""The report of Monte Carlo campaigns: the paper's Figs. 5-8 and the metrics tables.

From one or more campaign stores (:func:`tvcfdi.campaign.store.load`):

* :func:`reference_figure` (Fig. 5-like): the deflection command, the stroke reference, the
  vehicle-induced load and the commanded voltage, the median over the runs and the band
  between their extremes;
* :func:`residual_envelope_figure` (Fig. 6-like for a fault-free campaign, Fig. 7-like for a
  bias campaign): each residual's band over the runs against its thresholds ``+-tau``, the
  onset window shaded;
* :func:`consequence_figure` (Fig. 8-like): commanded, true and measured stroke of one run and
  the stroke error the ACC leaves when it follows a biased measurement, the onset and the first
  alarm marked;
* :func:`metrics_table` (Markdown) and :func:`metrics_json` (JSON) of :func:`tvcfdi.campaign.
  metrics.summary`, one row per campaign;
* :func:`write_report`: all of them into a folder.

The traces are those of the store (``trace_decimation`` of the records: 100 Hz by default).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tvcfdi.campaign import metrics
from tvcfdi.report.figures import save_figure
from tvcfdi.runtime.files import atomic_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["consequence_figure", "metrics_json", "metrics_table", "reference_figure",
           "report_files", "residual_envelope_figure", "write_report"]

#: Formats every figure is written in.
FORMATS = (".png", ".svg")

_REFERENCE = (("beta_cmd", "deflection command [deg]", np.degrees),
              ("stroke_ref", "stroke reference [mm]", lambda v: 1e3 * v),
              ("load", "vehicle-induced load [N m]", lambda v: v),
              ("v_q", "commanded v_q [V]", lambda v: v))


def _definition(ds: Any) -> dict[str, Any]:
    return json.loads(ds.attrs["campaign"])


def _onsets(ds: Any) -> np.ndarray:
    if "fault_onset" not in ds:
        return np.array([])
    first = ds["fault_onset"].values[:, 0]
    return first[np.isfinite(first)]


def _band(ax: Any, t: np.ndarray, values: np.ndarray, color: str, label: str) -> None:
    ax.fill_between(t, values.min(axis=0), values.max(axis=0), color=color, alpha=0.25,
                    lw=0, label=f"{label}: all runs")
    ax.plot(t, np.median(values, axis=0), color=color, lw=1, label=f"{label}: median")


def _mark_onsets(ax: Any, onsets: np.ndarray) -> None:
    if onsets.size:
        lo, hi = float(onsets.min()), float(onsets.max())
        if hi > lo:
            ax.axvspan(lo, hi, color="tab:gray", alpha=0.15, label="fault onsets")
        else:
            ax.axvline(lo, color="tab:gray", ls=":", lw=1, label="fault onset")


def _finish(fig: Figure, axes: Sequence[Any], title: str) -> Figure:
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    return fig


def _reference_signals(ds: Any) -> list[tuple[str, str, Any]]:
    # stores written before tvcfdi 0.2.1 lack the command, load and voltage traces
    return [item for item in _REFERENCE if f"trace_{item[0]}" in ds]


def _figure_kinds(ds: Any) -> list[str]:
    return ((["reference"] if _reference_signals(ds) else []) + ["residuals"]
            + (["consequence"] if _has_stroke_fault(ds) else []))


def reference_figure(ds: Any) -> Figure:
    """Fig. 5-like: the reference signals of a campaign, over its runs.

    Examples
    --------
    >>> import xarray as xr
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> ds = xr.Dataset({f"trace_{n}": (("run", "trace_time"), np.ones((2, 5)))
    ...                  for n in ("beta_cmd", "stroke_ref", "load", "v_q")},
    ...                 coords={"trace_time": t}, attrs={"campaign": '{"name": "x"}'})
    >>> len(reference_figure(ds).axes)
    4
    """
    from matplotlib.figure import Figure

    signals = _reference_signals(ds)
    if not signals:
        raise ValueError("the store has none of the reference traces "
                         f"({', '.join('trace_' + n for n, _, _ in _REFERENCE)})")
    fig = Figure(figsize=(9, 2 * len(signals)), layout="constrained")
    axes = fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0]
    t = np.asarray(ds.trace_time.values)
    for ax, (name, label, scale) in zip(axes, signals, strict=True):
        _band(ax, t, scale(np.asarray(ds[f"trace_{name}"].values)), "tab:blue", name)
        ax.set_ylabel(label)
    return _finish(fig, axes, f"{_definition(ds)['name']}: reference signals "
                   f"({ds.sizes['run']} runs)")


def residual_envelope_figure(ds: Any) -> Figure:
    """Fig. 6/7-like: each residual's band over the runs and its thresholds ``+-tau``.

    Examples
    --------
    >>> import xarray as xr
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> ds = xr.Dataset({"trace_r_a": (("run", "trace_time"), np.zeros((2, 5))),
    ...                  "threshold": (("residual",), [1.0])},
    ...                 coords={"trace_time": t, "residual": ["a"]}, attrs={"campaign":
    ...                     '{"name": "x", "faults": [], "thresholds": {"policy": "range"}}'})
    >>> len(residual_envelope_figure(ds).axes)
    1
    """
    from matplotlib.figure import Figure

    names = [str(n) for n in ds.residual.values]
    fig = Figure(figsize=(9, 2.6 * len(names) + 0.6), layout="constrained")
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    t = np.asarray(ds.trace_time.values)
    onsets = _onsets(ds)
    for ax, name, tau in zip(axes, names, ds["threshold"].values, strict=True):
        _band(ax, t, np.asarray(ds[f"trace_r_{name}"].values), "tab:blue", name)
        ax.axhline(tau, color="tab:red", ls="--", lw=1, label="threshold")
        ax.axhline(-tau, color="tab:red", ls="--", lw=1)
        _mark_onsets(ax, onsets)
        ax.set_ylabel(name)
    d = _definition(ds)
    faults = ", ".join(f"{f['kind']} on {f['sensor']}" for f in d.get("faults", [])) or \
        "fault-free"
    return _finish(fig, axes, f"{d['name']}: residuals of {ds.sizes['run']} runs ({faults}; "
                   f"thresholds: {d['thresholds']['policy']} policy)")


def consequence_figure(ds: Any, run: int = 0) -> Figure:
    """Fig. 8-like: stroke command, true and measured stroke of one run, and the stroke error.

    Examples
    --------
    >>> import xarray as xr
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> ds = xr.Dataset({**{f"trace_{n}": (("run", "trace_time"), np.zeros((1, 5)))
    ...                     for n in ("stroke_ref", "true_y_a", "meas_y_a")},
    ...                  "fault_onset": (("run", "fault"), [[0.5]]),
    ...                  "detection_delay": (("run",), [0.01])},
    ...                 coords={"trace_time": t}, attrs={"campaign": '{"name": "x"}'})
    >>> len(consequence_figure(ds).axes)
    2
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 5.5), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    t = np.asarray(ds.trace_time.values)
    one = ds.isel(run=run)
    ref = 1e3 * np.asarray(one["trace_stroke_ref"].values)
    true = 1e3 * np.asarray(one["trace_true_y_a"].values)
    top.plot(t, ref, lw=1, label="stroke reference")
    top.plot(t, true, lw=1, label="true stroke")
    top.plot(t, 1e3 * np.asarray(one["trace_meas_y_a"].values), lw=0.8, ls="--",
             label="measured y_a")
    top.set_ylabel("stroke [mm]")
    bottom.plot(t, ref - true, lw=1, color="tab:purple", label="reference - true stroke")
    bottom.set_ylabel("stroke error [mm]")
    onset = float(one["fault_onset"].values[0])
    delay = float(one["detection_delay"].values)
    for ax in (top, bottom):
        if np.isfinite(onset):
            ax.axvline(onset, color="tab:gray", ls=":", lw=1, label="fault onset")
            if np.isfinite(delay):
                ax.axvline(onset + delay, color="tab:red", lw=1,
                           label=f"first alarm (+{1e3 * delay:.3g} ms)")
    return _finish(fig, [top, bottom], f"{_definition(ds)['name']}: closed-loop consequence "
                   f"(run {int(one.run.values) if 'run' in one.coords else run})")


def _row(ds: Any) -> dict[str, Any]:
    d = _definition(ds)
    s = metrics.summary(ds)
    return {"campaign": d["name"], "runs": s["runs"], "of": d["runs"],
            "thresholds": d["thresholds"]["policy"], **s}


def metrics_json(stores: Sequence[Any]) -> str:
    """The summaries of the campaigns, as a JSON array (one object per campaign)."""
    return _json_text([_row(ds) for ds in stores])


def _json_text(rows: Sequence[dict[str, Any]]) -> str:
    return json.dumps(list(rows), indent=2) + "\n"


def metrics_table(stores: Sequence[Any]) -> str:
    """The metrics of the campaigns as Markdown: one row per campaign, then per residual.

    Examples
    --------
    >>> import xarray as xr
    >>> ds = xr.Dataset({"false_alarm": (("run",), [False, True]),
    ...                  "detected": (("run",), [False, False]),
    ...                  "detection_delay": (("run",), [np.nan, np.nan]),
    ...                  "isolation": (("run",), [0, 0]),
    ...                  "threshold": (("residual",), [1.0]),
    ...                  "peak_ratio": (("run", "residual"), [[0.5], [1.5]])},
    ...                 coords={"residual": ["r_a"]}, attrs={"campaign": json.dumps(
    ...                     {"name": "x", "runs": 2, "thresholds": {"policy": "range"},
    ...                      "faults": []})})
    >>> print(metrics_table([ds]).splitlines()[2])
    | x | 2 | range | 1 / 2 | - | - | - | - | - | - |
    """
    return _table_text([_row(ds) for ds in stores])


def _table_text(rows: Sequence[dict[str, Any]]) -> str:
    head = ("| campaign | runs | thresholds | false alarms | detected | correctly isolated | "
            "unisolable | wrongly isolated | worst delay, ms | min margin above threshold |")
    lines = [head, "|" + "---|" * head.count(" | ") + "---|"]
    per = ["", "| campaign | residual | threshold | max \\|r\\|/tau (run) | "
           "min \\|r\\|/tau after onset |", "|---|---|---|---|---|"]
    for r in rows:
        n = r["faulty_runs"]
        faulty = (f"{r['detected']} / {n}", f"{r['correctly_isolated']} / {n}",
                  f"{r['unisolable']} / {n}", f"{r['wrongly_isolated']} / {n}") if n else \
            ("-",) * 4
        delay = r["max_detection_delay"]
        margin = r.get("min_detection_margin")
        lines.append(f"| {r['campaign']} | {r['runs']} | {r['thresholds']} | "
                     f"{r['false_alarms']} / {r['runs']} | " + " | ".join(faulty)
                     + f" | {'-' if delay is None else f'{1e3 * delay:.3g}'} | "
                     f"{'-' if margin is None else f'{100 * margin:+.0f} %'} |")
        for name, c in r["residuals"].items():
            after = c.get("min_fault_peak_ratio")
            per.append(f"| {r['campaign']} | {name} | {c['threshold']:.4g} | "
                       f"{c['max_peak_ratio']:.3g} | "
                       f"{'-' if after is None else f'{after:.3g}'} |")
    return "\n".join(lines + per) + "\n"


def report_files(stores: Sequence[Any]) -> list[str]:
    """The file names :func:`write_report` writes for these stores (to check before)."""
    names = []
    for ds in stores:
        name = _definition(ds)["name"]
        names += [f"{name}-{k}{suffix}" for k in _figure_kinds(ds) for suffix in FORMATS]
    return names + ["metrics.md", "metrics.json"]


def _has_stroke_fault(ds: Any) -> bool:
    return any(f["sensor"] == "y_a" for f in _definition(ds).get("faults", []))


def write_report(stores: Sequence[Any], folder: str | os.PathLike[str]) -> list[Path]:
    """Write every figure (PNG and SVG) and the metrics tables of ``stores`` into ``folder``
    (which must exist); returns the paths written."""
    out = Path(folder)
    written = []
    for ds in stores:
        name = _definition(ds)["name"]
        draw = {"reference": reference_figure, "residuals": residual_envelope_figure,
                "consequence": consequence_figure}
        for kind in _figure_kinds(ds):
            fig = draw[kind](ds)
            for suffix in FORMATS:
                written.append(save_figure(fig, out / f"{name}-{kind}{suffix}"))
    rows = [_row(ds) for ds in stores]  # the summaries once, for both tables
    for file, text in (("metrics.md", _table_text(rows)), ("metrics.json", _json_text(rows))):
        with atomic_path(out / file) as tmp:
            Path(tmp).write_text(text)
        written.append(out / file)
    return written
