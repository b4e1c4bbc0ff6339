"""Benchmarks of the generic FDI layer on the TVC models of the paper.

* ``efdisyn`` on TVC case 1 (outputs theta_m, omega_m, y_a, i_q; sensor faults on
  omega_m, y_a, i_q; SFDI = I3, poles at -10, strong detection at 0);
* ``fdigenspec`` on TVC case 5 (outputs theta_m, omega_m, y_a, i_q, F_e; faults on
  omega_m, y_a, i_q, F_e; strong signatures at 0);
* baselines on the same plants: slycot ``ab08nd`` (zeros and Kronecker structure of the
  system pencil, one call) and ``control.ss2tf`` (transfer-matrix conversion);
* the same ``efdisyn`` and ``fdigenspec`` calls with the one-thread BLAS limit of the entry
  points switched off (``tvcfdi.lti.blas_threads(None)``: OpenBLAS at its default thread
  count), in the same run, so the cost of oversubscribed BLAS threads is measured beside
  the default (pytest-benchmark groups ``efdisyn-case1`` and ``fdigenspec-case5``).

* ``fdigenspec`` on case study CS1_1 of FaultDetectionTools.jl (21 states, 10 outputs, 22
  controls, 3 disturbances, 8 actuator faults; weak, and strong at 0 with
  ``fd_gain_tol=1e-3``), skipped where FaultDetectionTools.jl's data file ``cs1data.jld2``
  (its case studies' data, not shipped here) is not beside the checkout or ``h5py`` is
  absent, and on the linearised Boeing 747 of the reference's ``test_fdigenspec.jl`` (5
  states, 9 controls, 5 faults, with the reference's options), each with ``ab08nd`` and
  ``ss2tf`` on the same plant in the same run (groups ``fdigenspec-cs1``,
  ``fdigenspec-b747``).

The TVC plants come from ``tvcfdi.tvc.synthesis_model(load_params(), case=...)`` (the real
parameter set; benchmarks may import ``tvcfdi.tvc``, the library may not).
Run: ``.venv/bin/python -m pytest benchmarks -k bench_fdi --benchmark-only -o addopts=""``
(pointing pytest at the file itself collects it twice, through benchmarks/conftest.py).
"""

from __future__ import annotations

from pathlib import Path

import control as ct
import numpy as np
import pytest
import slycot

from tvcfdi.fdi import efdisyn, fdigenspec, fdimodset
from tvcfdi.lti import blas_thread_counts, blas_threads, minreal
from tvcfdi.tvc import load_params, synthesis_model


def _case(case: str):
    G = synthesis_model(load_params(), case=case)
    faults = [n for n in G.input_labels if n.startswith("f_")]
    return fdimodset(G, controls=["v_q"], disturbances=["d"], faults=faults)


@pytest.fixture(scope="module")
def case1():
    return _case("case1")


@pytest.fixture(scope="module")
def case5():
    return _case("case5")


def _ab08nd(sysm):
    A, B, C, D = sysm.matrices()
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    return slycot.ab08nd(n, m, p, A, B, C, D, ldwork=4 * (n + max(m, p)) ** 2 + 8 * (n + m + p)
                         + 64)


@pytest.mark.benchmark(group="efdisyn-case1")
def test_bench_efdisyn_case1(benchmark, case1):
    Qs, Rs, infos = benchmark(efdisyn, case1, np.eye(3), poles=[-10], fd_freq=0)
    assert [i.order for i in infos] == [1, 0, 1]


@pytest.mark.benchmark(group="efdisyn-case1")
def test_bench_efdisyn_case1_blas_default_threads(benchmark, case1):
    with blas_threads(None):
        Qs, Rs, infos = benchmark(efdisyn, case1, np.eye(3), poles=[-10], fd_freq=0)
    assert [i.order for i in infos] == [1, 0, 1]


@pytest.mark.benchmark(group="fdigenspec-case5")
def test_bench_fdigenspec_case5(benchmark, case5):
    S = benchmark(fdigenspec, case5, fd_freq=0)
    assert S.shape == (15, 4)


