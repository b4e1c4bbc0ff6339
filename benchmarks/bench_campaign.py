"""Campaign throughput on dask: the fault-free campaign on LocalClusters of 1 and 2 workers.

Each round runs ``RUNS`` runs of the built-in ``fault-free`` campaign (20 s paper-reference
runs, every parameter perturbed, the case-1 bank online) into a fresh store, cluster start-up
and the bank design included, as a user's ``tvcfdi campaign run`` would. The ratio of the two
medians is the scaling from 1 to 2 workers; runs per second times 400 gives the time of the
paper's four campaigns (README, "Monte Carlo campaigns").

The single-process simulator over the same runs (``simulate`` of the chunks in this process,
no dask) is measured in the same run as the baseline: the dask overhead is its ratio to the
1-worker figure.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest

from tvcfdi.campaign import runner
from tvcfdi.campaign.definitions import load_definition, parse_definition

RUNS = 40
CHUNK = 10


@pytest.fixture(scope="module")
def definition():
    d = load_definition("fault-free")
    d = parse_definition({**d.canonical(), "runs": RUNS, "chunk_size": CHUNK})
    # compile the kernels (cache=True) before any timing
    runner.simulate_chunk(runner.prepare(parse_definition({**d.canonical(), "runs": 1,
                                                           "duration": 0.05})), 0, 1)
    return d


def _campaign(definition, workers):
    folder = Path(tempfile.mkdtemp(prefix="bench-campaign-"))
    try:
        runner.run_campaign(definition, folder / "store", workers=workers)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


@pytest.mark.parametrize("workers", [1, 2])
def test_bench_campaign_workers(benchmark, definition, workers):
    benchmark.extra_info.update(runs=RUNS, duration_s=definition.duration, workers=workers)
    benchmark.pedantic(_campaign, args=(definition, workers), rounds=3, iterations=1)
    median = benchmark.stats.stats.median
    print(f"\n{workers} worker(s): {RUNS} runs in {median:.1f} s, {RUNS / median:.2f} runs/s; "
          f"400 runs would take {400 / (RUNS / median):.0f} s")


def test_bench_in_process_baseline(benchmark, definition):
    prepared = runner.prepare(definition)

    def chunks():
        for start in range(0, RUNS, CHUNK):
            runner.simulate_chunk(prepared, start, CHUNK)

    benchmark.extra_info.update(runs=RUNS, duration_s=definition.duration)
    benchmark.pedantic(chunks, rounds=3, iterations=1)
    median = benchmark.stats.stats.median
    print(f"\nin process, no dask: {RUNS} runs in {median:.1f} s, {RUNS / median:.2f} runs/s")
