"""Benchmarks of the generic FDI layer on the TVC models of the paper.

* ``efdisyn`` on TVC case 1 (outputs theta_m, omega_m, y_a, i_q; sensor faults on
  omega_m, y_a, i_q; SFDI = I3, poles at -10, strong detection at 0);
* ``fdigenspec`` on TVC case 5 (outputs theta_m, omega_m, y_a, i_q, F_e; faults on
  omega_m, y_a, i_q, F_e; strong signatures at 0);
* baselines on the same plants: slycot ``ab08nd`` (zeros and Kronecker structure of the
  system pencil, one call) and ``control.ss2tf`` (transfer-matrix conversion).

The matrices are built here from the physical constants (no tvcfdi.tvc import).
Run: ``.venv/bin/python -m pytest benchmarks/bench_fdi.py --benchmark-only -o addopts=""``.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
import slycot

from tvcfdi.fdi import efdisyn, fdigenspec, fdimodset

P = dict(Jg=20.0, ke=1000.0, be=30.0, ks=3e7, La=0.25, Lg=7.96e-4, eta=0.9, Ja=2.2e-4,
         ba=1e-4, kt=0.6, Rm=0.5, Lm=1e-3)


def _tvc(force_sensor: bool) -> ct.StateSpace:
    a = 1.0 / P["Jg"]
    ks, La, Lg, eta, Ja = P["ks"], P["La"], P["Lg"], P["eta"], P["Ja"]
    A = np.array([
        [0, 1, 0, 0, 0],
        [-a * (P["ke"] + La**2 * ks), -a * P["be"], a * ks * Lg * La, 0, 0],
        [0, 0, 0, 1, 0],
        [Lg * ks * La / (eta * Ja), 0, -(Lg**2) * ks / (eta * Ja), -P["ba"] / Ja, P["kt"] / Ja],
        [0, 0, 0, 0, -P["Rm"] / P["Lm"]],
    ])
    B = np.array([[0, 0], [0, 0], [0, 0], [0, 1 / Ja], [1 / P["Lm"], 0]])
    C = np.array([[0, 0, 1, 0, 0], [0, 0, 0, 1, 0], [0, 0, Lg, 0, 0], [0, 0, 0, 0, 1.0]])
    outs = ["theta_m", "omega_m", "y_a", "i_q"]
    if force_sensor:
        C = np.vstack([C, [-La * ks, 0, Lg * ks, 0, 0]])
        outs.append("F_e")
    return ct.ss(A, B, C, np.zeros((C.shape[0], 2)), inputs=["v_q", "d"], outputs=outs)


@pytest.fixture(scope="module")
def case1():
    return fdimodset(_tvc(False), controls=["v_q"], disturbances=["d"],
                     faults_sen=["omega_m", "y_a", "i_q"])


@pytest.fixture(scope="module")
def case5():
    return fdimodset(_tvc(True), controls=["v_q"], disturbances=["d"],
                     faults_sen=["omega_m", "y_a", "i_q", "F_e"])


def _ab08nd(sysm):
    A, B, C, D = sysm.matrices()
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    return slycot.ab08nd(n, m, p, A, B, C, D, ldwork=4 * (n + max(m, p)) ** 2 + 8 * (n + m + p)
                         + 64)


def test_bench_efdisyn_case1(benchmark, case1):
    Qs, Rs, infos = benchmark(efdisyn, case1, np.eye(3), poles=[-10], fd_freq=0)
    assert [i.order for i in infos] == [1, 0, 1]


def test_bench_fdigenspec_case5(benchmark, case5):
    S = benchmark(fdigenspec, case5, fd_freq=0)
    assert S.shape == (15, 4)


def test_bench_baseline_ab08nd_case1(benchmark, case1):
    out = benchmark(_ab08nd, case1)
    assert out[1] == 4  # normal rank of the 4 x 5 transfer matrix [Gu Gd Gf]


def test_bench_baseline_ab08nd_case5(benchmark, case5):
    out = benchmark(_ab08nd, case5)
    assert out[1] == 5


def test_bench_baseline_ss2tf_case1(benchmark, case1):
    G = benchmark(ct.ss2tf, case1.sys)
    assert G.noutputs == 4


def test_bench_baseline_ss2tf_case5(benchmark, case5):
    G = benchmark(ct.ss2tf, case5.sys)
    assert G.noutputs == 5