@pytest.mark.benchmark(group="fdigenspec-case5")
def test_bench_fdigenspec_case5_blas_default_threads(benchmark, case5):
    benchmark.extra_info["blas_threads"] = blas_thread_counts()
    with blas_threads(None):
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


CS1_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "fdt" / "cs1data.jld2"


def _jld2_system(f, rec):
    A, B, C, D = (np.asarray(f[rec[k]]).T for k in "ABCD")  # column-major in JLD2
    return ct.ss(A, B, C, D)


@pytest.fixture(scope="module")
def cs1():
    """CS1_1 as in tests/fdi/test_fdi_cs1.py: nominal model 7 in series with the actuators."""
    h5py = pytest.importorskip("h5py")
    if not CS1_DATA.is_file():
        pytest.skip(f"case-study data not found ({CS1_DATA})")
    mu, md = 22, 3
    with h5py.File(CS1_DATA, "r") as f:
        act = _jld2_system(f, f["ACT"][()])
        nominal = _jld2_system(f, f[f["SYSACM"][()][6]][()])
    ident = ct.ss(np.zeros((0, 0)), np.zeros((0, md)), np.zeros((md, 0)), np.eye(md))
    G = ct.series(ct.append(act, ident), nominal)
    A, B, C, D = minreal(G.A, G.B, G.C, G.D, tol=1e-6)
    return fdimodset(ct.ss(A, B, C, D), controls=list(range(mu)),
                     disturbances=list(range(mu, mu + md)),
                     faults=[j - 1 for j in [1, 2, 15, 16, 17, 19, 18, 20]])


@pytest.mark.benchmark(group="fdigenspec-cs1")
def test_bench_fdigenspec_cs1_weak(benchmark, cs1):
    S = benchmark.pedantic(fdigenspec, args=(cs1,), rounds=5, iterations=1)
    assert S.shape == (55, 8)


@pytest.mark.benchmark(group="fdigenspec-cs1")
def test_bench_fdigenspec_cs1_strong(benchmark, cs1):
    S = benchmark.pedantic(fdigenspec, args=(cs1,), kwargs=dict(fd_freq=0.0, fd_gain_tol=1e-3),
                           rounds=3, iterations=1)
    assert S.shape == (55, 8)  # 53 (monomial spaces), 54 (before weak-structure directions)


@pytest.mark.benchmark(group="fdigenspec-cs1")
def test_bench_baseline_ab08nd_cs1(benchmark, cs1):
    out = benchmark(_ab08nd, cs1)
    assert out[1] == 7  # normal rank of the 10 x 33 [Gu Gd Gf] (the faults are control columns)


@pytest.mark.benchmark(group="fdigenspec-cs1")
def test_bench_baseline_ss2tf_cs1(benchmark, cs1):
    G = benchmark(ct.ss2tf, cs1.sys)
    assert G.noutputs == 10


@pytest.fixture(scope="module")
def b747():
    """Linearised Boeing 747 (Varga 2007), as in FaultDetectionTools.jl's test_fdigenspec.jl."""
    A = np.array([[-0.4861, 0.000317, -0.5588, 0, -2.04e-6],
                  [0, -0.0199, 3.0796, -9.8048, 8.98e-5],
                  [1.0053, -0.0021, -0.5211, 0, 9.30e-6],
                  [1, 0, 0, 0, 0],
                  [0, 0, -92.6, 92.6, 0]])
    Bu = np.zeros((5, 9))
    Bu[0] = [-0.1455, -0.1455, -0.1494, -0.1494, -1.2860, 0.0013, 0.0035, 0.0035, 0.0013]
    Bu[1] = [0, 0, 0, 0, -0.3122, 0.1999, 0.1999, 0.1999, 0.1999]
    Bu[2] = [-0.0071, -0.0071, -0.0074, -0.0074, -0.0676, -0.0004, -0.0004, -0.0004, -0.0004]
    C = np.array([[0, 0, 1, 0, 0], [0, -0.0199, 3.0796, -9.8048, 8.98e-5], [0, 0, 0, 1, 0],
                  [1, 0, 0, 0, 0], [0, 0, -92.6, 92.6, 0], [0, 0, 0, 0, 1]])
    Du = np.zeros((6, 9))
    Du[1] = Bu[1]
    sys = ct.ss(A, np.hstack([Bu, Bu[:, :5]]), C, np.hstack([Du, Du[:, :5]]))
    return fdimodset(sys, controls=list(range(9)), faults=list(range(9, 14)))


