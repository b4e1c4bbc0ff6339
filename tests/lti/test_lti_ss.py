"""Zeros, gains, norms and coprime factorisation wrappers."""

from __future__ import annotations

import doctest
import importlib

import control as ct
import numpy as np
import pytest

from tvcfdi.lti import as_ss, balance, dcgain, glcf, gzero, hinfminus, hinfnorm, minreal


def test_gzero_matches_known_zeros():
    G = ct.tf([1, 3, 2], [1, 6, 11, 6])  # (s+1)(s+2)/((s+1)(s+2)(s+3)) -> minimal, no zeros
    assert gzero(G).size == 0
    G2 = ct.tf([1, -1], [1, 5, 6])
    np.testing.assert_allclose(gzero(G2), [1.0], atol=1e-10)


def test_dcgain_and_hinf():
    G = ct.tf([2], [1, 4])
    assert float(dcgain(G)[0, 0]) == pytest.approx(0.5)
    assert hinfnorm(G) == pytest.approx(0.5, rel=1e-8)
    res = ct.tf([1, 0.1], [1, 2, 100])  # resonance
    mag = np.abs(ct.frequency_response(res, np.logspace(-2, 3, 20000)).complex).max()
    assert hinfnorm(res) == pytest.approx(mag, rel=1e-4)
    assert np.isinf(dcgain(ct.tf([1], [1, 0]))).all()


def test_hinfminus_grid():
    G = ct.tf([1, 0], [1, 1])  # |G(j0)| = 0
    assert hinfminus(G) == pytest.approx(0.0, abs=1e-6)
    G = ct.tf([1, 2], [1, 1])  # gain decreases from 2 to 1
    assert hinfminus(G) == pytest.approx(1.0, rel=1e-3)


def test_glcf_places_poles_and_factorises():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((3, 3)) + 2 * np.eye(3)  # unstable
    B = rng.standard_normal((3, 2))
    C = rng.standard_normal((2, 3))
    D = rng.standard_normal((2, 2))
    (AN, BN, CN, DN), (AM, BM, CM, DM), _ = glcf(A, B, C, D, poles=[-1.0, -2.0, -3.0])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(AN).real), [-3, -2, -1], atol=1e-8)
    s = 0.7j
    G = C @ np.linalg.solve(s * np.eye(3) - A, B) + D
    N = CN @ np.linalg.solve(s * np.eye(3) - AN, BN) + DN
    M = CM @ np.linalg.solve(s * np.eye(3) - AM, BM) + DM
    np.testing.assert_allclose(np.linalg.solve(M, N), G, atol=1e-9)


def test_as_ss_minimal_and_balance():
    G = ct.tf([[[1, 1], [1]]], [[[1, 3, 2], [1, 2]]])
    s = as_ss(G)
    assert s.nstates == 1  # (s+1)/((s+1)(s+2)) and 1/(s+2) share the pole -2
    A = np.array([[-1.0, 1e8], [0.0, -2.0]])
    As, Bs, Cs, sc = balance(A, np.ones((2, 1)), np.ones((1, 2)))
    assert np.abs(As).max() < np.abs(A).max()
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(As).real), [-2, -1])
    with pytest.raises(TypeError):
        as_ss(np.eye(2))
    Ar, _, _, _ = minreal(np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]),
                          np.array([[1.0, 1.0]]), np.zeros((1, 1)))
    assert Ar.shape == (1, 1)


MODULES = [
    "tvcfdi.lti.tolerance",
    "tvcfdi.lti.pencil",
    "tvcfdi.lti.nullspace",
    "tvcfdi.lti.ss",
    "tvcfdi.lti.threads",
    "tvcfdi.fdi.errors",
    "tvcfdi.fdi.model",
    "tvcfdi.fdi.synthesis",
    "tvcfdi.fdi.analysis",
    "tvcfdi.fdi.objects",
    "tvcfdi.fdi.options",
    "tvcfdi.fdi.pencils",
    "tvcfdi.fdi.performance",
    "tvcfdi.fdi.selection",
    "tvcfdi.transfer",
    "tvcfdi.runtime.structure",
]


@pytest.mark.parametrize("modname", MODULES)
def test_every_public_function_and_class_has_an_example(modname):
    import inspect

    mod = importlib.import_module(modname)
    missing = [
        name
        for name, obj in vars(mod).items()
        if not name.startswith("_")
        and getattr(obj, "__module__", None) == modname
        and (inspect.isfunction(obj) or inspect.isclass(obj))
        and ">>>" not in (obj.__doc__ or "")
    ]
    assert missing == []


@pytest.mark.parametrize("modname", MODULES)
def test_doctests(modname):
    mod = importlib.import_module(modname)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0
    assert res.failed == 0
