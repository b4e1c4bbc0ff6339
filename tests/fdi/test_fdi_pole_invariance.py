"""Strong-detection decisions must not depend on the requested filter poles.

The rank tests are made on the pole-free polynomial numerators ``n`` of the
filters ``w = n / d`` and the gain threshold ``fd_gain_tol`` on the reference
internal form ``n g / dref`` (``dref``: all roots at the default stability
degree), see docs/fdi.md section 4.
"""

from __future__ import annotations

import re

import control as ct
import numpy as np
import pytest
from fdi_systems import decoupling_error, eval_sys, tvc_case1, tvc_case5

from tvcfdi.fdi import (
    FDISynthesisError,
    detectable_faults,
    efdisyn,
    efdsyn,
    fdichkspec,
    fdigenspec,
    fdimodset,
    fdisspec,
    is_strongly_detectable,
)
from tvcfdi.lti import pole_nullspace, poly_nullspace

POLES = [-1.0, -10.0, -1e3, -1e4, -1e5]


@pytest.fixture(scope="module")
def tvc1():
    return fdimodset(tvc_case1(), controls=["v_q"], disturbances=["d"],
                     faults_sen=["omega_m", "y_a", "i_q"])


@pytest.mark.parametrize("p", POLES)
def test_tvc_case1_bank_for_any_pole(tvc1, p):
    Qs, Rs, infos = efdisyn(tvc1, np.eye(3, dtype=int), poles=[p], fd_freq=0)
    assert [i.order for i in infos] == [1, 0, 1]
    np.testing.assert_array_equal(np.vstack([i.S for i in infos]).astype(int),
                                  np.eye(3, dtype=int))
    S = np.vstack([fdisspec(R, 0.0) for R in Rs]).astype(int)
    np.testing.assert_array_equal(S, np.eye(3, dtype=int))
    for Q, info in zip(Qs, infos, strict=True):
        assert decoupling_error(tvc1, Q, tvc1.disturbances, [1j, 30j, 400j, -3 + 5j]) < 1e-7
        if info.order:
            np.testing.assert_allclose(np.linalg.eigvals(Q.sys.A), [p], rtol=1e-8)
    # r1 = p (s theta_m - omega_m) / (s - p) up to sign/scale: unit DC gain to f_omega_m
    # relative to its unit peak, for every pole
    r1_dc = abs(complex(eval_sys(Rs[0].sys, 0.0)[0, 0]))
    assert r1_dc == pytest.approx(1.0, rel=1e-6)


def test_tvc_analysis_does_not_depend_on_poles(tvc1):
    m5 = fdimodset(tvc_case5(), controls=["v_q"], disturbances=["d"],
                   faults_sen=["omega_m", "y_a", "i_q", "F_e"])
    for m in (tvc1, m5):
        spec0 = fdigenspec(m, fd_freq=0.0)
        det0 = detectable_faults(m, fd_freq=0.0)
        chk0 = fdichkspec(m, np.eye(len(m.faults), dtype=int), fd_freq=0.0)
        assert det0.all()
        for p in POLES:
            np.testing.assert_array_equal(fdigenspec(m, fd_freq=0.0, poles=[p]), spec0)
            np.testing.assert_array_equal(detectable_faults(m, fd_freq=0.0, poles=[p]), det0)
            chk = fdichkspec(m, np.eye(len(m.faults), dtype=int), fd_freq=0.0, poles=[p])
            for a, b in zip(chk, chk0, strict=True):
                np.testing.assert_array_equal(a, b)
            assert is_strongly_detectable(m, 0.0, poles=[p])
            assert is_strongly_detectable(m, 0.0, sdeg=p)


def _s_over_s_plus_1():
    # x1' = -x1 + u, x2' = -x2 + f, y1 = x1, y2 = x1 + f - x2: after removing u the
    # fault reaches the residual through 1 - 1/(s+1) = s/(s+1) (DC gain exactly 0):
    # weakly but not strongly detectable at 0, whatever the filter poles
    G = ct.ss(-np.eye(2), [[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0], [1.0, -1.0]],
              [[0.0, 0.0], [0.0, 1.0]], inputs=["u", "f"], outputs=["y1", "y2"])
    return fdimodset(G, controls=["u"], faults=["f"])


@pytest.mark.parametrize("p", [-1e-3, -1.0, -1e3, -1e5])
def test_weak_only_fault_rejected_for_every_pole(p):
    m = _s_over_s_plus_1()
    Q, R, info = efdsyn(m, poles=[p])  # weak detection works
    assert info.S.astype(int).tolist() == [[1]]
    assert abs(complex(eval_sys(R.sys, 0.0)[0, 0])) < 1e-9  # DC gain exactly zero
    with pytest.raises(FDISynthesisError,
                       match=r"not strongly detectable at frequency 0: rank\[Gd Gf_j\]\(0\) "
                             r"= rank Gd\(0\)"):
        efdsyn(m, poles=[p], fd_freq=0.0)
    assert fdigenspec(m, fd_freq=0.0, poles=[p]).shape == (0, 1)
    assert not detectable_faults(m, fd_freq=0.0, poles=[p])[0]
    assert not fdisspec(R, 0.0)[0, 0]


