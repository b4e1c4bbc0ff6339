"""Energy balance over the simulator's own paper-reference run (issue 7, Validation).

tests/plant/test_plant_energy.py closes the energy books on runs of the plant tests' harness (a
Python controller on the true states, no delay, no sensors). This file closes them on the run
the product makes: ``simulate(load_params(), built_in("paper-reference"))`` with every ACC
effect, sensor model and the one-tick computation delay. The simulator does not integrate the
energy flows, so the run is replayed:

1. the voltages the inverter applied at each tick are rebuilt from the Dataset's ``v_d``,
   ``v_q`` (the ACC's commands): the previous tick's command (0 V at the first tick, the
   voltage held before the run) through ``inverter_limit``, and the load is the Dataset's
   ``load`` (held over the tick, as the closed loop applies it);
2. the plant is replayed from the run's initial state with the energy-tracking scalar step
   ``step_tracked_prepared`` (a Python loop: about 3 us a tick, 1-2 s for the 400 000 ticks of
   20 s; there is no compiled tracked loop in the product);
3. the replay must be the same run: ``step_batch_vector`` (the simulator's plant step) claims
   the bits of ``step_prepared``, and the tracked step's state arithmetic is that of the
   untracked one (the powers are computed beside it), so the replayed true states equal the
   Dataset's ``true_*`` at every tick, bit for bit;
4. the books of test_plant_energy.py (its helpers, imported, not copied) close on the replay.

The issue's target is 1 % of the (net) electrical input, the basis test_plant_energy.py uses;
the net input is smaller than the gross flows (the losses alone exceed it here, the load's
work adds to it), so the bound is the stricter reading of the issue's "within 1 %". The
tracked books close to the RK4 quadrature defect of the stage powers; they are also asserted at
test_plant_energy.py's 1e-6 of the input (observed: actuator 4.5e-8 over 3 s, 4.1e-8 over
20 s; nozzle 7.4e-12 and 6.6e-12: a rate, it does not grow with the duration). The
trapezoidal books (the pointwise powers at the tick instants, knowing nothing of the stages or
of the stick events) carry an O(h^2) error and are asserted at the issue's 1 % (observed
3.6e-4 over 3 s, 3.4e-4 over 20 s).
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from tvcfdi.plant import kernels as K
from tvcfdi.plant import layout as L
from tvcfdi.plant.parameters import pack_plant
from tvcfdi.sim.highfidelity import SimulationOptions, simulate
from tvcfdi.sim.scenarios import built_in
from tvcfdi.tvc import load_params


def _plant_energy_module():
    """tests/plant/test_plant_energy.py, loaded from its path: the tests are not a package
    (no __init__.py, pytest's importlib mode), so ``tests.plant...`` imports only where the
    repository root happens to be on sys.path. Its test functions are not collected here."""
    path = Path(__file__).resolve().parents[1] / "plant" / "test_plant_energy.py"
    spec = importlib.util.spec_from_file_location("_tvcfdi_tests_plant_energy", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # the import system's recipe (dataclasses look it up)
    spec.loader.exec_module(module)
    return module


_energy = _plant_energy_module()
_books = _energy._books
_trapezoid_books = _energy._trapezoid_books
_check_representative = _energy._check_representative

#: Dataset variable -> state index (F_e is a function of the state, see below)
TRUE_STATES = {"beta": L.BETA, "beta_dot": L.BETA_DOT, "theta_m": L.THETA_M,
               "omega_m": L.OMEGA_M, "i_d": L.I_D, "i_q": L.I_Q, "y_a": L.X_NUT}


@dataclass
class Replay:
    """The fields of tests/plant/conftest.py's ``Run`` that the books read, plus the run."""

    t: np.ndarray  # tick start times [s]
    x: np.ndarray  # state at the end of each tick, (n, N_STATES)
    v: np.ndarray  # applied voltages v_d, v_q of each tick (delayed, limited), (n, 2)
    load: np.ndarray  # held load of each tick [N m]
    energy: np.ndarray  # cumulative energy flows at the end of each tick, (n, N_ENERGY)
    stored: np.ndarray  # stored energy at the end of each tick
    stored0: float  # stored energy at t = 0
    x0: np.ndarray
    f_e: np.ndarray  # compliance force at the end of each tick
    ds: object  # the simulator's Dataset
    params: object
    p: np.ndarray
    duration: float | None  # as given to simulate (None: the scenario's)


def _applied_voltages(ds, p, options):
    """What the inverter applied at each tick: the ACC's command of the tick before (with the
    delay; 0 V at the first tick), through the SVPWM limit."""
    v_d = ds["v_d"].values[0]
    v_q = ds["v_q"].values[0]
    if options.delay:
        v_d = np.concatenate([[0.0], v_d[:-1]])
        v_q = np.concatenate([[0.0], v_q[:-1]])
    v = np.column_stack([v_d, v_q])
    if p[L.P_SW_INVERTER_LIMIT]:
        for k in range(len(v)):
            v[k] = K.inverter_limit(v[k, 0], v[k, 1], p[L.P_DC_BUS])
    return v


def _replay(duration):
    params = load_params()
    options = SimulationOptions(decimation=1)
    ds = simulate(params, built_in("paper-reference"), bank=None, duration=duration,
                  options=options)
    p = pack_plant(params, load_at=options.load_at, switches=options.switches)
    c = K.prepare(p)
    v = _applied_voltages(ds, p, options)
    load = ds["load"].values[0].copy()
    n = len(load)
    tick = 1.0 / params.controller.current_rate
    h = tick / options.n_sub
    x = np.zeros(L.N_STATES)  # simulate's initial state (the Dataset's first record, below)
    x0 = x.copy()
    e = np.zeros(L.N_ENERGY)
    X = np.empty((n, L.N_STATES))
    E = np.empty((n, L.N_ENERGY))
    S = np.empty(n)
    F = np.empty(n)
    stored0 = K.stored_energy(x, p)
    for k in range(n):
        K.step_tracked_prepared(x, v[k, 0], v[k, 1], load[k], c, h, options.n_sub, e)
        X[k], E[k] = x, e
        S[k] = K.stored_energy(x, p)
        F[k] = K.compliance_force_prepared(x, c)
    return Replay(np.arange(n) * tick, X, v, load, E, S, stored0, x0, F, ds, params, p,
                  duration)


@pytest.fixture(scope="module", params=[3.0, pytest.param(None, marks=pytest.mark.slow)],
                ids=["first-3s", "full-20s"])
def replay(request):
    """The paper-reference run and its tracked replay: its first 3 s, or all 20 s (slow)."""
    return _replay(request.param)


def test_the_run_is_the_paper_reference(replay):
    # every tick recorded, over the duration asked (the scenario's 20 s when None)
    ds = replay.ds
    duration = replay.duration or built_in("paper-reference").duration
    assert ds.attrs["scenario"] == "paper-reference" and ds.attrs["decimation"] == 1
    assert ds.sizes["time"] == len(replay.t) == round(duration * ds.attrs["current_rate"])
    np.testing.assert_array_equal(ds.time.values, replay.t)


def test_the_replay_is_the_simulators_run(replay):
    ds = replay.ds
    # the Dataset records the state at the start of each tick: record k is the replay's
    # state after k ticks (the last tick's end is not recorded)
    for name, index in TRUE_STATES.items():
        recorded = ds[f"true_{name}"].values[0]
        assert recorded[0] == replay.x0[index], name
        np.testing.assert_array_equal(replay.x[:-1, index], recorded[1:], err_msg=name)
    recorded = ds["true_F_e"].values[0]
    assert recorded[0] == K.compliance_force(replay.x0, replay.p)
    np.testing.assert_array_equal(replay.f_e[:-1], recorded[1:], err_msg="F_e")


def test_energy_books_close_over_the_paper_reference_run(replay):
    _check_representative(replay, replay.params)  # sticks, slides both ways, real power
    electrical = replay.energy[-1, L.E_ELECTRICAL]
    actuator, nozzle = _books(replay, replay.p)
    # the target, then the tracked quadrature's (test_plant_energy.py's bound)
    assert abs(actuator) <= 0.01 * electrical and abs(nozzle) <= 0.01 * electrical
    assert abs(actuator) <= 1e-6 * electrical and abs(nozzle) <= 1e-6 * electrical
    trapezoid, _ = _trapezoid_books(replay, replay.p)
    assert abs(trapezoid) <= 0.01 * electrical
