"""Case study CS1_1 of FaultDetectionTools.jl (``Examples/CS1_1.jl``): flight-actuator FDI.

The data (``cs1data.jld2``: the aircraft multiple model ``SYSACM``, the actuator model ``ACT``
and the output-feedback gain ``K``) are read from ``../shared/data/fdt/`` (HDF5 written by
JLD2, read with ``h5py``; matrices are stored column-major); the tests skip where that folder
is absent. No copy of the data is kept in the project.

Setup as in the reference: the nominal model ``SYSACM[7]`` (1-based) in series with
``append(ACT, I_md)``, minimal realisation with ``atol = 1e-6`` (21 states), controls 1..22,
disturbances 23..25, the primary actuators ``[1 2 15 16 17 19 18 20]`` as actuator faults.
What passes is asserted (issue 10: every row of the reference's ``SFDI`` synthesises with the
default options and with the reference's ``atol = 1e-6``, checked against the ab08nd oracle, a
decoupling grid, eigenvalues and ``fdisspec``).
"""

from __future__ import annotations

from pathlib import Path

import control as ct
import numpy as np
import pytest
from fdi_systems import decoupling_error, oracle_least_order

from tvcfdi.fdi import (
    efdisyn,
    fdichkspec,
    fdigenspec,
    fdimodset,
    fdisspec,
    is_fault_detectable,
)
from tvcfdi.fdi.synthesis import DECOUPLING_TOL
from tvcfdi.lti import minreal

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "fdt" / "cs1data.jld2"
h5py = pytest.importorskip("h5py", reason="h5py is needed to read the case-study data")
pytestmark = pytest.mark.skipif(not DATA.is_file(),
                                reason=f"case-study data not found ({DATA}; see issue 10)")

MU, MD = 22, 3
ACT_PRIM = [1, 2, 15, 16, 17, 19, 18, 20]  # 1-based, as in CS1_1.jl
ATOL = 1e-6
NOM = 7  # 1-based index of the nominal model
SFDI = np.array([[0, 1, 1, 1, 1, 0, 1, 0],
                 [1, 0, 1, 1, 0, 1, 1, 0],
                 [1, 1, 0, 1, 1, 0, 1, 0],
                 [1, 1, 1, 0, 1, 1, 0, 0],
                 [1, 1, 1, 1, 0, 0, 0, 0],
                 [0, 0, 0, 0, 0, 0, 0, 1]])


def _system(f, rec):
    A, B, C, D = (np.asarray(f[rec[k]]).T for k in "ABCD")
    assert float(rec["Ts"]) == 0.0  # continuous; E is the identity (UniformScaling)
    return ct.ss(A, B, C, D)


@pytest.fixture(scope="module")
def cs1():
    with h5py.File(DATA, "r") as f:
        act = _system(f, f["ACT"][()])
        models = [_system(f, f[r][()]) for r in f["SYSACM"][()]]
        K = np.asarray(f["K"]).T
    ident = ct.ss(np.zeros((0, 0)), np.zeros((0, MD)), np.zeros((MD, 0)), np.eye(MD))
    G = ct.series(ct.append(act, ident), models[NOM - 1])
    A, B, C, D = minreal(G.A, G.B, G.C, G.D, tol=ATOL)
    m = fdimodset(ct.ss(A, B, C, D), controls=list(range(MU)),
                  disturbances=list(range(MU, MU + MD)), faults=[j - 1 for j in ACT_PRIM])
    return m, models, K


def test_cs1_model(cs1):
    m, models, K = cs1
    assert len(models) == 11 and K.shape == (MU, 10)
    assert m.sys.nstates == 21 and m.sys.noutputs == 10


def test_cs1_1_specification_is_weakly_feasible(cs1):
    # the reference synthesises a filter for every row of SFDI
    m, _, _ = cs1
    rd, orders, least = fdichkspec(m, SFDI, atol=ATOL)
    assert np.all(rd > 0) and np.all(least >= 0)


def test_cs1_1_specification_is_strongly_feasible_at_dc_with_the_default_atol(cs1):
    m, _, _ = cs1
    rd, orders, least = fdichkspec(m, SFDI, fd_gain_tol=1e-3, fd_freq=0.0)
    assert np.all(rd > 0)
    # with atol = 0 the staircase decides every rank (issue 10 saw "inconsistent Kronecker
    # structure" on 5 of 6 rows with atol = 0 before the accumulated-block rank rule)
    assert orders.tolist() == [9, 9, 9, 8, 7, 7] and least.tolist() == [6, 6, 6, 5, 4, 4]


