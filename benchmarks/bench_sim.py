"""High-fidelity simulator throughput, memory and its references, in the same run (issue 7).

* ``test_bench_batch``: a batch of ``RUNS`` paper-reference runs (20 s each, 20 kHz, one RK4
  step per tick, the case-1 bank and its decision logic online, output decimated to 100 Hz);
  the figure of merit is simulated actuator-seconds per wall-second per core,
  ``runs x duration / wall`` (one core: the kernel is serial); ``extra_info`` also gives the
  process CPU time per tick (steadier than the wall time on a shared machine).
* ``test_bench_solve_ivp_reference``: the same closed loop with the plant integrated by
  ``scipy.integrate.solve_ivp`` (Radau, rtol 1e-9) between controller samples, restarted at each,
  on the smooth-friction variant of the plant (what solve_ivp can integrate), the controller
  in Python; only ``IVP_DURATION`` seconds, as it is some 10^4 times slower. The ratio of the
  two actuator-seconds per second is the speed-up.
* ``test_bench_evaluator_*``: the residual generator on records of the simulator (10 runs of
  1 s at 20 kHz, the case-1 bank's inputs): the numpy loop of ``ResidualGenerator.run``
  (its path below ``KERNEL_MIN_SAMPLES``) against the compiled evaluator
  (:class:`~tvcfdi.runtime.compiled.CompiledBank`), same bits.
* ``test_bench_batch_peak_memory``: a fresh process simulates the ``RUNS`` x 20 s batch with
  decimated output; ``extra_info`` has its peak resident memory (``ru_maxrss``, MB) before and
  after the batch (imports, LLVM and the compiled kernels set the first), the peak of the
  memory the batch call allocates through Python and numpy (``tracemalloc``: the records, the
  Dataset) and the Dataset's size.

Run: ``.venv/bin/python -m pytest benchmarks -k bench_sim --benchmark-only -o addopts=""``
(``benchmarks/conftest.py`` collects ``bench_*.py``; naming the file as well collects it twice)
(docs/simulator-performance.md has the figures and how they were measured).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from tvcfdi.sim.highfidelity import SimulationOptions, simulate
from tvcfdi.sim.scenarios import built_in
from tvcfdi.tvc import design_bank, load_params, range_decision

RUNS = 100
DURATION = 20.0
DECIMATION = 200
IVP_DURATION = 0.02
EVAL_RUNS, EVAL_DURATION = 10, 1.0


@pytest.fixture(scope="module")
def setup():
    p = load_params()
    bank = design_bank(p, "case1", back_emf=True)
    bank = bank.with_decision(range_decision(bank, p))
    scenario = built_in("paper-reference")
    simulate(p, scenario, bank=bank, duration=0.01)   # compile outside the timing
    return p, bank, scenario


def test_bench_batch(benchmark, setup):
    p, bank, scenario = setup
    cpu = []

    def run():
        start = time.process_time()
        ds = simulate(p, scenario, bank=bank, runs=RUNS,
                      options=SimulationOptions(decimation=DECIMATION))
        cpu.append(time.process_time() - start)
        return ds

    ds = benchmark.pedantic(run, rounds=3, iterations=1)
    wall = benchmark.stats.stats.median
    ticks = RUNS * DURATION * p.controller.current_rate
    benchmark.extra_info["runs"] = RUNS
    benchmark.extra_info["actuator_seconds_per_wall_second"] = RUNS * DURATION / wall
    benchmark.extra_info["actuator_seconds_per_wall_second_range"] = [
        RUNS * DURATION / benchmark.stats.stats.max, RUNS * DURATION / benchmark.stats.stats.min]
    benchmark.extra_info["cpu_ns_per_tick_median"] = float(np.median(cpu)) / ticks * 1e9
    # the CPU time moves less than the wall time when other jobs share the machine
    benchmark.extra_info["cpu_ns_per_tick_range"] = [min(cpu) / ticks * 1e9,
                                                     max(cpu) / ticks * 1e9]
    benchmark.extra_info["load_average"] = os.getloadavg()[0]
    assert ds.sizes["run"] == RUNS


def _ivp_loop(p, scenario, duration):
    from scipy.integrate import solve_ivp

    from tvcfdi.acc.cascade import CascadeController, tune_cascade
    from tvcfdi.plant import kernels, layout
    from tvcfdi.plant.parameters import PlantSwitches, pack_plant

    pp = pack_plant(p, load_at="nozzle", switches=PlantSwitches(smooth_friction=True))
    ctrl = CascadeController(tune_cascade(p))
    dt = 1.0 / p.controller.current_rate
    x = np.zeros(layout.N_STATES)
    x[layout.SLIP] = 1.0
    dx = np.zeros(layout.N_STATES)
    table = scenario.table()
    for k in range(int(round(duration / dt))):
        row = table[min(int(k * dt * scenario.rate), len(table) - 1)]
        stroke_ref = p.nozzle.L_a * row[0]
        v_d, v_q = ctrl.tick_dq(stroke_ref, kernels.stroke(x, pp), x[layout.OMEGA_M],
                                x[layout.I_Q], x[layout.I_D])
        load = kernels.vehicle_load(x[layout.BETA], row[1], row[2], row[3], 0.0, pp)

        def rhs(_t, state, v_d=v_d, v_q=v_q, load=load):
            kernels.derivatives(state, v_d, v_q, load, pp, dx)
            return dx.copy()

        x = solve_ivp(rhs, (0.0, dt), x, method="Radau", rtol=1e-9, atol=1e-12).y[:, -1]
    return x


def test_bench_solve_ivp_reference(benchmark, setup):
    p, _, scenario = setup
    benchmark.pedantic(_ivp_loop, args=(p, scenario, IVP_DURATION), rounds=3, iterations=1)
    wall = benchmark.stats.stats.median
    benchmark.extra_info["actuator_seconds_per_wall_second"] = IVP_DURATION / wall


@pytest.fixture(scope="module")
def records(setup):
    """The case-1 bank's inputs as the simulator measures them (every tick), per run."""
    from tvcfdi.runtime.compiled import CompiledBank

    p, bank, scenario = setup
    ds = simulate(p, scenario, bank=bank, runs=EVAL_RUNS, duration=EVAL_DURATION,
                  options=SimulationOptions(decimation=1))
    Y = np.stack([ds[f"meas_{n}"].values for n in bank.inputs if n != "v_q"], axis=-1)
    U = ds["v_q"].values[..., None]
    gen = bank.generator()
    compiled = CompiledBank.from_bank(bank)
    R = compiled.run(Y, U)   # compiles or loads the kernel
    return gen, compiled, Y, U, R


