"""The campaign report's figures and tables: their examples, and figures on synthetic stores."""

import doctest
import json

import numpy as np
import xarray as xr

from tvcfdi.report import campaign as report


def test_doctests_pass():
    result = doctest.testmod(report)
    assert result.attempted >= 4 and result.failed == 0


def _store(faults):
    t = np.linspace(0.0, 2.0, 21)
    runs = 3
    rng = np.random.default_rng(0)
    data = {f"trace_{n}": (("run", "trace_time"), rng.normal(size=(runs, t.size)))
            for n in ("beta_cmd", "stroke_ref", "load", "v_q", "true_y_a", "meas_y_a",
                      "r_r_a", "r_r_b")}
    onset = np.full((runs, 1), 1.0 if faults else np.nan)
    data.update({"threshold": (("residual",), [2.0, 3.0]),
                 "fault_onset": (("run", "fault"), onset),
                 "detection_delay": (("run",), np.full(runs, 0.01 if faults else np.nan))})
    definition = {"name": "synthetic", "runs": runs, "faults": faults,
                  "thresholds": {"policy": "data"}}
    return xr.Dataset(data, coords={"trace_time": t, "residual": ["r_a", "r_b"],
                                    "run": np.arange(runs)},
                      attrs={"campaign": json.dumps(definition)})


def test_envelope_bounds_every_run_and_thresholds_are_drawn_both_signs():
    ds = _store([{"sensor": "y_a", "kind": "bias"}])
    fig = report.residual_envelope_figure(ds)
    assert len(fig.axes) == 2
    for ax, name, tau in zip(fig.axes, ("r_a", "r_b"), (2.0, 3.0), strict=True):
        band = ax.collections[0].get_paths()[0].vertices[:, 1]
        values = ds[f"trace_r_{name}"].values
        assert np.isclose(band.max(), values.max()) and np.isclose(band.min(), values.min())
        levels = sorted(line.get_ydata()[0] for line in ax.lines
                        if line.get_label() in ("threshold", "_child2", "_child3")
                        or line.get_linestyle() == "--")
        assert levels == [-tau, tau]


def test_figure_kinds_follow_the_faults():
    assert report._figure_kinds(_store([])) == ["reference", "residuals"]
    assert report._figure_kinds(_store([{"sensor": "y_a", "kind": "bias"}]))[-1] == \
        "consequence"
    assert "consequence" not in report._figure_kinds(_store([{"sensor": "i_q",
                                                              "kind": "bias"}]))
