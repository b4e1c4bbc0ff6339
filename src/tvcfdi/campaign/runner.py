"""Running a campaign: per-run draws, chunks on dask.distributed, results into the store.

Run ``i``'s random draws depend only on ``(seed, i)``: parameter ``k`` of
:data:`~tvcfdi.campaign.definitions.PERTURBABLE` is drawn from the stream
``SeedSequence([seed, i, 1, k])``, fault ``k``'s size and onset from
``SeedSequence([seed, i, 2, k])``, and the simulator draws the sensor noise from ``(seed, i)``.
So the results are the same, bit for bit, for any number of workers and any chunk size.

Each dask task simulates one chunk of runs (:func:`simulate_chunk`: one call of
:func:`tvcfdi.sim.highfidelity.simulate` with ``runs=count, first_run=start``) and returns a
small Dataset (metrics, draws, decimated traces); the driver writes it to the store
(:mod:`tvcfdi.campaign.store`), so workers need no shared file system.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tvcfdi.campaign import metrics, store
from tvcfdi.campaign.definitions import PERTURBABLE, CampaignDefinition
from tvcfdi.errors import InputError, Problem, option_error
from tvcfdi.sim.faults import FAULT_KINDS, SIM_SENSORS, FaultSpec

__all__ = ["Prepared", "draw_faults", "draw_parameters", "input_hashes", "prepare",
           "run_campaign", "simulate_chunk"]

#: The signals kept as decimated traces besides the residuals (the report's Figs. 5-8).
TRACES = ("beta_cmd", "stroke_ref", "true_y_a", "meas_y_a", "true_omega_m", "true_i_q",
          "load", "v_q")


@dataclass(frozen=True)
class Prepared:
    """What every task needs: the definition, nominal parameters, scenario and bank."""

    definition: CampaignDefinition
    params: Any
    scenario: Any
    bank: Any


def _nominal(definition: CampaignDefinition) -> Any:
    from tvcfdi.tvc.params import load_params

    return load_params(definition.params)


def _scenario(definition: CampaignDefinition) -> Any:
    from tvcfdi.sim.scenarios import BUILT_IN, built_in, scenario_from_file

    s = built_in(definition.scenario) if definition.scenario in BUILT_IN else \
        scenario_from_file(definition.scenario)
    if definition.duration > s.duration + 1e-9:
        raise InputError(definition.name, [Problem("duration", definition.duration,
                         f"is longer than the scenario {s.name!r} ({s.duration:g} s)")],
                         what="campaign file")
    return s.truncated(definition.duration)


def _check_onset_ticks(definition: CampaignDefinition, dt: float) -> None:
    """Every onset a fault can draw acts on a tick the run samples (the simulator's rule,
    :meth:`tvcfdi.sim.faults.FaultSpec.problems`), checked before any run: the definition
    alone cannot, it does not know the current-loop rate."""
    for k, f in enumerate(definition.faults):
        rule = f.onset_problem(definition.duration, dt)
        if rule:
            raise InputError(definition.name, [Problem(f"faults[{k}].onset", f.onset, rule)],
                             what="campaign file")


def _thresholds_from_store(path: str, margin: float) -> np.ndarray:
    from tvcfdi.runtime.thresholds import thresholds_from_data

    ds = store.load(path)
    if "fault_onset" in ds and np.isfinite(ds["fault_onset"].values).any():
        raise InputError(path, [Problem("thresholds.store", path, "holds a campaign with "
                                        "faults; the data policy needs a fault-free one")],
                         what="campaign file")
    peak = ds["peak_abs"].values  # (run, residual)
    return thresholds_from_data(peak[:, None, :], margin)


def _file_hash(path: str, field: str, definition: CampaignDefinition) -> str:
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as error:
        raise InputError(definition.name, [Problem(field, path, f"cannot be read "
                                                   f"({error.strerror or error})")],
                         what="campaign file") from None


def input_hashes(definition: CampaignDefinition) -> dict[str, str]:
    """Content hashes of what the definition names by reference: the parameter set, a filter
    file, a scenario file, the fault-free store of the data thresholds; and the simulator's
    model revision (:data:`tvcfdi.sim.highfidelity.MODEL_REVISION`). A store records them; a
    changed file, or a simulator whose runs come out differently, is a changed campaign."""
    from tvcfdi.sim.highfidelity import MODEL_REVISION
    from tvcfdi.sim.scenarios import BUILT_IN as SCENARIOS

    out = {"simulator": MODEL_REVISION, "params": _nominal(definition).content_hash()}
    if definition.bank.file is not None:
        out["bank.file"] = _file_hash(definition.bank.file, "bank.file", definition)
    if definition.scenario not in SCENARIOS:
        out["scenario"] = _file_hash(definition.scenario, "scenario", definition)
    if definition.thresholds.store is not None:
        import hashlib
        import json

        ref = Path(definition.thresholds.store)
        meta = _file_hash(str(ref / "zarr.json"), "thresholds.store", definition)
        chunks = sorted(store.completed(ref))
        out["thresholds.store"] = hashlib.sha256(json.dumps([meta, chunks]).encode()
                                                 ).hexdigest()
    return out


def prepare(definition: CampaignDefinition) -> Prepared:
    """Load the parameters and scenario, build the bank and set its thresholds."""
    p = _nominal(definition)
    scenario = _scenario(definition)
    _check_onset_ticks(definition, 1.0 / p.controller.current_rate)
    b, th = definition.bank, definition.thresholds
    if b.file is not None:
        from tvcfdi.tvc.filterfile import load_bank

        bank = load_bank(b.file, params=p)
    else:
        from tvcfdi.tvc.bank import design_bank

        bank = design_bank(p, b.case, back_emf=b.back_emf)
    if th.policy == "range":
        from tvcfdi.tvc.bank import range_decision

        bank = bank.with_decision(range_decision(bank, p, fraction=th.fraction,
                                                 persistence=th.persistence))
    elif th.policy == "data":
        thr = _thresholds_from_store(th.store, th.margin)
        bank = bank.with_decision({"thresholds": [float(x) for x in thr],
                                   "persistence": th.persistence})
    return Prepared(definition, p, scenario, bank)


def draw_parameters(definition: CampaignDefinition, nominal: Any, run: int
                    ) -> tuple[Any, np.ndarray]:
    """Run ``run``'s perturbed parameter set and its factors ``1 + e`` (PERTURBABLE order)."""
    factors = np.ones(len(PERTURBABLE))
    groups: dict[str, dict[str, float]] = {}
    for k, name in enumerate(PERTURBABLE):
        dist = definition.perturbation.of(name)
        rng = np.random.default_rng(np.random.SeedSequence([definition.seed, run, 1, k]))
        u, sign = rng.random(2)
        if dist.distribution == "none":
            continue
        e = dist.low + (dist.high - dist.low) * u
        if dist.distribution == "uniform-magnitude" and sign < 0.5:
            e = -e
        group, _, field = name.partition(".")
        nominal_value = (nominal.transmission.ratio if field == "ratio"
                         else getattr(getattr(nominal, group), field))
        value = nominal_value * (1.0 + e)
        if field.startswith("eta_"):
            value = min(value, 1.0)
        if field == "ratio":
            groups.setdefault(group, {}).update({"L_g": value, "lead": None,
                                                 "gear_ratio": None})
        else:
            groups.setdefault(group, {})[field] = value
        factors[k] = value / nominal_value if nominal_value else 1.0
    update = {g: getattr(nominal, g).model_copy(update=v) for g, v in groups.items()}
    return nominal.model_copy(update={**update, "name": f"{nominal.name}#run{run}"}), factors