def _numpy_run(gen, Y, U):
    Z, single = gen._records(Y, U)
    R = gen._filter(gen._initial(Z, None), Z, False)
    return R[0] if single else R


@pytest.mark.benchmark(group="evaluator-case1-sim-10x1s")
def test_bench_evaluator_numpy(benchmark, records):
    gen, _, Y, U, R = records
    out = benchmark.pedantic(_numpy_run, (gen, Y, U), rounds=3, iterations=1)
    benchmark.extra_info["samples"] = int(Y.shape[0] * Y.shape[1])
    assert np.array_equal(out, R)


@pytest.mark.benchmark(group="evaluator-case1-sim-10x1s")
def test_bench_evaluator_compiled(benchmark, records):
    _, compiled, Y, U, R = records
    out = benchmark.pedantic(compiled.run, (Y, U), rounds=5, iterations=1, warmup_rounds=1)
    benchmark.extra_info["samples"] = int(Y.shape[0] * Y.shape[1])
    assert np.array_equal(out, R)


_MEMORY_SCRIPT = """
import json, resource, sys, tracemalloc
from tvcfdi.sim.highfidelity import SimulationOptions, simulate
from tvcfdi.sim.scenarios import built_in
from tvcfdi.tvc import design_bank, load_params, range_decision
runs, decimation = int(sys.argv[1]), int(sys.argv[2])
p = load_params()
bank = design_bank(p, "case1", back_emf=True)
bank = bank.with_decision(range_decision(bank, p))
scenario = built_in("paper-reference")
simulate(p, scenario, bank=bank, duration=0.01)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
tracemalloc.start()
ds = simulate(p, scenario, bank=bank, runs=runs, options=SimulationOptions(decimation=decimation))
traced = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"before_mb": before / 1024, "peak_mb": peak / 1024,
                  "batch_traced_peak_mb": traced / 2**20, "dataset_mb": ds.nbytes / 2**20}))
"""


def test_bench_batch_peak_memory(benchmark):
    def measure():
        out = subprocess.run([sys.executable, "-c", _MEMORY_SCRIPT, str(RUNS), str(DECIMATION)],
                             check=True, capture_output=True, text=True)
        return json.loads(out.stdout.strip().splitlines()[-1])

    figures = benchmark.pedantic(measure, rounds=1, iterations=1)
    benchmark.extra_info.update(figures)
    print(f"\npeak RSS {figures['peak_mb']:.0f} MB ({figures['before_mb']:.0f} MB before the "
          f"batch); the batch allocates at most {figures['batch_traced_peak_mb']:.1f} MB "
          f"(dataset {figures['dataset_mb']:.1f} MB)")
    assert figures["peak_mb"] > 0