def _check_row(m, Qs, Rs, infos, i, least):
    """Independent checks of the filter of row ``i``: indices = ab08nd's, order = the least
    order of ``fdichkspec``, decoupling on a frequency grid, stability by eigenvalues at the
    margin ``smarg = -0.2``, and the strong structure at DC recomputed from ``R``."""
    dec = [j for j in range(len(m.faults)) if SFDI[i, j] == 0]
    # the left minimal indices are ab08nd's (relative tolerance 1e-8: the model is a minimal
    # realisation at atol = 1e-6, and ab08nd's indices are the same for every tolerance from
    # 1e-8 to 1e-6; at 1e-10 and below it keeps near-cancelled modes, e.g. [1, 1, 1, 12] for
    # row 1); the least order is the smallest index that detects the row's faults
    # (fdichkspec's leastorders, test above: [6, 6, 6, 5, 4, 4])
    assert sorted(infos[0].degs) == oracle_least_order(m, dec, 1e-8)[1]
    assert infos[0].order == least
    assert infos[0].S.astype(int)[0].tolist() == SFDI[i].tolist()
    assert np.linalg.eigvals(Qs[0].sys.A).real.max() <= -0.2 + 1e-9
    assert fdisspec(Rs[0], 0.0, fd_gain_tol=1e-3).astype(int)[0].tolist() == SFDI[i].tolist()
    ev = np.abs(np.linalg.eigvals(m.sys.A))
    ev = ev[ev > 1e-9]
    lams = [1j * w for w in np.logspace(np.log10(ev.min()) - 1, np.log10(ev.max()) + 1, 9)]
    err = decoupling_error(m, Qs[0], list(m.disturbances) + [m.faults[j] for j in dec], lams)
    assert err <= DECOUPLING_TOL


# issue 10: rows 1-3 (least degree 6) used to fail the final structure check and every row with
# the reference's atol = 1e-6 the decoupling acceptance, on the polynomial (monomial) solution
# spaces; degrees above POLY_MAX_DEGREE now use the state-space route (docs/fdi.md, §3)
LEAST = [6, 6, 6, 5, 4, 4]


@pytest.mark.parametrize("i", range(6))
def test_cs1_1_synthesis_with_the_default_atol(cs1, i):
    m, _, _ = cs1
    Qs, Rs, infos = efdisyn(m, SFDI[[i]], fd_gain_tol=1e-3, fd_freq=0.0, sdeg=-5.0,
                            smarg=-0.2)
    _check_row(m, Qs, Rs, infos, i, LEAST[i])


@pytest.mark.parametrize("i", range(6))
def test_cs1_1_synthesis_with_the_reference_options(cs1, i):
    m, _, _ = cs1
    Qs, Rs, infos = efdisyn(m, SFDI[[i]], atol=ATOL, fd_gain_tol=1e-3, fd_freq=0.0,
                            sdeg=-5.0, smarg=-0.2)
    _check_row(m, Qs, Rs, infos, i, LEAST[i])


def test_cs1_1_bank_in_one_call(cs1):
    m, _, _ = cs1
    Qs, Rs, infos = efdisyn(m, SFDI, fd_gain_tol=1e-3, fd_freq=0.0, sdeg=-5.0, smarg=-0.2)
    assert [i.order for i in infos] == LEAST


def test_cs1_1_specification_is_strongly_feasible_at_dc(cs1):
    # the reference's options: every row feasible, as in the reference. Issue 10 saw row
    # [1 1 1 1 0 0 0 0] called infeasible: the strong constraint was decided by a new SVD of
    # the stacked polynomial equations, where atol = 1e-6 also cut the equations' own small
    # singular values; it is now measured on the solution space (constraint_is_active)
    m, _, _ = cs1
    rd, _, _ = fdichkspec(m, SFDI, atol=ATOL, fd_gain_tol=1e-3, fd_freq=0.0)
    assert np.all(rd > 0)


def _rows(S) -> set[tuple[int, ...]]:
    return {tuple(int(x) for x in r) for r in np.atleast_2d(S).tolist()}


def test_cs1_1_achievable_signatures_include_the_specification(cs1):
    # fdigenspec without the 2^8 enumeration (issue 10, item 5: 468 s before, now ~0.2 s):
    # the reference's SFDI rows are all weakly achievable, every fault is detectable
    m, _, _ = cs1
    weak = _rows(fdigenspec(m))
    assert _rows(SFDI) <= weak
    assert is_fault_detectable(m)
    assert np.array(sorted(weak)).any(axis=0).all()


@pytest.mark.slow
def test_cs1_1_every_achievable_signature_is_feasible(cs1):
    # the defining property, on each row: fdichkspec (the polynomial nullspace, an
    # independent computation) finds a filter for it
    m, _, _ = cs1
    S = fdigenspec(m)
    rd, _, _ = fdichkspec(m, S, minimal=False)
    assert np.all(rd > 0)


@pytest.mark.slow
def test_cs1_1_strong_signatures(cs1):
    m, _, _ = cs1
    opts = dict(fd_freq=0.0, fd_gain_tol=1e-3)
    strong = _rows(fdigenspec(m, **opts))
    assert _rows(SFDI) <= strong <= _rows(fdigenspec(m))
