"""Property-based tests of the synthesis on random plants with random input groups.

Oracle for least orders: the left Kronecker indices reported by slycot ``ab08nd``
for the system pencil of ``(A, [Bd Bf_dec], C, [Dd Df_dec])`` built on a *minimal*
realisation (slycot ``tb01pd``) of ``[Gu Gd Gf_dec]``; these equal the left minimal
indices of ``[[Gu, Gd, Gf_dec], [I, 0, 0]]``, and for a generic plant the least
order of a scalar filter is the smallest of them. (On a non-minimal realisation,
e.g. states excited only by faults, the pencil has extra left indices that are not
minimal indices of the transfer matrix.)
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import decoupling_error, stable_rss
from fdi_systems import oracle_least_order as _oracle_least_order
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from tvcfdi.fdi import (
    efdisyn,
    fdichkspec,
    fdifeval,
    fdigenspec,
    fdimodset,
    fdisspec,
    fditspec,
)
from tvcfdi.lti import ab08nd_kronecker, hinfnorm, minreal

POLES = [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0]


def _plant(seed: int):
    rng = np.random.default_rng(seed)
    p = int(rng.integers(2, 5))
    n = int(rng.integers(p, 6))
    mu = int(rng.integers(0, 3))
    md = int(rng.integers(0, p - 1))
    ma = int(rng.integers(0, 2))  # actuator faults
    A, B, C, D = stable_rss(rng, n, p, mu + md + ma, feedthrough=bool(rng.random() < 0.5))
    sens = sorted(rng.choice(p, size=int(rng.integers(1, p + 1)), replace=False).tolist())
    G = ct.ss(A, B, C, D)
    act = list(range(mu + md, mu + md + ma))
    m = fdimodset(G, controls=list(range(mu)), disturbances=list(range(mu, mu + md)),
                  faults=act, faults_sen=sens)
    return rng, m


def _feasible_rows(rng, m, nrows=3):
    mf = len(m.faults)
    cand = rng.integers(0, 2, size=(4 * nrows, mf))
    cand = cand[cand.any(axis=1)]
    if cand.shape[0] == 0:
        cand = np.ones((1, mf), dtype=int)
    rd, orders, least = fdichkspec(m, cand)
    # every candidate row, feasible or not, against the ab08nd oracle: the row is
    # feasible iff the nullspace of [Gd Gf_dec] is nonempty and appending any fault
    # to detect lowers its dimension (Eq. 24); then rdims = its dimension, orders =
    # the sum of the left Kronecker indices, least order = the smallest
    for i, row in enumerate(cand):
        dec = [j for j in range(mf) if row[j] == 0]
        lo, kronl = _oracle_least_order(m, dec)
        ok = bool(kronl) and all(len(_oracle_least_order(m, dec + [j])[1]) < len(kronl)
                                 for j in range(mf) if row[j] != 0)
        assert (rd[i], orders[i], least[i]) == (
            (len(kronl), sum(kronl), lo) if ok else (0, -1, -1)), row.tolist()
    keep = rd > 0
    return cand[keep][:nrows], rd[keep][:nrows], orders[keep][:nrows], least[keep][:nrows]


def _check_plant(seed: int, in_property: bool = True):
    rng, m = _plant(seed)
    S, rd, orders, least = _feasible_rows(rng, m)
    if in_property:
        assume(S.shape[0] > 0)  # a plant with no feasible candidate row says nothing here
    else:
        assert S.shape[0] > 0
    Qs, Rs, infos = efdisyn(m, S, poles=POLES)
    A, B, C, D = m.matrices()
    ev = np.abs(np.linalg.eigvals(A))
    lams = [0.2j * ev.min(), 1j * ev.max(), (0.5 + 1j) * np.sqrt(ev.min() * ev.max()), 3j]
    for i, row in enumerate(S):
        dec = [j for j in range(len(row)) if row[j] == 0]
        # exact decoupling of u, d and the faults to decouple
        cols = list(m.disturbances) + [m.faults[j] for j in dec]
        assert decoupling_error(m, Qs[i], cols, lams) <= 1e-8
        # ... and after forming the product and a minimal realisation
        mu = len(m.controls)
        if mu + len(cols):
            ud = list(m.controls) + cols
            Ge = ct.ss(A, B[:, ud], np.vstack([C, np.zeros((mu, A.shape[0]))]),
                       np.vstack([D[:, ud], np.hstack([np.eye(mu), np.zeros((mu, len(cols)))])]))
            R = fdifeval(Qs[i], m).sys  # R = Q [G; I 0] over every input of the model
            Ar, Br, Cr, Dr = minreal(R.A, R.B[:, ud], R.C, R.D[:, ud], tol=1e-7)
            gq, ge = hinfnorm(Qs[i].sys), hinfnorm(Ge)
            gr = hinfnorm(ct.ss(Ar, Br, Cr, Dr)) if Ar.shape[0] else np.abs(Dr).max()
            assert gr <= 1e-8 * gq * ge
        # structure matrix equals the requested row
        np.testing.assert_array_equal(fditspec(Rs[i]).astype(int)[0], row)
        np.testing.assert_array_equal(infos[i].S.astype(int)[0], row)
        # least order equals the smallest left Kronecker index (ab08nd oracle)
        lo, kronl = _oracle_least_order(m, dec)
        assert infos[i].order == lo == least[i]
        assert orders[i] == sum(kronl) and rd[i] == len(kronl)
        assert sorted(infos[i].degs) == kronl
        # stable, with the requested poles
        if infos[i].order:
            k = infos[i].order
            np.testing.assert_allclose(np.sort(np.linalg.eigvals(Qs[i].sys.A).real),
                                       np.sort(POLES[:k]), rtol=1e-6)
    return m, S, rd, [i.order for i in infos], [fditspec(R).astype(int) for R in Rs]


def _seeds(n: int, slow: bool = False):
    """Hypothesis-driven test over ``n`` plant seeds (``slow``: excluded by default)."""
    def deco(fn):
        t = settings(max_examples=n, deadline=None,
                     suppress_health_check=[HealthCheck.too_slow])(
            given(st.integers(0, 2**31 - 1))(fn))
        return pytest.mark.slow(t) if slow else t
    return deco


@_seeds(25)
def test_random_plants(seed):
    _check_plant(seed)


@_seeds(150, slow=True)
def test_random_plants_many(seed):
    _check_plant(seed)


def _transformed(m, rng):
    A, B, C, D = m.matrices()
    n, p = A.shape[0], C.shape[0]
    # a moderately conditioned dense transformation (cond <= ~30) composed with an
    # arbitrary diagonal state scaling, and input/output scalings over 6 decades
    Tq = np.linalg.qr(rng.standard_normal((n, n)))[0] @ np.diag(10.0 ** rng.uniform(-0.75, 0.75, n))
    T = Tq @ np.diag(10.0 ** rng.uniform(-3, 3, n))
    Ti = np.linalg.inv(T)
    su = 10.0 ** rng.uniform(-3, 3, B.shape[1])
    sy = 10.0 ** rng.uniform(-3, 3, p)
    A2 = Ti @ A @ T
    B2 = Ti @ B * su
    C2 = (sy[:, None] * C) @ T
    D2 = sy[:, None] * D * su
    G = ct.ss(A2, B2, C2, D2)
    return fdimodset(G, controls=m.controls, disturbances=m.disturbances, faults=m.faults,
                     noise=m.noise, aux=m.aux)


def _invariance(seed):
    m, S, rd, orders, structs = _check_plant(seed)
    rng = np.random.default_rng(seed + 1)
    m2 = _transformed(m, rng)
    rd2, _, _ = fdichkspec(m2, S)
    Qs, Rs, infos = efdisyn(m2, S, poles=POLES)
    assert rd2.tolist() == rd.tolist()
    assert [i.order for i in infos] == orders
    for R, s0 in zip(Rs, structs, strict=True):
        np.testing.assert_array_equal(fditspec(R).astype(int), s0)


@_seeds(12)
def test_invariance_under_state_transformation_and_io_scaling(seed):
    _invariance(seed)


@_seeds(80, slow=True)
def test_invariance_many(seed):
    _invariance(seed)


def _check_rdim2(seed):
    rng, m = _plant(seed)
    S, rd, _, _ = _feasible_rows(rng, m)
    rows = [row for row, r in zip(S, rd, strict=True) if r >= 2]
    assume(rows)  # only rows with a nullspace of dimension >= 2 allow rdim = 2
    for row in rows:
        Qs, Rs, infos = efdisyn(m, [row], rdim=2, poles=POLES)
        dec = [j for j in range(len(row)) if row[j] == 0]
        _, kronl = _oracle_least_order(m, dec)
        assert infos[0].order == sum(kronl[:2])
        assert Qs[0].sys.noutputs == 2
        np.testing.assert_array_equal(infos[0].S.any(axis=0).astype(int), row)


@_seeds(8)
def test_rdim2_order_is_sum_of_two_smallest_indices(seed):
    _check_rdim2(seed)


def _rank_oracle_genspec(m):
    """Weak achievable signatures from ab08nd normal ranks (Eq. 24 per decoupled set)."""
    import itertools

    A, B, C, D = m.matrices()
    n, p = A.shape[0], C.shape[0]
    mf = len(m.faults)

    def rank(cols):
        Bx = np.hstack([B[:, cols], np.zeros((n, 1))])
        Dx = np.hstack([D[:, cols], np.zeros((p, 1))])
        return ab08nd_kronecker(A, Bx, C, Dx)[2]

    sigs = set()
    for r in range(mf):
        for Z in itertools.combinations(range(mf), r):
            base = list(m.disturbances) + [m.faults[j] for j in Z]
            r0 = rank(base)
            sig = tuple(int(j not in Z and rank(base + [m.faults[j]]) > r0) for j in range(mf))
            if any(sig):
                sigs.add(sig)
    return sigs


@_seeds(10)
def test_fdigenspec_matches_rank_oracle(seed):
    _, m = _plant(seed)
    got = {tuple(r) for r in fdigenspec(m).tolist()}
    assert got == _rank_oracle_genspec(m)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.floats(0.1, 5.0))
def test_strong_structure_at_frequencies(seed, w):
    rng, m = _plant(seed)
    freqs = [0.0, w]
    mf = len(m.faults)
    cand = rng.integers(0, 2, size=(6, mf))
    cand = cand[cand.any(axis=1)]
    assume(cand.shape[0] > 0)
    rd, _, least = fdichkspec(m, cand, fd_freq=freqs, poles=POLES)
    S = cand[rd > 0]
    assume(S.shape[0] > 0)  # no strongly feasible candidate: nothing to synthesise
    Qs, Rs, infos = efdisyn(m, S, poles=POLES, fd_freq=freqs)
    for R, row, info, lo in zip(Rs, S, infos, least[rd > 0], strict=True):
        for f in freqs:
            np.testing.assert_array_equal(fdisspec(R, f).astype(int)[0], row)
        assert info.order == lo


def _check_full_basis(seed):
    rng, m = _plant(seed)
    S, rd, orders, _ = _feasible_rows(rng, m, nrows=2)
    assume(S.shape[0] > 0)
    for simple in (False, True):
        Qs, Rs, infos = efdisyn(m, S, minimal=False, simple=simple, poles=POLES)
        A = m.matrices()[0]
        ev = np.abs(np.linalg.eigvals(A))
        lams = [0.2j * ev.min(), 1j * ev.max(), 3j]
        for Q, R, info, row, r, o in zip(Qs, Rs, infos, S, rd, orders, strict=True):
            dec = [j for j in range(len(row)) if row[j] == 0]
            cols = list(m.disturbances) + [m.faults[j] for j in dec]
            assert decoupling_error(m, Q, cols, lams) <= 1e-8
            assert Q.sys.noutputs == r and info.order == o
            np.testing.assert_array_equal(fditspec(R).any(axis=0).astype(int), row)
            assert np.all(np.linalg.eigvals(Q.sys.A).real < 0)


@_seeds(6)
def test_full_and_simple_basis_filters(seed):
    _check_full_basis(seed)


@_seeds(8)
def test_nullspace_routes_agree(seed):
    rng, m = _plant(seed)
    S, _, _, least = _feasible_rows(rng, m)
    assume(S.shape[0] > 0)
    for route in (True, False):
        Qs, Rs, infos = efdisyn(m, S, poles=POLES, nullspace=route)
        assert [i.order for i in infos] == least.tolist()
        for R, row in zip(Rs, S, strict=True):
            np.testing.assert_array_equal(fditspec(R).astype(int)[0], row)


def test_regression_seed_85583_staircase_rank_decision():
    """The stored hypothesis example of ``test_random_plants`` (seed 85583), made explicit.

    Three states, outputs ``y = C x``, one actuator fault ``f_u`` and a sensor fault on
    every output. Row ``[0 1 1 0]`` decouples ``f_u`` and ``f_y[2]``: the one residual is
    ``[g2, -g1, 0] / d`` with ``g1``, ``g2`` the numerators (degree <= 2) of the first two
    outputs' response to ``f_u``, so its degree is at most 2; ``ab08nd`` says 2. A
    staircase rank decision made on a sub-block (see ``tvcfdi.lti.pencil._staircase``)
    gave degree 4.
    """
    A = np.array([[-3.497422969997324, 0.9829458599994969, 0.24526705609838637],
                  [-0.2450465961691872, -3.515507623400379, 0.7832089027355432],
                  [1.1670470690186705, 0.46588055907801346, -1.7449222026602658]])
    b = np.array([[-0.0011760615797845], [1.004737693115662], [0.580287027749358]])
    C = np.array([[0.03426296290377063, 1.9819920141845266, 0.34641646623531525],
                  [1.125307800372482, -0.7786791090090388, 1.0132432907461693],
                  [-1.074260071427662, 1.1689175378524908, 0.33172419912455553]])
    m = fdimodset(ct.ss(A, b, C, np.zeros((3, 1))), faults=[0], faults_sen=[0, 1, 2])
    row = np.array([0, 1, 1, 0])
    lo, kronl = _oracle_least_order(m, [0, 3])
    assert (lo, kronl) == (2, [2])
    rd, orders, least = fdichkspec(m, [row])
    assert (rd[0], orders[0], least[0]) == (1, 2, 2)
    Qs, Rs, infos = efdisyn(m, [row], poles=POLES)
    assert infos[0].order == 2
    lams = [0.2j, 1j, 0.5 + 3j, 10j]
    assert decoupling_error(m, Qs[0], [m.faults[0], m.faults[3]], lams) <= 1e-8
    np.testing.assert_array_equal(fditspec(Rs[0]).astype(int)[0], row)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(Qs[0].sys.A).real), np.sort(POLES[:2]),
                               rtol=1e-6)
    # the whole check of the property test on this seed
    _check_plant(85583, in_property=False)
