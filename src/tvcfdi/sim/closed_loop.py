"""The compiled closed loop of the high-fidelity simulator: plant, ACC, sensors, faults, FDI.

One numba kernel, :func:`run_batch`, simulates a batch of runs tick by tick at the current-loop
rate (issue 7, items 1-6). Every run has its own packed plant parameters, controller gains,
sensor figures, faults and random streams; the scenario (GNC command and vehicle motion) and
the FDI bank are shared. Per tick ``k`` and run:

1. every sensor's analogue lag advances on the true plant; the sensors due at ``k`` sample
   their lag's output (each at its loop's rate, then the faults on them); the others hold
   their last sample;
2. the GNC command (100 Hz, held) is shaped into the stroke reference and the ACC computes
   ``(v_d, v_q)`` from the measurements (:mod:`tvcfdi.acc.law`, the same code as
   :class:`~tvcfdi.acc.cascade.CascadeController`);
3. the FDI bank runs on the measured outputs and the commanded ``v_q`` (what the flight ACC
   sees) at its rate, with its decision logic (:mod:`tvcfdi.runtime.kernels`, the same code as
   :class:`~tvcfdi.runtime.generator.ResidualGenerator` and
   :class:`~tvcfdi.runtime.decision.DecisionLogic`);
4. the inverter applies the voltage computed one tick earlier (the ACC's computation delay; the
   current one when the delay is off) through its limit, and the plant advances one tick with
   the vehicle-induced load of the current nozzle angle (:mod:`tvcfdi.plant.kernels`).

Every ``decimation`` ticks the kernel records the true signals, the measurements, the commands,
the residuals, the alarms and the isolation verdict. The Python that builds the arrays and
wraps the output is :mod:`tvcfdi.sim.highfidelity`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tvcfdi.acc import law
from tvcfdi.plant import kernels as plant
from tvcfdi.plant import layout
from tvcfdi.runtime import kernels as fdi
from tvcfdi.sim import kernels as chain

# recorded true signals, measurement columns and commands (tvcfdi.sim.highfidelity names them)
TRUE_SIGNALS = ("beta", "beta_dot", "theta_m", "omega_m", "i_d", "i_q", "y_a", "F_e")
N_TRUE = len(TRUE_SIGNALS)
COMMANDS = ("beta_cmd", "stroke_ref", "v_d", "v_q", "load")
N_COMMANDS = len(COMMANDS)
# the measurement vector's order: tvcfdi.sim.faults.SIM_SENSORS
M_THETA, M_OMEGA, M_Y_A, M_I_Q, M_I_D, M_F_E = range(6)
N_MEASURED = 6


def bank_runs_batched(M: np.ndarray, cfg: np.ndarray) -> bool:
    """Whether :func:`run_batch` runs a bank as one batch (:func:`_bank_rows_narrow`): fewer
    than ``runtime.kernels.PAIRWISE_UNROLL`` columns and the decision filter "none" or
    "lowpass". The case-1 bank (7 columns) runs batched; the case-3 and case-5 banks (15 and
    11 columns) take the general path."""
    return (M.shape[1] < fdi.PAIRWISE_UNROLL
            and int(fdi.decision_variant(cfg)) in (fdi.VARIANT_NONE, fdi.VARIANT_LOWPASS))


@njit(cache=True, error_model="numpy")
def _bank_rows_narrow(M, n_x, cfg, V, OUT, E, COUNT, LATCH, seen):
    """One sample of a narrow bank (fewer than 8 columns) with the decision filter "none" or
    "lowpass", for every run at once, the runs innermost: ``V (n_v, b)`` the filter states
    (rows ``0 .. n_x - 1``, advanced in place) and the inputs (the rows after them), ``OUT
    (n_x + n_r, b)`` the outputs (the residuals in its last ``n_r`` rows), the decision states
    ``E``, ``COUNT``, ``LATCH (n_r, b)`` (the evaluation signal, the consecutive exceedances,
    the latched alarm: rows ``1 + i``, ``1 + n_r + i``, ``1 + 2 n_r + i`` of
    :func:`tvcfdi.runtime.kernels.decision_step`'s state) and ``seen`` the samples decided
    before this one (the same for every run). The same bits as
    :func:`tvcfdi.runtime.kernels.monitor_rows`: each sum in the order of ``_dot_row`` below 8
    terms (from 0.0, left to right), each decision the arithmetic of ``_persist``; written as
    loops over the runs on separate arrays, which vectorise. The alarms
    (:func:`_narrow_alarm`) and the isolation verdict have no state of their own: the
    simulator computes them when it records."""
    n_rows, n_v = M.shape
    n_b = V.shape[1]
    n_r = n_rows - n_x
    for i in range(n_rows):
        for b in range(n_b):
            OUT[i, b] = 0.0
        for j in range(n_v):
            m = M[i, j]
            for b in range(n_b):
                OUT[i, b] += m * V[j, b]
        for b in range(n_b):
            OUT[i, b] = 0.0 + OUT[i, b]
    for i in range(n_x):
        for b in range(n_b):
            V[i, b] = OUT[i, b]
    lowpass = int(cfg[fdi.C_FILTER]) == fdi.FILTER_LOWPASS
    alpha = cfg[fdi.C_ALPHA]
    persistence = cfg[fdi.C_PERSISTENCE]
    started = seen != 0
    for i in range(n_r):
        thr = cfg[fdi.C_THRESHOLDS + i]
        for b in range(n_b):
            a = abs(OUT[n_x + i, b])
            prev = E[i, b]
            filtered = prev + alpha * (a - prev) if started else a
            e = filtered if lowpass else a
            E[i, b] = e
            count = COUNT[i, b] + 1.0 if e > thr else 0.0
            COUNT[i, b] = count
            LATCH[i, b] = 1.0 if count >= persistence else LATCH[i, b]


@njit(cache=True, inline="always")
def _narrow_alarm(cfg, COUNT, LATCH, i, b):
    """Residual ``i``'s alarm of run ``b`` after :func:`_bank_rows_narrow` (``_persist``'s
    rule: latched, or the exceedance held for the persistence)."""
    if cfg[fdi.C_LATCH] != 0.0:
        alarm = LATCH[i, b] != 0.0
    else:
        alarm = COUNT[i, b] >= cfg[fdi.C_PERSISTENCE]
    _ = COUNT.size
    _ = LATCH.size
    return alarm


@njit(cache=True)
def run_batch(x0, p, gains, sensors, divisors, speed_from_angle, faults, n_faults, seeds,
              scenario, n_command, n_ticks, n_sub, delay, fdi_on, general, fdi_div, M, n_x, P,
              z_index, cfg, S, decimation, true_out, meas_out, cmd_out, r_out, alarm_out,
              iso_out):
    """Simulate every run of the batch; write the decimated records (see the module docstring).

    Shapes: ``x0 (b, N_STATES)``, ``p (b, N_PLANT_PARAMS)``, ``gains (b, GAINS_SIZE)``,
    ``sensors (b, 6, 5)``, ``divisors (6,)`` (int), ``faults (b, n_max, 4)``, ``n_faults (b,)``,
    ``seeds (b, 2)`` (int: campaign seed, run index), ``scenario (n_cmd, 5)``; the bank
    ``M (n_r + n_x, n_x + n_z)``, ``P (n_x, n_z)``, ``z_index (n_z,)`` (int: measurement
    column of each bank input, -1 for v_q), ``cfg``/``S`` its decision logic, ``general``
    ``None`` where the bank runs as a batch (:func:`bank_runs_batched`; also without a bank)
    and any array where it takes the general path (``runtime.kernels.monitor_rows``): numba
    prunes the path not taken, so the general one (some 16 s to compile) is compiled only for
    a bank that needs it; outputs
    ``true_out (b, n_rec, N_TRUE)``, ``meas_out (b, n_rec, 6)``, ``cmd_out (b, n_rec, 5)``,
    ``r_out``/``alarm_out (b, n_rec, n_r)``, ``iso_out (b, n_rec)`` (int).

    The time loop is outermost and every stage of a tick loops over the runs (their states
    are rows of per-batch arrays): the runs are independent, so the processor overlaps their
    chains of dependent operations (docs/simulator-performance.md). Each run's operations are
    those of a run simulated alone, in the same order: the same bits whatever the batch.
    """
    n_runs = x0.shape[0]
    n_r = M.shape[0] - n_x
    n_z = z_index.size
    n_v = M.shape[1]
    n_cmd = scenario.shape[0]
    n_max = faults.shape[1]
    dt = gains[0, law.G_CURRENT_DT]
    h = dt / n_sub
    speed_div = divisors[M_OMEGA]
    # per-run state, one row per run (allocated once)
    X = x0.copy()
    C = np.empty((n_runs, plant.N_DERIVED))
    # the controller's state and gains with the runs innermost (law.tick_column's layout);
    # zeros are the law's reset state (law.acc_reset)
    ACC = np.zeros((law.ACC_STATE_SIZE, n_runs))
    GAINS = np.empty((law.GAINS_SIZE, n_runs))
    RNG = np.zeros(n_runs, dtype=np.uint64)
    FAULT_RNG = np.zeros((n_runs, n_max), dtype=np.uint64)   # each fault's own stream
    rng = np.zeros(1, dtype=np.uint64)
    for b in range(n_runs):
        plant.prepare_into(p[b], C[b])
        for j in range(law.GAINS_SIZE):
            GAINS[j, b] = gains[b, j]
        chain.rng_seed(seeds[b, 0], seeds[b, 1], rng)
        RNG[b] = rng[0]
        for j in range(n_max):
            FAULT_RNG[b, j] = chain.fault_stream(seeds[b, 0], seeds[b, 1], j)
    # the sensors' arrays with the runs innermost (chain.sense_rows vectorises over them):
    # the figures (5, 6, b), the true values, last tick's and the lags' states (6, b), one
    # sensor's samples
    FIGURES = np.empty((sensors.shape[2], N_MEASURED, n_runs))
    for b in range(n_runs):
        for s in range(N_MEASURED):
            for j in range(sensors.shape[2]):
                FIGURES[j, s, b] = sensors[b, s, j]
    FILT = np.zeros((N_MEASURED, n_runs))
    TRUTH = np.zeros((N_MEASURED, n_runs))
    TRUTH_BEFORE = np.zeros((N_MEASURED, n_runs))
    SAMPLE = np.zeros(n_runs)
    MEAS = np.zeros((N_MEASURED, n_runs))   # the measurements, the runs innermost
    MEMORY = np.full((n_runs, n_max), np.nan)
    PREV = np.zeros(n_runs)   # the last resolver sample (speed from the angle)
    VD = np.zeros(n_runs)     # the ACC's voltages this tick
    VQ = np.zeros(n_runs)
    AD = np.zeros(n_runs)     # the voltages the inverter applies this tick
    AQ = np.zeros(n_runs)
    LOAD = np.zeros(n_runs)
    STROKE = np.zeros(n_runs)
    W = np.zeros((n_runs, plant.BATCH_WORK))
    n_tiles = -(-n_runs // plant.LANES)   # plant.vector_tiles
    CTF = np.zeros(n_tiles * plant.N_DERIVED * plant.LANES)
    plant.transpose_constants(C, CTF)
    VF = np.zeros(n_tiles * plant.VROWS * plant.LANES)
    XF = np.zeros((n_runs, n_x))
    Z = np.zeros((n_runs, n_z))
    R = np.zeros((n_runs, n_r))
    n_d = fdi.decision_state_size(cfg)
    DSTATE = np.zeros((n_runs, n_d))
    for b in range(n_runs):
        fdi.decision_init(cfg, DSTATE[b])
    ALARMS = np.zeros((n_runs, n_r), dtype=np.bool_)
    # a batched bank (general is None): every run's sample at once (_bank_rows_narrow), its
    # arrays with the runs innermost
    V = np.zeros((n_v, n_runs))
    OUT = np.zeros((n_x + n_r, n_runs))
    E_NARROW = np.zeros((n_r, n_runs))
    COUNT_NARROW = np.zeros((n_r, n_runs))
    LATCH_NARROW = np.zeros((n_r, n_runs))
    bank_samples = 0
    # 1-D scratch of one run's bank (copied from and back to the rows above)
    xf1 = np.zeros(n_x)
    z1 = np.zeros(n_z)
    z_rest = np.zeros(n_z)
    r1 = np.zeros(n_r)
    work1 = np.zeros(n_v)
    dstate1 = np.zeros(n_d)
    e1 = np.zeros(n_r)
    exceed1 = np.zeros(n_r, dtype=np.bool_)
    alarms1 = np.zeros(n_r, dtype=np.bool_)
    cand1 = np.zeros(S.shape[1], dtype=np.bool_)
    ISO = np.full(n_runs, fdi.ISOLATE_NONE, dtype=np.int64)
    # which sensors of which run have a fault (the others skip the fault loop)
    FAULTED = np.zeros((n_runs, N_MEASURED), dtype=np.bool_)
    SENSOR_FAULTED = np.zeros(N_MEASURED, dtype=np.bool_)
    for b in range(n_runs):
        for j in range(n_faults[b]):
            FAULTED[b, int(faults[b, j, chain.F_SENSOR])] = True
            SENSOR_FAULTED[int(faults[b, j, chain.F_SENSOR])] = True
    phase = np.zeros(N_MEASURED, dtype=np.int64)  # ticks since each sensor's last sample
    due = np.zeros(N_MEASURED, dtype=np.bool_)
    fdi_phase = 0
    rec_phase = 0
    for k in range(n_ticks):
        # 1. sensors due at this tick (the schedule is the same for every run)
        for s in range(N_MEASURED):
            due[s] = phase[s] == 0
            phase[s] = phase[s] + 1 if phase[s] + 1 < divisors[s] else 0
        for b in range(n_runs):
            TRUTH[M_THETA, b] = X[b, layout.THETA_M]
            TRUTH[M_OMEGA, b] = X[b, layout.OMEGA_M]
            TRUTH[M_Y_A, b] = X[b, layout.X_NUT]   # plant.stroke: the nut position
            TRUTH[M_I_Q, b] = X[b, layout.I_Q]
            TRUTH[M_I_D, b] = X[b, layout.I_D]
            TRUTH[M_F_E, b] = plant.compliance_force_row(X, C, b)
        if k == 0:   # the sensors' lags start at rest, at the initial true values
            FILT[:] = TRUTH
            TRUTH_BEFORE[:] = TRUTH
        chain.lag_rows(TRUTH, TRUTH_BEFORE, FILT, FIGURES)
        # sensor by sensor, each over all runs (a run's noise draws keep their order: its
        # sensors in turn; each fault draws from a stream of its own)
        for s in range(N_MEASURED):
            if not due[s]:
                continue
            chain.sense_rows(s, FILT, FIGURES, RNG, SAMPLE)
            if s == M_OMEGA and speed_from_angle:
                for b in range(n_runs):
                    SAMPLE[b] = (MEAS[M_THETA, b] - PREV[b]) / (speed_div * dt) if k else 0.0
                    PREV[b] = MEAS[M_THETA, b]
            for b in range(n_runs):
                MEAS[s, b] = SAMPLE[b]
            if SENSOR_FAULTED[s]:   # the faults of the runs that have one on this sensor
                for b in range(n_runs):
                    if FAULTED[b, s]:
                        MEAS[s, b] = chain.faults_scalar(s, MEAS[s, b], k, dt, faults, b,
                                                         n_faults[b], MEMORY, FAULT_RNG)
        # 2. command shaping and the ACC
        row = min(k // n_command, n_cmd - 1)
        beta_cmd = scenario[row, 0]
        for b in range(n_runs):
            STROKE[b] = law.shape_column(ACC, GAINS, b, beta_cmd)
            VD[b], VQ[b] = law.tick_column(ACC, GAINS, b, STROKE[b], MEAS[M_Y_A, b],
                                           MEAS[M_OMEGA, b], MEAS[M_I_Q, b], MEAS[M_I_D, b])
        # 3. the FDI bank on the measurements and the commanded v_q
        fdi_due = fdi_phase == 0
        fdi_phase = fdi_phase + 1 if fdi_phase + 1 < fdi_div else 0
        if fdi_on and fdi_due and general is None:
            for j in range(n_z):
                zi = z_index[j]
                for b in range(n_runs):
                    V[n_x + j, b] = VQ[b] if zi < 0 else MEAS[zi, b]
            if k == 0:
                # the plant starts at rest under the voltage held before the run (0 V), not
                # under the ACC's first output: start the filters there
                for b in range(n_runs):
                    for j in range(n_z):
                        z_rest[j] = 0.0 if z_index[j] < 0 else V[n_x + j, b]
                    fdi.generator_init(P, z_rest, xf1)
                    for j in range(n_x):
                        V[j, b] = xf1[j]
            _bank_rows_narrow(M, n_x, cfg, V, OUT, E_NARROW, COUNT_NARROW, LATCH_NARROW,
                              bank_samples)
            bank_samples += 1
        if fdi_on and fdi_due and general is not None:
            for b in range(n_runs):
                for j in range(n_z):
                    Z[b, j] = VQ[b] if z_index[j] < 0 else MEAS[z_index[j], b]
            if k == 0:
                # the plant starts at rest under the voltage held before the run (0 V), not
                # under the ACC's first output: start the filters there
                for b in range(n_runs):
                    for j in range(n_z):
                        z_rest[j] = 0.0 if z_index[j] < 0 else Z[b, j]
                    fdi.generator_init(P, z_rest, xf1)
                    for j in range(n_x):
                        XF[b, j] = xf1[j]
            # every run's sample, the bank's variant chosen once (runtime.kernels.monitor_rows)
            fdi.monitor_rows(M, n_x, cfg, S, Z, XF, DSTATE, R, ALARMS, ISO, xf1, z1, r1, work1,
                             dstate1, e1, exceed1, alarms1, cand1)
        # 4. inverter (computation delay) and plant
        direct = scenario[row, 4]
        vehicle = np.isnan(direct)
        for b in range(n_runs):
            if delay:
                if k == 0:
                    AD[b], AQ[b] = 0.0, 0.0
            else:
                AD[b], AQ[b] = VD[b], VQ[b]
        if vehicle:
            plant.vehicle_load_rows(X, scenario[row, 1], scenario[row, 2], scenario[row, 3], 0.0,
                                    p, LOAD)
        else:
            for b in range(n_runs):
                LOAD[b] = direct
        record = rec_phase == 0
        rec_phase = rec_phase + 1 if rec_phase + 1 < decimation else 0
        if record:
            i = k // decimation
            for b in range(n_runs):
                true_out[b, i, 0] = X[b, layout.BETA]
                true_out[b, i, 1] = X[b, layout.BETA_DOT]
                true_out[b, i, 2] = TRUTH[M_THETA, b]
                true_out[b, i, 3] = TRUTH[M_OMEGA, b]
                true_out[b, i, 4] = TRUTH[M_I_D, b]
                true_out[b, i, 5] = TRUTH[M_I_Q, b]
                true_out[b, i, 6] = TRUTH[M_Y_A, b]
                true_out[b, i, 7] = TRUTH[M_F_E, b]
                for s in range(N_MEASURED):
                    meas_out[b, i, s] = MEAS[s, b]
                cmd_out[b, i, 0] = beta_cmd
                cmd_out[b, i, 1] = STROKE[b]
                cmd_out[b, i, 2] = VD[b]
                cmd_out[b, i, 3] = VQ[b]
                cmd_out[b, i, 4] = LOAD[b]
                if general is None:
                    for j in range(n_r):
                        r_out[b, i, j] = OUT[n_x + j, b]
                        alarms1[j] = _narrow_alarm(cfg, COUNT_NARROW, LATCH_NARROW, j, b)
                        alarm_out[b, i, j] = alarms1[j]
                    iso_out[b, i] = fdi.isolate_index(S, alarms1, cand1)
                else:
                    for j in range(n_r):
                        r_out[b, i, j] = R[b, j]
                        alarm_out[b, i, j] = ALARMS[b, j]
                    iso_out[b, i] = ISO[b]
        plant.step_batch_vector(X, AD, AQ, LOAD, C, CTF, h, n_sub, W, VF)
        if delay:
            for b in range(n_runs):
                AD[b], AQ[b] = VD[b], VQ[b]
