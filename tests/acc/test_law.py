"""The ACC control law, written once (tvcfdi.acc.law): compiled = interpreted = the old loop."""

from __future__ import annotations

import contextlib
import dataclasses
import doctest
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

import tvcfdi.acc.cascade
import tvcfdi.acc.law as law
import tvcfdi.sim.linear
from tvcfdi.acc.cascade import CascadeController, tune_cascade
from tvcfdi.sim.linear import simulate_linear
from tvcfdi.tvc import load_params


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def gains(params):
    return tune_cascade(params)


@contextlib.contextmanager
def interpreted():
    """Every njit function of tvcfdi.acc.law replaced by its Python source, for the duration.

    ``acc_tick.py_func`` alone would still call the compiled helpers (``_pi``, ``_limit``): a
    helper swapped here runs as plain Python on numpy floats. The compiled functions were
    compiled before (they resolve their globals at compile time), so they stay compiled.
    """
    swapped = {name: obj for name, obj in vars(law).items() if hasattr(obj, "py_func")}
    try:
        for name, obj in swapped.items():
            setattr(law, name, obj.py_func)
        yield
    finally:
        for name, obj in swapped.items():
            setattr(law, name, obj)


def random_inputs(rng, n, gains):
    """Measurements that drive every limit and both anti-windup branches, in both signs."""
    stroke = 0.02 * rng.standard_normal(n)
    stroke[rng.random(n) < 0.3] = 0.0
    y_a = 0.01 * rng.standard_normal(n)
    omega = 3.0 * gains.speed_limit * rng.standard_normal(n) * (rng.random(n) < 0.5)
    i_q = 2.0 * gains.current_limit * rng.standard_normal(n)
    i_d = 2.0 * gains.current_limit * rng.standard_normal(n) * (rng.random(n) < 0.5)
    beta = 2.0 * gains.deflection_limit * rng.standard_normal(n)
    # slow stretches, so that integrators build up and hit the limits
    for arr in (stroke, y_a, omega, i_q, i_d, beta):
        for start in rng.integers(0, n - 500, 20):
            arr[start:start + 500] = arr[start]
    return stroke, y_a, omega, i_q, i_d, beta


def run_law(g, inputs, shape):
    """(v_d, v_q, state) per tick through tvcfdi.acc.law as it is bound now."""
    stroke, y_a, omega, i_q, i_d, beta = inputs
    n = stroke.size
    state = np.zeros(law.ACC_STATE_SIZE)
    law.acc_reset(state)
    out = np.zeros(2)
    V = np.empty((n, 2))
    S = np.empty((n, law.ACC_STATE_SIZE))
    refs = np.empty(n)
    for k in range(n):
        ref = law.shape_command(state, g, beta[k]) if shape else stroke[k]
        refs[k] = ref
        law.acc_tick(state, g, ref, y_a[k], omega[k], i_q[k], i_d[k], out)
        V[k] = out
        S[k] = state
    return V, S, refs


