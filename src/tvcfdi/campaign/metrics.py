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
* ``isolation[run]``: the final verdict, :data:`VERDICTS` (``correct`` when the isolated
  fault is the injected sensor's).

:func:`summary` adds ``min_detection_margin``: over the faulty runs, the smallest
``max_i fault_peak_ratio[run, i] - 1``, how far the residual that detects the fault rises
above its threshold (the paper: "exceeded by at least 20 %").
"""

from __future__ import annotations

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
    return {"peak_ratio": (("run", "residual"), peak),
            "fault_peak_ratio": (("run", "residual"), fault_peak),
            "false_alarm": (("run",), false_alarm), "false_alarm_time": (("run",), false_time),
            "detected": (("run",), detected), "detection_delay": (("run",), delay),
            "isolation": (("run",), verdict)}


def summary(ds: Any) -> dict[str, Any]:
    """Campaign figures: counts, rates and per-residual worst margins."""
    n = ds.sizes["run"]
    faulty = np.isfinite(ds["fault_onset"].values[:, 0]) if "fault_onset" in ds else \
        np.zeros(n, dtype=bool)
    iso = ds["isolation"].values
    out: dict[str, Any] = {
        "runs": int(n), "faulty_runs": int(faulty.sum()),
        "false_alarms": int(ds["false_alarm"].values.sum()),
        "detected": int(ds["detected"].values[faulty].sum()),
        "correctly_isolated": int((iso[faulty] == 1).sum()),
        "wrongly_isolated": int((iso[faulty] == 2).sum()),
        "unisolable": int((iso[faulty] == 3).sum()),
        "max_detection_delay": (float(np.nanmax(ds["detection_delay"].values))
                                if np.isfinite(ds["detection_delay"].values).any() else None),
        "residuals": {},
    }
    if faulty.any():
        # what detection rests on: the residual that rises most above its threshold after the
        # onset; the paper asks every fault to exceed its threshold by at least 20 %
        strongest = np.nanmax(ds["fault_peak_ratio"].values[faulty], axis=1)
        out["min_detection_margin"] = float(strongest.min() - 1.0)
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