def draw_faults(definition: CampaignDefinition, run: int) -> list[FaultSpec]:
    """Run ``run``'s faults, each size and onset uniform in its range."""
    out = []
    for k, f in enumerate(definition.faults):
        rng = np.random.default_rng(np.random.SeedSequence([definition.seed, run, 2, k]))
        u_size, u_onset = rng.random(2)
        lo, hi = f.size_range
        size = lo + (hi - lo) * u_size
        lo, hi = f.onset_range
        onset = lo + (hi - lo) * u_onset
        out.append(FaultSpec(f.sensor, f.kind, float(size), float(onset)))
    return out


def simulate_chunk(prepared: Prepared, start: int, count: int) -> Any:
    """Simulate runs ``start .. start + count - 1``: the chunk's Dataset for the store."""
    import xarray as xr

    from tvcfdi.sim.highfidelity import SimulationOptions, simulate

    d = prepared.definition
    runs = range(start, start + count)
    drawn = [draw_parameters(d, prepared.params, i) for i in runs]
    faults = [draw_faults(d, i) for i in runs]
    ds = simulate([s for s, _ in drawn], prepared.scenario, faults=faults, bank=prepared.bank,
                  seed=d.seed, runs=count, first_run=start, duration=d.duration,
                  options=SimulationOptions(decimation=d.decimation),
                  controller_params=prepared.params)  # the ACC is tuned on nominal values
    bank = prepared.bank
    names = list(bank.residual_names)
    thr = np.asarray(bank.decision.thresholds, dtype=float)
    labels = ds["isolated"].attrs["faults"].split(",")
    onset = np.array([min((f.onset for f in fs), default=np.nan) for fs in faults])
    first = [min(fs, key=lambda f: f.onset).sensor if fs else None for fs in faults]
    m = metrics.chunk_metrics(ds, thr, names, labels, onset, first)
    n_f = max(len(d.faults), 1)
    f_size = np.full((count, n_f), np.nan)
    f_onset = np.full((count, n_f), np.nan)
    f_sensor = np.full((count, n_f), -1, dtype=np.int8)
    f_kind = np.full((count, n_f), -1, dtype=np.int8)
    for i, fs in enumerate(faults):
        for k, f in enumerate(fs):
            f_size[i, k], f_onset[i, k] = f.size, f.onset
            f_sensor[i, k], f_kind[i, k] = SIM_SENSORS.index(f.sensor), FAULT_KINDS[f.kind]
    # the closed-loop consequence (Fig. 8): commanded minus true stroke, median over the last
    # quarter of the run, and over the quarter before the first onset (NaN fault-free)
    t = ds.time.values
    err = ds["stroke_ref"].values - ds["true_y_a"].values
    stroke_after = np.median(err[:, t >= 0.75 * d.duration], axis=1)
    stroke_before = np.full(count, np.nan)
    for i in range(count):
        if np.isfinite(onset[i]):
            window = (t >= 0.75 * onset[i]) & (t < onset[i])
            if window.any():
                stroke_before[i] = np.median(err[i, window])
    peak_abs = np.stack([np.abs(ds[f"r_{n}"].values).max(axis=1) for n in names], axis=-1)
    tr = ds.isel(time=slice(None, None, d.trace_decimation))
    data: dict[str, Any] = {
        **m,
        "peak_abs": (("run", "residual"), peak_abs),
        "param_factor": (("run", "parameter"), np.stack([f for _, f in drawn])),
        "fault_size": (("run", "fault"), f_size), "fault_onset": (("run", "fault"), f_onset),
        "fault_sensor": (("run", "fault"), f_sensor, {"codes": ",".join(SIM_SENSORS)}),
        "fault_kind": (("run", "fault"), f_kind, {"codes": ",".join(FAULT_KINDS)}),
        "threshold": (("residual",), thr),
        "stroke_error_end": (("run",), stroke_after, {"units": "m", "long_name":
                             "median stroke_ref - true y_a over the last quarter of the run"}),
        "stroke_error_before_onset": (("run",), stroke_before, {"units": "m", "long_name":
                                      "median stroke_ref - true y_a over the quarter of the "
                                      "time to the first onset before it"}),
        "isolated_final": (("run",), ds["isolated"].values[:, -1].astype(np.int8),
                           {"faults": ds["isolated"].attrs["faults"]}),
    }
    for n in names:
        data[f"trace_r_{n}"] = (("run", "trace_time"), tr[f"r_{n}"].values)
    for n in TRACES:
        data[f"trace_{n}"] = (("run", "trace_time"), tr[n].values, dict(tr[n].attrs))
    out = xr.Dataset(data, coords={
        "run": ds.run.values, "trace_time": ("trace_time", tr.time.values, {"units": "s"})})
    # names travel as attrs (Zarr v3 has no stable string dtype); store.load() restores them
    out.attrs.update({"residuals": ",".join(names), "parameters": ",".join(PERTURBABLE)})
    out["isolation"].attrs["codes"] = ",".join(metrics.VERDICTS)
    return out


