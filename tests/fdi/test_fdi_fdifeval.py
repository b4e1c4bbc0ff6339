"""``fdifeval`` (FaultDetectionTools.jl's ``fdIFeval``): the internal form of a filter on a
synthesis model, ``R = Q [[G], [I_u, 0]]``, checked on its definition and against the internal
form that ``efdisyn`` returns for the same filter."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import eval_sys, stable_rss, tvc_case1

from tvcfdi.fdi import FDIFilter, efdisyn, fdifeval, fdimodset, fditspec


@pytest.fixture(scope="module")
def case1():
    return fdimodset(tvc_case1(), controls=[0], disturbances=[1], faults_sen=[1, 2, 3])


def _points(m):
    ev = np.abs(np.linalg.eigvals(m.matrices()[0]))
    return [1j * w for w in np.geomspace(0.1 * ev.min(), 10 * ev.max(), 5)] + [0.3 + 2j]


def test_definition_on_random_plants():
    rng = np.random.default_rng(3)
    G = ct.ss(*stable_rss(rng, 4, 3, 5))
    m = fdimodset(G, controls=[0], disturbances=[1], faults=[2, 3], noise=[4])
    Q = ct.ss(*stable_rss(rng, 2, 1, 4))
    R = fdifeval(Q, m)
    assert (R.faults, R.noise, R.aux) == ([2, 3], [4], [])
    assert list(R.sys.input_labels) == list(m.sys.input_labels)
    for lam in _points(m):
        ge = np.vstack([eval_sys(m.sys, lam), np.eye(1, 5)])  # [G; I_u 0]
        np.testing.assert_allclose(eval_sys(R.sys, lam), eval_sys(Q, lam) @ ge, rtol=1e-10,
                                   atol=1e-12 * np.abs(eval_sys(Q, lam) @ ge).max())


def test_the_synthesis_internal_form_is_the_filter_on_the_plant(case1):
    # R from efdisyn (over [f]) equals fdifeval(Q) on the fault columns, and the control and
    # disturbance columns of fdifeval(Q) vanish (exact decoupling)
    m = case1
    Qs, Rs, _ = efdisyn(m, np.eye(3), poles=[-10], fd_freq=0)
    Rev = fdifeval(Qs, m)
    assert isinstance(Qs[0], FDIFilter) and len(Rev) == 3
    for Q, R, Re in zip(Qs, Rs, Rev, strict=True):
        for lam in _points(m):
            full = eval_sys(Re.sys, lam)
            f = full[:, Re.faults]
            np.testing.assert_allclose(f, eval_sys(R.sys, lam)[:, R.faults],
                                       atol=1e-10 * np.abs(f).max())
            ud = full[:, list(m.controls) + list(m.disturbances)]
            assert np.abs(ud).max() <= 1e-9 * np.abs(eval_sys(Q.sys, lam)).max() * max(
                1.0, np.abs(eval_sys(m.sys, lam)).max())
        np.testing.assert_array_equal(fditspec(Re), fditspec(R))


def test_minimal_removes_the_plant_states_the_filter_cancels(case1):
    # every plant mode is decoupled (u and d) or, for sensor faults, never excited: the
    # minimal internal form keeps the filter's own states only
    m = case1
    Qs, _, _ = efdisyn(m, np.eye(3), poles=[-10], fd_freq=0)
    for Q in Qs:
        R = fdifeval(Q, m, minimal=True, atol=1e-9)
        full = fdifeval(Q, m)
        assert full.sys.nstates == Q.order + m.sys.nstates and R.sys.nstates == Q.order
        for lam in _points(m):
            np.testing.assert_allclose(eval_sys(R.sys, lam), eval_sys(full.sys, lam),
                                       atol=1e-8 * np.abs(eval_sys(full.sys, lam)).max())


def test_wrong_filter_size_is_refused(case1):
    with pytest.raises(ValueError, match="inputs"):
        fdifeval(ct.ss([], [], [], [[1.0, 1.0]]), case1)
