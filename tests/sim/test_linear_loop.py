"""The linear closed loop: exact sampling, tracking, and co-simulated filters."""

from __future__ import annotations

import doctest

import control as ct
import numpy as np
import pytest
from scipy import signal

import tvcfdi.acc.cascade
import tvcfdi.sim.linear
from tvcfdi.acc.cascade import CascadeController, tune_cascade
from tvcfdi.sim.linear import simulate_linear
from tvcfdi.tvc import load_params, synthesis_model


@pytest.fixture(scope="module")
def params():
    return load_params()


def test_zoh_sampling_matches_scipy_lsim(params):
    run = simulate_linear(params, 0.05, stroke_ref=2e-3,
                          disturbance=lambda t: 3.0 * np.sin(2 * np.pi * 7 * t))
    plant = synthesis_model(params)
    A, B, C = np.asarray(plant.A), np.asarray(plant.B)[:, :2], np.asarray(plant.C)
    inputs = np.column_stack([run.u[:, 0], run.d])
    _, y, x = signal.lsim((A, B, C, np.zeros((4, 2))), inputs, run.t, interp=False)
    scale = np.abs(run.x).max(axis=0)
    np.testing.assert_allclose(run.x / scale, x / scale, atol=1e-9)


def test_tracks_a_stroke_step_and_rejects_a_constant_disturbance(params):
    run = simulate_linear(params, 1.5, stroke_ref=lambda t: 4e-3 * (t >= 0.01),
                          disturbance=lambda t: 0.5 * (t >= 0.6))
    y_a = run.output("y_a")
    # the speed-loop integrator absorbs both the gimbal spring and the constant torque
    assert y_a[-1] == pytest.approx(4e-3, rel=1e-4)
    assert np.all(np.isfinite(run.x))


def test_closed_loop_is_stable(params):
    # impulse-like initial kick must decay: the discrete loop has all poles inside the circle
    run = simulate_linear(params, 2.0, disturbance=lambda t: 1.0 * (t < 0.002))
    early = np.abs(run.x[: len(run.t) // 10]).max(axis=0)
    late = np.abs(run.x[-len(run.t) // 10:]).max(axis=0)
    assert np.all(late < 1e-3 * early + 1e-15)


def test_cosimulated_current_filter_is_exactly_decoupled(params):
    m = params.motor
    # r = i_q - v_q / (L_m s + R_m): a valid residual of the current sensor (Eq. 8 corrected)
    q = ct.ss([[-m.R_m / m.L_m]], [[0, 0, 0, 0, 1 / m.L_m]], [[-1.0]], [[0, 0, 0, 1, 0]])
    run = simulate_linear(params, 0.3, stroke_ref=lambda t: 3e-3 * (t > 0.01),
                          disturbance=lambda t: 5.0 * np.sin(2 * np.pi * 4 * t), filters=[q])
    i_q = np.abs(run.output("i_q")).max()
    assert np.abs(run.r).max() < 1e-12 * i_q
    faulty = simulate_linear(params, 0.3, faults={"i_q": lambda t: 0.2 * (t > 0.1)},
                             filters=[q])
    # a current-sensor bias shows in full in this residual at steady state
    assert faulty.r[-1, 0] == pytest.approx(0.2, rel=1e-6)


def test_saturation_limits_the_voltage(params):
    run = simulate_linear(params, 0.05, stroke_ref=0.03, saturate=True)
    assert np.abs(run.u).max() <= params.limits.dc_bus_voltage + 1e-12
    unlimited = simulate_linear(params, 0.05, stroke_ref=0.03, saturate=False)
    assert np.abs(unlimited.u).max() > params.limits.dc_bus_voltage


def test_gains_follow_bandwidth_targets(params):
    g = tune_cascade(params)
    w_c = 2 * np.pi * params.controller.current_bandwidth
    # technical optimum: the PI zero k_i/k_p cancels the electrical pole R/L
    assert g.current_ki / g.current_kp == pytest.approx(params.motor.R_m / params.motor.L_m)
    assert g.current_kp == pytest.approx(params.motor.L_m * w_c)
    assert g.divisors() == (10, 20)


def test_rates_must_divide(params):
    c = params.controller.model_copy(update={"speed_rate": 3000.0})
    with pytest.raises(ValueError, match="whole multiple") as info:
        tune_cascade(params.model_copy(update={"controller": c}))
    assert "controller.speed_rate" in str(info.value) and "3000" in str(info.value)
    # and the nesting: a position loop faster than the speed loop, each dividing 20 kHz
    c = params.controller.model_copy(update={"speed_rate": 2000.0, "position_rate": 4000.0})
    with pytest.raises(ValueError, match="current_rate >= speed_rate >= position_rate"):
        tune_cascade(params.model_copy(update={"controller": c}))


def test_controller_reset_restarts(params):
    ctrl = CascadeController(tune_cascade(params))
    first = [ctrl.tick(1e-3, 0.0, 0.0, 0.0) for _ in range(30)]
    ctrl.reset()
    again = [ctrl.tick(1e-3, 0.0, 0.0, 0.0) for _ in range(30)]
    assert first == again


@pytest.mark.parametrize(
    "kwargs, match",
    [({"outputs": ("theta_m", "y_a")}, "controller needs"), ({"duration": 1e-6}, "shorter")],
)
def test_bad_arguments(params, kwargs, match):
    kwargs = {"duration": 0.01, **kwargs}
    with pytest.raises(ValueError, match=match):
        simulate_linear(params, **kwargs)


@pytest.mark.parametrize("module", [tvcfdi.acc.cascade, tvcfdi.sim.linear])
def test_docstring_examples_run(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0