@pytest.mark.parametrize("p", [-1e-3, -0.1, -1.0, -1e3, -1e5])
def test_gain_threshold_does_not_depend_on_poles(p):
    # y_b = f - 0.9 x, x' = -x + u + f: after removing u, R_f = (s + 0.1)/(s - p).
    # Over the reference denominator s + 1 (the plant's slowest mode) the gain ratio
    # |R(0)| / ||R||_inf is 0.1, whatever p (the filter's own ratio is 0.1/|p| for |p| >= 0.1)
    G = ct.ss([[-1.0]], [[1.0, 1.0, 0.0]], [[0.0], [-0.9]],
              [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], inputs=["u", "f", "d"],
              outputs=["y_a", "y_b"])
    m = fdimodset(G, controls=["u"], faults=["f"], disturbances=["d"])
    Q, R, info = efdsyn(m, poles=[p], fd_freq=0.0)
    assert info.S.astype(int).tolist() == [[1]]
    np.testing.assert_allclose(np.linalg.eigvals(Q.sys.A), [p], rtol=1e-8)
    dc = abs(complex(eval_sys(R.sys, 0.0)[0, 0]))
    assert dc == pytest.approx(min(1.0, 0.1 / abs(p)), rel=1e-6)  # unit peak gain
    assert fdigenspec(m, fd_freq=0.0, poles=[p]).tolist() == [[1]]
    assert fdisspec(R, 0.0, fd_gain_tol=0.09)[0, 0]
    assert not fdisspec(R, 0.0, fd_gain_tol=0.11)[0, 0]
    with pytest.raises(FDISynthesisError) as exc:
        efdsyn(m, poles=[p], fd_freq=0.0, fd_gain_tol=0.2)
    msg = str(exc.value)
    assert "is strongly detectable at frequency 0 (rank test passes)" in msg
    assert "fd_gain_tol=0.2" in msg
    got = float(re.search(r"found is ([0-9.eE+-]+) ", msg).group(1))
    assert got == pytest.approx(0.1, rel=1e-2)
    assert fdigenspec(m, fd_freq=0.0, poles=[p], fd_gain_tol=0.2).shape == (0, 1)
    assert not detectable_faults(m, fd_freq=0.0, poles=[p], fd_gain_tol=0.2)[0]


def test_pole_nullspace_dimension_does_not_depend_on_poles(tvc1):
    from tvcfdi.fdi.pencils import decoupling_pencil, prepare
    from tvcfdi.lti.tolerance import TolerancePolicy

    pr = prepare(tvc1)
    P = decoupling_pencil(pr, pr.idd, True, TolerancePolicy())
    for eta in (0, 1, 2, 3):
        dims = {pole_nullspace(P.M0, P.N0, [p] * eta, scale=P.scale).dim for p in POLES}
        assert dims == {poly_nullspace(P.M0, P.N0, eta, scale=P.scale).dim}
        sol = pole_nullspace(P.M0, P.N0, [-1e3] * eta, scale=P.scale)
        for i in range(sol.dim):
            for s in (0.5j, 30j, -3.0 + 700j):
                S = P.M0 - s * P.N0
                n = sol.numerators(s)[i]  # pole-free numerator: n(s) S(s) = 0
                assert np.linalg.norm(n @ S) <= 1e-9 * np.linalg.norm(S) * np.linalg.norm(n)
                w = sol.deltas[i] + ((sol.c @ np.linalg.solve(s * np.eye(eta) - sol.L,
                                                              sol.betas[i])).ravel()
                                     if eta else 0)
                d = np.prod([(s + 1e3) / P.scale] * eta)  # w = n / d(s/scale)
                assert np.linalg.norm(w * d - n) <= 1e-8 * np.linalg.norm(n)
                assert np.linalg.norm(w @ S) <= 1e-9 * np.linalg.norm(S) * np.linalg.norm(w)


@pytest.mark.parametrize("p", [-1e-3, -1.0, -1e5])
def test_gain_threshold_on_the_plant_scale_not_on_a_fixed_reference(p):
    # R_f = (s + 0.005)/(s - p) (y_b = f - 0.995 x, plant mode -1): on the plant's own scale
    # the DC response is 0.5 % of the response above 1 rad/s, so with fd_gain_tol = 0.01 the
    # fault is not strongly detected at 0, whatever the poles; the reference denominator at
    # the old fixed root -0.05 had made it 10 % (it emphasised DC by (1/0.05)^eta)
    G = ct.ss([[-1.0]], [[1.0, 1.0, 0.0]], [[0.0], [-0.995]],
              [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], inputs=["u", "f", "d"],
              outputs=["y_a", "y_b"])
    m = fdimodset(G, controls=["u"], faults=["f"], disturbances=["d"])
    with pytest.raises(FDISynthesisError) as exc:
        efdsyn(m, poles=[p], fd_freq=0.0)
    got = float(re.search(r"found is ([0-9.eE+-]+) ", str(exc.value)).group(1))
    assert got == pytest.approx(0.005, rel=1e-2)
    Q, R, info = efdsyn(m, poles=[p], fd_freq=0.0, fd_gain_tol=0.004)
    assert info.S.astype(int).tolist() == [[1]]
    assert fdisspec(R, 0.0, fd_gain_tol=0.004)[0, 0]
    assert not fdisspec(R, 0.0, fd_gain_tol=0.006)[0, 0]
    assert fdigenspec(m, fd_freq=0.0, poles=[p]).shape == (0, 1)
