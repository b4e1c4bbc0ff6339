"""The control law of the ACC, once: compiled array functions shared by Python and the simulator.

One implementation of the cascade of :mod:`tvcfdi.acc.cascade` (position P -> speed PI ->
current PI, three rates, limits with conditional-integration anti-windup) and of the command
shaping of the GNC deflection command, as numba ``@njit(cache=True)`` functions of float64
arrays. :class:`~tvcfdi.acc.cascade.CascadeController` calls :func:`acc_tick`; the compiled
simulator calls it inside its own loop. The interpreted ``acc_tick.py_func`` and the compiled
function give the same bits (tests/acc/test_law.py), so there is nothing to keep in step.

Arrays
------
``g`` (``GAINS_SIZE`` floats, from :func:`pack_gains`), indexed by the ``G_*`` constants:
the loop gains (``G_CURRENT_KP``, ``G_CURRENT_KI``, ``G_SPEED_KP``, ``G_SPEED_KI``,
``G_POSITION_KP``), the sample times ``G_CURRENT_DT`` and ``G_SPEED_DT``, the current-loop ticks
per speed, position and GNC-command sample (``G_N_SPEED``, ``G_N_POSITION``, ``G_N_COMMAND``),
the limits ``G_VOLTAGE_LIMIT``, ``G_CURRENT_LIMIT``, ``G_SPEED_LIMIT``, the command-shaping
geometry and limits ``G_LEVER_ARM`` (L_a), ``G_DEFLECTION_LIMIT`` [rad],
``G_DEFLECTION_RATE_LIMIT`` [rad/s] with ``G_POSITION_DT``, and ``G_SATURATE`` (1: every
limit on; 0: no limit at all, the exactly linear loop).

``state`` (``ACC_STATE_SIZE`` floats), indexed by the ``S_*`` constants: ``S_TICK`` (the
current-loop tick counter ``k``), the held outputs of the slower loops ``S_SPEED_REF``
[rad/s] and ``S_CURRENT_REF`` [A], the integrators ``S_INT_SPEED``, ``S_INT_Q``, ``S_INT_D``,
the last voltages ``S_V_Q``, ``S_V_D`` [V], the command shaping's ``S_BETA_HELD`` (the GNC
sample being held) and ``S_BETA_REF`` (the limited deflection reference) [rad] and
``S_STROKE_REF`` [m], and the schedule: ``S_PHASE_SPEED``, ``S_PHASE_POSITION``,
``S_PHASE_COMMAND`` are ``k`` modulo ``G_N_SPEED``, ``G_N_POSITION``, ``G_N_COMMAND``, kept
as counters (an integer division per loop and tick would cost more than the law).

Per current-loop tick ``k``:

1. ``stroke_ref = shape_command(state, g, beta_cmd)`` (optional): the GNC deflection command
   is sampled every ``G_N_COMMAND`` ticks (100 Hz by default) and held, clipped to
   ``+-G_DEFLECTION_LIMIT``; every ``G_N_POSITION`` ticks the deflection reference moves
   towards it by at most ``G_DEFLECTION_RATE_LIMIT * G_POSITION_DT``; the stroke reference is
   ``L_a * beta_ref``, the stroke of the linear model (y_a = L_g theta_m = L_a beta when the
   screw compliance carries no force; its deflection under the gimbal spring is
   k_e / (k_s L_a^2) = 0.05 % of the stroke for callisto_class);
2. ``acc_tick(state, g, stroke_ref, y_a, omega_m, i_q, i_d, out)``: every ``G_N_POSITION``
   ticks the position P loop sets the speed reference, every ``G_N_SPEED`` ticks the speed PI
   sets the current reference, and every tick the d-axis current PI (reference i_d = 0) gives
   ``v_d`` and the q-axis current PI (same gains) ``v_q``: ``out[0] = v_d``, ``out[1] = v_q``.
   The voltage vector is limited to the inverter's circle ``|(v_d, v_q)| <= G_VOLTAGE_LIMIT``
   with the d axis first (``|v_q| <= sqrt(G_VOLTAGE_LIMIT^2 - v_d^2)``). With i_d = 0 measured,
   ``v_d = 0`` exactly and the q-axis bound is the limit itself. The counter then advances.

Call :func:`shape_command` before :func:`acc_tick` of the same tick (it reads the counter that
``acc_tick`` advances).

The law is written once, for one column of a batch: :func:`tick_column` and
:func:`shape_column` take the states ``S (ACC_STATE_SIZE, n)`` and gains ``G (GAINS_SIZE, n)``
of ``n`` runs and a run index ``b`` (the simulator's layout, the runs innermost), and
:func:`acc_tick` / :func:`shape_command` call them on a single state as a one-column batch.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from tvcfdi.acc.cascade import CascadeGains

__all__ = [
    "ACC_STATE_SIZE", "GAINS_SIZE", "acc_reset", "acc_tick", "pack_gains", "shape_column",
    "shape_command", "tick_column",
]

# --------------------------------------------------------------------------- layouts

G_CURRENT_KP = 0
G_CURRENT_KI = 1
G_SPEED_KP = 2
G_SPEED_KI = 3
G_POSITION_KP = 4
G_CURRENT_DT = 5
G_SPEED_DT = 6
G_N_SPEED = 7
G_N_POSITION = 8
G_N_COMMAND = 9
G_VOLTAGE_LIMIT = 10
G_CURRENT_LIMIT = 11
G_SPEED_LIMIT = 12
G_LEVER_ARM = 13
G_DEFLECTION_LIMIT = 14
G_DEFLECTION_RATE_LIMIT = 15
G_POSITION_DT = 16
G_SATURATE = 17
GAINS_SIZE = 18

S_TICK = 0
S_SPEED_REF = 1
S_CURRENT_REF = 2
S_INT_SPEED = 3
S_INT_Q = 4
S_INT_D = 5
S_V_Q = 6
S_V_D = 7
S_BETA_HELD = 8
S_BETA_REF = 9
S_STROKE_REF = 10
S_PHASE_SPEED = 11
S_PHASE_POSITION = 12
S_PHASE_COMMAND = 13
ACC_STATE_SIZE = 14


def pack_gains(gains: CascadeGains, saturate: bool) -> np.ndarray:
    """The gains vector ``g`` of :func:`acc_tick` and :func:`shape_command`.

    The sample times are computed as ``1.0 / rate`` in Python, as the controller always did.

    Examples
    --------
    >>> from tvcfdi.acc.cascade import tune_cascade
    >>> from tvcfdi.tvc import load_params
    >>> g = pack_gains(tune_cascade(load_params()), saturate=True)
    >>> g[[G_N_SPEED, G_N_POSITION, G_N_COMMAND, G_SATURATE]].tolist()
    [10.0, 20.0, 200.0, 1.0]
    """
    n_speed, n_pos = gains.divisors()
    g = np.zeros(GAINS_SIZE)
    g[G_CURRENT_KP] = gains.current_kp
    g[G_CURRENT_KI] = gains.current_ki
    g[G_SPEED_KP] = gains.speed_kp
    g[G_SPEED_KI] = gains.speed_ki
    g[G_POSITION_KP] = gains.position_kp
    g[G_CURRENT_DT] = gains.base_dt
    g[G_SPEED_DT] = 1.0 / gains.speed_rate
    g[G_N_SPEED] = n_speed
    g[G_N_POSITION] = n_pos
    g[G_N_COMMAND] = gains.command_divisor()
    g[G_VOLTAGE_LIMIT] = gains.voltage_limit
    g[G_CURRENT_LIMIT] = gains.current_limit
    g[G_SPEED_LIMIT] = gains.speed_limit
    g[G_LEVER_ARM] = gains.lever_arm
    g[G_DEFLECTION_LIMIT] = gains.deflection_limit
    g[G_DEFLECTION_RATE_LIMIT] = gains.deflection_rate_limit
    g[G_POSITION_DT] = 1.0 / gains.position_rate
    g[G_SATURATE] = 1.0 if saturate else 0.0
    return g


# --------------------------------------------------------------------------- the law


@njit(cache=True, error_model="numpy", inline="always")
def _limit(value, bound, saturate):
    """``value`` clipped to ``[-bound, bound]`` (unchanged without saturation)."""
    if not saturate:
        return value
    if value < -bound:
        return -bound
    if value > bound:
        return bound
    return value


@njit(cache=True, error_model="numpy", inline="always")
def _sign(value):
    """``np.sign`` of a float: -1, 0 or 1 (NaN for NaN)."""
    if value > 0.0:
        return 1.0
    if value < 0.0:
        return -1.0
    if value == 0.0:
        return 0.0
    return value


@njit(cache=True, error_model="numpy", inline="always")
def _pi(error, kp, ki, dt, integral, bound, saturate):
    """One PI sample with conditional integration; returns ``(output, new integral)``.

    The integrator freezes while the output is clipped and the error pushes it further out.
    """
    candidate = integral + ki * dt * error
    raw = kp * error + candidate
    out = _limit(raw, bound, saturate)
    if saturate and out != raw and _sign(error) == _sign(raw):
        candidate = integral
        out = _limit(kp * error + candidate, bound, saturate)
    return out, candidate


@njit(cache=True, error_model="numpy", inline="always")
def _advance(phase, n):
    """The next phase of a loop run every ``n`` ticks: ``(phase + 1) mod n``."""
    phase += 1.0
    return 0.0 if phase >= n else phase


@njit(cache=True, error_model="numpy", inline="always")
def acc_reset(state):
    """Zero the controller state (tick counter, held references, integrators, shaping)."""
    for i in range(state.shape[0]):
        state[i] = 0.0


@njit(cache=True, error_model="numpy", inline="always")
def tick_column(S, G, b, stroke_ref, y_a, omega_m, i_q, i_d):
    """One current-loop tick of run ``b``; returns ``(v_d, v_q)``.

    The law itself, for one column of a batch: the state ``S[:, b]`` (``S`` of shape
    ``(ACC_STATE_SIZE, n)``) and the gains ``G[:, b]`` (``(GAINS_SIZE, n)``). The position loop
    runs every ``G_N_POSITION`` ticks and the speed loop every ``G_N_SPEED`` ticks (both at tick
    0), each holding its output in between; the current loops run every tick. Then the tick
    counter and the schedule advance. :func:`acc_tick` is this on a single state array.
    """
    saturate = G[G_SATURATE, b] != 0.0
    if S[S_PHASE_POSITION, b] == 0.0:
        S[S_SPEED_REF, b] = _limit(G[G_POSITION_KP, b] * (stroke_ref - y_a),
                                   G[G_SPEED_LIMIT, b], saturate)
    if S[S_PHASE_SPEED, b] == 0.0:
        i_ref, integral = _pi(S[S_SPEED_REF, b] - omega_m, G[G_SPEED_KP, b], G[G_SPEED_KI, b],
                              G[G_SPEED_DT, b], S[S_INT_SPEED, b], G[G_CURRENT_LIMIT, b],
                              saturate)
        S[S_CURRENT_REF, b] = i_ref
        S[S_INT_SPEED, b] = integral
    # the inverter's limit is a circle |(v_d, v_q)| <= G_VOLTAGE_LIMIT: the d axis (which holds
    # i_d = 0 against the cross-coupling) has priority and the q axis gets what is left, so the
    # anti-windup of both sees the saturation the plant has (sqrt(V * V) == V exactly where
    # V * V neither overflows nor underflows, so with v_d = 0 the q-axis bound is the limit)
    limit = G[G_VOLTAGE_LIMIT, b]
    v_d, int_d = _pi(0.0 - i_d, G[G_CURRENT_KP, b], G[G_CURRENT_KI, b], G[G_CURRENT_DT, b],
                     S[S_INT_D, b], limit, saturate)
    left = limit * limit - v_d * v_d
    v_q, int_q = _pi(S[S_CURRENT_REF, b] - i_q, G[G_CURRENT_KP, b], G[G_CURRENT_KI, b],
                     G[G_CURRENT_DT, b], S[S_INT_Q, b], math.sqrt(left) if left > 0.0 else 0.0,
                     saturate)
    S[S_INT_Q, b] = int_q
    S[S_INT_D, b] = int_d
    S[S_V_Q, b] = v_q
    S[S_V_D, b] = v_d
    S[S_TICK, b] += 1.0
    S[S_PHASE_SPEED, b] = _advance(S[S_PHASE_SPEED, b], G[G_N_SPEED, b])
    S[S_PHASE_POSITION, b] = _advance(S[S_PHASE_POSITION, b], G[G_N_POSITION, b])
    S[S_PHASE_COMMAND, b] = _advance(S[S_PHASE_COMMAND, b], G[G_N_COMMAND, b])
    # both arrays used once more after every branch: numba then releases them once, not on
    # each path (two atomic reference-count calls per array and call in the batch loop)
    _ = S.size
    _ = G.size
    return v_d, v_q


@njit(cache=True, error_model="numpy", inline="always")
def shape_column(S, G, b, beta_cmd):
    """The stroke reference [m] of run ``b`` for this tick from the GNC deflection command
    ``beta_cmd`` [rad]; ``S``, ``G`` as in :func:`tick_column`.

    The command is sampled every ``G_N_COMMAND`` ticks and held (the GNC rate), clipped to
    ``+-G_DEFLECTION_LIMIT``; every ``G_N_POSITION`` ticks (when the position loop reads its
    reference) the deflection reference steps towards the held command by at most
    ``G_DEFLECTION_RATE_LIMIT * G_POSITION_DT``; the stroke reference is
    ``G_LEVER_ARM * beta_ref``. Without saturation the held command passes unlimited. Call it
    before :func:`tick_column` of the same tick.
    """
    saturate = G[G_SATURATE, b] != 0.0
    if S[S_PHASE_COMMAND, b] == 0.0:
        S[S_BETA_HELD, b] = _limit(beta_cmd, G[G_DEFLECTION_LIMIT, b], saturate)
    if S[S_PHASE_POSITION, b] == 0.0:
        held = S[S_BETA_HELD, b]
        ref = S[S_BETA_REF, b]
        max_step = G[G_DEFLECTION_RATE_LIMIT, b] * G[G_POSITION_DT, b]
        if saturate and held - ref > max_step:
            ref = ref + max_step
        elif saturate and held - ref < -max_step:
            ref = ref - max_step
        else:  # within one step: exactly the command
            ref = held
        S[S_BETA_REF, b] = ref
        S[S_STROKE_REF, b] = G[G_LEVER_ARM, b] * S[S_BETA_REF, b]
    stroke_ref = S[S_STROKE_REF, b]
    _ = S.size
    _ = G.size
    return stroke_ref


@njit(cache=True, error_model="numpy", inline="always")
def acc_tick(state, g, stroke_ref, y_a, omega_m, i_q, i_d, out):
    """One current-loop tick with the measured signals; ``out[0] = v_d``, ``out[1] = v_q``:
    :func:`tick_column` on the single state array ``state`` and gains ``g``."""
    v_d, v_q = tick_column(state.reshape((ACC_STATE_SIZE, 1)), g.reshape((GAINS_SIZE, 1)), 0,
                           stroke_ref, y_a, omega_m, i_q, i_d)
    out[0] = v_d
    out[1] = v_q


@njit(cache=True, error_model="numpy", inline="always")
def shape_command(state, g, beta_cmd):
    """The stroke reference [m] for this tick from the GNC deflection command ``beta_cmd`` [rad]:
    :func:`shape_column` on the single state array ``state`` and gains ``g``. Call it before
    :func:`acc_tick` of the same tick.
    """
    return shape_column(state.reshape((ACC_STATE_SIZE, 1)), g.reshape((GAINS_SIZE, 1)), 0,
                        beta_cmd)
