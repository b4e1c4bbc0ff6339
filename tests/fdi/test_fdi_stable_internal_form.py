"""Issue 10, item 3: the internal form ``R`` is stable as well as ``Q`` (Varga's formulation).

A plant mode that only faults excite is not controllable from ``[u, d, f_dec]``, so the
decoupling pencil does not see it and ``R = w g`` kept it: an unstable fault-only mode made
``R`` unstable (+0.43 on a random plant in the issue). Each such row is now replaced by
``m [Q R]``, ``m`` a stable scalar whose zeros are those poles (left coprime factorisation by
output injection). Checked on the defining properties: both stable, decoupling, weak structure,
strong structure at real frequencies, and the order (the least order plus one state per moved
pole). Poles *on* the boundary are not moved (docs/fdi.md, Limitations).
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import decoupling_error

from tvcfdi.fdi import efdisyn, efdsyn, fdimodset, fdisspec, fditspec


def _plant(a_unst: float):
    # x1' = -x1 + u, x2' = a x2 + f; y1 = x1, y2 = x1 + x2: the least-order residual is the
    # static y2 - y1 = x2, which sees f through 1/(s - a)
    G = ct.ss(np.diag([-1.0, a_unst]), np.eye(2), np.array([[1.0, 0.0], [1.0, 1.0]]),
              np.zeros((2, 2)), inputs=["u", "f"])
    return fdimodset(G, controls=["u"], faults=["f"])


def _eig(sys):
    return np.linalg.eigvals(sys.A) if sys.nstates else np.zeros(0)


@pytest.mark.parametrize("a", [0.43, 3.0])
def test_unstable_fault_only_mode_is_moved_out_of_R(a):
    m = _plant(a)
    Q, R, info = efdsyn(m, poles=[-2.0])
    assert np.all(_eig(Q.sys).real < 0) and np.all(_eig(R.sys).real < 0)
    # least order 0 (r = y2 - y1) plus the moved pole, placed at the next pole of the list
    # (-2): r = (s - a)/(s + 2) (y2 - y1), R_f = 1/(s + 2)
    assert info.order == Q.sys.nstates == 1 and info.degs == [0, 1]
    np.testing.assert_allclose(np.sort(_eig(R.sys).real), [-2.0] * R.sys.nstates, atol=1e-5)
    assert decoupling_error(m, Q, [], [0.3j, 1j, 0.5 + 3j]) <= 1e-8
    assert fditspec(R).astype(int).tolist() == [[1]]
    for w in (0.0, 1.0):
        assert fdisspec(R, w)[0, 0]
    # the same filter with strong detection requested
    Q, R, info = efdsyn(m, poles=[-2.0], fd_freq=[0.0, 1.0])
    assert np.all(_eig(R.sys).real < 0)
    assert fdisspec(R, [0.0, 1.0]).astype(int).tolist() == [[1]]
    r0 = complex(np.atleast_2d(ct.evalfr(R.sys, 0j))[0, 0])
    np.testing.assert_allclose(abs(r0), 1.0, rtol=1e-6)  # R_f = 2/(s + 2), unit peak


def test_rows_of_an_identity_bank_each_stabilised():
    # two unstable fault-only modes, one per fault, decoupled from each other by the bank
    G = ct.ss(np.diag([-1.0, 0.5, 2.0]), np.eye(3),
              np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 1.0]]), np.zeros((3, 3)),
              inputs=["u", "f1", "f2"])
    m = fdimodset(G, controls=["u"], faults=["f1", "f2"])
    Qs, Rs, infos = efdisyn(m, np.eye(2, dtype=int), poles=[-3.0, -4.0])
    for i, (Q, R) in enumerate(zip(Qs, Rs, strict=True)):
        assert np.all(_eig(Q.sys).real < 0) and np.all(_eig(R.sys).real < 0)
        np.testing.assert_array_equal(fditspec(R).astype(int)[0], np.eye(2, dtype=int)[i])
        assert decoupling_error(m, Q, [m.faults[1 - i]], [0.3j, 1j, 0.5 + 3j]) <= 1e-8


def test_stable_plants_are_left_alone():
    # no unstable fault-only mode: the filter is the least-order one, order unchanged
    m = _plant(-0.7)
    Q, R, info = efdsyn(m, poles=[-2.0])
    assert Q.sys.nstates == info.order == 0
    np.testing.assert_allclose(_eig(R.sys), [-0.7])


@pytest.mark.parametrize("seed", range(8))
def test_random_plants_with_an_unstable_fault_only_mode(seed):
    rng = np.random.default_rng(seed)
    n, p = 3, 3
    A0 = rng.standard_normal((n, n))
    A0 -= (np.max(np.linalg.eigvals(A0).real) + 0.5) * np.eye(n)  # stable plant part
    a = float(rng.uniform(0.1, 3.0))  # unstable mode excited by the fault alone
    A = np.block([[A0, np.zeros((n, 1))], [np.zeros((1, n)), np.array([[a]])]])
    B = np.zeros((n + 1, 2))
    B[:n, 0] = rng.standard_normal(n)
    B[n, 1] = 1.0
    C = rng.standard_normal((p, n + 1))
    m = fdimodset(ct.ss(A, B, C, np.zeros((p, 2)), inputs=["u", "f"]), controls=["u"],
                  faults=["f"], faults_sen=[0])
    S = np.array([[1, 0], [1, 1]])
    Qs, Rs, infos = efdisyn(m, S, poles=[-1.0, -2.0, -3.0])
    for Q, R, row in zip(Qs, Rs, S, strict=True):
        assert np.all(_eig(Q.sys).real < 0) and np.all(_eig(R.sys).real < 0)
        np.testing.assert_array_equal(fditspec(R).astype(int)[0], row)
        dec = [m.faults[j] for j in range(2) if row[j] == 0]
        assert decoupling_error(m, Q, dec, [0.3j, 1j, 0.5 + 3j]) <= 1e-8


@pytest.mark.parametrize("simple", [False, True])
def test_full_and_simple_basis_stabilised_too(simple):
    m = _plant(0.43)
    Q, R, info = efdsyn(m, minimal=False, simple=simple)
    assert np.all(_eig(Q.sys).real < 0) and np.all(_eig(R.sys).real < 0)
    assert fditspec(R).any(axis=0).astype(int).tolist() == [1]
    assert decoupling_error(m, Q, [], [0.3j, 1j, 0.5 + 3j]) <= 1e-8
