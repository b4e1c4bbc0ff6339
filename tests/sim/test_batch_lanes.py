"""A run's results do not depend on its place in the batch: the vectorised loops (sensors,
plant stages) put the runs in lanes of tiles, and a run must give the same bits in any lane,
in the scalar remainder, alone, and whatever parameters its neighbours have."""

from __future__ import annotations

import numpy as np
import pytest

from tvcfdi.plant.parameters import PlantSwitches
from tvcfdi.sim.faults import parse_fault
from tvcfdi.sim.highfidelity import SimulationOptions, simulate
from tvcfdi.sim.scenarios import built_in
from tvcfdi.tvc import design_bank, load_params, range_decision


def test_runs_are_the_same_in_any_lane_and_alone():
    params = load_params()
    bank = design_bank(params, "case1", back_emf=True)
    bank = bank.with_decision(range_decision(bank, params))
    scenario = built_in("paper-reference")
    options = SimulationOptions(decimation=20)
    faults = [parse_fault("y_a:noise:1e-4@0.1")]
    # 21 runs: two tiles of 16 lanes, the second partly filled
    batch = simulate(params, scenario, bank=bank, runs=21, seed=3, duration=0.3,
                     faults=faults, options=options)
    names = ("true_beta", "true_omega_m", "true_F_e", "meas_y_a", "meas_i_q", "v_q",
             "r_r_y_a", "isolated")
    for first, runs in ((17, 1), (0, 1), (5, 12)):
        part = simulate(params, scenario, bank=bank, runs=runs, seed=3, duration=0.3,
                        first_run=first, faults=faults, options=options)
        for name in names:
            np.testing.assert_array_equal(part[name].values,
                                          batch[name].values[first:first + runs], name)
    # the runs differ (their noise), and the shaft both slid and stuck in them
    assert not np.array_equal(batch["meas_i_q"].values[0], batch["meas_i_q"].values[1])
    omega = batch["true_omega_m"].values
    assert (omega == 0.0).any() and (np.abs(omega) > 1.0).any()


def test_smooth_friction_runs_take_the_scalar_path_with_the_same_bits():
    params = load_params()
    scenario = built_in("step")
    options = SimulationOptions(decimation=20, switches=PlantSwitches(smooth_friction=True))
    batch = simulate(params, scenario, runs=18, seed=1, duration=0.3, options=options)
    alone = simulate(params, scenario, runs=1, seed=1, duration=0.3, first_run=17,
                     options=options)
    for name in ("true_beta", "true_omega_m", "meas_theta_m", "v_q"):
        np.testing.assert_array_equal(alone[name].values[0], batch[name].values[17], name)


@pytest.mark.parametrize("filt", ["none", "lowpass"])
@pytest.mark.parametrize("latch", [True, False])
def test_batched_bank_equals_monitor_rows(filt, latch):
    from tvcfdi.runtime import kernels as fdi
    from tvcfdi.sim.closed_loop import _bank_rows_narrow, _narrow_alarm

    rng = np.random.default_rng(7)
    n_b, n_x, n_z, n_r, n_f = 21, 2, 5, 3, 3
    M = rng.normal(size=(n_x + n_r, n_x + n_z)) * 0.5
    cfg = fdi.decision_config(np.array([0.8, 1.0, 1.2]), filt,
                              alpha=0.3 if filt == "lowpass" else None, persistence=2,
                              latch=latch)
    S = rng.random((n_r, n_f)) < 0.5
    n_d = fdi.decision_state_size(cfg)
    XF = rng.normal(size=(n_b, n_x))
    DSTATE = np.zeros((n_b, n_d))
    R = np.zeros((n_b, n_r))
    ALARMS = np.zeros((n_b, n_r), dtype=np.bool_)
    ISO = np.zeros(n_b, dtype=np.int64)
    scratch = (np.zeros(n_x), np.zeros(n_z), np.zeros(n_r), np.zeros(n_x + n_z), np.zeros(n_d),
               np.zeros(n_r), np.zeros(n_r, dtype=np.bool_), np.zeros(n_r, dtype=np.bool_),
               np.zeros(n_f, dtype=np.bool_))
    V = np.zeros((n_x + n_z, n_b))
    V[:n_x] = XF.T
    OUT = np.zeros((n_x + n_r, n_b))
    E, COUNT, LATCH = (np.zeros((n_r, n_b)) for _ in range(3))
    alarmed = False
    for k in range(30):
        Z = rng.normal(size=(n_b, n_z))
        V[n_x:] = Z.T
        fdi.monitor_rows(M, n_x, cfg, S, Z, XF, DSTATE, R, ALARMS, ISO, *scratch)
        _bank_rows_narrow(M, n_x, cfg, V, OUT, E, COUNT, LATCH, k)
        np.testing.assert_array_equal(V[:n_x], XF.T)
        np.testing.assert_array_equal(OUT[n_x:], R.T)
        alarms = np.array([[_narrow_alarm(cfg, COUNT, LATCH, i, b) for b in range(n_b)]
                           for i in range(n_r)])
        np.testing.assert_array_equal(alarms, ALARMS.T)
        for rows, mine in ((slice(1, 1 + n_r), E), (slice(1 + n_r, 1 + 2 * n_r), COUNT),
                           (slice(1 + 2 * n_r, 1 + 3 * n_r), LATCH)):
            np.testing.assert_array_equal(mine, DSTATE.T[rows])
        for b in range(n_b):
            assert fdi.isolate_index(S, ALARMS[b], scratch[-1]) == ISO[b]
        alarmed = alarmed or ALARMS.any()
    assert alarmed
