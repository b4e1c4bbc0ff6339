"""The state-space solution spaces (``tvcfdi.lti.nullspace.state_nullspace``, issue 10 item 5).

Checked against independent truth: the Sylvester residual, the dimension formula from the
ab08nd left Kronecker indices, ``w(s) S(s) = 0`` evaluated at complex points, the numerators
being unchanged by :meth:`StateNullspace.realize` / ``stabilized`` (the same transfer function
times ``d_old / d_new``), and the poles of the realised rows by eigenvalues.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tvcfdi.lti import ab08nd_kronecker, glnull
from tvcfdi.lti.nullspace import (
    StateNullspace,
    SylvesterSolver,
    annihilator_equations,
    basis_poles,
    nullspace_dimension,
    state_nullspace,
    system_pencil_states,
)
from tvcfdi.lti.ss import minimal_part


def _system(seed, n, m, p):
    rng = np.random.default_rng(seed)
    return (rng.standard_normal((n, n)), rng.standard_normal((n, m)),
            rng.standard_normal((p, n)), rng.standard_normal((p, m)))


def _pencil(A, B, C, D):
    M0 = np.block([[A, B], [C, D]])
    N0 = np.zeros_like(M0)
    N0[: A.shape[0], : A.shape[0]] = np.eye(A.shape[0])
    return M0, N0


def _row(w, i, s):
    eta = w.L.shape[0]
    if eta == 0:
        return w.deltas[i].astype(complex)
    return w.deltas[i] + (w.c @ np.linalg.solve(s * np.eye(eta) - w.L, w.betas[i])).ravel()


def test_sylvester_solver_complex_spectra():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    Ap = rng.standard_normal((4, 4)) + 3 * np.eye(4)
    Y = rng.standard_normal((3, 5, 4))
    X = SylvesterSolver(A, Ap).solve(Y)
    for k in range(3):
        assert np.abs(A @ X[k] - X[k] @ Ap - Y[k]).max() <= 1e-12 * np.abs(Y[k]).max() * 100


systems = st.tuples(st.integers(0, 10_000), st.integers(1, 6), st.integers(1, 3),
                    st.integers(2, 5))


@settings(max_examples=25, deadline=None)
@given(systems, st.integers(0, 4))
def test_state_nullspace_annihilates_and_has_the_ab08nd_dimension(args, eta):
    seed, n, m, p = args
    A, B, C, D = _system(seed, n, m, p)
    kronl, _, _ = ab08nd_kronecker(A, B, C, D)
    M0, N0 = _pencil(A, B, C, D)
    sp = state_nullspace(M0, N0, eta)
    assert sp.dim == nullspace_dimension(kronl, eta)
    for w in (sp, sp.realize([-1.0 - 0.3 * k for k in range(eta)])):
        for i in range(w.dim):
            for s in (0.5j, 2.0 - 1.0j):
                S = M0 - s * N0
                row = _row(w, i, s)
                assert np.linalg.norm(row @ S) <= 1e-9 * np.linalg.norm(S) * np.linalg.norm(row)


@settings(max_examples=15, deadline=None)
@given(systems, st.integers(1, 3))
def test_realize_keeps_the_numerators(args, eta):
    seed, n, m, p = args
    A, B, C, D = _system(seed, n, m, p)
    M0, N0 = _pencil(A, B, C, D)
    sp = state_nullspace(M0, N0, eta)
    poles = [-2.0 - k for k in range(eta)]
    w = sp.realize(poles)
    assert np.allclose(np.sort(np.linalg.eigvals(w.L).real), np.sort(poles), atol=1e-6)
    for s in (0.7 + 0.4j, -0.2 + 1.5j):
        d_new = np.prod([s - q for q in poles])
        d_ref = np.prod([(s - q) / sp.scale for q in sp.poles])
        for i in range(sp.dim):
            lhs = _row(w, i, s) * d_new
            rhs = _row(sp, i, s) * np.prod([s - q for q in sp.poles])
            assert np.allclose(lhs, rhs, rtol=1e-7, atol=1e-9 * np.abs(rhs).max())
            assert np.allclose(sp.numerators(s)[i], _row(sp, i, s) * d_ref)


def test_annihilator_equations_match_the_constant_equations():
    A, B, C, D = _system(5, 4, 2, 4)
    M0, N0 = _pencil(A, B, C, D)
    L = np.array([[-1.0, 0.0], [1.0, -2.0]])
    c = np.array([[0.0, 1.0]])
    eq = annihilator_equations(L, c, M0, 4)
    z = np.random.default_rng(1).standard_normal(eq.K.shape[1])
    Bw, Dw = eq.rows(z)
    # the state-column equations hold exactly (Sylvester), the others are K z
    res_state = Bw @ M0[:, :4] - L @ Bw @ N0[:, :4]
    assert np.abs(res_state).max() <= 1e-12 * np.abs(Bw).max() * 10
    full = np.concatenate([(Bw @ M0[:, 4:]).ravel(), (Dw @ M0[:, :4] - c @ Bw @ N0[:, :4])
                           .ravel(), (Dw @ M0[:, 4:]).ravel()])
    assert np.allclose(full, eq.K @ z)


def test_single_staircase_row_and_stabilized():
    # one output combination annihilates G = C (sI - A)^-1 B: glnull gives one row of degree n
    A, B, C, D = _system(11, 3, 2, 3)
    ln = glnull(A, B, C, D)
    assert ln.degrees == [3]
    Aq, Bq, Cq, Dq = ln.standard()
    Am, Bm, Cm, Dm = minimal_part(Aq, Bq, Cq, Dq)
    sp = StateNullspace.single_row(Am, Bm, Cm, Dm)
    M0, N0 = _pencil(A, B, C, D)
    w = sp.stabilized(-0.5, -0.5)
    assert np.linalg.eigvals(w.L).real.max() <= -0.5 + 1e-8
    for s in (0.3j, 1.0 + 2.0j):
        S = M0 - s * N0
        row = _row(w, 0, s)
        assert np.linalg.norm(row @ S) <= 1e-9 * np.linalg.norm(S) * np.linalg.norm(row)


def test_basis_poles_are_distinct_and_away_from_the_plant():
    A = -np.diag([1.0, 1.0, 4.0])
    pl = basis_poles(5, A)
    assert len(set(np.round(pl, 12))) == 5
    ev = np.linalg.eigvals(A)
    assert min(abs(p - e) for p in pl for e in ev) >= 0.02 * min(abs(p) for p in pl)


def test_system_pencil_states():
    M0, N0 = _pencil(*_system(2, 3, 1, 2))
    assert system_pencil_states(M0, N0) == 3
    N0[0, 1] = 1.0
    assert system_pencil_states(M0, N0) is None
