"""Per-run metrics of a campaign chunk, and the campaign summary.

From the records at the campaign's ``decimation`` (the online decision logic runs at every
FDI sample inside the simulator; the alarms latch, so a first alarm is timed to one record
period; peaks ``max |r|`` are taken over the recorded samples):

* ``peak_ratio[run, residual]``: ``max_t |r_i| / tau_i`` over the whole run;
* ``fault_peak_ratio[run, residual]``: the same from the first fault onset on (NaN fault-free);
* ``false_alarm[run]``, ``false_alarm_time[run]``: an alarm before the first onset (or at all
  in a fault-free run), and its time;
* ``detected[run]``, ``detection_delay[run]``: a residual whose first alarm comes at or after
  the first onset (an alarm latched before it is a false alarm, not a detection), and the
  delay of the earliest such alarm from the onset;
* ``first_alarm_time[run, residual]``: each residual's first alarm (NaN: none);
* ``isolation[run]``: the final verdict, :data:`VERDICTS` (``correct`` when the isolated
  fault is the injected sensor's).

:func:`summary` counts isolation verdicts over the detected runs, and adds
``min_detection_margin``: over the detected runs, the smallest ``max_i fault_peak_ratio[run,
i] - 1`` over the residuals ``i`` whose first alarm came at or after the onset
(``first_alarm_time``), how far the residuals that detect the fault rise above their thresholds
(the paper: "exceeded by at least 20 %").
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

__all__ = ["VERDICTS", "chunk_metrics", "summary"]

#: Codes of ``isolation``.
VERDICTS = ("none", "correct", "wrong", "unisolable")


def chunk_metrics(ds: Any, thresholds: np.ndarray, residuals: list[str],
                  fault_labels: list[str], onset: np.ndarray, sensor: list[str | None]
                  ) -> dict[str, tuple[tuple[str, ...], np.ndarray]]:
    """Metrics of one simulated chunk. ``onset[run]`` is the first fault onset (NaN
    fault-free), ``sensor[run]`` the first fault's sensor (None fault-free)."""
    t = ds.time.values
    n = ds.sizes["run"]
    R = np.stack([np.abs(ds[f"r_{name}"].values) for name in residuals], axis=-1)
    ratio = R / np.asarray(thresholds)[None, None, :]
    each = np.stack([ds[f"alarm_{name}"].values for name in residuals], axis=-1)
    alarm = each.any(axis=-1)
    # each residual's first alarm time (inf: none); alarms may latch, so detection is a
    # residual whose *first* alarm comes at or after the onset
    first = np.where(each.any(axis=1), t[each.argmax(axis=1)], np.inf)
    peak = ratio.max(axis=1)
    fault_peak = np.full((n, len(residuals)), np.nan)
    false_alarm = np.zeros(n, dtype=bool)
    false_time = np.full(n, np.nan)
    detected = np.zeros(n, dtype=bool)
    delay = np.full(n, np.nan)
    verdict = np.zeros(n, dtype=np.int8)
    iso = ds["isolated"].values
    for i in range(n):
        before = t < onset[i] if np.isfinite(onset[i]) else np.ones_like(t, dtype=bool)
        early = alarm[i] & before
        if early.any():
            false_alarm[i] = True
            false_time[i] = t[int(early.argmax())]
        if np.isfinite(onset[i]):
            fault_peak[i] = ratio[i, ~before].max(axis=0)
            late = first[i][first[i] >= onset[i]]
            if late.size and np.isfinite(late.min()):
                detected[i] = True
                delay[i] = float(late.min()) - onset[i]
        final = int(iso[i, -1])
        if final == -2:
            verdict[i] = 0
        elif final == -1:
            verdict[i] = 3
        else:
            verdict[i] = 1 if sensor[i] is not None and fault_labels[final] == sensor[i] else 2
    first_time = np.where(np.isfinite(first), first, np.nan)
    return {"peak_ratio": (("run", "residual"), peak),
            "first_alarm_time": (("run", "residual"), first_time),
            "fault_peak_ratio": (("run", "residual"), fault_peak),
            "false_alarm": (("run",), false_alarm), "false_alarm_time": (("run",), false_time),
            "detected": (("run",), detected), "detection_delay": (("run",), delay),
            "isolation": (("run",), verdict)}


def _detection_margins(ds: Any) -> np.ndarray:
    """Per run: how far the residuals that detected the fault (first alarm at or after the
    onset) rise above their thresholds after it, ``max fault_peak_ratio - 1`` over them."""
    ratio = ds["fault_peak_ratio"].values
    if "first_alarm_time" in ds:
        onset = ds["fault_onset"].values[:, :1]
        with np.errstate(invalid="ignore"):
            detecting = ds["first_alarm_time"].values >= onset
        ratio = np.where(detecting, ratio, np.nan)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: no detection
        return np.nanmax(ratio, axis=1) - 1.0


def summary(ds: Any) -> dict[str, Any]:
    """Campaign figures: counts, rates and per-residual worst margins."""
    n = ds.sizes["run"]
    faulty = np.isfinite(ds["fault_onset"].values[:, 0]) if "fault_onset" in ds else \
        np.zeros(n, dtype=bool)
    iso = ds["isolation"].values
    detected = ds["detected"].values & faulty
    out: dict[str, Any] = {
        "runs": int(n), "faulty_runs": int(faulty.sum()),
        "false_alarms": int(ds["false_alarm"].values.sum()),
        "detected": int(detected.sum()),
        # a verdict counts where the fault was detected: a run that false-alarmed before the
        # onset and raised nothing new after it has a final verdict that the fault did not make
        "correctly_isolated": int((iso[detected] == 1).sum()),
        "wrongly_isolated": int((iso[detected] == 2).sum()),
        "unisolable": int((iso[detected] == 3).sum()),
        "max_detection_delay": (float(np.nanmax(ds["detection_delay"].values))
                                if np.isfinite(ds["detection_delay"].values).any() else None),
        "residuals": {},
    }
    if detected.any():
        out["min_detection_margin"] = float(_detection_margins(ds)[detected].min())
    if "stroke_error_end" in ds:
        end = ds["stroke_error_end"].values
        out["stroke_error_end"] = [float(end.min()), float(end.max())]
    for j, name in enumerate(ds.residual.values):
        col = {"threshold": float(ds["threshold"].values[j]),
               "max_peak_ratio": float(ds["peak_ratio"].values[:, j].max())}
        if faulty.any():
            fp = ds["fault_peak_ratio"].values[faulty, j]
            col["min_fault_peak_ratio"] = float(fp.min())
        out["residuals"][str(name)] = col
    return out