@pytest.mark.parametrize("saturate", [True, False])
@pytest.mark.parametrize("shape", [False, True])
def test_compiled_and_interpreted_law_agree_bit_for_bit(gains, saturate, shape):
    rng = np.random.default_rng(7 + saturate + 2 * shape)
    inputs = random_inputs(rng, 30_000, gains)
    g = law.pack_gains(gains, saturate)
    compiled = run_law(g, inputs, shape)
    with interpreted():
        assert not hasattr(law.acc_tick, "py_func")  # really the Python source now
        python = run_law(g, inputs, shape)
    for a, b in zip(compiled, python, strict=True):
        assert a.tobytes() == b.tobytes()
    V, S, refs = compiled
    if saturate:  # the sequence reached every limit, so the test covers the clipped branches
        magnitude = np.hypot(V[:, 0], V[:, 1])
        # the voltage vector stays in the inverter's circle (within the plant's 1e-12 slack, so
        # the inverter applies it unchanged) and reaches it with the q axis clipped
        assert magnitude.max() <= gains.voltage_limit * (1 + 1e-12)
        on_circle = np.abs(magnitude - gains.voltage_limit) <= 1e-12 * gains.voltage_limit
        assert np.any(on_circle & (np.abs(V[:, 1]) > 0) & (np.abs(V[:, 0]) > 0))
        assert np.any(np.abs(V[:, 0]) == gains.voltage_limit)
        assert np.any(np.abs(S[:, law.S_CURRENT_REF]) == gains.current_limit)
        assert np.any(np.abs(S[:, law.S_SPEED_REF]) == gains.speed_limit)
        frozen = np.diff(S[:, law.S_INT_Q]) == 0.0  # conditional integration held it
        assert frozen.mean() > 0.01
        if shape:
            assert np.any(np.abs(S[:, law.S_BETA_HELD]) == gains.deflection_limit)
    else:
        assert np.abs(V[:, 1]).max() > 10 * gains.voltage_limit


# ---------------------------------------------------------------- the controller before the law


@dataclass
class OldCascadeController:
    """CascadeController as it was before tvcfdi.acc.law (commit 6fe4adb), the oracle."""

    gains: object
    saturate: bool = True
    _speed_ref: float = field(default=0.0, init=False)
    _current_ref: float = field(default=0.0, init=False)
    _voltage: float = field(default=0.0, init=False)
    _int_speed: float = field(default=0.0, init=False)
    _int_current: float = field(default=0.0, init=False)
    _tick: int = field(default=0, init=False)

    def reset(self) -> None:
        self._speed_ref = self._current_ref = self._voltage = 0.0
        self._int_speed = self._int_current = 0.0
        self._tick = 0

    def _limit(self, value, bound):
        return min(max(value, -bound), bound) if self.saturate else value

    def tick(self, stroke_ref, y_a, omega_m, i_q):
        g = self.gains
        n_speed, n_pos = g.divisors()
        if self._tick % n_pos == 0:
            self._speed_ref = self._limit(g.position_kp * (stroke_ref - y_a), g.speed_limit)
        if self._tick % n_speed == 0:
            self._current_ref, self._int_speed = self._pi(
                self._speed_ref - omega_m, g.speed_kp, g.speed_ki, 1.0 / g.speed_rate,
                self._int_speed, g.current_limit)
        self._voltage, self._int_current = self._pi(
            self._current_ref - i_q, g.current_kp, g.current_ki, g.base_dt,
            self._int_current, g.voltage_limit)
        self._tick += 1
        return self._voltage

    def _pi(self, error, kp, ki, dt, integral, bound):
        candidate = integral + ki * dt * error
        raw = kp * error + candidate
        out = self._limit(raw, bound)
        if self.saturate and out != raw and np.sign(error) == np.sign(raw):
            candidate = integral
            out = self._limit(kp * error + candidate, bound)
        return out, candidate


@pytest.mark.parametrize("saturate", [True, False])
def test_controller_equals_the_previous_implementation(gains, saturate):
    rng = np.random.default_rng(11)
    stroke, y_a, omega, i_q, _, _ = random_inputs(rng, 20_000, gains)
    new, old = CascadeController(gains, saturate=saturate), OldCascadeController(gains, saturate)
    v_new = [new.tick(*s) for s in zip(stroke, y_a, omega, i_q, strict=True)]
    v_old = [old.tick(*s) for s in zip(stroke, y_a, omega, i_q, strict=True)]
    assert np.array(v_new).tobytes() == np.array(v_old).tobytes()
    # with i_d = 0 measured the d axis outputs exactly zero: the linear results are unchanged
    assert new.state[law.S_V_D] == 0.0 and new.state[law.S_INT_D] == 0.0


