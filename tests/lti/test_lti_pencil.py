"""Staircase nullspace numerics checked against slycot ab08nd and direct evaluation."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvcfdi.lti import (
    TolerancePolicy,
    ab08nd_kronecker,
    glnull,
    minreal,
    normal_rank,
    observable_pair,
    pencil_rank,
    pole_nullspace,
)


def _random_system(seed: int, n: int, m: int, p: int, with_d: bool):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = rng.standard_normal((p, m)) if with_d else np.zeros((p, m))
    # rank-deficient columns sometimes: duplicate a column
    if m >= 2 and rng.random() < 0.3:
        B[:, -1] = B[:, 0]
        D[:, -1] = D[:, 0]
    return A, B, C, D


def _basis_eval(ln, s):
    A, B, C, D = ln.standard()
    if A.shape[0] == 0:
        return D
    return D + C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B)


systems = st.tuples(
    st.integers(0, 10_000),
    st.integers(1, 6),
    st.integers(1, 3),
    st.integers(1, 5),
    st.booleans(),
)


@settings(max_examples=25, deadline=None)
@given(systems)
def test_glnull_is_left_annihilator_and_degrees_match_ab08nd(args):
    seed, n, m, p, with_d = args
    A, B, C, D = _random_system(seed, n, m, p, with_d)
    ln = glnull(A, B, C, D)
    kronl, _, rank = ab08nd_kronecker(A, B, C, D)
    assert sorted(ln.degrees) == kronl
    assert ln.nvec == p - rank
    for s in (0.3j, 1.0 + 2.0j, -0.7):
        w = _basis_eval(ln, s)
        S = np.block([[A - s * np.eye(n), B], [C, D]])
        if w.size:
            assert np.linalg.norm(w @ S) <= 1e-9 * np.linalg.norm(w) * np.linalg.norm(S)
    # proper and minimal: McMillan degree equals the sum of the left minimal indices
    Al, Bl, Cl, Dl = ln.standard()
    if Al.shape[0]:
        Am, _, _, _ = minreal(Al, Bl, Cl, Dl)
        assert Am.shape[0] == sum(ln.degrees)
    # the output part has full row rank (a basis, no lost vectors)
    if ln.nvec:
        Nout = _basis_eval(ln, 0.9 + 0.4j)[:, n:]
        assert np.linalg.matrix_rank(Nout) == ln.nvec


def test_glnull_known_example():
    # G = [1/(s+1); 1/(s+2)] -> left nullspace [(s+1), -(s+2)] up to a factor, degree 1
    A = np.diag([-1.0, -2.0])
    ln = glnull(A, np.ones((2, 1)), np.eye(2), np.zeros((2, 1)))
    assert ln.degrees == [1]
    w = _basis_eval(ln, 3.0)[:, 2:]
    ratio = w[0, 0] / w[0, 1]
    assert ratio == pytest.approx(-(3.0 + 1.0) / (3.0 + 2.0))


def test_glnull_full_rank_has_empty_nullspace():
    A = np.array([[-1.0]])
    ln = glnull(A, np.array([[1.0, 0.0]]), np.array([[1.0], [0.0]]), np.array([[0.0, 0.0],
                                                                            [0.0, 1.0]]))
    assert ln.nvec == 0 and ln.degrees == []


@settings(max_examples=15, deadline=None)
@given(systems, st.integers(0, 3))
def test_pole_nullspace_dimension_formula(args, eta):
    seed, n, m, p, with_d = args
    A, B, C, D = _random_system(seed, n, m, p, with_d)
    degs = glnull(A, B, C, D).degrees
    M0 = np.block([[A, B], [C, D]])
    N0 = np.zeros_like(M0)
    N0[:n, :n] = np.eye(n)
    sol = pole_nullspace(M0, N0, [-1.0 - 0.5 * k for k in range(eta)])
    assert sol.dim == sum(max(0, eta - d + 1) for d in degs)
    for i in range(sol.dim):
        for s in (0.5j, 2.0 - 1.0j):
            L, c = sol.L, sol.c
            w = sol.deltas[i] + (
                (c @ np.linalg.solve(s * np.eye(eta) - L, sol.betas[i])).ravel() if eta else 0
            )
            S = M0 - s * N0
            assert np.linalg.norm(w @ S) <= 1e-9 * np.linalg.norm(S) * max(np.linalg.norm(w), 1)


def test_observable_pair_complex_and_errors():
    L, c = observable_pair([-1 + 2j, -1 - 2j, -3.0])
    ev = np.sort_complex(np.linalg.eigvals(L))
    np.testing.assert_allclose(ev, np.sort_complex(np.array([-3.0, -1 - 2j, -1 + 2j])),
                               atol=1e-12)
    obs = np.vstack([c @ np.linalg.matrix_power(L, k) for k in range(3)])
    assert np.linalg.matrix_rank(obs) == 3
    with pytest.raises(ValueError, match="conjugate"):
        observable_pair([-1 + 2j])


def test_pencil_rank_and_normal_rank():
    # G = 1/s has a pole at 0: pencil rank at 0 is still full (n + 1)
    A, B, C, D = np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1))
    assert pencil_rank(A, B, C, D, 0.0) == 2
    # G = s/(s+1) = 1 - 1/(s+1): zero at 0 -> rank drop
    A, B, C, D = -np.ones((1, 1)), np.ones((1, 1)), -np.ones((1, 1)), np.ones((1, 1))
    assert pencil_rank(A, B, C, D, 0.0) == 1
    assert normal_rank(A, B, C, D) == 1


def test_tolerance_policy_controls_rank():
    M = np.diag([1.0, 1e-9])
    assert TolerancePolicy().rank(M) == 2
    assert TolerancePolicy(atol=1e-6).rank(M) == 1
    assert TolerancePolicy(rtol=1e-6).rank(M) == 1


def test_glnull_on_transfer_function_route():
    G = ct.ss(ct.tf([[[1, 1]], [[1, 2]]], [[[1, -2]], [[1, -3]]]))
    A, B, C, D = minreal(G.A, G.B, G.C, G.D)
    ln = glnull(A, B, C, D)
    # [(s+2)(s-2), -(s+1)(s-3)] is the minimal polynomial basis: degree 2
    assert ln.degrees == [2]
    w = _basis_eval(ln, 1.0j)[:, A.shape[0]:]
    g = np.array([(1j + 1) / (1j - 2), (1j + 2) / (1j - 3)])
    assert abs(w @ g) <= 1e-12 * np.linalg.norm(w)


def test_glnull_descriptor_improper_plant():
    # G(s) = [s; 1] realised with a nilpotent E: the proper basis is [1, -s]/(s - a)
    E = np.array([[0.0, 1.0], [0.0, 0.0]])
    A, B, C, D = np.eye(2), np.array([[0.0], [1.0]]), -np.eye(2), np.zeros((2, 1))
    ln = glnull(A, B, C, D, E=E)
    assert ln.degrees == [1]
    Al, Bl, Cl, Dl = ln.standard()
    for s in (0.5j, 2.0, -1.3 + 0.2j):
        w = Dl + Cl @ np.linalg.solve(s * np.eye(Al.shape[0]) - Al, Bl)
        S = np.block([[A - s * E, B], [C, D]])
        assert np.linalg.norm(w @ S) <= 1e-12 * np.linalg.norm(S) * np.linalg.norm(w)
        assert w[0, 3] / w[0, 2] == pytest.approx(-s)


# Regression (hypothesis seed 85583 of tests/fdi/test_fdi_properties.py): the equilibrated
# decoupling pencil of G_e = [C (sI - A)^{-1} b, e_3] (3 states). The old staircase decided
# the rank of a row compression on the sub-block alone: the second pass met a pivot of
# 7.6e-12 (threshold 5.8e-12) whose accumulated block had its smallest singular value at
# 4e-16, and reported the left index [4], larger than the state dimension.
REG_A = np.array([[-3.497422969997324, 0.9829458599994969, 0.24526705609838637],
                  [-0.2450465961691872, -3.515507623400379, 0.7832089027355432],
                  [1.1670470690186705, 0.46588055907801346, -1.7449222026602658]])
REG_B = np.array([[-0.001013608088209475, 0.0], [0.8659497680874639, 0.0],
                  [0.5001299548596455, 0.0]])
REG_C = np.array([[0.017131481451885314, 0.9909960070922633, 0.17320823311765762],
                  [0.562653900186241, -0.3893395545045194, 0.5066216453730846],
                  [-0.537130035713831, 0.5844587689262454, 0.16586209956227776]])
REG_D = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]])


def test_staircase_rank_decided_on_the_accumulated_block():
    ln = glnull(REG_A, REG_B, REG_C, REG_D)
    kronl, _, rank = ab08nd_kronecker(REG_A, REG_B, REG_C, REG_D)
    assert ln.degrees == kronl == [2] and rank == 2
    # defining property of a left index: the McMillan degree of the minimal basis
    # equals the index sum and cannot exceed the state dimension
    A, B, C, D = ln.standard()
    Am, _, _, _ = minreal(A, B, C, D)
    assert Am.shape[0] == sum(ln.degrees) <= REG_A.shape[0]
    S = lambda s: np.block([[REG_A - s * np.eye(3), REG_B], [REG_C, REG_D]])  # noqa: E731
    for s in (0.3j, 1.0 + 2.0j, -0.7 + 5j):
        W = _basis_eval(ln, s)
        assert np.linalg.norm(W @ S(s)) <= 1e-12 * np.linalg.norm(W) * np.linalg.norm(S(s))