@pytest.mark.benchmark(group="fdigenspec-b747")
def test_bench_fdigenspec_b747_weak(benchmark, b747):
    S = benchmark(fdigenspec, b747, atol=1e-7, fd_tol=1e-5)
    assert S.shape == (7, 5)


@pytest.mark.benchmark(group="fdigenspec-b747")
def test_bench_fdigenspec_b747_strong(benchmark, b747):
    S = benchmark(fdigenspec, b747, atol=1e-8, fd_tol=1e-5, fd_gain_tol=1e-5, fd_freq=[0, 1])
    assert S.shape == (4, 5)


@pytest.mark.benchmark(group="fdigenspec-b747")
def test_bench_baseline_ab08nd_b747(benchmark, b747):
    out = benchmark(_ab08nd, b747)
    assert out[1] == 3  # normal rank of the 6 x 14 [Gu Gf] (three states driven)


@pytest.mark.benchmark(group="fdigenspec-b747")
def test_bench_baseline_ss2tf_b747(benchmark, b747):
    G = benchmark(ct.ss2tf, b747.sys)
    assert G.noutputs == 6


# --- efdisyn against the plant order (issue 10, items 4 and 5) -------------------------------
# The random plants of the issue: np.random.seed(n); control.rss(n, 4, 2), control input 0,
# disturbance input 1, sensor faults on outputs 0..2, SFDI = I3, default options; the least
# order of each row is about n - 1. Each order n has its group with the two baselines on the
# same plant in the same run (ss2tf of the whole plant and one ab08nd call).
SCALING_ORDERS = [5, 10, 20, 40, 80]


def _issue_plant(n: int):
    state = np.random.get_state()  # noqa: NPY002 - control.rss uses the global generator
    np.random.seed(n)  # noqa: NPY002 - the issue's plants are defined by this seed
    G = ct.rss(n, 4, 2)
    np.random.set_state(state)  # noqa: NPY002
    return fdimodset(ct.ss(G.A, G.B, G.C, G.D), controls=[0], disturbances=[1],
                     faults_sen=[0, 1, 2])


@pytest.fixture(scope="module", params=SCALING_ORDERS, ids=lambda n: f"n{n}")
def issue_plant(request):
    return request.param, _issue_plant(request.param)


def test_bench_efdisyn_scaling(benchmark, issue_plant):
    n, m = issue_plant
    benchmark.group = f"efdisyn-rss-n{n:02d}"
    benchmark.extra_info["n"] = n
    Qs, Rs, infos = benchmark.pedantic(efdisyn, args=(m, np.eye(3)), rounds=3 if n >= 40 else 5,
                                       iterations=1)
    benchmark.extra_info["orders"] = [i.order for i in infos]
    assert len(infos) == 3


def test_bench_efdisyn_scaling_baseline_ss2tf(benchmark, issue_plant):
    n, m = issue_plant
    benchmark.group = f"efdisyn-rss-n{n:02d}"
    G = benchmark.pedantic(ct.ss2tf, args=(m.sys,), rounds=3 if n >= 40 else 5, iterations=1)
    assert G.noutputs == 4


def test_bench_efdisyn_scaling_baseline_ab08nd(benchmark, issue_plant):
    n, m = issue_plant
    benchmark.group = f"efdisyn-rss-n{n:02d}"
    out = benchmark(_ab08nd, m)
    assert out[1] == 4
