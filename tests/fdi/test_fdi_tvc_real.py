"""Synthesis on the real TVC models (``tvcfdi.tvc.synthesis_model(load_params())``).

The library itself never imports ``tvcfdi.tvc``; the tests may. These models have
``c_s != 0`` and the exact parameter set, unlike the hand-built matrices of
``fdi_systems.tvc_matrices`` (kept for tests that need ``c_s = 0`` explicitly).

Accuracy bound. For filters whose poles (-10) are slower than the plant frequency
scale (``wc ~ 74 rad/s``) the realisation ``c (sI - L)^{-1} beta + delta`` does not
cancel, so the only error sources are the rounding of the equilibrated data and of
the orthogonal steps (``tb01pd``, ``tb01id``) on at most 7 states, each of order
``eps`` times a modest factor. ``1e-12`` (about ``4500 eps``) is that budget; it is
not a tuned value: the worst measured level is ``1.7e-13`` (case 3, row 0), and
before the nullspace vectors were refined (``tvcfdi.lti.nullspace._refine_null``)
the same quantity was ``2e-10`` (case 1), ``4e-6`` (case 3) and ``8e-11`` (case 5),
so the test fails on that regression. The spurious gains of the decoupled fault
channels (exactly zero for the exact filter) are bounded by the same ``1e-12``
relative to the detected channel; before the refinement they were ``3e-8`` (case 1),
``4e-5`` (case 3) and ``2e-6`` (case 5).
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import decoupling_error, eval_sys, oracle_least_order

from tvcfdi.fdi import efdisyn, fdimodset, fdisspec, fditspec
from tvcfdi.tvc import load_params, synthesis_model

BOUND = 1e-12  # see the module docstring
#: ab08nd's relative rank tolerance for the least-order oracle on these plants. Its default
#: (about n eps) misjudges row f_omega_m of cases 3 and 5 (left index 4: the unscaled pencil's
#: entries span seven decades; the block-Toeplitz system of the degree-3 solutions has its null
#: vector at 4e-19 and its next singular value at 8e-8, relative), and from 1e-9 up it loses a
#: structural term of case 3. The oracle is the same for every tolerance in [1e-12, 1e-10]
#: (test_least_order_oracle_is_stable), so it is not tuned to a knife edge.
ORACLE_TOL = 1e-11


def oracle_orders(m, tol=ORACLE_TOL):
    """Least order per row of the identity bank, from the ab08nd oracle."""
    mf = len(m.faults)
    return [oracle_least_order(m, [j for j in range(mf) if j != i], tol)[0] for i in range(mf)]


def real_tvc(case: str, disturbance: str = "motor"):
    """FDIModel of a Table 1 case from the real parameter set (c_s != 0)."""
    G = synthesis_model(load_params(), case=case, disturbance=disturbance)
    faults = [n for n in G.input_labels if n.startswith("f_")]
    return fdimodset(G, controls=["v_q"], disturbances=["d"], faults=faults)


def _grid(m):
    ev = np.abs(np.linalg.eigvals(m.matrices()[0]))
    ev = ev[ev > 0]
    return [1j * w for w in np.logspace(np.log10(ev.min()) - 1, np.log10(ev.max()) + 1, 9)]


CASES = [("case1", "motor"), ("case1", "nozzle"), ("case3", "motor"), ("case5", "motor")]


@pytest.mark.parametrize("case, disturbance", CASES)
def test_least_order_oracle_is_stable(case, disturbance):
    m = real_tvc(case, disturbance)
    assert oracle_orders(m, 1e-12) == oracle_orders(m) == oracle_orders(m, 1e-10)


def test_case1_orders_are_the_papers():
    # Table 1 of the paper: the case-1 bank has orders [1, 0, 1]; the oracle agrees
    for disturbance in ("motor", "nozzle"):
        assert oracle_orders(real_tvc("case1", disturbance)) == [1, 0, 1]


@pytest.mark.parametrize("case, disturbance", CASES)
def test_identity_bank_on_real_model(case, disturbance):
    m = real_tvc(case, disturbance)
    mf = len(m.faults)
    Qs, Rs, infos = efdisyn(m, np.eye(mf), poles=[-10], fd_freq=0)
    # least orders from the ab08nd oracle (not from this code's own output)
    assert [i.order for i in infos] == oracle_orders(m)
    assert all(np.array_equal(i.S, np.eye(mf, dtype=bool)[[k]]) for k, i in enumerate(infos))
    # structure recomputed from the internal forms: strong at DC, weak everywhere
    S0 = np.vstack([fdisspec(R, 0.0) for R in Rs]).astype(int)
    np.testing.assert_array_equal(S0, np.eye(mf, dtype=int))
    np.testing.assert_array_equal(np.vstack([fditspec(R) for R in Rs]).astype(int),
                                  np.eye(mf, dtype=int))
    lams = _grid(m)
    for i in range(mf):
        dec = [m.faults[j] for j in range(mf) if j != i]
        assert decoupling_error(m, Qs[i], list(m.disturbances) + dec, lams) <= BOUND
        # the decoupled fault channels of the internal form vanish to the same level
        g = np.max([np.abs(eval_sys(Rs[i].sys, lam)[0]) for lam in lams], axis=0)
        others = [j for j in range(mf) if j != i]
        assert g[others].max() <= BOUND * g[i]
        poles = np.linalg.eigvals(Qs[i].sys.A) if Qs[i].order else np.zeros(0)
        assert np.allclose(poles, -10.0, atol=1e-6 * 10)


def test_case1_omega_m_residual_coefficients():
    """r_omega_m of case 1 uses theta_m and omega_m only: the y_a, i_q and v_q entries
    of its transfer function are zero to the bound (were 3e-8 relative before)."""
    m = real_tvc("case1")
    Qs, _, _ = efdisyn(m, np.eye(3), poles=[-10], fd_freq=0)
    T = ct.ss2tf(Qs[0].sys)
    coefs = {n: np.abs(np.atleast_1d(np.squeeze(T.num[0][j])))
             for j, n in enumerate(Qs[0].sys.input_labels)}
    ref = coefs["theta_m"].max()
    assert ref > 0 and coefs["omega_m"].max() > 0
    for name in ("y_a", "i_q", "v_q"):
        assert coefs[name].max() <= BOUND * ref, name


@pytest.mark.parametrize("case, row", [("case5", 3), ("case3", 0)])
def test_fast_poles_never_give_a_wrong_filter(case, row):
    """Order-3 rows with all poles at -1e5: the realisation cancels by (|p|/wc)^3 ~ 2e9
    (docs/fdi.md), so the filter is either rejected by the internal check or, if
    returned, decoupled to that check's 1e-7 on the wider frequency grid as well."""
    from tvcfdi.fdi import FDISynthesisError

    m = real_tvc(case)
    mf = len(m.faults)
    try:
        Qs, _, _ = efdisyn(m, np.eye(mf)[[row]], poles=[-1e5], fd_freq=0)
    except FDISynthesisError as exc:
        assert "decoupling residual" in str(exc)
        return
    dec = [m.faults[j] for j in range(mf) if j != row]
    assert decoupling_error(m, Qs[0], list(m.disturbances) + dec, _grid(m)) <= 1e-7
