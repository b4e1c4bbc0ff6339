"""Case study CS1_2 of FaultDetectionTools.jl (``Examples/CS1_2.jl``): flight-actuator FDI
with local measurements of the control-surface angles (Varga 2017, §8.2, Table 8.3).

Setup as in the reference: each of the 11 aircraft models ``SYSACM[i]`` in series with
``append(ACT, I_md)`` and with the 8 primary actuator positions added as measurements
(outputs ``[delta_prim; y]``, 18 in all), minimal realisation with ``atol = 1e-6``; controls
1..22, disturbances 23..25, actuator faults on the primary actuators. Data are read by
``fdt_data`` from ``../shared/data/fdt/cs1data.jld2``; the module skips without them.

Every ``@test`` of the reference is asserted here on the same property; the reference's
scaling of the residuals (``fdt_data.reference_scale``) is applied where its numbers depend
on it. Convention differences are explained where they matter.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import oracle_least_order
from fdt_data import (
    columns,
    extended,
    positive_feedback,
    read,
    reference_scale,
    skip_without,
    static,
    vstack,
)

from tvcfdi.fdi import efdisyn, fdifeval, fdigenspec, fdimodset, fdisspec, fditspec
from tvcfdi.lti import hinfnorm, minreal

pytest.importorskip("h5py", reason="h5py is needed to read the case-study data")
pytestmark = skip_without("cs1data.jld2")

MU, MD = 22, 3
ACT_PRIM = [1, 2, 15, 16, 17, 19, 18, 20]  # 1-based, as in CS1_2.jl
MF = len(ACT_PRIM)
P_AC = 10  # aircraft outputs
ATOL = 1e-6
NOM = 7  # 1-based index of the nominal model
IND_U = list(range(MU))  # feedback inputs (controls)
IND_Y = [MF + k for k in range(P_AC)]  # feedback outputs: the aircraft outputs
SFDI = np.eye(MF, dtype=int)
# Part 3 options of the reference: efdisyn(...; atol, FDGainTol=0.01, FDfreq=0, rdim=1,
# sdeg=-5, smarg=-1)
SYN = dict(atol=ATOL, fd_gain_tol=0.01, fd_freq=0.0, rdim=1, sdeg=-5.0, smarg=-1.0)
# a frequency grid for the checks that the reference makes with iszero on minimal
# realisations (the open-loop aircraft has a pole at 0, so H-inf norms of products with
# the open-loop plant are infinite before that pole is removed)
W = np.logspace(-3, 3, 61)


def _grid_peak(sys: ct.StateSpace) -> float:
    return max(np.linalg.norm(sys(1j * w), 2) for w in W)


@pytest.fixture(scope="module")
def cs1_2():
    act, models, K = read("cs1data.jld2", "ACT", "SYSACM", "K")
    front = ct.append(act, static(np.eye(MD)))
    sel = np.eye(MU + MD)[[j - 1 for j in ACT_PRIM]]
    fmodels = []
    for G in models:
        # [ee[act_prim, :]; SYSACM[i]] * append(ACT, I_md), then gir(...; atol)
        meas = ct.ss(G.A, G.B, np.vstack([np.zeros((MF, G.nstates)), G.C]), np.vstack([sel, G.D]))
        S = ct.series(front, meas)
        A, B, C, D = minreal(S.A, S.B, S.C, S.D, tol=ATOL)
        fmodels.append(fdimodset(ct.ss(A, B, C, D), controls=IND_U,
                                 disturbances=list(range(MU, MU + MD)),
                                 faults=[j - 1 for j in ACT_PRIM]))
    return fmodels, K


@pytest.fixture(scope="module")
def design(cs1_2):
    fmodels, _ = cs1_2
    Qs, Rs, infos = efdisyn(fmodels[NOM - 1], SFDI, **SYN)
    # the reference's residuals: tvcfdi's times the reference's scaling (unit DC gain of the
    # weakest detected fault, positive sign); both conventions give unit gains here
    scales = [reference_scale(R, row) for R, row in zip(Rs, SFDI, strict=True)]
    Qtot = vstack([ct.ss(Q.sys.A, Q.sys.B, c * Q.sys.C, c * Q.sys.D)
                   for Q, c in zip(Qs, scales, strict=True)])
    Rtil = vstack([columns(R.sys, R.faults) * c for R, c in zip(Rs, scales, strict=True)])
    return Qs, Rs, infos, scales, Qtot, Rtil


def test_cs1_2_model(cs1_2):
    fmodels, K = cs1_2
    assert len(fmodels) == 11 and K.shape == (MU, P_AC)
    for m in fmodels:
        assert m.sys.noutputs == MF + P_AC and m.sys.ninputs == MU + MD + MF


def test_cs1_2_closed_loop_stability_margin(cs1_2):
    # @test sdeg_cloop < 0: u = K y + v (positive feedback of the aircraft outputs) is
    # stable for every model
    fmodels, K = cs1_2
    sdeg_cloop = -5.0
    for m in fmodels:
        cl = positive_feedback(m.sys, K, IND_U, IND_Y)
        sdeg_cloop = max(sdeg_cloop, float(np.linalg.eigvals(cl.A).real.max()))
    assert sdeg_cloop < 0


@pytest.mark.slow
def test_cs1_2_every_signature_is_strongly_achievable(cs1_2):
    # @test size(S_strong, 1) == 2^mf - 1, with atol, FDtol = 1e-5, FDGainTol = 1e-3, FDfreq = 0
    # (CS1_2.jl: sdeg = -0.05; CS1_2_noplot.jl: -0.01; tvcfdi's result does not depend on it)
    fmodels, _ = cs1_2
    S = fdigenspec(fmodels[NOM - 1], atol=ATOL, fd_tol=1e-5, fd_gain_tol=1e-3, fd_freq=0.0,
                   sdeg=-0.05)
    assert S.shape == (2**MF - 1, MF)
    assert len({tuple(r) for r in S.tolist()}) == 2**MF - 1


def test_cs1_2_every_signature_is_weakly_achievable(cs1_2):
    # the fast part of the check above (strong rows are a subset of the weak ones)
    fmodels, _ = cs1_2
    S = fdigenspec(fmodels[NOM - 1], atol=ATOL, fd_tol=1e-5)
    assert len({tuple(r) for r in S.tolist()}) == 2**MF - 1


def test_cs1_2_synthesis_orders_and_poles(cs1_2, design):
    # the reference prints the orders; they are checked against the least order from the
    # left Kronecker indices (slycot ab08nd) of [Gu Gd Gf_dec; I 0 0]
    fmodels, _ = cs1_2
    Qs, Rs, infos, _, _, _ = design
    for i, (Q, info) in enumerate(zip(Qs, infos, strict=True)):
        least, _ = oracle_least_order(fmodels[NOM - 1], [j for j in range(MF) if j != i])
        assert Q.order == info.order == least
        assert np.all(np.linalg.eigvals(Q.sys.A).real <= SYN["smarg"])


def test_cs1_2_open_loop_synthesis_conditions(cs1_2, design):
    # @test iszero(Qtot*syse[nom][:, 1:mu+md]; atol) && iszero(Qtot*syse[nom][:, faults] -
    # Rftilde; atol) && isequal(fditspec_(Rftilde; FDfreq, atol), SFDI)
    fmodels, _ = cs1_2
    Qs, Rs, _, _, Qtot, Rtil = design
    m = fmodels[NOM - 1]
    prod = ct.series(extended(m), Qtot)
    ud = columns(prod, range(MU + MD))
    fdiff = columns(prod, [MU + MD + j for j in range(MF)]) - Rtil
    for sys in (ud, fdiff):
        A, B, C, D = minreal(sys.A, sys.B, sys.C, sys.D, tol=ATOL)  # gir(...; atol)
        assert A.shape[0] == 0 and np.abs(D).max() < ATOL
        assert _grid_peak(sys) < ATOL
    # the same through tvcfdi's own internal form of the bank
    for R, Rf in zip(Rs, fdifeval(Qs, m), strict=True):
        assert _grid_peak(columns(Rf.sys, range(MU + MD))) < ATOL
        assert _grid_peak(columns(Rf.sys, Rf.faults) - columns(R.sys, R.faults)) < ATOL
    # the achieved structure (the reference's fditspec_ with FDfreq = 0: weak and at DC)
    assert np.vstack([fditspec(R) for R in Rs]).astype(int).tolist() == SFDI.tolist()
    assert np.vstack([fdisspec(R, fd_freq=0.0) for R in Rs]).astype(int).tolist() == SFDI.tolist()


def test_cs1_2_residual_normalisation(design):
    # convention: tvcfdi scales each residual to unit largest fault peak gain, its largest
    # detected-fault gain at the first detection frequency positive (docs/fdi.md,
    # Conventions); the reference (efdsyn, FDfreq containing 0) to unit DC gain of its weakest
    # detected fault, that entry positive. For these first-order channels of one fault each
    # the peak gain is the DC gain, so the two coincide
    _, Rs, _, scales, _, _ = design
    for R in Rs:
        assert hinfnorm(columns(R.sys, R.faults)) == pytest.approx(1.0, rel=1e-9)
    assert np.allclose(scales, 1.0, rtol=1e-9, atol=0)


def _table_8_3(fmodel, K, Qtot, Rtil):
    cl = positive_feedback(extended(fmodel), K, IND_U, IND_Y)
    Rtot = ct.series(cl, Qtot)
    nu = hinfnorm(columns(Rtot, range(MU)))
    nd = hinfnorm(columns(Rtot, range(MU, MU + MD)))
    nf = hinfnorm(columns(Rtot, range(MU + MD, MU + MD + MF)) - Rtil)
    return nu, nd, nf


def test_cs1_2_closed_loop_robustness_nominal(cs1_2, design):
    # Table 8.3, @test NormRu[nom] < 1e-6 && NormRd[nom] < 1e-6 && NormRfmRfnom[nom] < 1e-6
    fmodels, K = cs1_2
    *_, Qtot, Rtil = design
    nu, nd, nf = _table_8_3(fmodels[NOM - 1], K, Qtot, Rtil)
    assert nu < 1e-6 and nd < 1e-6 and nf < 1e-6


def test_cs1_2_closed_loop_robustness_all_models(cs1_2, design):
    # beyond the reference's @test (it prints Table 8.3 for all 11 models, asserts the
    # nominal one): the least-order filters read the local position measurements and the
    # commands only, which the actuator model ACT relates in the same way in every flight
    # condition, so the filter designed on the nominal model decouples u, d exactly on all
    # of them
    fmodels, K = cs1_2
    Qs, *_, Qtot, Rtil = design
    for Q in Qs:
        qy_aircraft = columns(Q.sys, IND_Y)
        assert hinfnorm(qy_aircraft) <= 1e-9 * hinfnorm(Q.sys)
    for m in fmodels:
        assert max(_table_8_3(m, K, Qtot, Rtil)) < 1e-6