@pytest.mark.parametrize("saturate", [False, True])
def test_linear_closed_loop_is_unchanged(params, monkeypatch, saturate):
    kwargs = {"stroke_ref": lambda t: 0.03 * (t > 0.01) - 0.05 * (t > 0.15),
              "disturbance": lambda t: 20.0 * np.sin(2 * np.pi * 5 * t),
              "faults": {"y_a": lambda t: 5e-3 * (t > 0.1)}, "saturate": saturate}
    new = simulate_linear(params, 0.25, **kwargs)
    monkeypatch.setattr(tvcfdi.sim.linear, "CascadeController", OldCascadeController)
    old = simulate_linear(params, 0.25, **kwargs)
    for name in ("x", "y", "u"):
        assert getattr(new, name).tobytes() == getattr(old, name).tobytes(), name
    if saturate:  # the limits were active in this run (the current limit here)
        free = simulate_linear(params, 0.25, **(kwargs | {"saturate": False}))
        assert np.abs(free.output("i_q")).max() > 2 * params.limits.current
        assert np.abs(new.output("i_q")).max() < 1.01 * params.limits.current


# ---------------------------------------------------------------- the d axis


def test_d_axis_is_the_current_pi_with_zero_reference_and_priority(gains):
    # stroke = y_a = omega = 0 keeps the current reference at 0, so both axes run PI(0 - i) on
    # the same sequence: the d axis is the old single-axis PI with the whole voltage limit, and
    # the q axis gets what the d axis leaves of the inverter's circle
    rng = np.random.default_rng(3)
    n = 5000
    i = 40.0 * rng.standard_normal(n)
    i[1000:3000] = 25.0  # a long push: saturation and anti-windup
    limit = gains.voltage_limit
    for saturate in (True, False):
        ctrl = CascadeController(gains, saturate=saturate)
        out = np.array([ctrl.tick_dq(0.0, 0.0, 0.0, x, x) for x in i])
        old = OldCascadeController(gains, saturate)
        single_axis = np.array([old.tick(0.0, 0.0, 0.0, x) for x in i])
        assert out[:, 0].tobytes() == single_axis.tobytes()
        assert np.any(np.abs(out[:, 0]) == limit) == saturate
        if not saturate:
            assert out[:, 1].tobytes() == out[:, 0].tobytes()
            continue
        # d-axis priority: |v_q| <= sqrt(limit^2 - v_d^2), with equality where q was clipped
        room = np.sqrt(limit**2 - out[:, 0] ** 2)
        assert np.all(np.abs(out[:, 1]) <= room)
        clipped = (np.abs(out[:, 1]) == room) & (np.abs(out[:, 0]) < limit)
        assert clipped.sum() > 10
        assert np.hypot(out[:, 0], out[:, 1]).max() <= limit * (1 + 1e-12)
    ctrl = CascadeController(gains)
    assert ctrl.tick_dq(1e-3, 0.0, 0.0, 0.0, 0.0)[0] == 0.0


def test_voltage_limit_is_the_inverters_circle(params, gains):
    # the ACC's voltage limit is the plant inverter's SVPWM radius, V_dc / sqrt(2) in this
    # project's power-invariant dq scaling (191 V on 270 V), not the bus voltage itself
    assert gains.voltage_limit == params.limits.dq_voltage_limit
    assert gains.voltage_limit == pytest.approx(270.0 / math.sqrt(2.0), rel=1e-15)
    from tvcfdi.plant.kernels import inverter_limit

    rng = np.random.default_rng(5)
    ctrl = CascadeController(gains)
    for k in range(20_000):  # hard pushes on both axes: the vector sits on the circle
        i_q, i_d = (60.0 * rng.standard_normal(2)) if k % 400 < 200 else (0.0, 0.0)
        v_d, v_q = ctrl.tick_dq(0.0, 0.0, 0.0, i_q, i_d)
        applied = inverter_limit(v_d, v_q, params.limits.dc_bus_voltage)
        assert applied == (v_d, v_q)  # what the ACC commands is what the inverter applies


