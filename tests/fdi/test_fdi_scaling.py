"""``efdisyn`` on random plants of real size (issue 10, items 4 and 5).

The plants of the issue: ``np.random.seed(seed); control.rss(n, 4, 2)``, control input 0,
disturbance input 1, sensor faults on outputs 0..2, ``SFDI = I3``, default options. Before the
state-space route the least-order rows (degree ``~ n - 1``) were computed from one dense SVD of
a block-Toeplitz matrix in monomials of ``s / wc``: ``FDINumericalError`` at ``n = 10``, an
unstable internal form at 20 and 30, 20.8 s at ``n = 40``. Every claim is checked against
independent truth:

* **order**: the ab08nd least-order oracle (``tests/fdi/fdi_systems.oracle_least_order``, left
  Kronecker indices of a ``tb01pd`` minimal realisation). At ``n = 20`` they agree exactly. From
  ``n ~ 40`` these plants are numerically almost uncontrollable (controllability Gramian
  condition ``~1e18`` at ``n = 40``): the staircase rank rule (``TolerancePolicy``) finds filters
  up to 3 (``n = 40``) and 15 (``n = 80``) orders below the oracle, which keeps those modes; such a
  filter is accepted only because it decouples on the grid below, so the order is asserted
  ``<= oracle`` there;
* **decoupling**: ``max ||Q(jw) [Gu Gd Gf_dec; I 0 0](jw)|| / (||Q|| ||G_e||)`` on 9 frequencies
  from a decade below the slowest to a decade above the fastest mode (not the synthesis' own
  three points), against the synthesis acceptance ``DECOUPLING_TOL``;
* **stability**: eigenvalues of ``Q`` and ``R``;
* **structure**: ``fditspec`` of the internal form equals the row of ``SFDI``.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import decoupling_error, oracle_least_order

from tvcfdi.fdi import efdisyn, fdimodset, fditspec
from tvcfdi.fdi.synthesis import DECOUPLING_TOL


def issue_plant(n: int, seed: int, p: int = 4):
    """The random plant of issue 10 (global numpy seed, as ``control.rss`` uses it); ``p``
    outputs (4 in the issue: one basis vector per row; more give several, the general
    state-space route of reduced Sylvester equations instead of the single staircase row)."""
    state = np.random.get_state()  # noqa: NPY002 - control.rss uses the global generator
    np.random.seed(seed)  # noqa: NPY002 - the issue's plants are defined by this seed
    G = ct.rss(n, p, 2)
    np.random.set_state(state)  # noqa: NPY002
    return G, fdimodset(ct.ss(G.A, G.B, G.C, G.D), controls=[0], disturbances=[1],
                        faults_sen=[0, 1, 2])


def _grid(G):
    ev = np.abs(np.linalg.eigvals(G.A))
    ev = ev[ev > 0]
    return [1j * w for w in np.logspace(np.log10(ev.min()) - 1, np.log10(ev.max()) + 1, 9)]


def check_bank(n: int, seed: int, exact_order: bool, p: int = 4):
    G, m = issue_plant(n, seed, p)
    Qs, Rs, infos = efdisyn(m, np.eye(3))
    lams = _grid(G)
    for i in range(3):
        dec = [j for j in range(3) if j != i]
        oracle = oracle_least_order(m, dec)[0]
        if exact_order:
            assert infos[i].order == oracle
        else:
            assert infos[i].order <= oracle
        assert infos[i].order == min(infos[i].degs)  # least order of the staircase indices
        err = decoupling_error(m, Qs[i], list(m.disturbances) + [m.faults[j] for j in dec],
                               lams)
        assert err <= DECOUPLING_TOL
        assert np.linalg.eigvals(Qs[i].sys.A).real.max() < 0
        assert np.linalg.eigvals(Rs[i].sys.A).real.max() < 0
        assert fditspec(Rs[i]).astype(int).tolist() == [np.eye(3, dtype=int)[i].tolist()]
    return infos


def test_random_plant_n20_fast_representative():
    infos = check_bank(20, 20, exact_order=True)
    assert [i.order for i in infos] == [19, 19, 19]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [21, 22, 23, 24, 25, 26, 27])
def test_random_plants_n20(seed):
    check_bank(20, seed, exact_order=True)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [40, 41, 42, 43, 44])
def test_random_plants_n40(seed):
    check_bank(40, seed, exact_order=False)


@pytest.mark.slow
@pytest.mark.parametrize("n", [10, 30, 60, 80])
def test_random_plants_up_to_n80(n):
    check_bank(n, n, exact_order=n <= 30)


@pytest.mark.parametrize("p, n", [(6, 30), pytest.param(6, 40, marks=pytest.mark.slow),
                                  pytest.param(8, 40, marks=pytest.mark.slow)])
def test_random_plants_with_several_basis_vectors(p, n):
    # 6 outputs: 3 basis vectors of degree 10 per row at n = 30 (reduced Sylvester equations on
    # a staircase row's coordinates), 8 outputs: 5 of degrees 7, 8 at n = 40
    check_bank(n, n, exact_order=True, p=p)


def test_state_space_route_is_used_above_the_polynomial_degrees():
    # the bank of the fast representative runs on the state-space spaces (degree 19 > 6)
    from tvcfdi.fdi.pencils import POLY_MAX_DEGREE, decoupling_pencil, prepare
    from tvcfdi.lti import TolerancePolicy
    from tvcfdi.lti.nullspace import StateNullspace

    _, m = issue_plant(20, 20)
    pr = prepare(m)
    P = decoupling_pencil(pr, pr.idd + [pr.ifa[1], pr.ifa[2]], True, TolerancePolicy())
    eta = min(P.degrees())
    assert eta > POLY_MAX_DEGREE and isinstance(P.space(eta), StateNullspace)
