"""``hdesign``, per-row ``rdim`` and the default ``SFDI`` of ``efdisyn`` (issue 10), as in the
reference's ``efdisyn``/``efdsyn`` (FaultDetectionTools.jl: ``HDesign`` a vector of design
matrices, ``rdim`` an integer or one per row, ``SFDI = trues(1, mf)`` by default).

The checks are on the defining properties, through the public API: the structure of every
returned filter is its ``SFDI`` row, ``rdim`` rows are returned, a design matrix is honoured
(the filter of ``h = a e_1 + b e_2`` is the same constant combination of the filters of the unit
designs at every frequency, and it decouples ``u``, ``d`` on a ``jw`` grid), and a design that
misses a fault or has the wrong shape is refused.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import decoupling_error, eval_sys, stable_rss

from tvcfdi.fdi import (
    FDIInfeasibleError,
    FDISynthesisError,
    efdisyn,
    efdsyn,
    fdimodset,
    fditspec,
)

PTS = [0.3 + 1.0j, 2.0j, 0.5, -0.2 + 3.0j, 7.0j]
GRID = [1j * w for w in np.logspace(-2, 2, 9)]


def _random_model(seed=0):
    # 3 states, 3 sensors with faults, one control and one disturbance: left minimal
    # indices [1, 1], so the degree-1 solution space has dimension 2
    A, B, C, D = stable_rss(np.random.default_rng(seed), 3, 3, 2, feedthrough=False)
    return fdimodset(ct.ss(A, B, C, D), controls=[0], disturbances=[1], faults_sen=[0, 1, 2])


def _duplicated_sensor_model():
    # y3 measures the same signal as y1: a static relation (index 0) and a dynamic one
    A = np.array([[-1.0, 0.5], [0.0, -3.0]])
    B = np.array([[1.0, 0.0], [0.5, 1.0]])
    C = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    return fdimodset(ct.ss(A, B, C, np.zeros((3, 2))), controls=[0], disturbances=[1],
                     faults_sen=[0, 1, 2])


def _values(Q):
    return np.stack([eval_sys(Q.sys, s) for s in PTS])  # points x rows x inputs


def _coefficients(target, parts):
    """Constant c with target(lam) = sum_i c_i parts_i(lam) at every point (least squares
    over all points at once) and the relative residual."""
    M = np.stack([p.ravel() for p in parts], axis=1)
    c, *_ = np.linalg.lstsq(M, target.ravel(), rcond=None)
    return c, np.linalg.norm(M @ c - target.ravel()) / np.linalg.norm(target)


def test_default_sfdi_is_one_row_of_all_faults():
    # reference: efdisyn(sysf, SFDI = trues(1, mf)) is efdsyn(sysf)
    m = _random_model()
    Qs, Rs, infos = efdisyn(m)
    Q, _, info = efdsyn(m)
    assert len(Qs) == 1 and infos[0].S.astype(int).tolist() == [[1, 1, 1]]
    assert np.allclose(_values(Qs[0]), _values(Q), rtol=1e-10, atol=1e-12)
    assert fditspec(Rs[0]).astype(int).tolist() == [[1, 1, 1]]


def test_rdim_per_row():
    m = _random_model()
    S = np.array([[1, 1, 1], [0, 1, 1], [1, 1, 1]])
    Qs, Rs, infos = efdisyn(m, S, rdim=[2, 1, None])
    assert [Q.sys.noutputs for Q in Qs] == [2, 1, 1]
    for Q, R, row in zip(Qs, Rs, S, strict=True):
        # every fault of the row seen (by some output), the others decoupled exactly
        st = fditspec(R)
        assert st.any(axis=0).astype(int).tolist() == row.tolist()
        dec = [m.faults[j] for j in range(3) if row[j] == 0]
        assert decoupling_error(m, Q, dec, GRID) < 1e-9
    # two independent residuals: Q of rank 2 at a generic point
    assert np.linalg.matrix_rank(eval_sys(Qs[0].sys, 0.3 + 1j), tol=1e-8) == 2
    # an integer applies to every row (row [0 1 1] has one basis vector only: refused, where
    # the reference silently takes min(rdim, nvec))
    Qs, _, _ = efdisyn(m, S[[0, 2]], rdim=2)
    assert [Q.sys.noutputs for Q in Qs] == [2, 2]
    with pytest.raises(FDIInfeasibleError, match="SFDI row 1 .*rdim=2 exceeds"):
        efdisyn(m, S[:2], rdim=2)


def test_hdesign_reproduces_the_synthesis():
    m = _random_model()
    Q, _, info = efdsyn(m, fd_freq=0.0)
    Q2, _, info2 = efdsyn(m, fd_freq=0.0, hdesign=info.hdesign)
    assert np.allclose(_values(Q2), _values(Q), rtol=1e-9, atol=1e-12)
    assert np.array_equal(info2.hdesign, info.hdesign)


def test_hdesign_is_honoured():
    # the filter of h = a e1 + b e2 is the constant combination of the unit designs' filters
    # (each normalised by its own constant: the ratio of the coefficients is not a / b, but
    # one constant pair must fit every frequency), decoupled and of the requested structure
    m = _random_model()
    Q1, _, i1 = efdsyn(m, hdesign=[1.0, 0.0])
    Q2, _, i2 = efdsyn(m, hdesign=[0.0, 1.0])
    assert i1.order == i2.order == 1
    units = [_values(Q1), _values(Q2)]
    coefs = []
    for h in ([1.0, 1.0], [0.3, -0.7], [2.0, 0.5]):
        Qh, Rh, ih = efdsyn(m, hdesign=h)
        assert ih.order == 1 and np.array_equal(ih.hdesign, np.array([h]))
        c, res = _coefficients(_values(Qh), units)
        assert res < 1e-9
        coefs.append(c)
        assert decoupling_error(m, Qh, [], GRID) < 1e-9
        assert fditspec(Rh).astype(int).tolist() == [[1, 1, 1]]
    # linearity: with k_i the unit designs' normalisations, c = s_h (a / k_1, b / k_2), so
    # c_1 / c_2 = (a / b) (k_2 / k_1) for every h: the same k_2 / k_1 from each
    ratios = [c[0] / c[1] / (h[0] / h[1])
              for c, h in zip(coefs, ([1.0, 1.0], [0.3, -0.7], [2.0, 0.5]), strict=True)]
    assert np.allclose(ratios, ratios[0], rtol=1e-8)


def test_hdesign_selects_the_degree_by_its_columns():
    # left minimal indices [0, 1]: the degree-0 space has dimension 1, the degree-1 space 3
    m = _duplicated_sensor_model()
    Q, _, info = efdsyn(m)  # all three faults: degree 1 needed (y1 - y3 misses f2)
    assert info.degs == [0, 1] and info.hdesign.shape == (1, 3) and info.order == 1
    # row [1 0 1]: the least order is 0 (y1 - y3); with a 3-column design, degree 1
    Qs, Rs, infos = efdisyn(m, [[1, 1, 1], [1, 0, 1]])
    assert [i.order for i in infos] == [1, 0]
    with pytest.raises(ValueError, match=r"one of 1 \(eta = 0\)"):
        efdsyn(m, hdesign=[1.0, 0.0])


def test_hdesign_that_misses_a_fault_is_refused():
    # three sensors of one signal, u and d entering it: the degree-0 space is the pairs of
    # sensor differences (dimension 2). From the unit designs' filters (public API only) build
    # the combination whose y1 coefficient vanishes: it cannot see the sensor fault f_y1
    G = ct.ss(-1.0, [[1.0, 1.0]], np.ones((3, 1)), 0.0)
    m = fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2])
    D1 = np.asarray(efdsyn(m, hdesign=[1.0, 0.0])[0].sys.D)[0]
    D2 = np.asarray(efdsyn(m, hdesign=[0.0, 1.0])[0].sys.D)[0]
    D11 = np.asarray(efdsyn(m, hdesign=[1.0, 1.0])[0].sys.D)[0]
    # D11 = s (D1 / k1 + D2 / k2): the unnormalised unit rows are B_i = c_i D_i
    c, *_ = np.linalg.lstsq(np.stack([D1, D2], axis=1), D11, rcond=None)
    b1, b2 = c[0] * D1[0], c[1] * D2[0]  # y1 coefficients of B_1, B_2
    hd = np.array([b2, -b1])  # hd_1 B_1 + hd_2 B_2 has no y1 term
    with pytest.raises(FDIInfeasibleError, match="does not detect fault 'f_"):
        efdsyn(m, hdesign=hd)


@pytest.mark.parametrize(("kw", "msg"), [
    (dict(hdesign=[[1.0, 0.0, 0.0]]), "3 columns"),
    (dict(hdesign=[[1.0, 2.0], [2.0, 4.0]]), "full row rank"),
    (dict(hdesign=[[1.0, 0.0]], rdim=2), "rdim = 2 requires 2"),
    (dict(hdesign=[[np.nan, 0.0]]), "finite"),
    (dict(hdesign=[[1.0, 0.0]], simple=True, minimal=False), "simple=True"),
    (dict(rdim=0), "positive integer"),
    (dict(rdim=True), "positive integer"),
    (dict(rdim=1.5), "positive integer"),
])
def test_efdsyn_validation(kw, msg):
    with pytest.raises(ValueError, match=msg):
        efdsyn(_random_model(), **kw)


@pytest.mark.parametrize(("kw", "msg"), [
    (dict(rdim=[1, 2]), "rdim has 2 entries; SFDI has 3 rows"),
    (dict(rdim=[1, 0, 1]), "rdim must be a positive integer, got 0"),
    (dict(hdesign=[None, None]), "hdesign has 2 entries"),
    (dict(hdesign=[None, [[1.0, 1.0]], None]), r"SFDI row 1 \[0, 1, 1\]: hdesign has 2 columns"),
    (dict(hdesign=np.ones(3)), "2-D ndarray"),
    (dict(hdesign="x"), "list/tuple"),
])
def test_efdisyn_validation(kw, msg):
    with pytest.raises(ValueError, match=msg):
        efdisyn(_random_model(), [[1, 1, 1], [0, 1, 1], [1, 0, 1]], **kw)


def test_efdisyn_hdesign_per_row():
    m = _random_model()
    S = [[1, 1, 1], [0, 1, 1]]
    Qs, Rs, infos = efdisyn(m, S, fd_freq=0.0)
    Qh, Rh, ih = efdisyn(m, S, fd_freq=0.0, hdesign=[None, infos[1].hdesign])
    for a, b in zip(Qs, Qh, strict=True):
        assert np.allclose(_values(a), _values(b), rtol=1e-9, atol=1e-12)
    assert [i.S.astype(int).tolist() for i in ih] == [[[1, 1, 1]], [[0, 1, 1]]]


def test_errors_keep_their_types():
    # a model without faults is an invalid request, also with the default SFDI
    m = fdimodset(ct.ss(-1.0, 1.0, 1.0, 0.0), controls=[0])
    with pytest.raises(FDISynthesisError, match="no fault inputs"):
        efdisyn(m)