# ---------------------------------------------------------------- command shaping


def test_command_shaping_holds_limits_and_scales(params, gains):
    g = law.pack_gains(gains, saturate=True)
    n_cmd, n_pos = gains.command_divisor(), gains.divisors()[1]
    assert (n_cmd, n_pos) == (200, 20)  # 100 Hz commands, 1 kHz position loop
    max_step = gains.deflection_rate_limit / gains.position_rate
    state = np.zeros(law.ACC_STATE_SIZE)
    out = np.zeros(2)
    n = 16_000
    t = np.arange(n) / gains.current_rate
    beta_cmd = np.where(t < 0.1, 0.02, np.where(t < 0.65, -1.0, 0.05 * np.sin(40 * t)))
    refs = np.empty(n)
    beta_ref = np.empty(n)
    for k in range(n):
        refs[k] = law.shape_command(state, g, beta_cmd[k])
        beta_ref[k] = state[law.S_BETA_REF]
        law.acc_tick(state, g, refs[k], 0.0, 0.0, 0.0, 0.0, out)
    # stroke = L_a beta, and the reference changes only on position ticks
    np.testing.assert_array_equal(refs, params.nozzle.L_a * beta_ref)
    changes = np.flatnonzero(np.diff(beta_ref)) + 1
    assert np.all(changes % n_pos == 0)
    # the rate limit: at most max_step per position sample, reached while slewing
    steps = np.diff(beta_ref[::n_pos])
    assert np.all(np.abs(steps) <= max_step * (1 + 1e-12))
    assert np.isclose(np.abs(steps).max(), max_step, rtol=1e-12)
    # the first command (0.02 rad) is reached exactly, with the 56th step (ceil(0.02 /
    # max_step); the first step is taken at tick 0)
    assert beta_ref[54 * n_pos] < 0.02
    assert beta_ref[55 * n_pos] == 0.02 == beta_ref[int(0.099 * gains.current_rate)]
    # -1 rad is beyond the deflection limit: the reference stops at -limit, 0.16 rad away, with
    # the 445th step from the command change at position tick 100
    assert beta_ref[(100 + 443) * n_pos] > -gains.deflection_limit
    assert beta_ref[(100 + 444) * n_pos] == -gains.deflection_limit
    assert beta_ref[int(0.649 * gains.current_rate)] == -gains.deflection_limit
    assert gains.deflection_limit == pytest.approx(params.limits.stroke / params.nozzle.L_a)
    # the sine is sampled at 100 Hz and held: the held command changes on command ticks only
    h = []
    state[:] = 0.0
    for k in range(n):
        law.shape_command(state, g, beta_cmd[k])
        h.append(state[law.S_BETA_HELD])
        law.acc_tick(state, g, 0.0, 0.0, 0.0, 0.0, 0.0, out)
    assert np.all((np.flatnonzero(np.diff(h)) + 1) % n_cmd == 0)
    np.testing.assert_array_equal(np.array(h)[::n_cmd], np.clip(beta_cmd[::n_cmd],
                                  -gains.deflection_limit, gains.deflection_limit))


def test_command_shaping_without_limits_passes_the_held_command(params, gains):
    ctrl = CascadeController(gains, saturate=False)
    refs = []
    for k in range(1000):
        refs.append(ctrl.shape(5.0 if k < 400 else -3.0))
        ctrl.tick(refs[-1], 0.0, 0.0, 0.0)
    expected = np.where(np.arange(1000) < 400, 5.0, -3.0) * params.nozzle.L_a
    np.testing.assert_array_equal(refs, expected)  # 400 is a command and a position tick


# ---------------------------------------------------------------- API