def _warm_up(prepared: Prepared) -> None:
    from tvcfdi.sim.highfidelity import simulate

    simulate(prepared.params, prepared.scenario, bank=prepared.bank,
             duration=10.0 / prepared.params.controller.current_rate)


def _client(scheduler: str | None, workers: int | None) -> tuple[Any, Any]:
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError, ValueError) as error:
            raise option_error("--scheduler", scheduler, f"no dask scheduler answered within "
                               f"10 s ({type(error).__name__}: {error})") from None
    n = workers or os.cpu_count() or 1
    # silence_logs: the nanny's shutdown warnings ("still alive after 4 s, killing") are
    # noise at the end of a campaign whose chunks are all stored; errors still show
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_campaign(definition: CampaignDefinition, path: str | os.PathLike[str], *,
                 client: Any = None, scheduler: str | None = None, workers: int | None = None,
                 on_chunk: Callable[[int, int], None] | None = None,
                 on_plan: Callable[[int, int], None] | None = None) -> Path:
    """Run (or resume) a campaign into the store at ``path``; compute only missing chunks.

    ``on_plan(runs to do, runs already done)`` is called once, ``on_chunk(start, count)``
    after each chunk is written. Give ``client`` to use a running dask Client; else
    ``scheduler`` (an address) or a LocalCluster of ``workers`` processes (default: cores).
    """
    owned: list[Any] = []  # the client and cluster made here, closed here
    try:
        if client is None and scheduler is not None:  # an unreachable address fails first
            client, _ = _client(scheduler, None)
            owned.append(client)
        root = store.open_store(path, definition.canonical(), input_hashes(definition))
        done = store.completed(root)
        todo = [(s, c) for s, c in store.chunk_starts(definition.runs, definition.chunk_size)
                if s not in done]
        if on_plan is not None:
            on_plan(sum(c for _, c in todo), definition.runs - sum(c for _, c in todo))
        if not todo:
            return root
        prepared = prepare(definition)
        if client is None:
            # compile (or load) the kernels here once, so that the local workers load them
            # from numba's cache instead of each compiling them at the same time
            _warm_up(prepared)
            client, cluster = _client(None, workers)
            owned += [client, cluster]
        from distributed import as_completed

        shared = client.scatter(prepared, broadcast=True)
        futures = {client.submit(simulate_chunk, shared, s, c, pure=False): (s, c)
                   for s, c in todo}
        for future in as_completed(futures):
            # popped, so that the client releases the result: a worker keeps a task's result
            # for as long as a future refers to it (a 1000-run campaign grew to 2 GB)
            s, c = futures.pop(future)
            store.write_chunk(root, s, future.result())
            future.release()
            if on_chunk is not None:
                on_chunk(s, c)
        return root
    finally:
        for item in owned:
            item.close()
