"""Cases of FaultDetectionTools.jl ``test/test_fdigenspec.jl`` (``fdigenspec``, ``fdichkspec``).

Each test quotes its case. The reference's options are passed where it sets them (``atol``,
``FDtol`` -> ``fd_tol``, ``FDGainTol`` -> ``fd_gain_tol``, ``FDfreq`` -> ``fd_freq``); rows are
compared as sets (the reference sorts by decimal value, we in decreasing binary order).
Beyond the reference's asserts, the filters of the strong rows are synthesised and checked on
their defining property (the strong structure at every test frequency).
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from tvcfdi.fdi import efdisyn, fdichkspec, fdigenspec, fdimodset, fdisspec

from .fdi_systems import boeing747


def _rows(S) -> set[tuple[int, ...]]:
    return {tuple(int(x) for x in r) for r in np.atleast_2d(S).tolist()}


# Yuan et al., IJC (1997): p = 3, mu = 1, md = 0, mf = 8, n = 4
YUAN_A = np.array([[-1, 1, 0, 0], [1, -2, 1, 0], [0, 1, -2, 1], [0, 0, 1, -2]], dtype=float)
YUAN_BU = np.array([[1.0], [0.0], [0.0], [0.0]])
YUAN_BF = np.array([[1, 0, 0, 0, 1, 0, 0, 0], [0, 1, 0, 0, -1, 1, 0, 0],
                    [0, 0, 1, 0, 0, -1, 1, 0], [0, 0, 0, 1, 0, 0, -1, 1]], dtype=float)
YUAN_C = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)

YUAN_WEAK = {
    (0, 0, 0, 1, 0, 0, 1, 1), (0, 1, 1, 0, 1, 1, 1, 0), (0, 1, 1, 1, 1, 1, 0, 1),
    (0, 1, 1, 1, 1, 1, 1, 1), (1, 0, 1, 0, 1, 1, 1, 0), (1, 0, 1, 1, 1, 1, 0, 1),
    (1, 0, 1, 1, 1, 1, 1, 1), (1, 1, 0, 0, 1, 1, 0, 0), (1, 1, 0, 1, 1, 1, 1, 1),
    (1, 1, 1, 0, 0, 1, 1, 0), (1, 1, 1, 0, 1, 0, 1, 0), (1, 1, 1, 0, 1, 1, 1, 0),
    (1, 1, 1, 1, 0, 1, 0, 1), (1, 1, 1, 1, 0, 1, 1, 1), (1, 1, 1, 1, 1, 0, 0, 1),
    (1, 1, 1, 1, 1, 0, 1, 1), (1, 1, 1, 1, 1, 1, 0, 1), (1, 1, 1, 1, 1, 1, 1, 1),
}
YUAN_STRONG = {
    (0, 0, 0, 1, 0, 0, 1, 1), (0, 1, 1, 0, 1, 1, 1, 0), (0, 1, 1, 1, 1, 1, 0, 1),
    (0, 1, 1, 1, 1, 1, 1, 1), (1, 0, 1, 0, 1, 1, 1, 0), (1, 0, 1, 1, 1, 1, 0, 1),
    (1, 0, 1, 1, 1, 1, 1, 1), (1, 1, 0, 0, 1, 1, 0, 0), (1, 1, 0, 1, 1, 1, 1, 1),
    (1, 1, 1, 0, 1, 1, 1, 0), (1, 1, 1, 1, 1, 1, 0, 1), (1, 1, 1, 1, 1, 1, 1, 1),
}


def _yuan(time_scale: float = 1.0):
    sys = ct.ss(time_scale * YUAN_A, time_scale * np.hstack([YUAN_BU, YUAN_BF]), YUAN_C,
                np.zeros((3, 9)))
    return fdimodset(sys, controls=[0], faults=list(range(1, 9)))


REF_OPTS = dict(atol=1e-7, fd_tol=1e-5)


@pytest.fixture(scope="module")
def yuan():
    return _yuan()


def test_yuan_weak_signatures(yuan):
    # @test size(S_weak,1) == 18 && sort(binmat2dec(S_weak)) == ...
    S_weak = fdigenspec(yuan, **REF_OPTS)
    assert S_weak.shape[0] == 18 and _rows(S_weak) == YUAN_WEAK
    # fdichkspec(sysf, S_weak; atol, FDtol, minimal = true): all rdims > 0, orders <= n
    rd, orders, _ = fdichkspec(yuan, S_weak, **REF_OPTS)
    assert np.all(rd > 0) and np.all(orders <= 4)


@pytest.mark.parametrize("gain_tol", [1e-3, None])
def test_yuan_strong_signatures_at_0_and_1(yuan, gain_tol):
    # S_strong = fdigenspec(sysf, atol = 1.e-7, FDtol = 1.e-5, FDGainTol = 1.e-3, FDfreq=[0,1])
    # @test size(S_strong,1) == 12 && ...; and fdichkspec(S_weak; FDfreq=[0,1]) feasible rows
    # == S_strong. Issue 10, item 2: with the default fd_gain_tol (0.01) the reference
    # denominator at the fixed root -0.05 gave 4 rows (best ratio 0.00249 = 0.05^2 at 1 rad/s);
    # judged on the plant's scale the default gives the reference's 12 as well.
    opts = dict(REF_OPTS) if gain_tol is not None else {}
    if gain_tol is not None:
        opts["fd_gain_tol"] = gain_tol
    S_strong = fdigenspec(yuan, fd_freq=[0.0, 1.0], **opts)
    assert S_strong.shape[0] == 12 and _rows(S_strong) == YUAN_STRONG
    S_weak = np.array(sorted(YUAN_WEAK))
    rd, _, _ = fdichkspec(yuan, S_weak, fd_freq=[0.0, 1.0], **opts)
    assert _rows(S_weak[rd > 0]) == YUAN_STRONG


def test_yuan_strong_filters_have_the_strong_structure(yuan):
    S = np.array(sorted(YUAN_STRONG))
    Qs, Rs, infos = efdisyn(yuan, S, fd_freq=[0.0, 1.0], poles=[-1.0, -2.0])
    for R, row in zip(Rs, S, strict=True):
        for w in (0.0, 1.0):
            np.testing.assert_array_equal(fdisspec(R, w).astype(int)[0], row)


def test_yuan_strong_verdicts_are_invariant_under_time_scaling():
    # A, B scaled by 10 and the test frequencies by 10: the same plant in another time unit
    # (a fixed reference root would judge it differently)
    m = _yuan(10.0)
    assert _rows(fdigenspec(m, fd_freq=[0.0, 10.0])) == YUAN_STRONG
    m = _yuan(0.1)
    assert _rows(fdigenspec(m, fd_freq=[0.0, 0.1])) == YUAN_STRONG


B747_WEAK = {(0, 0, 0, 0, 1), (0, 0, 1, 1, 0), (0, 0, 1, 1, 1), (1, 1, 0, 0, 0),
             (1, 1, 0, 0, 1), (1, 1, 1, 1, 0), (1, 1, 1, 1, 1)}
B747_STRONG = {(1, 1, 1, 1, 1), (0, 0, 1, 1, 1), (1, 1, 0, 0, 1), (1, 1, 1, 1, 0)}


def test_boeing747_signatures():
    # Linearized Boeing-747 (Varga, 2007): S_weak with atol = 1e-7, FDtol = 1e-5 (7 rows);
    # S_strong with atol = 1e-8, FDtol = 1e-5, FDGainTol = 1e-5, FDfreq = [0, 1] (4 rows)
    m = boeing747()
    assert _rows(fdigenspec(m, atol=1e-7, fd_tol=1e-5)) == B747_WEAK
    assert _rows(fdigenspec(m, atol=1e-8, fd_tol=1e-5, fd_gain_tol=1e-5,
                            fd_freq=[0.0, 1.0])) == B747_STRONG