def test_pack_gains_layout(gains):
    g = law.pack_gains(gains, saturate=False)
    assert g.shape == (law.GAINS_SIZE,)
    assert g[law.G_CURRENT_KP] == gains.current_kp and g[law.G_SPEED_KI] == gains.speed_ki
    assert g[law.G_CURRENT_DT] == gains.base_dt and g[law.G_SPEED_DT] == 1.0 / gains.speed_rate
    assert g[law.G_SATURATE] == 0.0 and g[law.G_LEVER_ARM] == gains.lever_arm
    names = [n for n in vars(law) if n.startswith("G_")]
    assert sorted(getattr(law, n) for n in names) == list(range(law.GAINS_SIZE))
    names = [n for n in vars(law) if n.startswith("S_")]
    assert sorted(getattr(law, n) for n in names) == list(range(law.ACC_STATE_SIZE))


def test_reset_and_saturate_switch(gains):
    ctrl = CascadeController(gains)
    first = [ctrl.tick(0.03, 0.0, 0.0, 0.0) for _ in range(300)]
    assert max(abs(v) for v in first) <= gains.voltage_limit
    ctrl.reset()
    assert not ctrl.state.any()
    assert [ctrl.tick(0.03, 0.0, 0.0, 0.0) for _ in range(300)] == first
    ctrl.reset()
    ctrl.saturate = False  # the attribute still switches the limits, as before
    free = [ctrl.tick(0.03, 0.0, 0.0, 0.0) for _ in range(300)]
    assert max(abs(v) for v in free) > 10 * gains.voltage_limit
    assert ctrl.packed_gains[law.G_SATURATE] == 0.0


@pytest.mark.parametrize("rate", [30.0, 0.0, -100.0, math.inf])
def test_command_rate_must_divide_the_current_rate(params, rate):
    with pytest.raises(ValueError, match="command_rate"):
        tune_cascade(params, command_rate=rate)
    assert tune_cascade(params, command_rate=50.0).command_divisor() == 400


@pytest.mark.parametrize("module", [law, tvcfdi.acc.cascade])
def test_docstring_examples_run(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0


def test_a_column_of_a_batch_is_the_single_controller(gains):
    """The simulator runs the law on columns of (state, run) arrays: each column gives the bits
    of acc_tick / shape_command on its own arrays, whatever the other columns hold."""
    from numba import njit

    @njit
    def batch(S, G, inputs):
        stroke, y_a, omega, i_q, i_d, beta = inputs
        n_t, n_b = stroke.shape
        V = np.empty((n_t, n_b, 2))
        for k in range(n_t):
            for b in range(n_b):
                ref = law.shape_column(S, G, b, beta[k, b])
                v_d, v_q = law.tick_column(S, G, b, ref + stroke[k, b], y_a[k, b], omega[k, b],
                                           i_q[k, b], i_d[k, b])
                V[k, b, 0] = v_d
                V[k, b, 1] = v_q
        return V

    n_t, n_b = 4000, 3
    other = dataclasses.replace(gains, current_kp=1.3 * gains.current_kp,
                                speed_ki=0.7 * gains.speed_ki, position_kp=1.1 * gains.position_kp)
    G = np.stack([law.pack_gains(gains, True), law.pack_gains(other, True),
                  law.pack_gains(gains, False)], axis=1)
    inputs = tuple(np.stack(a, axis=1) for a in zip(
        *[random_inputs(np.random.default_rng(s), n_t, gains) for s in range(n_b)],
        strict=True))
    S = np.zeros((law.ACC_STATE_SIZE, n_b))
    V = batch(S, G, inputs)
    for b in range(n_b):
        state, out = np.zeros(law.ACC_STATE_SIZE), np.zeros(2)
        g = np.ascontiguousarray(G[:, b])
        for k in range(n_t):
            ref = law.shape_command(state, g, inputs[5][k, b])
            law.acc_tick(state, g, ref + inputs[0][k, b], inputs[1][k, b], inputs[2][k, b],
                         inputs[3][k, b], inputs[4][k, b], out)
            assert out.tobytes() == V[k, b].tobytes()
        assert state.tobytes() == np.ascontiguousarray(S[:, b]).tobytes()
