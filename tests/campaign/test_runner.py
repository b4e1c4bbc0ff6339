"""Campaign execution: determinism across workers and chunk sizes, atomic chunks, resuming,
refusal of a changed definition, metrics against the simulator itself."""

import json

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from tvcfdi.campaign import runner, store
from tvcfdi.campaign.definitions import parse_definition
from tvcfdi.cli import app
from tvcfdi.errors import InputError

TINY = {"name": "tiny", "scenario": "step", "duration": 0.3, "runs": 5, "seed": 5,
        "chunk_size": 2, "faults": [{"sensor": "y_a", "kind": "bias", "size": [4e-3, 6e-3],
                                     "onset": [0.1, 0.2]}]}


@pytest.fixture(scope="module")
def client():
    """Two in-process workers (threads): the scheduler and the store logic of a real cluster
    without the process start-up; the slow test runs real worker processes."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                           protocol="tcp", dashboard_address=":0")
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def reference(tmp_path_factory, client):
    """The tiny campaign, uninterrupted, on 2 workers, chunks of 2."""
    path = tmp_path_factory.mktemp("ref") / "store"
    runner.run_campaign(parse_definition(TINY), path, client=client)
    return path, store.load(path)


def _plain(ds):
    return ds.drop_attrs()


def test_a_finished_store_holds_every_run_once(reference):
    path, ds = reference
    assert ds.run.values.tolist() == [0, 1, 2, 3, 4]
    assert store.completed(path) == {0, 2, 4}
    assert not list((path / ".tmp").iterdir())
    assert json.loads(ds.attrs["campaign"]) == parse_definition(TINY).canonical()
    assert ds.residual.values.tolist() == ["r_omega_m", "r_y_a", "r_i_q"]


def test_chunks_of_any_size_give_the_same_bits(reference):
    """The fast representative of the test below: the runs simulated as one chunk of 5 equal
    the stored chunks of 2."""
    _, ref = reference
    prep = runner.prepare(parse_definition({**TINY, "chunk_size": 5}))
    whole = runner.simulate_chunk(prep, 0, 5)
    stored = ref.drop_vars(["residual", "parameter"])
    xr.testing.assert_equal(_plain(whole), _plain(stored))


def test_a_local_cluster_of_two_worker_processes_gives_the_same_bits(tmp_path, reference):
    """The fast representative of the test below: the first 2 runs, one per chunk, on a real
    LocalCluster of 2 worker processes (what `tvcfdi campaign run` starts)."""
    _, ref = reference
    path = tmp_path / "w2"
    runner.run_campaign(parse_definition({**TINY, "runs": 2, "chunk_size": 1}), path,
                        workers=2)
    assert store.completed(path) == {0, 1}
    xr.testing.assert_equal(_plain(store.load(path).drop_vars(["residual", "parameter"])),
                            _plain(ref.isel(run=[0, 1]).drop_vars(["residual", "parameter"])))


@pytest.mark.slow
def test_results_do_not_depend_on_worker_processes_or_chunk_size(tmp_path, reference):
    """LocalClusters of 1 and of 2 worker processes, chunks of 3 and of 2: the same bits."""
    _, ref = reference
    for workers, chunk in ((1, 3), (2, 2)):
        other = parse_definition({**TINY, "chunk_size": chunk})
        path = tmp_path / f"w{workers}"
        runner.run_campaign(other, path, workers=workers)
        assert len(store.completed(path)) == len(store.chunk_starts(5, chunk))
        xr.testing.assert_equal(_plain(store.load(path)), _plain(ref))


def test_an_interrupted_campaign_resumes_computing_only_missing_chunks(tmp_path, client,
                                                                      reference):
    _, ref = reference
    d = parse_definition(TINY)
    path = tmp_path / "store"
    written = []

    def crash(start, count):
        written.append(start)
        raise KeyboardInterrupt  # the driver stops after its first chunk

    with pytest.raises(KeyboardInterrupt):
        runner.run_campaign(d, path, client=client, on_chunk=crash)
    assert store.completed(path) == set(written) and len(written) == 1
    partial = store.load(path)
    assert partial.sizes["run"] in (1, 2)  # the chunk of 4 is one run
    # a half-written chunk (as a kill during the write leaves it) is not a chunk
    (path / ".tmp" / "c00000099-junk").mkdir(parents=True)
    resumed = []
    runner.run_campaign(d, path, client=client, on_chunk=lambda s, c: resumed.append(s))
    assert sorted(resumed) == sorted({0, 2, 4} - set(written))
    assert not (path / ".tmp" / "c00000099-junk").exists()
    xr.testing.assert_equal(_plain(store.load(path)), _plain(ref))
    again = []
    runner.run_campaign(d, path, client=client, on_chunk=lambda s, c: again.append(s))
    assert again == []


def test_a_changed_definition_is_refused_naming_what_differs(tmp_path, reference):
    path, _ = reference
    changed = parse_definition({**TINY, "seed": 6, "faults": [{**TINY["faults"][0],
                                                                "onset": 0.15}]})
    with pytest.raises(InputError) as info:
        runner.run_campaign(changed, path)
    text = str(info.value)
    assert "another definition" in text and "seed: 5 -> 6" in text
    assert "faults: " in text and "0.15" in text
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="is a file"):
        runner.run_campaign(changed, tmp_path / "file")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "data.txt").write_text("x")
    with pytest.raises(InputError, match="non-empty directory that is not a campaign store"):
        runner.run_campaign(changed, tmp_path / "other")


def test_a_store_of_another_model_revision_is_not_resumed(tmp_path, reference, monkeypatch):
    # runs of a changed simulator must not be mixed into a store of the old one's
    import shutil

    import tvcfdi.sim.highfidelity as hf

    path, _ = reference
    copy = tmp_path / "copy"
    shutil.copytree(path, copy)
    monkeypatch.setattr(hf, "MODEL_REVISION", "a-later-revision")
    d = parse_definition(TINY)
    with pytest.raises(InputError) as info:
        runner.run_campaign(d, copy)
    text = str(info.value)
    assert "another revision of the simulator" in text and "cannot be resumed" in text
    assert "inputs.simulator" in text and "a-later-revision" in text


def test_stored_runs_are_the_simulator_runs_and_metrics_follow_from_them(reference):
    """Run 3 re-simulated alone from its draws equals the stored run, and the metrics are
    those of its residuals and alarms."""
    from tvcfdi.sim.highfidelity import SimulationOptions, simulate

    _, ds = reference
    d = parse_definition(TINY)
    prep = runner.prepare(d)
    params, _ = runner.draw_parameters(d, prep.params, 3)
    faults = runner.draw_faults(d, 3)
    alone = simulate(params, prep.scenario, faults=faults, bank=prep.bank, seed=d.seed,
                     first_run=3, duration=d.duration,
                     options=SimulationOptions(decimation=d.decimation),
                     controller_params=prep.params)
    run = ds.sel(run=3)
    thr = np.asarray(prep.bank.decision.thresholds)
    np.testing.assert_array_equal(run["threshold"].values, thr)
    for j, name in enumerate(prep.bank.residual_names):
        r = alone[f"r_{name}"].values[0]
        np.testing.assert_array_equal(run[f"trace_r_{name}"].values, r[::d.trace_decimation])
        assert run["peak_abs"].values[j] == np.abs(r).max()
        assert run["peak_ratio"].values[j] == np.abs(r).max() / thr[j]
    onset = faults[0].onset
    assert run["fault_onset"].values[0] == onset
    t = alone.time.values
    alarm = np.any([alone[f"alarm_{n}"].values[0] for n in prep.bank.residual_names], axis=0)
    firsts = [t[a.argmax()] for a in (alone[f"alarm_{n}"].values[0]
                                      for n in prep.bank.residual_names) if a.any()]
    late = [f for f in firsts if f >= onset]
    for j, name in enumerate(prep.bank.residual_names):
        a = alone[f"alarm_{name}"].values[0]
        stored = float(run["first_alarm_time"].values[j])
        assert stored == t[a.argmax()] if a.any() else np.isnan(stored)
    assert bool(run["detected"]) == bool(late)
    if late:
        assert float(run["detection_delay"]) == min(late) - onset
    early = alarm & (t < onset)
    assert bool(run["false_alarm"]) == early.any()
    err = alone["stroke_ref"].values[0] - alone["true_y_a"].values[0]
    assert float(run["stroke_error_end"]) == np.median(err[t >= 0.75 * d.duration])
    # the stroke residual sees the 4-6 mm bias above its 3.5 mm threshold after the onset
    k = prep.bank.residual_names.index("r_y_a")
    assert run["fault_peak_ratio"].values[k] > 1.0


def test_cli_report_prints_the_metrics_and_a_bad_store_is_one_paragraph(tmp_path, reference):
    path, ds = reference
    cli = CliRunner()
    result = cli.invoke(app, ["campaign", "report", "--store", str(path)])
    assert result.exit_code == 0, result.output
    assert "5 of 5 runs" in result.output and "detected" in result.output
    assert f"{int(ds['detected'].sum())} / 5" in result.output
    bad = cli.invoke(app, ["campaign", "report", "--store", str(tmp_path)])
    assert bad.exit_code == 2 and "not a campaign store" in bad.output


def test_data_thresholds_come_from_a_fault_free_store(tmp_path, client, reference):
    from tvcfdi.runtime.thresholds import thresholds_from_data

    free = parse_definition({**TINY, "name": "free", "faults": [], "runs": 3, "chunk_size": 3})
    runner.run_campaign(free, tmp_path / "free", client=client)
    ff = store.load(tmp_path / "free")
    assert not ff["fault_onset"].notnull().any()
    assert ff["detected"].sum() == 0 and np.isnan(ff["fault_peak_ratio"].values).all()
    biased = parse_definition({**TINY, "thresholds": {"policy": "data", "margin": 1.5,
                                                      "store": str(tmp_path / "free")}})
    prep = runner.prepare(biased)
    expected = 1.5 * ff["peak_abs"].values.max(axis=0)
    np.testing.assert_array_equal(prep.bank.decision.thresholds, expected)
    np.testing.assert_array_equal(
        expected, thresholds_from_data(ff["peak_abs"].values[:, None, :], 1.5))
    # a store with faults is no fault-free reference
    wrong = parse_definition({**TINY, "thresholds": {"policy": "data",
                                                     "store": str(reference[0])}})
    with pytest.raises(InputError, match="needs a fault-free one"):
        runner.prepare(wrong)


@pytest.mark.slow
def test_a_campaign_killed_with_sigkill_resumes_with_no_run_lost_or_duplicated(tmp_path,
                                                                               client):
    """The CLI driver and its workers get SIGKILL once the first chunk is stored; the rerun
    completes the store, whose runs equal those simulated in one go."""
    import os
    import signal
    import subprocess
    import sys
    import time

    definition = {**TINY, "runs": 12, "chunk_size": 1}
    lines = [f"{k} = {json.dumps(v)}" for k, v in definition.items() if k != "faults"]
    f = TINY["faults"][0]
    lines += ["[[faults]]"] + [f"{k} = {json.dumps(v)}" for k, v in f.items()]
    path = tmp_path / "tiny.toml"
    path.write_text("\n".join(lines) + "\n")
    d = parse_definition(definition)
    target = tmp_path / "store"
    proc = subprocess.Popen([sys.executable, "-m", "tvcfdi", "campaign", "run", str(path),
                             "--store", str(target), "--workers", "1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (target.exists() and store.completed(target)):
            assert proc.poll() is None, "the campaign ended before it could be killed"
            assert time.monotonic() < deadline, "no chunk within 120 s"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver's session: it and its workers
        proc.wait()
    done = store.completed(target)
    assert 1 <= len(done) < 12
    resumed = []
    runner.run_campaign(d, target, client=client, on_chunk=lambda s, c: resumed.append(s))
    assert sorted(resumed) == sorted(set(range(12)) - done)
    whole = runner.simulate_chunk(runner.prepare(d), 0, 12)
    ds = store.load(target)
    assert ds.run.values.tolist() == list(range(12))
    xr.testing.assert_equal(_plain(ds.drop_vars(["residual", "parameter"])), _plain(whole))


def test_a_changed_input_file_is_a_changed_campaign(tmp_path, client):
    """The store records the hashes of the files the definition names: a fault-free store
    recomputed with another seed changes the data thresholds, so the bias store refuses."""
    import shutil

    free = {**TINY, "name": "free", "faults": [], "runs": 2, "chunk_size": 2}
    runner.run_campaign(parse_definition(free), tmp_path / "free", client=client)
    biased = parse_definition({**TINY, "runs": 2, "thresholds": {
        "policy": "data", "store": str(tmp_path / "free")}})
    runner.run_campaign(biased, tmp_path / "biased", client=client)
    runner.run_campaign(biased, tmp_path / "biased", client=client)  # same inputs: resumes
    shutil.rmtree(tmp_path / "free")
    runner.run_campaign(parse_definition({**free, "seed": 9}), tmp_path / "free",
                        client=client)
    with pytest.raises(InputError) as info:
        runner.run_campaign(biased, tmp_path / "biased", client=client)
    assert "inputs.thresholds.store: " in str(info.value)
    assert "seed" not in str(info.value)  # the definition itself is the same


def test_cli_run_on_a_scheduler_resumes_and_thresholds_prints_both_policies(tmp_path, client):
    path = tmp_path / "free.toml"
    path.write_text("\n".join(f"{k} = {json.dumps(v)}" for k, v in TINY.items()
                              if k != "faults") + "\n")
    cli = CliRunner()
    target = tmp_path / "store"
    address = client.scheduler.address
    assert address.startswith("tcp://")
    first = cli.invoke(app, ["campaign", "run", str(path), "--store", str(target),
                             "--scheduler", address])
    assert first.exit_code == 0, first.output
    assert "5 runs computed" in first.output and "false alarms (runs)" in first.output
    again = cli.invoke(app, ["campaign", "run", str(path), "--store", str(target),
                             "--scheduler", address])
    assert again.exit_code == 0 and "0 runs computed" in again.output
    shown = cli.invoke(app, ["campaign", "thresholds", "--store", str(target),
                             "--margin", "1.5"])
    assert shown.exit_code == 0, shown.output
    ds = store.load(target)
    data = 1.5 * ds["peak_abs"].values.max(axis=0)
    for j, name in enumerate(ds.residual.values):
        assert name in shown.output and f"{data[j]:.6g}" in shown.output
    assert '[thresholds] policy = "data"' in shown.output
    bad = cli.invoke(app, ["campaign", "run", str(path), "--store", str(tmp_path / "x"),
                           "--workers", "0"])
    assert bad.exit_code == 2 and "--workers" in bad.output
    more = cli.invoke(app, ["campaign", "run", str(path), "--store", str(target),
                            "--scheduler", address, "--runs", "6"])
    assert more.exit_code == 2 and "runs: 5 -> 6" in more.output  # 5 is not whole chunks
    none = cli.invoke(app, ["campaign", "run", str(path), "--store", str(target), "--runs", "0"])
    assert none.exit_code == 2 and "--runs" in none.output


def test_more_runs_of_the_same_campaign_extend_a_store_of_whole_chunks(tmp_path, client,
                                                                        reference):
    _, ref = reference
    path = tmp_path / "store"
    runner.run_campaign(parse_definition({**TINY, "runs": 4}), path, client=client)
    added = []
    runner.run_campaign(parse_definition(TINY), path, client=client,
                        on_chunk=lambda s, c: added.append(s))
    assert added == [4]
    ds = store.load(path)
    assert json.loads(ds.attrs["campaign"])["runs"] == 5
    xr.testing.assert_equal(_plain(ds), _plain(ref))
    # 5 runs in chunks of 2 end in a chunk of 1: 7 runs would change it, so it is refused
    with pytest.raises(InputError, match="runs: 5 -> 7"):
        runner.run_campaign(parse_definition({**TINY, "runs": 7}), path, client=client)
    with pytest.raises(InputError, match="runs: 5 -> 3"):
        runner.run_campaign(parse_definition({**TINY, "runs": 3}), path, client=client)


def test_closed_loop_consequence_the_true_stroke_is_off_by_the_bias(tmp_path, client):
    """Fig. 8: the ACC follows the biased stroke measurement, so the true stroke ends 5 mm
    from the command; the stroke residual alarms at the onset and isolates y_a."""
    from tvcfdi.campaign.definitions import load_definition

    d = parse_definition({**load_definition("closed-loop-consequence").canonical(), "runs": 2})
    runner.run_campaign(d, tmp_path / "s", client=client)
    ds = store.load(tmp_path / "s")
    np.testing.assert_allclose(ds["stroke_error_end"].values, 5e-3, rtol=0.01)
    assert (np.abs(ds["stroke_error_before_onset"].values) < 1e-3).all()
    assert ds["detected"].all() and (ds["isolation"].values == 1).all()
    assert not ds["false_alarm"].any()
    assert (ds["detection_delay"].values <= 2e-3).all()


def test_cli_report_writes_the_figures_and_the_metrics_tables(tmp_path, reference):
    from tvcfdi.campaign import metrics

    path, ds = reference
    cli = CliRunner()
    out = tmp_path / "report"
    result = cli.invoke(app, ["campaign", "report", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in out.iterdir())
    # the tiny campaign has a y_a bias: Fig. 5-, 7- and 8-like figures, PNG and SVG each
    assert names == sorted([f"tiny-{k}.{s}" for k in ("reference", "residuals",
                                                       "consequence") for s in ("png", "svg")]
                           + ["metrics.json", "metrics.md"])
    assert (out / "tiny-residuals.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "tiny-consequence.svg").read_text().lstrip().startswith("<?xml")
    row, = json.loads((out / "metrics.json").read_text())
    s = metrics.summary(ds)
    assert row["campaign"] == "tiny" and row["detected"] == s["detected"] == 5
    # the margin of the residuals whose first alarm came after the onset, worst run
    onset = ds["fault_onset"].values[:, 0]
    margins = [max(ds["fault_peak_ratio"].values[i, j] - 1 for j in range(ds.sizes["residual"])
                   if ds["first_alarm_time"].values[i, j] >= onset[i])
               for i in range(ds.sizes["run"]) if ds["detected"].values[i]]
    assert row["min_detection_margin"] == pytest.approx(min(margins))
    table = (out / "metrics.md").read_text()
    assert f"| tiny | 5 | range | {s['false_alarms']} / 5 | 5 / 5 |" in table
    again = cli.invoke(app, ["campaign", "report", str(path), "--out", str(out)])
    assert again.exit_code == 2 and "--force" in again.output
    forced = cli.invoke(app, ["campaign", "report", str(path), "--out", str(out), "--force"])
    assert forced.exit_code == 0, forced.output
    (tmp_path / "file").write_text("x")
    blocked = cli.invoke(app, ["campaign", "report", str(path), "--out", str(tmp_path / "file")])
    assert blocked.exit_code == 2 and "is a file" in blocked.output
    none = cli.invoke(app, ["campaign", "report"])
    assert none.exit_code == 2 and "at least one campaign store" in none.output


def test_cli_thresholds_from_a_fault_free_store_and_the_default_store(tmp_path, client,
                                                                      monkeypatch):
    free = parse_definition({**TINY, "name": "free", "faults": [], "runs": 2, "chunk_size": 2})
    runner.run_campaign(free, tmp_path / "free", client=client)
    path = tmp_path / "tiny.toml"
    lines = [f"{k} = {json.dumps(v)}" for k, v in TINY.items() if k != "faults"]
    lines += ["[[faults]]"] + [f"{k} = {json.dumps(v)}" for k, v in TINY["faults"][0].items()]
    path.write_text("\n".join(lines) + "\n")
    monkeypatch.chdir(tmp_path)
    cli = CliRunner()
    result = cli.invoke(app, ["campaign", "run", str(path), "--scheduler",
                              client.scheduler.address, "--thresholds-from", "free",
                              "--margin", "1.5", "--runs", "2"])
    assert result.exit_code == 0, result.output
    ds = store.load(tmp_path / "tiny.zarr")  # the default store: NAME.zarr here
    definition = json.loads(ds.attrs["campaign"])
    assert definition["thresholds"] == {"policy": "data", "store": "free", "margin": 1.5,
                                        "persistence": 1, "fraction": 0.05}
    np.testing.assert_array_equal(ds["threshold"].values,
                                  1.5 * store.load(tmp_path / "free")["peak_abs"].values.max(0))
    for args, rule in ((["--thresholds-from", "nowhere"], "not a campaign store"),
                       (["--thresholds-from", "free", "--margin", "0.5"], "must be a number")):
        bad = cli.invoke(app, ["campaign", "run", str(path), *args])
        assert bad.exit_code == 2 and rule in bad.output, bad.output
