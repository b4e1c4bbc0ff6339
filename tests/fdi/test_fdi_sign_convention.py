"""Sign convention of the residuals (docs/fdi.md, "Conventions": unit peak, fixed sign).

A residual generator is defined up to a nonzero constant; tvcfdi scales each row to unit
largest fault-channel peak gain and fixes its sign: the detected-fault entry of largest
modulus at the first detection frequency (DC without ``fd_freq``) is positive. Without a fixed
sign, filters designed on neighbouring models of one family can come out with opposite signs
(CS2 of FaultDetectionTools.jl: row 1 was +1 on model 1 and -1 on models 2-11), and anything
that combines them across the family (the interpolated gains of CS2_2, an average filter)
breaks. The tests check the convention on independently known filters: the unique constant
solutions of CS2 (Remark 8.1 of Varga 2017) and a one-parameter family whose DC gains are
known in closed form.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdt_data import data_file, extended, read

from tvcfdi.fdi import efdisyn, efdsyn, fdimodset
from tvcfdi.lti import dcgain


def _family(a: float) -> ct.StateSpace:
    """``y1 = 1/(s+a) (u + f1)``, ``y2 = 2/(s+2a) u - f2``, ``y3 = y1 - 3 f2``: inputs
    ``[u, f1, f2]`` (f2 enters with a negative sign, so an unscaled residual may see it
    negatively)."""
    A = np.diag([-a, -2 * a])
    B = np.array([[1.0, 1.0, 0.0], [2.0, 0.0, 0.0]])
    C = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    D = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, -3.0]])
    return ct.ss(A, B, C, D)


def _model(a: float):
    return fdimodset(_family(a), controls=[0], faults=[1, 2])


def _fault_dc(R) -> np.ndarray:
    return np.atleast_2d(dcgain(R.sys))[:, list(R.faults)]


@pytest.mark.parametrize("a", [0.5, 0.9, 1.0, 1.1, 2.0, 7.0])
def test_largest_dc_entry_is_positive(a):
    # fd_freq = 0: the entry of largest |DC gain| among the detected faults is positive
    for S in (np.eye(2, dtype=int), np.ones((1, 2), dtype=int)):
        _, Rs, _ = efdisyn(_model(a), S, fd_freq=0.0)
        for R, row in zip(Rs, S, strict=True):
            g = _fault_dc(R)[0, row != 0]
            assert g[np.argmax(np.abs(g))] > 0


def test_same_family_same_sign():
    # every model of the family gives a filter of the same sign: the filters depend
    # continuously on the parameter, so neighbours are close (a flipped one would be ~2 apart)
    pts = np.array([0.3 + 1j, 1.5j, 2.0 + 0.0j])
    prev = None
    for a in np.linspace(0.8, 1.2, 9):
        Q, _, _ = efdsyn(_model(a), fd_freq=0.0)
        vals = np.concatenate([np.ravel(ct.evalfr(Q.sys, s)) for s in pts])
        if prev is not None:
            assert np.linalg.norm(vals - prev) < 0.5 * np.linalg.norm(prev)
        prev = vals


def test_sign_without_detection_frequency():
    # without fd_freq the sign is fixed at DC too (weak design): f1 seen positively
    _, Rs, _ = efdisyn(_model(1.0), np.eye(2, dtype=int))
    for R, row in zip(Rs, np.eye(2), strict=True):
        g = _fault_dc(R)[0, row != 0]
        assert g[np.argmax(np.abs(g))] > 0


@pytest.mark.skipif(not data_file("cs2data.jld2").is_file(),
                    reason="CS2 case-study data not found (issue 10)")
def test_cs2_constant_filters_have_the_reference_sign():
    # CS2_1 Part 3 (efdisyn per model, constant filters): [C D] of [Gu Gd Gf; I 0 0] is square
    # and invertible, so Q_i = Dsol_i / ||R_i|| up to sign, with Dsol [C D] = [0 0 0 I]
    # (Remark 8.1; R_i = +e_i). The convention gives R_i = +e_i on every one of the 11 models
    # (before it, row 1 was +e_1 on model 1 and -e_1 on models 2-11).
    pytest.importorskip("h5py")
    (models,) = read("cs2data.jld2", "SYSACSM")
    dref = np.hstack([np.zeros((2, 4 + 3 + 2)), np.eye(2)])
    for G in models:
        m = fdimodset(G, controls=[0, 1, 2], disturbances=[3, 4], faults_sen=[1, 3])
        Qs, _, _ = efdisyn(m, np.eye(2, dtype=int), rdim=1, fd_freq=0.0, fd_gain_tol=1e-4,
                           atol=1e-6, sdeg=-5.0, smarg=-0.05)
        ext = extended(m)
        cde = np.hstack([ext.C, ext.D])
        Dsol = np.linalg.solve(cde.T, dref.T).T
        for k, Q in enumerate(Qs):
            D = np.asarray(Q.sys.D).ravel()
            assert Q.order == 0
            assert D @ Dsol[k] > 0
            assert np.linalg.norm(D - Dsol[k]) <= 1e-8 * np.linalg.norm(Dsol[k])
