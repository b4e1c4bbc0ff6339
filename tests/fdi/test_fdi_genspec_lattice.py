"""``fdigenspec`` without the ``2^mf`` enumeration (issue 10, item 5): the closure search
gives exactly the rows a brute-force enumeration gives, and ``is_fault_detectable`` is its
rank test.

The brute force is the definition: a nonzero row is an achievable signature iff
:func:`fdichkspec` calls it feasible (some filter decouples its zeros and detects its ones,
weakly or strongly by one filter). ``fdichkspec`` decides with the polynomial nullspace, the
search with normal ranks of the system matrix, so the two are independent computations.
"""

from __future__ import annotations

import itertools

import control as ct
import numpy as np
import pytest

from tvcfdi.fdi import fdichkspec, fdigenspec, fdimodset, is_fault_detectable
from tvcfdi.fdi.analysis import _closed_sets, _NullspaceDims
from tvcfdi.fdi.options import FDIOptions
from tvcfdi.fdi.pencils import basis_degrees, decoupling_pencil, prepare

from .fdi_systems import boeing747, tvc_plant
from .test_fdi_genspec_ported import REF_OPTS, _yuan


def _rows(S) -> set[tuple[int, ...]]:
    return {tuple(int(x) for x in r) for r in np.atleast_2d(S).tolist() if len(r)}


def _brute_force(m, **kw) -> set[tuple[int, ...]]:
    mf = len(m.faults)
    S = np.array([r for r in itertools.product([0, 1], repeat=mf) if any(r)], dtype=int)
    rd, _, _ = fdichkspec(m, S, minimal=False, **kw)
    return _rows(S[rd > 0])


def _random_model(seed: int):
    """A seeded random plant with structure: 1 control, ``md`` disturbances, faults on two
    sensors and on two actuator channels, one of them (now and then) in the span of the
    disturbance or control columns so that some faults are decoupled with ``d``."""
    rng = np.random.default_rng(seed)
    n, p, md = int(rng.integers(1, 5)), int(rng.integers(2, 5)), int(rng.integers(0, 2))
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.5) * np.eye(n)
    Bud = rng.standard_normal((n, 1 + md))
    Bf = rng.standard_normal((n, 2))
    if rng.random() < 0.5:
        Bf[:, 0] = Bud[:, -1] * rng.standard_normal()
    C = rng.standard_normal((p, n))
    sys = ct.ss(A, np.hstack([Bud, Bf]), C, np.zeros((p, 3 + md)))
    sens = sorted(rng.choice(p, size=2, replace=False).tolist())
    return fdimodset(sys, controls=[0], disturbances=list(range(1, 1 + md)),
                     faults=[1 + md, 2 + md], faults_sen=sens)


@pytest.mark.parametrize("seed", range(12))
def test_weak_signatures_equal_the_brute_force_on_random_plants(seed):
    m = _random_model(seed)
    assert _rows(fdigenspec(m)) == _brute_force(m)


@pytest.mark.parametrize("seed", range(6))
def test_strong_signatures_equal_the_brute_force_on_random_plants(seed):
    m = _random_model(seed)
    assert _rows(fdigenspec(m, fd_freq=0.0)) == _brute_force(m, fd_freq=0.0)


@pytest.mark.parametrize("case", ["case1", "case3", "case5"])
def test_signatures_equal_the_brute_force_on_the_tvc_cases(case):
    G = tvc_plant(case)
    m = fdimodset(G, controls=[0], disturbances=[1],
                  faults_sen=list(range(1, G.noutputs)))
    assert _rows(fdigenspec(m)) == _brute_force(m)
    assert _rows(fdigenspec(m, fd_freq=0.0)) == _brute_force(m, fd_freq=0.0)


@pytest.mark.parametrize("fd_freq", [None, [0.0, 1.0]])
def test_signatures_equal_the_brute_force_on_yuans_plant(fd_freq):
    # 18 weak rows of 255, 12 of them strong at [0, 1] (test_fdi_genspec_ported)
    m = _yuan()
    assert _rows(fdigenspec(m, fd_freq=fd_freq, **REF_OPTS)) == _brute_force(
        m, fd_freq=fd_freq, **REF_OPTS)


def test_signatures_equal_the_brute_force_on_the_boeing747():
    m = boeing747()
    assert _rows(fdigenspec(m, atol=1e-7, fd_tol=1e-5)) == _brute_force(m, atol=1e-7,
                                                                          fd_tol=1e-5)
    strong = dict(atol=1e-8, fd_tol=1e-5, fd_gain_tol=1e-5, fd_freq=[0.0, 1.0])
    assert _rows(fdigenspec(m, **strong)) == _brute_force(m, **strong)


@pytest.mark.parametrize("seed", range(8))
def test_nullspace_dimension_is_the_staircase_count_and_monotone(seed):
    # dim N(Z) by normal ranks equals the number of left minimal indices of the decoupling
    # pencil (staircase), for every subset Z; and Z <= Z' gives dim N(Z') <= dim N(Z)
    m = _random_model(seed)
    tol = FDIOptions().tolerance()
    pr = prepare(m)
    dims = _NullspaceDims(pr, tol)
    mf = len(pr.ifa)
    subsets = [frozenset(c) for r in range(mf + 1) for c in itertools.combinations(range(mf), r)]
    for Z in subsets:
        P = decoupling_pencil(pr, pr.idd + [pr.ifa[j] for j in sorted(Z)], True, tol)
        assert dims(Z) == len(basis_degrees(P, tol))
        for j in set(range(mf)) - Z:
            assert dims(Z | {j}) <= dims(Z)


@pytest.mark.parametrize("seed", range(8))
def test_closed_sets_are_closed_and_complete(seed):
    # every closed set C has: each fault outside C lowers dim N(C); and the closure of
    # every subset with a nonzero nullspace is among them
    m = _random_model(seed)
    pr = prepare(m)
    dims = _NullspaceDims(pr, FDIOptions().tolerance())
    mf = len(pr.ifa)
    closed = set(_closed_sets(dims, mf))
    for C in closed:
        assert dims(C) > 0
        assert all(dims(C | {j}) < dims(C) for j in range(mf) if j not in C)
    for r in range(mf + 1):
        for Z in map(frozenset, itertools.combinations(range(mf), r)):
            if dims(Z) == 0:
                continue
            cl = Z | {j for j in range(mf) if dims(Z | {j}) == dims(Z)}
            assert cl in closed


@pytest.mark.parametrize("seed", range(12))
def test_is_fault_detectable_is_the_rank_test(seed):
    # Eq. 24: every fault appears in some achievable signature iff rank[Gd Gf_j] > rank Gd
    m = _random_model(seed)
    by_rows = bool(len(_brute_force(m)) and np.array(sorted(_brute_force(m))).any(axis=0).all())
    assert is_fault_detectable(m) == by_rows


def test_is_fault_detectable_on_the_tvc_case5():
    G = tvc_plant("case5")
    m = fdimodset(G, controls=[0], disturbances=[1], faults_sen=list(range(1, G.noutputs)))
    assert is_fault_detectable(m) == bool(fdigenspec(m).any(axis=0).all())
